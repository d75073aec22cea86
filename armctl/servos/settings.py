"""Servo settings over a ServoBus (mixed into it): EEPROM writes that persist, id and
baud changes with a check afterwards, operating modes and motion profiles by name."""

from __future__ import annotations

import contextlib
from collections.abc import Iterable
from typing import Any

from armctl.errors import BusError, CommError, ConfigError
from armctl.protocol import tables
from armctl.protocol.tables import RegisterError

# register roles (armctl.protocol.tables.ROLES) of a servo-side motion profile
PROFILE_VELOCITY = "profile_speed"
PROFILE_ACCELERATION = "profile_accel"


def mode_code(model: tables.ModelTable, mode: str | int) -> int:
    """Operating-mode register code for a mode name ("position", "velocity"...) or code.

    Names come from the model's table (Dynamixel X), else from its protocol family
    (Feetech STS register note: 0 position, 1 constant speed, 2 PWM, 3 step)."""
    if isinstance(mode, int):
        return mode
    names = {v: k for k, v in model.operating_modes.items()} or dict(model.family.operating_modes)
    if mode not in names:
        raise ConfigError(f"{model.name} has no operating mode {mode!r} "
                          f"(known: {', '.join(sorted(names))})")
    return int(names[mode])


class SettingsMixin:
    """Settings for :class:`armctl.servos.bus.ServoBus`."""

    # provided by ServoBus
    models: dict[int, Any]
    names: dict[int, str]
    protocol: str

    def set_operating_mode(self, ids: Iterable[int], mode: str | int) -> None:
        """Write the operating mode (EEPROM): torque is switched off first and left off."""
        ids = [int(i) for i in ids]
        self.torque(ids, False)
        for i in ids:
            self._write_mode(i, mode)

    def _write_mode(self, servo_id: int, mode: str | int) -> None:
        model = self.model(servo_id)
        code = mode_code(model, mode)
        self.write(servo_id, "operating_mode", code)

    def set_profile(self, ids: Iterable[int], velocity: int | None = None,
                    acceleration: int | None = None) -> None:
        """Servo-side motion profile in raw units, one SYNC WRITE per register.

        Dynamixel X: profile_velocity / profile_acceleration; Protocol 1.0: moving_speed
        (and goal_acceleration on MX); Feetech: goal_speed / acceleration.
        """
        ids = [int(i) for i in ids]
        for value, role in ((velocity, PROFILE_VELOCITY), (acceleration, PROFILE_ACCELERATION)):
            if value is None:
                continue
            by_reg: dict[str, dict[int, int]] = {}
            for i in ids:
                reg = self.model(i).resolve(role)
                if reg is None:
                    if role == PROFILE_ACCELERATION:
                        continue  # e.g. AX-12A, SCS0009: no acceleration register
                    raise RegisterError(f"{self._who(i)}: {self.model(i).name} has no "
                                        "speed/profile register")
                by_reg.setdefault(reg, {})[i] = int(value)
            for reg_name, vals in by_reg.items():
                self.sync_write(reg_name, vals)

    def write_eeprom(self, servo_id: int, name: str, value: int, *,
                     torque_off: bool = False) -> None:
        """Write an EEPROM register so it persists: torque must be off (or ``torque_off``
        switches it off), Feetech's lock register is opened and closed around the write."""
        reg = self.register(servo_id, name)
        if reg.eeprom and self.read(servo_id, "torque_enable"):
            if not torque_off:
                raise BusError(f"{self._who(servo_id)}: torque is on; {name} is in EEPROM and "
                               "can only be written with torque off", servo_id=servo_id,
                               register=name, result="torque on", joint=self.names.get(servo_id))
            self.write(servo_id, "torque_enable", 0)
        self._eeprom_write(servo_id, name, value)

    def _eeprom_write(self, servo_id: int, name: str, value: int,
                      accept_ids: Iterable[int] = ()) -> None:
        self._write_bytes(servo_id, name, self.encode(servo_id, name, value),
                          accept_ids=accept_ids)

    def change_id(self, old: int, new: int) -> None:
        """Give servo ``old`` the id ``new`` (EEPROM, torque off first), then check it."""
        if new in self.models and new != old:
            raise ConfigError(f"id {new} is already declared on this bus")
        model = self.model(old)
        self.add_servo(new, model)
        if self.read(old, "torque_enable"):
            self.write(old, "torque_enable", 0)
        self._eeprom_write(old, "id", new, accept_ids=[new])
        self.models.pop(old, None)
        number = self.identify(new).model_number
        if number != model.model_number:
            raise BusError(f"after the id change servo {new} answers model {number}",
                           servo_id=new, register="id", result="model mismatch")

    def change_baudrate(self, servo_id: int, baudrate: int) -> None:
        """Set the servo's baud rate (EEPROM), switch the host to it and check the servo."""
        model = self.model(servo_id)
        code = tables.baud_code(model, baudrate)
        if self.read(servo_id, "torque_enable"):
            self.write(servo_id, "torque_enable", 0)
        data = self.encode(servo_id, "baud_rate", code)
        # the servo may answer at the new rate already: the ping below decides
        with contextlib.suppress(CommError):
            self._write_bytes(servo_id, "baud_rate", data, attempts=1)
        self.set_baudrate(baudrate)
        self.identify(servo_id)

    # -- health and recovery --------------------------------------------------------------
