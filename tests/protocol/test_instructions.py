"""The instruction codes and the broadcast id are written once, in armctl/protocol/
(issue 23 item 2): the host side (servos/) and the device side (sim/) import them, and no
module outside protocol/ assigns one of their names or writes 0xFE as a number."""

from __future__ import annotations

import ast
import io
import tokenize
from pathlib import Path

from armctl.protocol import instructions

ROOT = Path(__file__).resolve().parents[2] / "armctl"
CODES = {name for name in vars(instructions) if name.isupper()}


def _outside_protocol() -> list[Path]:
    return [p for p in sorted(ROOT.rglob("*.py")) if "protocol" not in p.relative_to(ROOT).parts]


def _assigned(path: Path) -> list[str]:
    found = []
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, ast.AnnAssign) else []
        for t in targets:
            names = [e.id for e in ast.walk(t) if isinstance(e, ast.Name)]
            found += [f"{path.relative_to(ROOT.parent)}:{node.lineno} {n}" for n in names
                      if n in CODES or n.startswith("INST_")]
    return found


def _broadcast_literals(path: Path) -> list[str]:
    tokens = tokenize.generate_tokens(io.StringIO(path.read_text(encoding="utf-8")).readline)
    return [f"{path.relative_to(ROOT.parent)}:{t.start[0]}" for t in tokens
            if t.type == tokenize.NUMBER and t.string.lower() == "0xfe"]


def test_no_instruction_code_is_defined_outside_protocol():
    found = [f for p in _outside_protocol() for f in _assigned(p)]
    assert not found, f"instruction codes defined outside armctl/protocol/: {found}"


def test_the_broadcast_id_is_named_not_written():
    found = [f for p in _outside_protocol() for f in _broadcast_literals(p)]
    assert not found, f"0xFE written outside armctl/protocol/ (use BROADCAST_ID): {found}"


def test_both_sides_read_the_same_codes():
    from armctl.servos import bus
    from armctl.sim import wire

    assert wire.PING == instructions.PING and wire.BROADCAST_ID == instructions.BROADCAST_ID
    assert bus.inst is instructions
    assert wire.INSTRUCTION_NAMES[instructions.FAST_SYNC_READ] == "fast_sync_read"


def test_the_sim_asks_the_family_record_which_group_instructions_exist():
    from armctl.protocol.families import family
    from armctl.sim import wire
    from armctl.sim.bus import GROUP_INSTRUCTIONS

    before = {"dxl2": {"sync_read", "sync_write", "fast_sync_read", "bulk_read", "bulk_write",
                       "fast_bulk_read"},
              "dxl1": {"sync_write", "bulk_read"}, "sts": {"sync_read", "sync_write"},
              "scs": {"sync_write"}}  # the table sim/bus.py wrote by hand
    assert {name: set(kinds) for name, kinds in GROUP_INSTRUCTIONS.items()} == before
    assert [wire.protocol_version(p) for p in ("dxl1", "dxl2", "sts", "scs")] == [1, 2, 1, 1]
    assert family("dxl2").fast_bulk_read and not family("dxl1").fast_bulk_read
