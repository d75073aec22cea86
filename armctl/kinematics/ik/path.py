"""``solve_path``: targets in order, warm-started, reporting discontinuities instead of jumping.

Each target is solved with the previous answer as the seed (least motion), so a closed form stays
on the seed's branch and a numeric solver starts next to the answer. A step is a *discontinuity*
when its largest joint change exceeds ``max_jump`` (a branch flip, or a wrist spinning through a
singularity), when the target cannot be solved, or — for closed forms — when the nearest branch
changes configuration (sign of the elbow). The result keeps going after a failure (from the last
good answer) so every bad index is reported, but ``ok`` tells whether the path is usable as is.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from armctl.errors import IKInputError, MotionRefusedError, UnreachableError
from armctl.kinematics.ik.solve import IKResult, solve_ik, solver_for
from armctl.kinematics.trajectory import (
    PathTrajectory,
    ToolSpline,
    spline_poses,
    time_parameterize_path,
)

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from armctl.kinematics.chain import ChainLike
    from armctl.kinematics.ik.model import KinModel
    from armctl.kinematics.ik.solve import Solver
    from armctl.kinematics.ik.tasks import IKTargetLike

__all__ = ["Discontinuity", "PathResult", "SplinePlan", "plan_tool_spline", "solve_path"]


class SolveOptions(TypedDict, total=False):
    """The keywords of :func:`solve_ik` that :func:`solve_path` passes on (each as there)."""

    task: str
    method: str
    weights: ArrayLike | None
    tol_position: float
    tol_orientation: float
    max_iterations: int | None
    restarts: int | None
    rng: int | np.random.Generator | None
    orientation_scale: float
    step_size: float | str
    column_scale: ArrayLike | None
    max_joint_step: float | None
    explain: bool


@dataclass(frozen=True)
class Discontinuity:
    """Where a path breaks: target ``index``, ``kind`` ("unreachable" | "jump"), and words."""

    index: int
    kind: str
    message: str
    jump: float = 0.0  # largest joint change (rad / m) into this target


@dataclass
class PathResult:
    """Joint path (len(targets) x dof), per-target results, and every discontinuity found."""

    q: np.ndarray
    results: list[IKResult]
    discontinuities: list[Discontinuity] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when every target solved and no step jumped."""
        return not self.discontinuities

    @property
    def first_break(self) -> int | None:
        """Index of the first discontinuity, or None."""
        return self.discontinuities[0].index if self.discontinuities else None


def solve_path(chain: ChainLike | KinModel | Solver, targets: Sequence[IKTargetLike],
               seed: ArrayLike | None = None, *, max_jump: float = 0.35,
               **kwargs: Unpack[SolveOptions]) -> PathResult:
    """Solve ``targets`` in order, each warm-started from the previous answer.

    Args:
        chain: the Chain.
        targets: poses / positions / IKTargets, as :func:`solve_ik` takes them.
        seed: joint vector the path starts from (default the middle of the limits).
        max_jump: largest joint change (rad, or m for prismatic joints) allowed between two
            consecutive targets; bigger ones are reported. Choose it from your target spacing.
        kwargs: passed to :func:`solve_ik` (task, method, weights, tolerances...). Numeric
            methods use no random restarts by default here (``restarts=0``): a restart could land
            on another branch, which is exactly what a path must not do silently.
    """
    solver = solver_for(chain)
    kwargs.setdefault("restarts", 0)
    q_prev = solver.model.mid() if seed is None else np.asarray(seed, float)
    qs, results, breaks = [], [], []
    for i, target in enumerate(targets):
        once: SolveOptions = {"explain": False, **kwargs}
        res = solve_ik(solver, target, seed=q_prev, **once)
        if not res.success and kwargs.get("restarts") == 0:
            # a local solver may have stalled; a second try with restarts tells "unreachable"
            # apart from "stalled", and the jump check below reports any branch change.
            again: SolveOptions = {**kwargs, "restarts": 20}
            res = solve_ik(solver, target, seed=q_prev, **again)
        jump = float(np.abs(res.q - q_prev).max())
        if not res.success:
            breaks.append(Discontinuity(i, "unreachable", f"target {i}: {res.message}", jump))
        elif jump > max_jump:
            j = int(np.argmax(np.abs(res.q - q_prev)))
            breaks.append(Discontinuity(
                i, "jump", f"target {i}: joint {solver.model.names[j]} must jump by {jump:.3f} "
                f"(bound {max_jump:.3f}): no continuous solution from the previous target", jump))
        qs.append(res.q)
        results.append(res)
        if res.success:
            q_prev = res.q
    q = np.array(qs).reshape(len(qs), solver.model.dof)
    return PathResult(q, results, breaks)


@dataclass(frozen=True)
class SplinePlan:
    """A tool spline solved and timed: ``trajectory`` (joint path, at rest at both ends),
    ``spline`` (the sampled poses, their path lengths and where each keyframe falls) and
    ``q`` (samples x dof, the IK answer of every sample)."""

    trajectory: PathTrajectory
    spline: ToolSpline
    q: np.ndarray


