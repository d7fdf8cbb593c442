"""The dependency rules: ``planner/`` is a pure numeric core and never imports I/O packages; ``gcs/`` imports
only downward through its layers; the flight code never imports the mocks; the mocks import only pymavlink
and the stdlib; no import cycle anywhere in ``gcs/`` or ``sitl_mocks/`` (TYPE_CHECKING imports included)."""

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


# --- gcs/: layers, no import cycles, flight code free of the mocks --------------------------------------------
# Each gcs subpackage (or top-level module) and the layer it sits in; a module imports only from lower layers or
# from its own subpackage. The entry points (top layer) may also use each other.
LAYERS = {
    "gcs.errors": 0, "gcs.progress": 0, "gcs.mavsdk_log": 0, "gcs.jsonsafe": 0,
    "gcs.config": 1, "gcs.geo": 1,
    "gcs.outputs": 2,
    "gcs.planning": 3, "gcs.mission": 3,
    "gcs.uplink": 4,
    "gcs.service": 5,
    "gcs.inputs": 6,
    "gcs.web": 6,  # the live map: reads the daemon (service); served by `sar-gcs serve` beside it
    "gcs.inputs.gpx": 1,  # a leaf file reader (gcs.errors only): the daemon reads GPX track puts with it
    "gcs.commands": 7, "gcs.bench": 7, "gcs.demo": 7, "gcs.cli": 7, "gcs.__main__": 7,
    "gcs.exercise": 7,  # a simulated incident: runs the daemon (service) beside the mocks, as the demo does
}  # fmt: skip
ENTRY_LAYER = 7
MAY_USE_MOCKS = {"gcs.commands", "gcs.bench", "gcs.demo", "gcs.exercise"}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_imports(source: str, name: str, is_package: bool, known: set[str]) -> set[str]:
    """Every module of ``known`` that module ``name`` (code ``source``) imports, anywhere in the file (functions
    and TYPE_CHECKING blocks too); ``from pkg import mod`` counts as importing ``pkg.mod`` when that is a module."""
    package = name if is_package else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return {m for m in found if m in known and m != name}


def import_graph(*packages: str) -> dict[str, set[str]]:
    files = [f for p in packages for f in (ROOT / p).rglob("*.py")]
    known = {module_name(f) for f in files}
    return {
        module_name(f): project_imports(f.read_text(), module_name(f), f.name == "__init__.py", known) for f in files
    }


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def unit(module: str) -> str:
    """The LAYERS entry ``module`` belongs to."""
    parts = module.split(".")
    return ".".join(parts[:3]) if ".".join(parts[:3]) in LAYERS else ".".join(parts[:2])


def test_no_import_cycles_in_gcs_or_sitl_mocks() -> None:
    graph = import_graph("gcs", "sitl_mocks")
    assert len(graph) > 80
    assert cycles(graph) == []


def test_gcs_imports_only_downward() -> None:
    graph = import_graph("gcs")
    assert {unit(m) for m in graph if m != "gcs"} <= set(LAYERS), "a new gcs subpackage needs a layer"
    upward = []
    for source, targets in graph.items():
        if source == "gcs":
            continue
        for target in targets:
            if target == "gcs" or unit(target) == unit(source):
                continue
            s, t = LAYERS[unit(source)], LAYERS[unit(target)]
            if not (t < s or (s == t == ENTRY_LAYER)):
                upward.append(f"{source} -> {target}")
    assert upward == []


def test_flight_code_never_imports_the_mocks() -> None:
    graph = import_graph("gcs", "sitl_mocks")
    offenders = sorted(
        f"{source} -> {target}"
        for source, targets in graph.items()
        if source.startswith("gcs") and unit(source) not in MAY_USE_MOCKS
        for target in targets
        if target.startswith("sitl_mocks")
    )
    assert offenders == []


def test_the_graph_checks_see_what_they_look_for() -> None:
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []
    known = {"gcs.service", "gcs.service.daemon", "gcs.mission.items", "gcs.errors"}
    code = (
        "from typing import TYPE_CHECKING\nfrom ..mission import items\n"
        "def f() -> None:\n    import gcs.errors\nif TYPE_CHECKING:\n    from gcs.service import daemon\n"
    )
    assert project_imports(code, "gcs.uplink.probe", False, known) == known
