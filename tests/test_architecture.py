"""The dependency rules: ``planner/`` is a pure numeric core and never imports I/O packages; the flight code
never imports the mocks; the mocks import only pymavlink and the stdlib, with no import cycle among them."""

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


FLIGHT_CODE = ("gcs/config", "gcs/geo", "gcs/planning", "gcs/mission", "gcs/uplink", "gcs/service")


def test_flight_code_never_imports_the_mocks() -> None:
    files = [f for d in FLIGHT_CODE for f in sorted((ROOT / d).rglob("*.py"))]
    assert len(files) > 20
    offenders = [str(f.relative_to(ROOT)) for f in files if "sitl_mocks" in imported_top_level_modules(f)]
    assert offenders == []


def sitl_mocks_imports(path: Path) -> set[str]:
    """The ``sitl_mocks`` modules ``path`` imports, counting every import (``if TYPE_CHECKING:`` ones too)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)  # from sitl_mocks import spec
    modules = {f"sitl_mocks.{f.stem}" for f in (ROOT / "sitl_mocks").glob("*.py")}
    return {n.split(".")[1] for n in names & modules} - {path.stem}


def import_cycle(graph: dict[str, set[str]]) -> list[str]:
    """One cycle of ``graph`` (module -> modules it imports) as a path ``[a, b, ..., a]``; ``[]`` if none."""
    done: set[str] = set()

    def visit(node: str, path: list[str]) -> list[str]:
        if node in path:
            return path[path.index(node) :] + [node]
        if node in done:
            return []
        for nxt in sorted(graph.get(node, ())):
            found = visit(nxt, [*path, node])
            if found:
                return found
        done.add(node)
        return []

    return next((c for c in (visit(n, []) for n in sorted(graph)) if c), [])


def test_sitl_mocks_import_graph_has_no_cycle() -> None:
    graph = {f.stem: sitl_mocks_imports(f) for f in (ROOT / "sitl_mocks").glob("*.py")}
    assert "vehicle" in graph["runner"]  # the checker sees the imports
    assert import_cycle(graph) == []


def test_the_cycle_checker_sees_type_checking_imports(tmp_path: Path) -> None:
    probe = tmp_path / "commands.py"
    probe.write_text("if TYPE_CHECKING:\n    from sitl_mocks.vehicle import MockVehicle\nfrom sitl_mocks import spec\n")
    assert sitl_mocks_imports(probe) == {"vehicle", "spec"}
    assert import_cycle({"commands": {"vehicle"}, "vehicle": {"commands"}}) == ["commands", "vehicle", "commands"]


def _stdlib() -> set[str]:
    import sys

    return set(sys.stdlib_module_names) | {"__future__"}
