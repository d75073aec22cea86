"""``[gripper]``: the gripper joint (not part of q), its servo, and where it sits when
``origin`` / ``axis`` place it on the chain (SI: rad, or m for a prismatic gripper)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from armctl import config_schema as S
from armctl.config.limits import read_limits
from armctl.config.reader import FRAMES, Reader, fmt, vec3
from armctl.config.servos import read_servo
from armctl.config_types import GripperConfig
from armctl.kinematics.chain import Joint

KEY = "gripper"


def read_gripper(rd: Reader, g: S.GripperRaw | None, joint_names: Sequence[str]
                 ) -> tuple[GripperConfig | None, Joint | None]:
    """The gripper, and its joint on the chain when placed (``joint_names``: the file's
    joints, frames it may hang from); (None, None) without a [gripper]."""
    if g is None:
        return None, None
    jtype = rd.choice(f"{KEY}.type", g.type, ("revolute", "prismatic"), "gripper type")
    unit = rd.units.joint_unit(jtype)
    scale = rd.units.joint_scale(jtype)
    limits = read_limits(rd, f"{KEY}.limits", g.limits, scale, unit)
    for side in ("open", "closed"):
        v = getattr(g, side)
        if not g.limits.min <= v <= g.limits.max:
            raise rd.fail(f"{KEY}.{side}", f"{fmt(v, unit)} is outside the gripper "
                          f"limits [{fmt(g.limits.min, unit)}, "
                          f"{fmt(g.limits.max, unit)}]")
    rd.positive(f"{KEY}.max_velocity", g.max_velocity, f"{unit}/s")
    rd.positive(f"{KEY}.max_acceleration", g.max_acceleration, f"{unit}/s^2")
    rd.positive(f"{KEY}.width", g.width, rd.units.length)
    if not 0.0 < g.max_effort <= 1.0:
        raise rd.fail(f"{KEY}.max_effort", f"must be a fraction in (0, 1], got "
                      f"{g.max_effort:g}")
    servo = read_servo(rd, f"{KEY}.servo", g.servo, jtype)
    cfg = GripperConfig(
        name=g.name, type=jtype, servo=servo, limits=limits, open=g.open * scale,
        closed=g.closed * scale, max_velocity=g.max_velocity * scale,
        max_acceleration=None if g.max_acceleration is None else g.max_acceleration * scale,
        width=None if g.width is None else g.width * rd.to_metres, max_effort=g.max_effort)
    return cfg, _placed(rd, g, jtype, limits, joint_names)


def _placed(rd: Reader, g: S.GripperRaw, jtype: str, limits: tuple[float, float],
            joint_names: Sequence[str]) -> Joint | None:
    """The gripper's joint on the chain (hung from ``parent``, default the flange), or None
    when the file gives neither origin nor axis."""
    if g.axis is None and g.origin is None:
        return None
    if g.axis is None:
        raise rd.fail(f"{KEY}.axis", "missing required key (origin given: the "
                      "gripper joint also needs axis = [x, y, z])")
    rd.finite(f"{KEY}.axis", g.axis)
    if float(np.linalg.norm(g.axis)) < 1e-12:
        raise rd.fail(f"{KEY}.axis", "must not be the zero vector")
    parent = g.parent or "flange"
    if parent not in {*joint_names, *FRAMES}:
        raise rd.fail(f"{KEY}.parent", f"unknown frame {parent!r}")
    return Joint(g.name, jtype, rd.pose(f"{KEY}.origin", g.origin), vec3(g.axis), limits,
                 parent)
