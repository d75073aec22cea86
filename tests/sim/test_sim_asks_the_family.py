"""The simulator asks the protocol family record (armctl.protocol.families) what a servo
does; it never compares a protocol or vendor name (issue 23 item 2)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from armctl.errors import ConfigError
from armctl.protocol.families import FAMILIES
from armctl.protocol.tables import Register, get_model
from armctl.sim.register_units import from_ticks, to_ticks

SIM = Path(__file__).resolve().parents[2] / "armctl" / "sim"
NAMES = {spelling for f in FAMILIES.values() for spelling in (f.name, f.vendor, *f.aliases)}


def _names_in(node: ast.AST) -> set[str]:
    items = node.elts if isinstance(node, (ast.Tuple, ast.List, ast.Set)) else [node]
    return {n.value for n in items if isinstance(n, ast.Constant) and n.value in NAMES}


def test_no_module_of_the_simulator_compares_a_protocol_name():
    found = []
    for path in sorted(SIM.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Compare) and any(
                    _names_in(side) for side in (node.left, *node.comparators)):
                found.append(f"{path.relative_to(SIM.parent.parent)}:{node.lineno}")
    assert not found, f"protocol names compared (ask the family record): {found}"


def test_rate_registers_convert_in_the_units_their_table_writes():
    xl = get_model("XL430-W250")
    tpr = 2 * 3.141592653589793 / xl.radians_per_tick
    pv = xl.register("profile_velocity")  # 0.229 rev/min
    assert to_ticks(100, pv, tpr) == 100 * 0.229 / 60.0 * tpr
    assert from_ticks(to_ticks(100, pv, tpr), pv, tpr) == pytest.approx(100)
    sts = get_model("STS3215")
    assert to_ticks(7, sts.register("acceleration"), 4096.0) == 700.0  # 100 step/s^2
    assert to_ticks(5, get_model("SCS0009").register("goal_speed"), 1024.0) == 5.0  # no unit


def test_a_register_without_a_rate_unit_is_refused_naming_it():
    current = Register("present_current", 126, 2, "R", unit="2.69 mA")
    with pytest.raises(ConfigError, match=r"present_current.*2\.69 mA"):
        to_ticks(1, current, 4096.0)
