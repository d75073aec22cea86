"""LeRobot calibration files (JSON), read and written as they are.

Hugging Face LeRobot keeps one JSON file per physical arm, keyed by its motor names::

    {
        "shoulder_pan": {"id": 1, "drive_mode": 0, "homing_offset": -1195,
                         "range_min": 758, "range_max": 3278},
        ...
    }

``homing_offset`` is the value LeRobot wrote into the servo's Homing_Offset register (so the
present position the servo reports already includes it); ``range_min`` / ``range_max`` are the
travel it recorded, in present ticks, which it also wrote into the Min/Max_Position_Limit
registers; ``drive_mode`` is the Dynamixel Drive_Mode value (bit 0: reverse), 0 on Feetech.

LeRobot's normalisation (its ``MotorNormMode``), stated here once for the tests and plugins:

* degrees: ``(present - mid) * 360 / (resolution - 1)`` with ``mid = (range_min + range_max) / 2``
  (not clamped, drive mode not applied);
* range 0..100 (grippers): ``100 * (clamp(present) - range_min) / (range_max - range_min)``,
  mirrored (``100 - x``) when the bus applies the drive mode (Feetech does, Dynamixel does not:
  there the servo reverses by itself).

How armctl reads such a file (the convention the arm config states in ``[lerobot]``): each
LeRobot motor is mapped to a joint by ``[lerobot].motors`` (else by the same name, else by servo
id); a joint's q = 0 is the middle of the recorded range, which is LeRobot's 0 deg, and q grows
with the ticks times the config's ``servo.direction`` (a Dynamixel in reverse drive mode turns
that round once more, as the servo does); the gripper reads ``closed`` at the end of the range on
its closed side. armctl's scale is the physical one (2 pi / resolution per tick), LeRobot's is
360 deg / (resolution - 1): they differ by 1 / resolution of the angle (0.04 deg at 180 deg).
The recorded range narrows the joint limits. Nothing here writes to a servo: the EEPROM values
are only compared (:func:`eeprom_mismatches`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from armctl.errors import ConfigError
from armctl.protocol.families import family
from armctl.servos.calibration_file import CalibrationFile, JointRecord, write_text_atomically

if TYPE_CHECKING:  # servos sits below config: the types only, never the import
    from armctl.config_types import ArmConfig, ServoConfig
    from armctl.servos.bus import ServoBus
    from armctl.servos.calibration import JointCalibration

FIELDS = ("id", "drive_mode", "homing_offset", "range_min", "range_max")
REVERSE_BIT = 0x01  # Dynamixel Drive_Mode bit 0: the servo counts the other way round


@dataclass(frozen=True)
class LeRobotMotor:
    """One motor's entry in a LeRobot calibration file (ticks, present-position frame)."""

    id: int
    drive_mode: int
    homing_offset: int
    range_min: int
    range_max: int

    @property
    def mid(self) -> float:
        """The middle of the recorded range: LeRobot's 0 deg (ticks, may be a half tick)."""
        return (self.range_min + self.range_max) / 2.0


# -------------------------------------------------------------------- LeRobot's formulas
def lerobot_degrees(present: float, motor: LeRobotMotor, resolution: int) -> float:
    """LeRobot's degree normalisation of ``present`` ticks (see the module docstring)."""
    return (present - motor.mid) * 360.0 / (resolution - 1)


def lerobot_percent(present: float, motor: LeRobotMotor, *, apply_drive_mode: bool) -> float:
    """LeRobot's 0..100 normalisation of ``present`` ticks (grippers)."""
    lo, hi = motor.range_min, motor.range_max
    value = 100.0 * (min(max(present, lo), hi) - lo) / (hi - lo)
    return 100.0 - value if apply_drive_mode and motor.drive_mode else value


def applies_drive_mode(protocol: str) -> bool:
    """Whether LeRobot's bus for ``protocol`` mirrors 0..100 values by drive_mode itself."""
    return family(protocol).vendor == "feetech"