def plan_tool_spline(chain: ChainLike | KinModel | Solver,
                     keyframes: Sequence[np.ndarray] | np.ndarray, seed: ArrayLike, *,
                     v_max: Sequence[float] | np.ndarray, a_max: Sequence[float] | np.ndarray,
                     tool_speed: float | None = None,
                     task: str = "pose", pitches: Sequence[float] | None = None,
                     check: Callable[[np.ndarray], None] | None = None,
                     max_jump: float = math.radians(15.0), max_step: float = 0.002,
                     max_angle_step: float = math.radians(1.0), chunk: int = 16) -> SplinePlan:
    """Plan a smooth tool path through ``keyframes`` (world 4x4 poses, m; the first is where
    the tool is at ``seed``), all or nothing.

    The path is :func:`~armctl.kinematics.trajectory.spline_poses` (C2 position spline,
    SQUAD orientation); every sample is solved in order, warm-started (:func:`solve_path`,
    in chunks of ``chunk``), each keyframe first so that a target out of reach is refused
    before the rest is sampled. The first sample that cannot be reached, or whose joints
    would jump by more than ``max_jump`` (rad / m) from the previous one, refuses the whole
    path (UnreachableError / MotionRefusedError naming the point, its position and the
    keyframes it lies between). The joint path is then timed under ``v_max`` / ``a_max``
    (per joint) and ``tool_speed`` (m/s along the path).

    ``task``: what each sample asks of the IK: "pose" (the full pose), "position", or
    "position+pitch" with ``pitches`` (one approach pitch per keyframe, rad, blended linearly
    along the path between keyframes: a 4/5-DOF arm). ``check(poses)`` sees every sample
    (N, 4, 4) before anything is solved (a workspace / floor check that raises to refuse).
    """
    solver = solver_for(chain)
    model = solver.model
    q0 = np.asarray(seed, dtype=float)
    spline = spline_poses(keyframes, max_step=max_step, max_angle_step=max_angle_step)
    if check is not None:
        check(spline.poses)
    targets = _spline_targets(spline, task, pitches)
    n = len(targets) - 1
    for j, idx in enumerate(spline.knots[1:], start=1):
        res = solve_ik(solver, targets[idx], seed=q0)
        if not res.success:
            raise UnreachableError(f"tool spline refused before moving: keyframe {j} at "
                                   f"{_mm(spline.poses[idx])} cannot be reached ({res.message})",
                                   result=res)
    qs: list[np.ndarray] = [q0]
    prev = q0
    for start in range(1, n + 1, chunk):
        part = solve_path(solver, targets[start:start + chunk], seed=prev, max_jump=max_jump)
        if not part.ok:
            brk = part.discontinuities[0]
            k = start + brk.index
            seg, frac = spline.segment_of(k)
            where = (f"point {k} of {n} at {_mm(spline.poses[k])} (between keyframes {seg} "
                     f"and {seg + 1}, {100 * frac:.0f}% of the way)")
            res = part.results[brk.index]
            if brk.kind == "unreachable":
                raise UnreachableError(f"tool spline refused before moving: {where} cannot be "
                                       f"reached ({res.message})", result=res)
            last = part.q[brk.index - 1] if brk.index else prev
            jn = int(np.argmax(np.abs(res.q - last)))
            raise MotionRefusedError(
                f"tool spline refused before moving: joint {model.names[jn]} would jump "
                f"{math.degrees(brk.jump):.0f}° at {where} (a singularity or a branch "
                "change): add a keyframe or move in joint space")
        qs.extend(part.q)
        prev = part.q[-1]
    q = np.asarray(qs, dtype=float)
    traj = time_parameterize_path(q, v_max, a_max, path_lengths=spline.lengths,
                                  max_path_speed=tool_speed)
    return SplinePlan(traj, spline, q)


def _spline_targets(spline: ToolSpline, task: str, pitches: Sequence[float] | None
                    ) -> list[IKTargetLike]:
    """The IK target of every sample of ``spline`` for ``task`` (see plan_tool_spline)."""
    from armctl.kinematics.ik.tasks import IKTarget

    poses = spline.poses
    if task == "pose":
        return list(poses)
    if task == "position":
        return [T[:3, 3].copy() for T in poses]
    if task != "position+pitch":
        raise IKInputError(f"tool spline task must be 'pose', 'position' or 'position+pitch', "
                           f"got {task!r}")
    pk = np.asarray(pitches, dtype=float).reshape(-1)
    if pk.shape != (len(spline.knots),) or not np.all(np.isfinite(pk)):
        raise IKInputError(f"tool spline: {len(spline.knots)} finite pitches needed, one per "
                           f"keyframe, got {pitches!r}")
    # pitch along the path: linear in path length between the keyframes' pitches
    at = np.interp(spline.lengths, spline.lengths[spline.knots], pk)
    return [IKTarget(T[:3, 3].copy(), pitch=float(a)) for T, a in zip(poses, at)]


def _mm(T: np.ndarray) -> str:
    p = np.asarray(T)[:3, 3] * 1000.0
    return f"({p[0]:.1f}, {p[1]:.1f}, {p[2]:.1f}) mm"
