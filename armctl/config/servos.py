"""``[bus]`` and the ``servo`` tables of the joints and the gripper: models, directions,
offsets, shadows; then across the arm: unique ids, the bus's protocol and baud rate, and
joint limits the servo can reach."""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from armctl import config_schema as S
from armctl.config.reader import Keys, MovingRows, Reader, fmt
from armctl.config_types import BusConfig, GripperConfig, JointConfig, ServoConfig, ShadowConfig
from armctl.protocol.families import PROTOCOLS, family
from armctl.servos.calibration import JointCalibration

if TYPE_CHECKING:  # pragma: no cover
    from armctl.protocol.tables import ModelTable

SHADOW_MODES = ("secondary-id", "mirrored")


def read_bus(keys: Keys, b: S.BusRaw) -> BusConfig:
    keys.choice("bus.protocol", b.protocol, PROTOCOLS, "protocol")
    if b.baudrate <= 0:
        raise keys.fail("bus.baudrate", f"must be a positive number of bit/s, got "
                        f"{b.baudrate}")
    return BusConfig(b.protocol, b.baudrate)


def read_servo(rd: Reader, key: str, s: S.ServoRaw, jtype: str) -> ServoConfig:
    """One ``servo`` table (``key``) of a joint of type ``jtype``; its offset in SI."""
    model = model_name(rd, f"{key}.model", s.model)
    if s.direction not in (1, -1):
        raise rd.fail(f"{key}.direction", f"must be 1 or -1, got {s.direction}")
    if not (math.isfinite(s.gear_ratio) and s.gear_ratio > 0):
        raise rd.fail(f"{key}.gear_ratio", f"must be > 0, got {s.gear_ratio:g}")
    rd.finite(f"{key}.offset", [s.offset])
    shadow = None
    if s.shadow is not None:
        sh = s.shadow
        sh_model = model_name(rd, f"{key}.shadow.model", sh.model or model)
        if sh.direction not in (1, -1):
            raise rd.fail(f"{key}.shadow.direction", f"must be 1 or -1, got "
                          f"{sh.direction}")
        rd.choice(f"{key}.shadow.mode", sh.mode, SHADOW_MODES, "shadow mode")
        shadow = ShadowConfig(sh.id, sh_model, sh.direction, sh.mode)
    return ServoConfig(s.id, model, s.direction, s.offset * rd.units.joint_scale(jtype),
                       float(s.gear_ratio), shadow)


def model_name(keys: Keys, key: str, name: str) -> str:
    """The control table's spelling of servo model ``name``; else the known names."""
    from armctl.protocol.tables import UnknownModelError, get_model

    try:
        return get_model(name).name
    except UnknownModelError:
        from armctl.protocol.tables import model_names

        hint = difflib.get_close_matches(name.upper(), model_names(), n=1)
        extra = f"; did you mean {hint[0]!r}?" if hint else ""
        raise keys.fail(key, f"unknown servo model {name!r} (known: "
                        f"{', '.join(model_names())}{extra})") from None


@dataclass(frozen=True)
class _Driven:
    """A servo table to check across the arm: its ``key`` ("joints[2].servo"), the table as
    written (``raw``: ids, model names) and as read (``servo``, SI), the joint's type and
    its ``limits`` as written (file units)."""

    key: str
    raw: S.ServoRaw
    servo: ServoConfig
    jtype: str
    limits: S.LimitsRaw


def check_servos(rd: Reader, moving: MovingRows, joints: list[JointConfig],
                 gripper_raw: S.GripperRaw | None, gripper: GripperConfig | None,
                 bus: BusConfig) -> None:
    """Unique ids across joints, shadows and gripper; protocol, baud rate, servo range.

    ``moving`` and ``joints``: the moving joints of the serial path as written and as read
    (the same order); ``gripper_raw`` and ``gripper`` likewise."""
    from armctl.protocol.tables import get_model

    seen: dict[int, str] = {}
    for d in _driven(moving, joints, gripper_raw, gripper):
        s = d.raw
        ids = [(f"{d.key}.id", s.id, s.model)]
        if s.shadow is not None:
            ids.append((f"{d.key}.shadow.id", s.shadow.id, s.shadow.model or s.model))
        for id_key, sid, name in ids:
            _check_id(rd, id_key, sid, get_model(name), bus, seen)
        _check_servo_range(rd, d, get_model(s.model))


def _driven(moving: MovingRows, joints: list[JointConfig], gripper_raw: S.GripperRaw | None,
            gripper: GripperConfig | None) -> list[_Driven]:
    out: list[_Driven] = []
    for (i, j), jc in zip(moving, joints):
        if j.servo is not None and jc.servo is not None and j.limits is not None:
            out.append(_Driven(f"joints[{i}].servo", j.servo, jc.servo, j.type, j.limits))
    if gripper_raw is not None and gripper is not None:
        out.append(_Driven("gripper.servo", gripper_raw.servo, gripper.servo, gripper.type,
                           gripper_raw.limits))
    return out


def _check_id(keys: Keys, id_key: str, sid: int, model: ModelTable, bus: BusConfig,
              seen: dict[int, str]) -> None:
    """Servo id ``sid`` (of ``model``) on ``bus``: in range, not ``seen`` (noted there)."""
    limit = family(bus.protocol).max_id
    if not 0 <= sid <= limit:
        raise keys.fail(id_key, f"servo id {sid} is outside 0..{limit}")
    if sid in seen:
        raise keys.fail(id_key, f"duplicate servo id {sid} (also {seen[sid]})")
    seen[sid] = id_key
    if model.protocol != bus.protocol:
        raise keys.fail(f"{id_key[:-3]}.model", f"{model.name} speaks protocol "
                        f"{model.protocol!r} but bus.protocol is {bus.protocol!r}")
    if model.baud_rates and bus.baudrate not in set(model.baud_rates.values()):
        rates = ", ".join(str(r) for r in sorted(set(model.baud_rates.values())))
        raise keys.fail("bus.baudrate", f"{bus.baudrate} bit/s is not a baud rate "
                        f"of {model.name} (supported: {rates})")


def _check_servo_range(rd: Reader, d: _Driven, model: ModelTable) -> None:
    """Both joint limits must map to ticks the servo can reach in position mode (the
    joint <-> ticks scale of :class:`~armctl.servos.calibration.JointCalibration`)."""
    scale = rd.units.joint_scale(d.jtype)
    unit = rd.units.joint_unit(d.jtype)
    cal = JointCalibration(model, d.servo.offset, d.servo.direction, d.servo.gear_ratio,
                           name=d.key)
    top = cal.resolution - 1
    for side in ("min", "max"):
        q = getattr(d.limits, side)
        ticks = cal.ticks_exact(q * scale)
        # one tick of slack: ±180° on a 4096-step servo lands on tick 0 or 4096
        if ticks < -1.0 - 1e-6 or ticks > top + 1.0 + 1e-6:
            raise rd.fail(d.key, f"joint limit {side} ({fmt(q, unit)}) is tick "
                          f"{ticks:.0f}, outside the {model.name}'s 0..{top} (change "
                          f"offset, gear_ratio or the limits)")