# -------------------------------------------------------------------------- the file
def is_lerobot_text(text: str) -> bool:
    """A LeRobot calibration is a JSON object; armctl's own format is TOML (never ``{``)."""
    return text.lstrip().startswith("{")


def parse_lerobot_calibration(text: str, path: str = "<string>") -> dict[str, LeRobotMotor]:
    """The motors of a LeRobot calibration JSON; every problem names the file and key."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"not valid JSON: {exc}", path=path) from None
    if not isinstance(data, dict) or not data:
        raise ConfigError("a LeRobot calibration is a JSON object of motors", path=path)
    motors = {}
    for name, entry in data.items():
        if not isinstance(entry, dict):
            raise ConfigError("expected an object with " + ", ".join(FIELDS), path=path,
                              key=name)
        unknown = sorted(set(entry) - set(FIELDS))
        if unknown:
            raise ConfigError(f"unknown key {unknown[0]!r}", path=path, key=f"{name}.{unknown[0]}")
        values = {}
        for field_name in FIELDS:
            value = entry.get(field_name)
            if value is None:
                raise ConfigError("missing", path=path, key=f"{name}.{field_name}")
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"expected an integer, got {value!r}", path=path,
                                  key=f"{name}.{field_name}")
            values[field_name] = value
        if values["range_min"] >= values["range_max"]:
            raise ConfigError(f"range_min {values['range_min']} must be below range_max "
                              f"{values['range_max']}", path=path, key=f"{name}.range_min")
        motors[name] = LeRobotMotor(**values)
    return motors


def load_lerobot_calibration(path: str | os.PathLike[str]) -> dict[str, LeRobotMotor]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError("calibration file not found", path=str(p)) from None
    return parse_lerobot_calibration(text, str(p))


def dumps_lerobot_calibration(motors: Mapping[str, LeRobotMotor]) -> str:
    """The JSON text LeRobot writes (four-space indent, fields in its order)."""
    data = {name: {f: int(getattr(m, f)) for f in FIELDS} for name, m in motors.items()}
    return json.dumps(data, indent=4)


def save_lerobot_calibration(motors: Mapping[str, LeRobotMotor], path: str | os.PathLike[str]
                             ) -> Path:
    """Write ``motors`` to ``path`` atomically (temp file + fsync + rename)."""
    return write_text_atomically(path, dumps_lerobot_calibration(motors))


# ----------------------------------------------------------------- names and servos
def _driven(cfg: ArmConfig) -> list[tuple[str, ServoConfig, bool]]:
    """(name, servo, is_gripper) of every servo-driven joint and the gripper."""
    out = [(j.name, j.servo, False) for j in cfg.joints if j.servo is not None]
    g = getattr(cfg, "gripper", None)
    if g is not None and g.servo is not None:
        out.append((g.name, g.servo, True))
    return out


def joint_for_motors(motors: Mapping[str, LeRobotMotor], cfg: ArmConfig, path: str = "<string>"
                     ) -> dict[str, str]:
    """LeRobot motor name -> joint name: the config's ``[lerobot].motors``, else the same name,
    else the joint driven by the motor's servo id. Refuses a motor that fits no joint."""
    mapping = dict(getattr(cfg, "lerobot_motors", {}) or {})
    driven = _driven(cfg)
    by_name = {name for name, _s, _g in driven}
    by_id = {int(s.id): name for name, s, _g in driven}
    out: dict[str, str] = {}
    for motor, m in motors.items():
        if mapping:
            joint = mapping.get(motor)
            if joint is None:
                raise ConfigError(f"motor {motor!r} is not in the config's [lerobot].motors "
                                  f"({', '.join(mapping)})", path=path, key=motor)
        elif motor in by_name:
            joint = motor
        elif m.id in by_id:
            joint = by_id[m.id]
        else:
            raise ConfigError(f"motor {motor!r} (id {m.id}) matches no joint of config "
                              f"{cfg.name} by name or servo id: add [lerobot].motors to the "
                              "config", path=path, key=motor)
        if joint in out.values():
            raise ConfigError(f"two motors map to joint {joint!r}", path=path, key=motor)
        out[motor] = joint
    return out


