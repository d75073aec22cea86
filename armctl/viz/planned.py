"""A planned motion as a recording, so ``teach plot`` can draw what a sequence *will* do.

:func:`plan_recording` samples the joint steps of a :class:`~armctl.motion.plan.Plan`
(joint moves, lines, tool splines, keyframe splines) on a regular time grid, one step after
the other (a wait holds the pose), into an :class:`armctl.teach_files.Recording`: the joint curves
and the tool path of the plan, in SI units, without moving anything.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from armctl.teach_files import Recording

if TYPE_CHECKING:  # pragma: no cover
    from armctl.motion.plan import Plan

__all__ = ["plan_recording"]


def plan_recording(plan: Plan, start: np.ndarray, *, arm: str, joints: Sequence[str],
                   joint_types: Sequence[str], rate_hz: float = 50.0) -> Recording:
    """Samples (every 1/``rate_hz`` s, and each step's last point) of ``plan``'s joint
    trajectories from ``start`` (rad / m); gripper steps take no time here."""
    ts: list[np.ndarray] = [np.zeros(1)]
    qs: list[np.ndarray] = [np.asarray(start, dtype=float)[None, :]]
    t0 = 0.0
    for step in plan.steps:
        if step.kind == "wait":
            t0 += float(step.seconds)
            ts.append(np.array([t0]))
            qs.append(qs[-1][-1:])
        elif step.kind == "joints" and step.traj is not None:
            d = float(step.traj.duration)
            n = max(1, int(np.ceil(d * rate_hz)))
            t = np.linspace(0.0, d, n + 1)[1:]
            ts.append(t0 + t)
            qs.append(np.atleast_2d(step.traj.sample(t)))
            t0 += d
    header = {"arm": arm, "joints": list(joints), "joint_types": list(joint_types),
              "planned": True}
    return Recording(header, np.concatenate(ts), np.vstack(qs))
