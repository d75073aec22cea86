"""Every unit table is armctl/units.py's (issue 23 item 2): no other module writes a dict of
unit names to factors, so a unit accepted in one place and not in another is a choice of a
subset (``units.pick``) and never two tables that drift."""

from __future__ import annotations

import ast
import math
from pathlib import Path

from armctl import units

ROOT = Path(__file__).resolve().parents[1] / "armctl"
UNIT_NAMES = {*units.METRES, *units.RADIANS, *units.REGISTER_UNITS, *units.STEP_UNITS}


def _tables(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [f"{path.relative_to(ROOT.parent)}:{node.lineno}" for node in ast.walk(tree)
            if isinstance(node, ast.Dict) and any(
                isinstance(k, ast.Constant) and k.value in UNIT_NAMES for k in node.keys)]


def test_no_module_but_units_writes_a_unit_table():
    found = [t for path in sorted(ROOT.rglob("*.py")) if path.name != "units.py"
             or path.parent != ROOT for t in _tables(path)]
    assert not found, f"unit tables outside armctl/units.py: {found}"


def test_the_readers_take_their_documented_subsets():
    from armctl.cli import units as cli_units
    from armctl.config_types import ANGLE_UNITS, LENGTH_UNITS
    from armctl.servos.calibration import unit_to_si

    assert list(LENGTH_UNITS) == ["mm", "m"] and list(ANGLE_UNITS) == ["deg", "rad"]
    assert cli_units.LENGTH_UNITS == {"m": 1.0, "cm": 0.01, "mm": 0.001}
    assert cli_units.ANGLE_UNITS["°"] == cli_units.ANGLE_UNITS["deg"] == math.pi / 180.0
    assert unit_to_si(1, "0.229 rev/min") == 0.229 * 2 * math.pi / 60.0
    assert unit_to_si(2, "1 step/s", 0.5) == 1.0
