"""Register units as the control tables write them ("0.229 rev/min", "~0.111 rev/min (joint
mode)", "100 step/s^2", "2.69 mA"): a register's number in ticks and seconds, and back.

The tables are the one place a unit is written; the simulator reads it here instead of
keeping its own copy of each model's units.
"""

from __future__ import annotations

import functools
import math

from armctl.errors import ConfigError
from armctl.protocol.tables import Register
from armctl.units import REGISTER_UNITS, STEP_UNITS, split_register_unit


def _text(reg: Register | None) -> str:
    return (reg.unit or "") if reg is not None else ""


def register_unit(reg: Register | None) -> float:
    """The number in a register's unit text ("2.69 mA" -> 2.69), 1.0 when none."""
    parts = split_register_unit(_text(reg))
    return parts[0] if parts else 1.0


@functools.cache
def _rate(reg: Register | None) -> tuple[float, float, bool]:
    """(number, units of a turn per s (s^2), counted in turns) of a speed / acceleration
    register; a register without a unit counts ticks (Feetech SCS: steps/s)."""
    text = _text(reg)
    parts = split_register_unit(text)
    if reg is None or parts is None:
        return 1.0, 1.0, False
    number, name = parts
    if name in STEP_UNITS:
        return number, 1.0, False
    si = REGISTER_UNITS.get(name) if name.startswith(("rev/", "deg/")) else None
    if si is None:
        raise ConfigError(f"register {reg.name}: unit {text!r} is not a speed or "
                          f"acceleration (rev/min, rev/min^2, deg/s^2, {', '.join(STEP_UNITS)})")
    return number, 2 * math.pi / si, True  # per turn and s: 60, 3600, 360


def to_ticks(value: float, reg: Register | None, ticks_per_rev: float) -> float:
    """A speed (acceleration) register's ``value`` in ticks/s (ticks/s^2)."""
    number, divisor, turns = _rate(reg)
    if turns:
        return value * number / divisor * ticks_per_rev
    return value * number


def from_ticks(rate: float, reg: Register | None, ticks_per_rev: float) -> float:
    """A speed (acceleration) in ticks/s (ticks/s^2) in the units of ``reg``."""
    number, divisor, turns = _rate(reg)
    if turns:
        return rate / ticks_per_rev * divisor / number
    return rate / number
