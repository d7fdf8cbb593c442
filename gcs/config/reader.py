"""Typed, validated access to one TOML table: the one reader every config section is parsed with.

Each error names the dotted key, the value received and the unit expected.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from gcs.errors import ConfigError
from planner.errors import InvalidScenarioError


class TableReader:
    """Typed access to one TOML table, with the dotted path for error messages."""

    def __init__(self, data: dict[str, Any], path: str) -> None:
        self.data = data
        self.path = path

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def raw(self, name: str) -> Any:
        if name not in self.data:
            raise ConfigError(self.key(name), "missing")
        return self.data[name]

    def table(self, name: str) -> TableReader:
        value = self.raw(name)
        if not isinstance(value, dict):
            raise ConfigError(self.key(name), f"must be a table, got {value!r}")
        return TableReader(value, self.key(name))

    def tables(self, name: str, fields: set[str]) -> list[TableReader]:
        value = self.raw(name)
        if not isinstance(value, list):
            raise ConfigError(self.key(name), f"must be an array of tables, got {value!r}")
        readers = []
        for i, item in enumerate(value):
            path = f"{self.key(name)}[{i}]"
            if not isinstance(item, dict):
                raise ConfigError(path, f"must be a table, got {item!r}")
            unknown = set(item) - fields
            if unknown:
                raise ConfigError(f"{path}.{sorted(unknown)[0]}", f"unknown key (known: {sorted(fields)})")
            readers.append(TableReader(item, path))
        return readers

    def number(self, name: str, unit: str, check: Callable[[float], bool] = np.isfinite, what: str = "") -> float:
        value = self.raw(name)
        if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
            raise ConfigError(self.key(name), f"must be a finite number in {unit}, got {value!r}")
        if not check(float(value)):
            raise ConfigError(self.key(name), f"must be {what} {unit}, got {value!r} {unit}")
        return float(value)

    def integer(self, name: str, minimum: int = 0) -> int:
        value = self.raw(name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(self.key(name), f"must be an integer, got {value!r}")
        if value < minimum:
            raise ConfigError(self.key(name), f"must be >= {minimum}, got {value!r}")
        return value

    def text(self, name: str, choices: tuple[str, ...] | None = None) -> str:
        value = self.raw(name)
        if not isinstance(value, str):
            raise ConfigError(self.key(name), f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise ConfigError(self.key(name), f"must be one of {list(choices)}, got {value!r}")
        return value

    def flag(self, name: str) -> bool:
        value = self.raw(name)
        if not isinstance(value, bool):
            raise ConfigError(self.key(name), f"must be true or false, got {value!r}")
        return value

    def numbers(self, name: str, unit: str, length: int | None = None) -> tuple[float, ...]:
        value = self.raw(name)
        ok = isinstance(value, list) and all(
            isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) for v in value
        )
        if not ok or (length is not None and len(value) != length):
            shape = f"{length} " if length is not None else ""
            raise ConfigError(self.key(name), f"must be a list of {shape}finite numbers in {unit}, got {value!r}")
        return tuple(float(v) for v in value)

    def strings(self, name: str) -> tuple[str, ...]:
        value = self.raw(name)
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            raise ConfigError(self.key(name), f"must be a list of non-empty strings, got {value!r}")
        return tuple(value)

    def point(self, name: str) -> tuple[float, float]:
        x, y = self.numbers(name, "m", 2)
        return (x, y)

    def polygon(self, name: str) -> list[tuple[float, float]]:
        value = self.raw(name)
        if not isinstance(value, list) or not all(isinstance(v, list) and len(v) == 2 for v in value):
            raise ConfigError(self.key(name), f"must be a list of [x, y] pairs in m, got {value!r}")
        points = []
        for i, v in enumerate(value):
            if not all(isinstance(c, int | float) and not isinstance(c, bool) and np.isfinite(c) for c in v):
                raise ConfigError(f"{self.key(name)}[{i}]", f"must be finite numbers in m, got {v!r}")
            points.append((float(v[0]), float(v[1])))
        return points

    @contextmanager
    def building(self) -> Iterator[None]:
        """Turn a dataclass validation error into a ConfigError under this table's path."""
        try:
            yield
        except InvalidScenarioError as err:
            field = err.field
            key = field if ("." in field or not field) else self.key(field)
            raise ConfigError(key, str(err).split(": ", 1)[-1]) from None


def positive(x: float) -> bool:
    return x > 0


def non_negative(x: float) -> bool:
    return x >= 0


# One Zenoh key chunk, no wildcards or verbatim chunks; also what may appear in a file name.
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.:-]{0,63}$")


def check_identifier(value: str, key: str) -> str:
    """``value`` if it is a valid id (one key chunk: letters, digits, ``_ . : -``; 1-64 chars), else raise."""
    if not _ID_RE.match(value):
        raise ConfigError(
            key,
            f"must be 1-64 letters, digits, '_', '.', ':' or '-' (not starting with one of "
            f"the last four), got {value!r}",
        )
    return value