# ----------------------------------------------------------------- reading into armctl
@dataclass
class LeRobotJointRecord(JointRecord):
    """A joint's calibration taken from a LeRobot file (see the module docstring).

    The encoder zero is only known once the joint's scale and direction are: :meth:`apply`
    fills ``zero_ticks`` / ``pose_q`` from the LeRobot range, then applies them as usual.
    """

    lerobot: LeRobotMotor | None = None
    protocol: str = ""
    gripper_closed: float | None = None  # the gripper's `closed` (SI); None for an arm joint
    gripper_open: float | None = None

    def apply(self, jc: JointCalibration, *, servo_id: int | None = None,
              path: str | None = None) -> None:
        m = self.lerobot
        assert m is not None
        self.model = str(jc.model.name)
        if self.protocol.startswith("dxl") and m.drive_mode & REVERSE_BIT:
            jc.direction = -jc.direction  # the servo itself counts the other way round
        per_tick = jc.q_per_tick
        if self.gripper_closed is None:  # q = 0 at the middle of the range
            self.zero_ticks = math.floor(m.mid)
            self.pose_q = (self.zero_ticks - m.mid) * per_tick
        else:  # `closed` at the range end on the closed side
            opens_up = per_tick * ((self.gripper_open or 0.0) - self.gripper_closed) >= 0
            self.zero_ticks = m.range_min if opens_up else m.range_max
            self.pose_q = self.gripper_closed
        super().apply(jc, servo_id=servo_id, path=path)

    def gripper_span(self, jc: JointCalibration, closed: float, opened: float
                     ) -> tuple[float, float]:
        """The gripper's (closed, open) joint values (SI): LeRobot's 0 % and 100 %, the
        ends of its recorded range (swapped when LeRobot's bus mirrors by drive mode)."""
        m = self.lerobot
        if m is None:  # not read from a LeRobot file: armctl's own rule
            return super().gripper_span(jc, closed, opened)
        q0, q100 = jc.to_q(m.range_min), jc.to_q(m.range_max)
        if applies_drive_mode(self.protocol) and m.drive_mode:
            q0, q100 = q100, q0
        return q0, q100


def calibration_from_lerobot(motors: Mapping[str, LeRobotMotor], cfg: ArmConfig, *,
                             path: str | os.PathLike[str] | None = None) -> CalibrationFile:
    """An armctl :class:`CalibrationFile` (joints by name) for a LeRobot file of ``cfg``'s arm."""
    where = str(path) if path is not None else "<string>"
    names = joint_for_motors(motors, cfg, where)
    grip = getattr(cfg, "gripper", None)
    models = {name: str(s.model) for name, s, _g in _driven(cfg)}
    joints: dict[str, JointRecord] = {}
    for motor, m in motors.items():
        joint = names[motor]
        gripper = grip if grip is not None and joint == grip.name else None
        joints[joint] = LeRobotJointRecord(
            servo_id=m.id, model=models[joint], zero_ticks=m.range_min,
            range_ticks=(m.range_min, m.range_max), homing_offset=m.homing_offset,
            homing_offset_written=True, wrapped=False, lerobot=m, protocol=cfg.bus.protocol,
            gripper_closed=float(gripper.closed) if gripper is not None else None,
            gripper_open=float(gripper.open) if gripper is not None else None)
    p = Path(path) if path is not None else None
    return CalibrationFile(config=cfg.name, arm_id=p.stem if p else cfg.name, joints=joints,
                           path=p)


