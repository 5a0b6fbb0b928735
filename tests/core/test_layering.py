"""The floors of docs/architecture.md, kept true: a package or module of nmm_hri imports only
what stands on a lower floor (any import: at the top, inside a function, under
TYPE_CHECKING). A new upward import fails here; one that must stay for a while goes in
KNOWN_UPWARD with its reason, and one listed there that is gone fails too (strike it)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "src" / "nmm_hri"

# floor -> the top-level packages and modules of nmm_hri on it (docs/architecture.md)
FLOORS: dict[int, tuple[str, ...]] = {
    0: ("errors", "messages", "api", "device", "progress", "cli_lazy"),
    1: ("config", "cli_args", "journal", "vocabulary"),
    2: ("robot", "sensors"),
    3: ("motion", "perception", "speech", "understanding"),
    4: ("verify", "fusion", "session", "sim"),
    5: ("execute", "planning"),
    6: ("pipeline",),
    7: ("runtime",),
    8: ("system",),
    9: ("demo", "nodes", "safety"),
    10: ("bench", "ui", "doctor", "calibrate"),
    11: ("cli",),
}
FLOOR = {unit: floor for floor, units in FLOORS.items() for unit in units}

# (importing file, imported unit) -> why it may run upward for now. Empty: none does.
KNOWN_UPWARD: dict[tuple[str, str], str] = {}


def _unit(path: Path) -> str:
    """The top-level package or module of nmm_hri that a file belongs to."""
    return path.relative_to(PACKAGE).parts[0].removesuffix(".py")


def _imported_units(path: Path) -> set[str]:
    """The nmm_hri units a file of the package imports."""
    package = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if path.name != "__init__.py":
        package = package[:-1]
    return _units_in(path.read_text(encoding="utf-8"), package)


def _units_in(source: str, package: list[str]) -> set[str]:
    """The nmm_hri units that source, a module of package (["nmm_hri", "robot"]), imports:
    absolute and relative imports, anywhere in it."""
    tree = ast.parse(source)
    found: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                names = [".".join([*base, *([node.module] if node.module else [])])]
                if not node.module:  # from . import x: x may be a module of its own
                    names = [f"{names[0]}.{alias.name}" for alias in node.names]
            elif node.module:
                names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
        for name in names:
            parts = name.split(".")
            if parts[0] == "nmm_hri" and len(parts) > 1 and parts[1] in FLOOR:
                found.add(parts[1])
    return found


def _files() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _upward() -> dict[tuple[str, str], int]:
    """(file, imported unit) -> the floor it climbs to, for every import that runs up."""
    found: dict[tuple[str, str], int] = {}
    for path in _files():
        unit = _unit(path)
        if unit == "__init__" or unit == "__main__":
            continue
        for other in _imported_units(path) - {unit}:
            if FLOOR[other] >= FLOOR[unit]:
                found[(str(path.relative_to(PACKAGE)), other)] = FLOOR[other]
    return found


def test_every_unit_stands_on_a_floor() -> None:
    units = {_unit(p) for p in _files()} - {"__init__", "__main__"}
    missing = sorted(units - set(FLOOR))
    assert not missing, (f"not on any floor: {missing}; place each in FLOORS here and in "
                         "docs/architecture.md")


def test_no_import_runs_back_up() -> None:
    upward = _upward()
    new = {k: v for k, v in upward.items() if k not in KNOWN_UPWARD}
    assert not new, "imports that run up (or across one floor): " + "; ".join(
        f"{f} imports {u} (floor {FLOOR[_unit(PACKAGE / f)]} -> {floor})"
        for (f, u), floor in sorted(new.items()))


def test_every_known_exception_is_still_needed() -> None:
    gone = sorted(set(KNOWN_UPWARD) - set(_upward()))
    assert not gone, f"no longer imported upward, strike from KNOWN_UPWARD: {gone}"


def test_the_rule_sees_imports_of_every_form() -> None:
    """The checker itself, on a robot module that reaches up in every way there is."""
    robot = ["nmm_hri", "robot"]
    assert _units_in("def f():\n    from nmm_hri.execute.executor import Executor\n",
                     robot) == {"execute"}
    assert _units_in("import nmm_hri.sim.world\n", robot) == {"sim"}
    assert _units_in("from nmm_hri import runtime\n", robot) == {"runtime"}
    assert _units_in("from ..motion import skills\n", robot) == {"motion"}
    # its own package: no arrow (the rule leaves a unit's own imports out)
    assert _units_in("from . import kinematics\n", robot) == {"robot"}
    assert _units_in("from .kinematics import fk_tool\n", robot) == {"robot"}
