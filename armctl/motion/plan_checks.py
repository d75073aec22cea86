"""The checks a motion passes before it may run, with reads only: joint values inside the
soft limits, the tool in the workspace and above the table, every control-tick sample clear
of the arm itself and its scene, a plan still starting where the arm is held. Owned by the
:class:`~armctl.motion.core.MotionCore` as ``core.checks``; every planner of
:mod:`armctl.motion` calls them, and a refusal names what the user asked first.

Units: SI (rad, m for prismatic joints, s); tool points in the arm's base frame (where the
workspace box and the table are given).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from armctl.errors import ArgumentError, MotionRefusedError
from armctl.motion.plan import Plan
from armctl.motion.safety import format_joints

if TYPE_CHECKING:  # pragma: no cover
    from armctl.kinematics.trajectory import Trajectory
    from armctl.motion.executor import Executor

STALE_STEPS = 3.0  # a plan may start this many per-tick steps from the goal held, no more


def _every_step(qs: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Indices of the tick samples ``qs`` (n, dof) to check: the first, the last, and each one
    where some joint has moved a full control step (``step``, per joint) since the last kept
    one, so no two checked samples are more than one fast tick apart (a slow move needs few)."""
    keep = [0]
    ref = qs[0]
    for k in range(1, len(qs) - 1):
        if np.any(np.abs(qs[k] - ref) >= step):
            keep.append(k)
            ref = qs[k]
    if len(qs) > 1:
        keep.append(len(qs) - 1)
    return np.array(keep, dtype=int)


class PlanChecks:
    """One arm's checks (see module doc) over its control loop ``executor`` (soft limits,
    workspace, scene, step limit). ``names``/``types``: the joints; ``base_pose_of(q)``: the
    tool pose (4x4) in the base frame; ``start()``: where the next motion starts (the goal
    held)."""

    def __init__(self, executor: Executor, names: Sequence[str], types: Sequence[str], *,
                 base_pose_of: Callable[[np.ndarray], np.ndarray],
                 start: Callable[[], np.ndarray]) -> None:
        self.executor = executor
        self.names = tuple(names)
        self.types = tuple(types)
        self._base_pose_of = base_pose_of
        self._start = start

    # ------------------------------------------------------------------ joints
    def joints(self, q: object, what: str) -> np.ndarray:
        """``q`` as dof finite joint values inside the soft limits, or a refusal."""
        dof = len(self.names)
        try:
            v = np.asarray(q, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ArgumentError(f"{what}: expected {dof} joint values, got {q!r}") from None
        if v.shape != (dof,):
            raise ArgumentError(f"{what}: expected {dof} joint values "
                                f"({', '.join(self.names)}), got {v.size}")
        if not np.all(np.isfinite(v)):
            raise ArgumentError(f"{what}: joint values must be finite numbers, got {v.tolist()}")
        self.soft(v, what)
        return v

    def soft(self, q: np.ndarray, what: str) -> None:
        """``q`` inside the soft limits, or a JointLimitError naming the joint."""
        self.executor.soft.check(q, what)

    def outside_soft(self, q: np.ndarray, tol: float = 1e-9) -> list[int]:
        """Indices of the joints of ``q`` outside their soft limits."""
        return list(self.executor.soft.violations(q, tol=tol))

    def describe(self, q: np.ndarray) -> str:
        """Joint values (SI) as the user reads them (deg, mm)."""
        return format_joints(self.types, q)

    # ------------------------------------------------------------------ workspace
    def workspace(self, qs: np.ndarray, what: str,
                  where: Callable[[int], str] | None = None) -> None:
        """Every joint vector of ``qs`` keeps the tool in the workspace and above the table;
        a refusal names ``what`` (the user's input) first, then ``where(k)`` the point."""
        ws = self.executor.workspace
        if not ws.active:
            return
        ws.check_points(np.array([self._base_pose_of(q)[:3, 3] for q in qs]), what, where)

    def points(self, base_points: np.ndarray, what: str,
               where: Callable[[int], str] | None = None) -> None:
        """Tool points (m, base frame) in the workspace and above the table (see
        :meth:`workspace`)."""
        self.executor.workspace.check_points(base_points, what, where)

    def tool_target(self, p: np.ndarray, start: np.ndarray, what: str) -> None:
        """The tool target ``p`` (m, base frame) of a motion starting at joints ``start`` is
        in the workspace (no further out than the start, if that is out), else a refusal
        naming ``what``, the user's target, first."""
        ws = self.executor.workspace
        if ws.active:
            ws.check_target(p, self._base_pose_of(start)[:3, 3], what)

    # ------------------------------------------------------------------ collisions
    def checked(self, plan: Plan) -> Plan:
        """``plan``, once :meth:`collisions` has passed it: every planner returns its plan
        through here, so a plan in hand is clear of the arm itself and its scene."""
        self.collisions(plan)
        return plan

    def collisions(self, plan: Plan) -> None:
        """Every control-tick sample of every joint step of ``plan`` keeps the arm clear of
        itself and the scene (a SafetyError naming the two shapes and the time otherwise).
        Not again for a plan already checked against the scene as it is now."""
        guard = self.executor.scene.guard
        if guard is None or plan.checked_against is guard:
            return
        t0 = 0.0
        for step in plan.steps:
            if step.kind == "wait":
                t0 += step.seconds
            if step.kind != "joints":
                continue
            self.trajectory(step.trajectory, step.note or "planned motion", t0)
            t0 += float(step.trajectory.duration)
        plan.checked_against = guard

    def trajectory(self, traj: Trajectory, what: str, t0: float = 0.0) -> None:
        """:meth:`collisions` for one joint trajectory whose time 0 is ``t0`` (s) of its plan:
        its control-tick samples, one kept wherever some joint has moved a full step."""
        guard = self.executor.scene.guard
        if guard is None:
            return
        duration = float(traj.duration)
        ts = np.append(np.arange(0.0, duration, self.executor.dt), duration)
        qs = np.asarray(traj.sample(ts), dtype=float).reshape(len(ts), -1)
        keep = _every_step(qs, self.executor.step_limit)
        guard.check_path(qs[keep], what, times=t0 + ts[keep])

    # ------------------------------------------------------------------ freshness
    def fresh(self, plan: Plan) -> None:
        """A plan made before the arm moved elsewhere (its first joint step starts more than
        :data:`STALE_STEPS` control steps from the goal held now) is refused: plan it again."""
        first = next((s for s in plan.steps if s.kind == "joints"), None)
        if first is None:
            return
        begin = np.asarray(first.trajectory.sample(0.0), dtype=float)
        now = self._start()
        off = np.abs(begin - now) > STALE_STEPS * self.executor.step_limit
        if np.any(off):
            j = int(np.flatnonzero(off)[0])
            raise MotionRefusedError(
                f"this plan starts {math.degrees(abs(begin[j] - now[j])):.1f} deg (joint "
                f"{self.names[j]}) away from where the arm is held now: it was planned before "
                "the arm moved; plan it again")
