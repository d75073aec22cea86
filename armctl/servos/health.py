"""One health record per servo, and the one conversion of its readings to SI.

:class:`ServoHealth` is what a servo reports about itself: decoded error flags,
temperature (degC), supply voltage (V), load (signed fraction of full load) and current
(A), torque state. ``bus.health()`` fills every field it can in one READ per servo;
``bus.read_si(name, ids)`` reads one quantity of many servos in one SYNC READ per register
(what a control loop polls), through the same :func:`to_si`.

Load is a fraction of full load: from ``present_load`` where the model has it, else from
``present_current`` over the model's factory current limit (X330, XM430 sense current).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from armctl.protocol.tables import ModelTable

# what health reads (registers and register roles, see armctl.protocol.tables.ROLES)
HEALTH_REGISTERS = ("torque_enable", "error_status", "present_load", "present_current",
                    "supply_voltage", "present_temperature")


@dataclass(frozen=True)
class ServoHealth:
    """What one servo reports about itself (SI units; None where not read or the model
    has no register for it). ``errors`` are decoded flags (status byte and hardware error
    register); an unreachable servo has ``reachable=False`` and the failure in ``errors``.
    """

    servo_id: int
    model: str
    joint: str | None = None
    errors: tuple[str, ...] = ()
    temperature_c: float | None = None
    voltage_v: float | None = None
    load: float | None = None  # signed fraction of full load
    current_a: float | None = None
    torque_enabled: bool | None = None
    shadow_of: int | None = None
    reachable: bool = True

    @property
    def ok(self) -> bool:
        return self.reachable and not self.errors

    @property
    def problem(self) -> str | None:
        """The errors in words ("no answer" for a silent servo), None when healthy."""
        if not self.reachable and not self.errors:
            return "no answer"
        return ", ".join(self.errors) or None




def to_si(model: ModelTable, name: str, raw: int) -> float:
    """A health register's raw value -> SI (degC, V, A, or a load fraction for
    ``"load"``). ``name`` is a register or role the model has (``"load"`` resolves to
    present_load, else present_current over the current limit)."""
    from armctl.servos.calibration import unit_to_si

    if name == "load":
        reg = model.register("load")
        if reg.name == "present_current":
            limit = model.registers.get("current_limit")
            default = limit.default if limit is not None else None
            return float(raw) / float(default) if default else math.nan
        name = reg.name
    reg = model.register(name)
    return round(unit_to_si(raw, reg.unit or "", model.radians_per_tick), 6)
