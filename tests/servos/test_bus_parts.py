"""ServoBus is a facade over parts with one job each (issue 23, item 5): the names others
call stay on the bus, each part stays small, and the bus owns no exchange of its own."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

from armctl.servos import bus as bus_module
from armctl.servos.bus import ServoBus
from armctl.servos.group import GroupIO
from armctl.servos.link import Link
from armctl.servos.packets import Packets
from armctl.servos.presence import Presence
from armctl.servos.roster import Roster
from armctl.servos.servo_io import ServoIO
from armctl.servos.settings import Settings
from armctl.servos.upkeep import Upkeep

# the public methods ServoBus had before the split (armctl/, integrations/, tests/, tools/
# and docs/ call nearly all of them): a contract
BEFORE = {
    "add_servo", "add_shadow", "model", "register", "common_register", "open", "close",
    "set_baudrate", "error_flags", "hardware_error_flags", "status_bytes", "encode", "ping",
    "identify", "read", "read_with_status", "read_regs", "write", "write_with_status", "mirror",
    "sync_write", "sync_read", "bulk_read", "torque", "torque_state", "reg_write", "action",
    "reboot", "scan", "anyone_there", "identify_unknown", "health", "primary_ids", "read_si",
    "recover", "verify", "configure_shadows", "set_operating_mode", "set_profile",
    "write_eeprom", "change_id", "change_baudrate",
}
PARTS = [Roster, Link, Packets, ServoIO, GroupIO, Presence, Settings, Upkeep]


def _public_methods(cls: type) -> set[str]:
    return {n for n, v in vars(cls).items() if callable(v) and not n.startswith("_")}


def test_the_bus_keeps_every_name_it_had():
    assert _public_methods(ServoBus) >= BEFORE


@pytest.mark.parametrize("part", PARTS, ids=lambda c: c.__name__)
def test_each_part_is_small(part):
    assert len(_public_methods(part)) <= 15, sorted(_public_methods(part))


def test_the_facade_only_delegates():
    """Every public method of ServoBus is one statement (a call of a part, maybe returned),
    so behaviour lives in the parts only."""
    tree = ast.parse(Path(inspect.getfile(bus_module)).read_text(encoding="utf-8"))
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "ServoBus")
    for fn in (n for n in cls.body if isinstance(n, ast.FunctionDef)):
        if fn.name.startswith("_") or fn.name == "open":
            continue
        body = [s for s in fn.body if not (isinstance(s, ast.Expr)
                                           and isinstance(s.value, ast.Constant))]
        assert len(body) == 1, f"ServoBus.{fn.name} does more than delegate"
