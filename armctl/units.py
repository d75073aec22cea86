"""The units armctl reads, as SI factors: the one table of every unit a number may carry.

The API is SI (m, rad, s). Where a person writes a number (a config or sequence file, the
command line, the simulator's hand channel) it may carry a unit, and each reader takes the
subset its format documents, by name, from these tables: a file declares ``mm`` or ``m``,
``deg`` or ``rad`` (:data:`FILE_LENGTHS`, :data:`FILE_ANGLES`); the command line also takes
``cm`` and ``°``. :data:`REGISTER_UNITS` are the units of servo control-table registers
(``control_tables.json``: ``"0.229 rev/min"``): SI per unit, the step-based ones scaled by
the model's radians per tick. This module imports nothing of armctl: every layer may read it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from types import MappingProxyType

DEGREE = math.pi / 180.0  # rad
METRES: Mapping[str, float] = MappingProxyType({"m": 1.0, "cm": 0.01, "mm": 0.001})
RADIANS: Mapping[str, float] = MappingProxyType({"rad": 1.0, "deg": DEGREE, "°": DEGREE})
FILE_LENGTHS = ("mm", "m")  # what a config or sequence file may declare (the default first)
FILE_ANGLES = ("deg", "rad")

# SI per register unit (rad/s, rad/s^2, a fraction of 1, degC, V, A, s)
REGISTER_UNITS: Mapping[str, float] = MappingProxyType({
    "rev/min": 2 * math.pi / 60.0,
    "rev/min^2": 2 * math.pi / 3600.0,
    "%": 0.01,
    "degC": 1.0,
    "V": 1.0,
    "mA": 1e-3,
    "ms": 1e-3,
    "deg/s^2": DEGREE,
})
STEP_UNITS = ("step/s", "step/s^2")  # per encoder tick: times the model's rad per tick

# a register's unit text as control_tables.json writes it: "0.229 rev/min", "~0.1 %",
# "1 step/s", "~0.111 rev/min (joint mode)" (what follows the unit's name is a remark)
_REGISTER_UNIT = re.compile(r"\s*~?\s*([0-9.]+)\s*([A-Za-z/%^0-9]+)")


def split_register_unit(text: str) -> tuple[float, str] | None:
    """A register's unit text as (its number, the unit's name): ``"0.229 rev/min"`` ->
    ``(0.229, "rev/min")``; None when the text is not of that form."""
    match = _REGISTER_UNIT.match(text)
    return (float(match.group(1)), match.group(2)) if match else None


def pick(table: Mapping[str, float], names: Iterable[str]) -> dict[str, float]:
    """The entries of ``table`` named by ``names``, in that order (a reader's subset)."""
    return {name: table[name] for name in names}