def lerobot_motors_of(cal: CalibrationFile) -> dict[str, LeRobotMotor] | None:
    """The LeRobot entries (by joint name) when ``cal`` was read from a LeRobot file."""
    out = {name: r.lerobot for name, r in cal.joints.items()
           if isinstance(r, LeRobotJointRecord) and r.lerobot is not None}
    return out or None


# --------------------------------------------------------------- writing for LeRobot
def lerobot_from_calibration(cal: CalibrationFile, cfg: ArmConfig,
                             eeprom: Mapping[int, Mapping[str, int]] | None = None,
                             resolution: Mapping[int, int] | None = None
                             ) -> dict[str, LeRobotMotor]:
    """The LeRobot entries of an armctl calibration, keyed by LeRobot motor name.

    ``eeprom`` gives what the servos hold now (``{id: {"homing_offset": v, "drive_mode": v}}``,
    read from the arm), so LeRobot finds the file matching the motors; without it the file's
    own homing offset is used and drive_mode is 0. A range outside the servo's 0..resolution-1
    cannot be a LeRobot position limit and is refused.
    """
    inverse = {joint: motor for motor, joint in (cfg.lerobot_motors or {}).items()}
    eeprom = eeprom or {}
    out: dict[str, LeRobotMotor] = {}
    for joint, r in cal.joints.items():
        if isinstance(r, LeRobotJointRecord) and r.lerobot is not None:
            out[inverse.get(joint, joint)] = r.lerobot
            continue
        lo, hi = r.range_ticks
        top = (resolution or {}).get(r.servo_id, 4096) - 1
        if lo < 0 or hi > top:
            raise ConfigError(f"joint {joint}: range {lo}..{hi} ticks lies outside 0..{top}, "
                              "which LeRobot's position limits cannot hold: recalibrate with "
                              "the homing offset written", key=f"joints.{joint}.range_ticks")
        regs = eeprom.get(r.servo_id, {})
        offset = regs.get("homing_offset", r.homing_offset if r.homing_offset_written else 0)
        out[inverse.get(joint, joint)] = LeRobotMotor(
            id=r.servo_id, drive_mode=int(regs.get("drive_mode", 0)),
            homing_offset=int(offset), range_min=int(lo), range_max=int(hi))
    return out


def export_for_lerobot(bus: ServoBus, cal: CalibrationFile, cfg: ArmConfig,
                       path: str | os.PathLike[str]
                       ) -> Path:
    """Write ``cal`` as a LeRobot calibration of the arm on ``bus``: the homing offset and
    drive mode are read (never written) from each servo, so LeRobot finds them matching."""
    eeprom: dict[int, dict[str, int]] = {}
    resolution: dict[int, int] = {}
    for r in cal.joints.values():
        table = bus.model(r.servo_id)
        resolution[r.servo_id] = int(table.resolution)
        regs = [n for n in ("homing_offset", "drive_mode") if table.has(n)]
        eeprom[r.servo_id] = {n: int(bus.read(r.servo_id, n)) for n in regs}
    return save_lerobot_calibration(lerobot_from_calibration(cal, cfg, eeprom, resolution), path)


# ----------------------------------------------------------------- checking the arm
def eeprom_mismatches(bus: ServoBus, motors: Mapping[str, LeRobotMotor]) -> list[str]:
    """Read (never write) each servo's homing offset and position limits and name every value
    that differs from the LeRobot file: such an arm was recalibrated since the file was made."""
    problems = []
    for name, m in motors.items():
        table = bus.model(m.id)
        wanted = [("homing_offset", m.homing_offset), ("min_position_limit", m.range_min),
                  ("max_position_limit", m.range_max)]
        if table.protocol.startswith("dxl"):
            wanted.append(("drive_mode", m.drive_mode))
        for reg, value in wanted:
            if not table.has(reg):
                continue
            have = int(bus.read(m.id, reg))
            if have != value:
                problems.append(f"{name} (servo {m.id}): {reg} is {have} in the servo, "
                                f"{value} in the calibration file")
    return problems
