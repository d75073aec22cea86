"""Joint limits: the hard ``limits`` of a joint or the gripper, and the soft limits a
``soft_margin`` leaves inside them (SI: rad, or m for a prismatic joint)."""

from __future__ import annotations

from armctl import config_schema as S
from armctl.config.reader import MovingRows, Reader, fmt
from armctl.config_types import JointConfig


def read_limits(rd: Reader, key: str, lim: S.LimitsRaw, scale: float, unit: str
                ) -> tuple[float, float]:
    """``lim`` (file units) as SI (``scale``: SI per file unit): finite, min below max."""
    for side in ("min", "max"):
        rd.finite(f"{key}.{side}", [getattr(lim, side)])
    if not lim.min < lim.max:
        raise rd.fail(key, f"min ({fmt(lim.min, unit)}) must be below max "
                      f"({fmt(lim.max, unit)})")
    return (lim.min * scale, lim.max * scale)


def soft_limits(rd: Reader, joints: list[JointConfig], moving: MovingRows,
                default_margin: float) -> list[JointConfig]:
    """``joints`` with their soft limits: each joint's ``soft_margin`` (or [safety]'s
    ``default_margin``, rad, for a revolute joint) inside the hard limits."""
    out = []
    for jc, (i, j) in zip(joints, moving):
        scale = rd.units.joint_scale(jc.type)
        if j.soft_margin is not None:
            margin = j.soft_margin * scale
        elif jc.type == "prismatic":
            margin = 0.0  # [safety].soft_margin is an angle; prismatic joints opt in
        else:
            margin = default_margin
        lo, hi = jc.limits
        if 2 * margin >= hi - lo:
            unit = rd.units.joint_unit(jc.type)
            raise rd.fail(f"joints[{i}].soft_margin", f"margin "
                          f"{fmt(margin / scale, unit)} leaves no range inside the "
                          f"limits [{fmt(lo / scale, unit)}, {fmt(hi / scale, unit)}]")
        out.append(JointConfig(jc.name, jc.type, jc.limits, (lo + margin, hi - margin),
                               jc.max_velocity, jc.max_acceleration, jc.servo))
    return out
