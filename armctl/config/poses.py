"""``[poses]``: named joint vectors (one value per moving joint, inside its limits) → SI."""

from __future__ import annotations

import numpy as np

from armctl.config.reader import Reader, fmt
from armctl.config_types import JointConfig


def read_poses(rd: Reader, poses: dict[str, list[float]], joints: list[JointConfig]
               ) -> dict[str, np.ndarray]:
    """Each pose as a read-only joint vector (rad, or m for a prismatic joint)."""
    out: dict[str, np.ndarray] = {}
    for name, values in poses.items():
        key = f"poses.{name}"
        if len(values) != len(joints):
            raise rd.fail(key, f"expected {len(joints)} joint values "
                          f"({', '.join(j.name for j in joints)}), got {len(values)}")
        q = np.empty(len(joints))
        for k, (v, jc) in enumerate(zip(values, joints)):
            scale = rd.units.joint_scale(jc.type)
            unit = rd.units.joint_unit(jc.type)
            lo, hi = jc.limits
            if not lo - 1e-9 <= v * scale <= hi + 1e-9:
                raise rd.fail(key, f"{jc.name} = {fmt(v, unit)} is outside its limits "
                              f"[{fmt(lo / scale, unit)}, {fmt(hi / scale, unit)}]")
            q[k] = v * scale
        q.setflags(write=False)
        out[name] = q
    return out
