"""Servo settings: EEPROM writes that persist, id and baud changes with a check afterwards,
operating modes and motion profiles by name, the secondary-id shadows' setup.

:class:`Settings` is one part of a :class:`~armctl.servos.bus.ServoBus`; a backend whose
servos guard their EEPROM another way subclasses it (Feetech's lock register).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable

from armctl.errors import ArgumentError, BusError, CommError
from armctl.protocol import tables
from armctl.protocol.tables import RegisterError
from armctl.servos.group import GroupIO
from armctl.servos.link import Link
from armctl.servos.presence import Presence
from armctl.servos.roster import Roster
from armctl.servos.servo_io import ServoIO

# register roles (armctl.protocol.tables.ROLES) of a servo-side motion profile
PROFILE_VELOCITY = "profile_speed"
PROFILE_ACCELERATION = "profile_accel"


def mode_code(model: tables.ModelTable, mode: str | int) -> int:
    """Operating-mode register code for a mode name ("position", "velocity"...) or code.

    Names come from the model's table (Dynamixel X), else from its protocol family
    (Feetech STS register note: 0 position, 1 constant speed, 2 PWM, 3 step)."""
    names = {v: k for k, v in model.operating_modes.items()} or dict(model.family.operating_modes)
    if isinstance(mode, int):
        if names and mode not in names.values():
            raise ArgumentError(f"{model.name} has no operating mode {mode} (known: "
                                + ", ".join(f"{c} {n}" for n, c in sorted(names.items(),
                                                                           key=lambda e: e[1]))
                                + ")")
        return mode
    if mode not in names:
        raise ArgumentError(f"{model.name} has no operating mode {mode!r} "
                            f"(known: {', '.join(sorted(names))})")
    return int(names[mode])


class Settings:
    """What a servo keeps: modes, profiles, EEPROM registers, its id and baud rate."""

    def __init__(self, link: Link, roster: Roster, io: ServoIO, group: GroupIO,
                 presence: Presence) -> None:
        self.link = link
        self.roster = roster
        self.io = io
        self.group = group
        self.presence = presence

    def set_operating_mode(self, ids: Iterable[int], mode: str | int) -> None:
        """Write the operating mode (EEPROM): torque is switched off first and left off.
        An unknown mode is refused before the first packet."""
        codes = {int(i): mode_code(self.roster.model(int(i)), mode) for i in ids}
        for i, code in codes.items():  # a servo without the register: refused here too
            self.roster.encode(i, "operating_mode", code)
        self.group.torque(list(codes), False)
        for i, code in codes.items():
            self.io.write(i, "operating_mode", code)

    def set_profile(self, ids: Iterable[int], velocity: int | None = None,
                    acceleration: int | None = None) -> None:
        """Servo-side motion profile in raw units, one SYNC WRITE per register.

        Dynamixel X: profile_velocity / profile_acceleration; Protocol 1.0: moving_speed
        (and goal_acceleration on MX); Feetech: goal_speed / acceleration.
        """
        roster = self.roster
        ids = [int(i) for i in ids]
        for value, role in ((velocity, PROFILE_VELOCITY), (acceleration, PROFILE_ACCELERATION)):
            if value is None:
                continue
            by_reg: dict[str, dict[int, int]] = {}
            for i in ids:
                reg = roster.model(i).resolve(role)
                if reg is None:
                    if role == PROFILE_ACCELERATION:
                        continue  # e.g. AX-12A, SCS0009: no acceleration register
                    raise RegisterError(f"{roster.who(i)}: {roster.model(i).name} has no "
                                        "speed/profile register")
                by_reg.setdefault(reg, {})[i] = int(value)
            for reg_name, vals in by_reg.items():
                self.group.sync_write(reg_name, vals)

    def write_eeprom(self, servo_id: int, name: str, value: int, *,
                     torque_off: bool = False) -> None:
        """Write an EEPROM register so it persists: torque must be off (or ``torque_off``
        switches it off), Feetech's lock register is opened and closed around the write."""
        reg = self.roster.register(servo_id, name)
        data = self.roster.encode(servo_id, name, value)  # out of range: refused before torque
        if reg.eeprom and self.io.read(servo_id, "torque_enable"):
            if not torque_off:
                raise BusError(f"{self.roster.who(servo_id)}: torque is on; {name} is in EEPROM "
                               "and can only be written with torque off", servo_id=servo_id,
                               register=name, result="torque on",
                               joint=self.roster.names.get(servo_id))
            self.io.write(servo_id, "torque_enable", 0)
        self.eeprom_write(servo_id, name, value, data)

    def eeprom_write(self, servo_id: int, name: str, value: int, data: bytes,
                     accept_ids: Iterable[int] = ()) -> None:
        """The WRITE of an EEPROM register (torque already off): ``data``, the encoded
        ``value``, encoded by the caller before anything was written."""
        self.io.write_bytes(servo_id, name, data, accept_ids=accept_ids)

    def _torque_off(self, servo_id: int) -> None:
        """Torque off before an EEPROM write (one READ; a WRITE only when it was on)."""
        if self.io.read(servo_id, "torque_enable"):
            self.io.write(servo_id, "torque_enable", 0)

    def change_id(self, old: int, new: int) -> None:
        """Give servo ``old`` the id ``new`` (EEPROM, torque off first), then check it."""
        roster = self.roster
        if new in roster.models and new != old:
            raise ArgumentError(f"id {new} is already declared on this bus")
        model = roster.model(old)
        data = roster.encode(old, "id", new)  # an id out of range: refused before torque
        roster.add_servo(new, model)
        self._torque_off(old)
        self.eeprom_write(old, "id", new, data, accept_ids=[new])
        roster.models.pop(old, None)
        number = self.presence.identify(new).model_number
        if number != model.model_number:
            raise BusError(f"after the id change servo {new} answers model {number}",
                           servo_id=new, register="id", result="model mismatch")

    def change_baudrate(self, servo_id: int, baudrate: int) -> None:
        """Set the servo's baud rate (EEPROM), switch the host to it and check the servo."""
        data = self._baud_data(servo_id, baudrate)
        self._torque_off(servo_id)
        self._switch_baud(servo_id, data, baudrate)

    def _baud_data(self, servo_id: int, baudrate: int) -> bytes:
        """The baud_rate register's bytes for ``baudrate`` bit/s (RegisterError if none)."""
        code = tables.baud_code(self.roster.model(servo_id), baudrate)
        return self.roster.encode(servo_id, "baud_rate", code)

    def _switch_baud(self, servo_id: int, data: bytes, baudrate: int) -> None:
        # the servo may answer at the new rate already: the ping below decides
        with contextlib.suppress(CommError):
            self.io.write_bytes(servo_id, "baud_rate", data, attempts=1)
        self.link.set_baudrate(baudrate)
        self.presence.identify(servo_id)

    def configure_shadows(self) -> None:
        """Write each secondary-id shadow's secondary_id (= primary id) and drive direction."""
        for primary, shadow in self.roster.shadows.items():
            if shadow.mode != "secondary-id":
                continue
            sid = int(shadow.id)
            self.write_eeprom(sid, "secondary_id", primary, torque_off=True)
            drive = self.io.read(sid, "drive_mode")
            want = (drive | 1) if int(shadow.direction) == -1 else (drive & ~1)
            if want != drive:
                self.write_eeprom(sid, "drive_mode", want, torque_off=True)
