"""The dependency rule: ``planner/`` is a pure numeric core and never imports I/O packages."""

from __future__ import annotations

import ast
from pathlib import Path

BANNED = {"gcs", "zenoh", "mavsdk", "pymavlink", "asyncio", "rasterio", "sqlite3", "socket"}
ROOT = Path(__file__).resolve().parent.parent


def imported_top_level_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_planner_never_imports_io_packages() -> None:
    files = sorted((ROOT / "planner").rglob("*.py"))
    assert len(files) > 5
    offenders = {str(f.relative_to(ROOT)): imported_top_level_modules(f) & BANNED for f in files}
    assert {f: bad for f, bad in offenders.items() if bad} == {}


def test_the_checker_sees_banned_imports(tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text("import numpy\nfrom zenoh import Session\nimport gcs.config.load\n")
    assert imported_top_level_modules(probe) & BANNED == {"zenoh", "gcs"}


def test_sitl_mocks_import_only_pymavlink_and_stdlib() -> None:
    allowed_third_party = {"pymavlink"}
    project = {"planner", "gcs"}
    for f in (ROOT / "sitl_mocks").rglob("*.py"):
        mods = imported_top_level_modules(f)
        assert not mods & project, f
        third = {m for m in mods if m not in _stdlib() and m != "sitl_mocks"}
        assert third <= allowed_third_party, (f, third)


def _stdlib() -> set[str]:
    import sys

    return set(sys.stdlib_module_names) | {"__future__"}
