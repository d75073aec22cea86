"""Cartesian motion of one arm: pose targets, straight tool lines and tick-grid end goals.

:func:`pose_step` turns a checked world pose into a planned step: a joint move to the
solved end, or a straight line. :func:`plan_line` first solves the end of the line (a
target out of reach is refused before anything is sampled), then samples it every
``LINE_STEP`` (position lerp, orientation slerp), solves every sample with the IK's
``solve_path`` (warm-started, in chunks) and refuses the whole line before anything moves
at the first unreachable sample or joint jump, saying where. :func:`snap_to_ticks` picks
the end goal on the servos' tick grid whose tool pose is closest to the target.
Every function takes the arm's :class:`~armctl.motion.core.MotionCore`.
Units: m, rad, 4x4 world poses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from armctl.errors import ArgumentError, MotionRefusedError, UnreachableError
from armctl.kinematics.spatial import rotation_angle_of
from armctl.kinematics.trajectory import (
    PathTrajectory,
    line_poses,
    rotation_angle,
    time_parameterize_path,
)
from armctl.motion.core import finite_number, finite_vector
from armctl.motion.plan import Step
from armctl.motion.safety import format_mm

if TYPE_CHECKING:  # pragma: no cover
    from armctl.armlike import ArmLike
    from armctl.kinematics.ik.tasks import IKTargetLike
    from armctl.motion.core import MotionCore

JUMP_LIMIT = math.radians(15.0)  # largest joint change between two samples of a line
LINE_STEP = 0.002  # m between the IK samples of a straight line
LINE_ANGLE_STEP = math.radians(1.0)  # rad between them when the tool turns
MAX_LINE_SAMPLES = 20_000  # 40 m at LINE_STEP: any longer line is a unit mistake
_PATH_CHUNK = 16  # IK samples solved per solve_path call
FRAMES = ("base", "world", "tool")


def _frame(frame: str) -> str:
    if frame not in FRAMES:
        raise ArgumentError(f"frame must be 'base', 'world' or 'tool', got {frame!r}", key="frame")
    return frame


def pose_target(core: MotionCore, position: Sequence[float] | np.ndarray,
                rpy: Sequence[float] | np.ndarray | None, *,
                pitch: float | None, axis: Sequence[float] | None, frame: str,
                start: np.ndarray | None = None
                ) -> tuple[np.ndarray, bool, float | None, Sequence[float] | None]:
    """The world pose a ``move_to`` asks for, checked at the door (finite numbers, a
    non-zero axis, a known frame): ``(Tw, rotation, pitch, axis)`` where ``rotation`` says the
    orientation is part of the target. ``start``: the joints the move starts from
    (default the held goal), for the tool frame and a 6+ DOF arm's kept orientation."""
    from armctl.kinematics.spatial import frame_from_z, rpy_to_matrix

    _frame(frame)
    T = np.eye(4)
    T[:3, 3] = finite_vector(position, 3, "position (m)")
    if rpy is not None and pitch is not None:
        raise ArgumentError("give rpy or pitch, not both")
    if pitch is not None:
        pitch = finite_number(pitch, "pitch (rad)")
    if rpy is not None:
        T[:3, :3] = rpy_to_matrix(*finite_vector(rpy, 3, "rpy (rad)"))
    elif axis is not None:
        z = finite_vector(axis, 3, "axis")
        if np.linalg.norm(z) < 1e-9:
            raise ArgumentError("axis: the tool z direction must not be the zero vector")
        T[:3, :3] = frame_from_z(z)[:3, :3]  # only its z axis is the target (axis task)
    # Position only on a 6+ DOF arm: keep the tool orientation the arm has now (a
    # redundant arm would otherwise drift in orientation along the way).
    keep = rpy is None and pitch is None and axis is None and core.dof >= 6
    if frame == "tool" and rpy is None and axis is None:
        T[:3, :3] = np.eye(3)  # relative to the tool: its own orientation
    q0 = core.start() if start is None else start
    if frame == "base":
        Tw = core.chain.base @ T
    elif frame == "tool":
        Tw = core.fk(q0) @ T
    else:
        Tw = T
    if keep and frame != "tool":
        Tw[:3, :3] = core.fk(q0)[:3, :3]
    return Tw, rpy is not None or keep, pitch, axis


def relative_target(core: MotionCore, T0: np.ndarray, dxyz: Sequence[float],
                    drpy: Sequence[float] | None, frame: str
                    ) -> tuple[np.ndarray, bool, np.ndarray | None]:
    """The world pose ``T0`` moved by ``dxyz`` (m) and rotated by ``drpy`` (rad) in
    ``frame``, checked at the door: ``(T1, rotation, axis)``."""
    from armctl.kinematics.spatial import rpy_to_matrix

    _frame(frame)
    d = finite_vector(dxyz, 3, "dxyz (m)")
    R = rpy_to_matrix(*finite_vector(drpy, 3, "drpy (rad)")) if drpy is not None else np.eye(3)
    T1 = T0.copy()
    if frame == "tool":
        T1[:3, 3] = T0[:3, 3] + T0[:3, :3] @ d
        T1[:3, :3] = T0[:3, :3] @ R
    else:
        Rb = core.chain.base[:3, :3] if frame == "base" else np.eye(3)
        T1[:3, 3] = T0[:3, 3] + Rb @ d
        T1[:3, :3] = Rb @ R @ Rb.T @ T0[:3, :3]
    full = core.dof >= 6
    axis = None if full else (T1[:3, :3] @ [0, 0, 1.0] if drpy is not None else None)
    return T1, full, axis


def pose_step(core: MotionCore, Tw: np.ndarray, *, rotation: bool, pitch: float | None,
              axis: Sequence[float] | np.ndarray | None, path: str, speed: float | None,
              start: np.ndarray | None = None, note: str = "") -> Step:
    """A checked, planned move of the tool to world pose ``Tw``: ``path="joint"`` solves
    the end and moves in joint space, ``path="line"`` plans a straight tool line."""
    s = core.speed(speed)
    if path == "joint":
        asked = f"target {format_mm(base_point(core, Tw))}"
        q0 = core.start() if start is None else np.asarray(start, dtype=float)
        core.checks.tool_target(base_point(core, Tw), q0, asked)  # before the IK: what was asked
        q = core.solve(core.ik_target(Tw, rotation=rotation, pitch=pitch, axis=axis),
                       seed=start)
        q = snap_to_ticks(core, q, Tw, rotation=rotation)
        return core.joint_step(q, start=start, speed=s, note=note, what=asked,
                               target_named=True)
    if path != "line":
        raise ArgumentError(f"path must be 'joint' or 'line', got {path!r}", key="path")
    traj = plan_line(core, Tw, rotation=rotation, pitch=pitch, axis=axis, speed=s, start=start)
    return Step("joints", traj, note=note)


def base_point(core: MotionCore, Tw: np.ndarray) -> np.ndarray:
    """The position (m) of world pose ``Tw`` in the arm's base frame (where the user gives it)."""
    return np.linalg.solve(core.chain.base, Tw)[:3, 3]


def plan_line(core: MotionCore, Tw: np.ndarray, *, rotation: bool = True,
              pitch: float | None = None, axis: Sequence[float] | np.ndarray | None = None,
              speed: float | None = None,
              start: np.ndarray | None = None) -> PathTrajectory:
    """Plan a straight tool line from ``start`` (default the held goal) to world pose
    ``Tw``; every point solved within the soft limits with no jump, in the workspace, or
    a refusal naming the first bad point. Returns the timed joint trajectory."""
    s = core.speed(speed)
    Tw = np.asarray(Tw, dtype=float)
    if Tw.shape != (4, 4) or not np.all(np.isfinite(Tw)):
        raise ArgumentError("straight line: the target pose must be a finite 4x4 transform")
    q0 = core.start() if start is None else np.asarray(start, dtype=float)
    T0 = core.fk(q0)
    pitch0 = approach_pitch(core, T0) if pitch is not None else None
    line = f"straight line to {format_mm(base_point(core, Tw))}"
    # The end first: a target out of reach is refused before a single point is sampled.
    dist = float(np.linalg.norm(Tw[:3, 3] - T0[:3, 3]))
    n_end = max(1, math.ceil(dist / LINE_STEP),
                math.ceil(rotation_angle(T0[:3, :3], Tw[:3, :3]) / LINE_ANGLE_STEP))
    if n_end > MAX_LINE_SAMPLES:  # a unit mistake: say so before any IK or sampling
        raise MotionRefusedError(
            f"{line} refused before moving: {dist:.3g} m long is far beyond this arm "
            "(are the numbers in metres?)")
    core.checks.tool_target(base_point(core, Tw), q0, f"target {format_mm(base_point(core, Tw))}")
    end_target = core.ik_target(Tw, rotation=rotation, pitch=pitch, axis=axis)
    _solve_end(core, end_target, q0, line, _along(n_end, n_end, base_point(core, Tw)))
    poses, lengths = line_poses(T0, Tw, max_step=LINE_STEP, max_angle_step=LINE_ANGLE_STEP)
    base_pts = np.array([base_point(core, P) for P in poses])
    n = len(poses)
    core.checks.points(base_pts, line, lambda k: _along(k, n - 1, base_pts[k]))
    targets = []
    for k, P in enumerate(poses):
        pk = (None if pitch is None or pitch0 is None
              else pitch0 + (pitch - pitch0) * k / max(n - 1, 1))
        targets.append(core.ik_target(P, rotation=rotation, pitch=pk, axis=axis))
    qs = solve_line(core, targets, q0, base_pts, line)
    qs[-1] = snap_to_ticks(core, qs[-1], Tw, rotation=rotation)
    return time_parameterize_path(qs, core.v_max * s, core.a_max * s, path_lengths=lengths,
                                  max_path_speed=core.cfg.safety.max_tool_speed * s)


def _along(k: int, n: int, p: np.ndarray) -> str:
    """Where sample ``k`` of ``n`` lies on a straight line through base point ``p`` (m)."""
    return f"point {k} of {n} at {format_mm(p)} ({100.0 * k / max(n, 1):.0f}% along the line)"


def _solve_end(core: MotionCore, target: IKTargetLike, q0: np.ndarray, line: str, where: str
               ) -> None:
    from armctl.kinematics.ik import solve_ik

    end = solve_ik(core.ik_chain, target, seed=q0)
    if not end.success:
        raise UnreachableError(
            f"{line} refused before moving: its end, {where}, cannot be reached within the "
            f"soft limits ({end.message})", result=end)


def snap_to_ticks(core: MotionCore, q: np.ndarray, Tw: np.ndarray, *, rotation: bool = False
                  ) -> np.ndarray:
    """The joint vector on the servos' tick grid next to ``q`` whose tool pose is
    closest to ``Tw`` (position, plus orientation at 0.05 m/rad when ``rotation``).

    Goals are whole ticks; rounding each joint on its own can add up to more than a
    millimetre on a long arm with geared-down servos. Trying the tick below and above
    for every joint (2^dof candidates, inside the soft limits) picks the best one.
    """
    q = np.asarray(q, dtype=float)
    if core.dof > 8:
        return q
    options = []
    for name, v, lo, hi in zip(core.names, q, core.soft_lower, core.soft_upper):
        cal = core.driver.cal[name].calibration
        x = cal.ticks_exact(v)
        cands = {cal.to_q(math.floor(x)), cal.to_q(math.ceil(x))}
        inside = [c for c in cands if lo - 1e-12 <= c <= hi + 1e-12]
        options.append(inside or [v])
    grids = np.array(np.meshgrid(*options, indexing="ij")).reshape(core.dof, -1).T
    best, best_cost = q, math.inf
    for cand in grids:
        T = core.fk(cand)
        cost = float(np.linalg.norm(T[:3, 3] - Tw[:3, 3]))
        if rotation:
            R = T[:3, :3].T @ Tw[:3, :3]
            cost += 0.05 * rotation_angle_of(R)
        if cost < best_cost:
            best, best_cost = cand, cost
    return best


def approach_pitch(core: MotionCore | ArmLike, T: np.ndarray) -> float:
    """Approach pitch (rad) of tool pose T, measured exactly as the IK's position+pitch task."""
    from armctl.kinematics.ik.solve import solver_for
    from armctl.kinematics.ik.tasks import make_task, needed

    task = make_task(solver_for(core.ik_chain).model, T, "position+pitch")
    return float(needed(task.pitch, task.kind, "pitch"))


def solve_line(core: MotionCore, targets: list[IKTargetLike], q0: np.ndarray, points: np.ndarray,
               line: str = "straight line") -> np.ndarray:
    """IK for every sample of a line (solve_path, warm-started); refuse at the first
    unreachable point or joint jump, naming the ``line`` (its target) and where the point is
    along it (``points``: the samples' tool positions, m, base frame)."""
    from armctl.kinematics.ik import solve_path

    n = len(targets) - 1
    # In chunks, so a break is reported without solving (and retrying) the rest.
    qs: list[np.ndarray] = []
    seed = q0
    brk, results, offset = None, [], 0
    for offset in range(0, len(targets), _PATH_CHUNK):
        res = solve_path(core.ik_chain, targets[offset:offset + _PATH_CHUNK], seed=seed,
                         max_jump=JUMP_LIMIT)
        if not res.ok:
            brk, results = res.discontinuities[0], res.results
            qs.extend(res.q[:brk.index])
            break
        qs.extend(res.q)
        seed = res.q[-1]
    if brk is None:
        return np.asarray(qs, dtype=float)
    k = offset + brk.index
    res_k = results[brk.index]
    where = _along(k, n, points[k])
    # solve_path numbers targets within its chunk: keep only the reason.
    why = brk.message.split(": ", 1)[1] if brk.message.startswith("target ") else brk.message
    if brk.kind == "unreachable":
        raise UnreachableError(f"{line} refused before moving: {where} cannot be reached "
                               f"within the soft limits ({why})", result=res_k)
    prev = qs[-1] if qs else q0
    j = int(np.argmax(np.abs(np.asarray(res_k.q) - prev)))
    raise MotionRefusedError(
        f"{line} refused before moving: joint {core.names[j]} would jump "
        f"{math.degrees(brk.jump):.0f} deg at {where} (a singularity or a branch change): "
        "split the move or use path='joint'")


# positions, rpys, pitch are object: a user's input (checked here) or a keyframe run's lists
# of its keyframes' fields (typed Optional in KeyframeSequence although the loader set them)
def spline_step(core: MotionCore, positions: object, rpys: object = None, *,
                pitch: object = None, frame: str = "base", speed: float | None = None,
                start: np.ndarray | None = None, note: str = "") -> Step:
    """A checked, planned smooth tool path from ``start`` (default the held goal) through
    ``positions`` (K x 3, m, in ``frame``: "base" or "world"): a C2 position spline with
    the orientation interpolated smoothly (SQUAD), no faster than the tool speed and the
    joint limits, every sample solved or the whole path refused before moving, naming the
    first bad point (see :func:`armctl.kinematics.ik.path.plan_tool_spline`).

    Orientation: ``rpys`` (K x 3, rad: full poses), or ``pitch`` (approach pitch, rad: one
    for all keyframes or one per keyframe, blended along the path: a 4/5-DOF arm), or
    neither (position only; a 6+ DOF arm keeps its present tool orientation).
    """
    from armctl.kinematics.ik.path import plan_tool_spline
    from armctl.kinematics.spatial import rpy_to_matrix

    s = core.speed(speed)
    if _frame(frame) == "tool":
        raise ArgumentError("a tool spline takes keyframes in the base or world frame",
                            key="frame")
    try:
        P = np.asarray(positions, dtype=float).reshape(-1, 3)
    except (TypeError, ValueError):
        raise ArgumentError("tool spline: positions must be K x 3 numbers (m)",
                            key="positions") from None
    k = len(P)
    if k < 1 or not np.all(np.isfinite(P)):
        raise ArgumentError("tool spline: give at least one finite position (m)", key="positions")
    if rpys is not None and pitch is not None:
        raise ArgumentError("tool spline: give rpys or pitch, not both")
    q0 = core.start() if start is None else np.asarray(start, dtype=float)
    T0 = core.fk(q0)
    keys = [T0]
    R = np.asarray(rpys, dtype=float).reshape(-1, 3) if rpys is not None else None
    if R is not None and (len(R) != k or not np.all(np.isfinite(R))):
        raise ArgumentError(f"tool spline: {k} finite rpy triples needed (rad)", key="rpys")
    for i, p in enumerate(P):
        T = np.eye(4)
        T[:3, 3] = p
        T[:3, :3] = rpy_to_matrix(*R[i]) if R is not None else np.eye(3)
        Tw = core.chain.base @ T if frame == "base" else T
        if R is None:
            Tw[:3, :3] = T0[:3, :3]  # not asked for: the spline keeps the start's rotation
        keys.append(Tw)
    task, pitches = "position", None
    if R is not None or (pitch is None and core.dof >= 6):
        task = "pose"
    elif pitch is not None:
        pk = np.asarray(pitch, dtype=float).reshape(-1)
        if pk.size == 1:
            pk = np.full(k, float(pk[0]))
        if pk.shape != (k,) or not np.all(np.isfinite(pk)):
            raise ArgumentError(f"tool spline: pitch is one number or {k} (rad)", key="pitch")
        task, pitches = "position+pitch", [approach_pitch(core, T0), *pk.tolist()]

    ends = [base_point(core, T) for T in keys[1:]]
    what = f"tool spline through {format_mm(ends[0])}" + (
        f" .. {format_mm(ends[-1])} ({k} keyframes)" if k > 1 else "")
    for i, p in enumerate(ends):  # the positions asked for first, then the path between
        core.checks.tool_target(p, q0, f"tool spline keyframe {i + 1} of {k} at {format_mm(p)}")

    def check(poses: np.ndarray) -> None:
        if len(poses) > MAX_LINE_SAMPLES:
            raise MotionRefusedError(f"{what} refused before moving: it is far beyond this "
                                     "arm (are the numbers in metres?)")
        base_pts = np.array([base_point(core, T) for T in poses])
        core.checks.points(base_pts, what, lambda j: f"point {j} of {len(poses) - 1} at "
                          f"{format_mm(base_pts[j])}")

    plan = plan_tool_spline(core.ik_chain, keys, q0, v_max=core.v_max * s,
                            a_max=core.a_max * s, tool_speed=core.cfg.safety.max_tool_speed * s,
                            task=task, pitches=pitches, check=check, max_jump=JUMP_LIMIT,
                            max_step=LINE_STEP, max_angle_step=LINE_ANGLE_STEP)
    qs = plan.q.copy()
    qs[-1] = snap_to_ticks(core, qs[-1], keys[-1], rotation=task == "pose")
    traj = time_parameterize_path(qs, core.v_max * s, core.a_max * s,
                                  path_lengths=plan.spline.lengths,
                                  max_path_speed=core.cfg.safety.max_tool_speed * s)
    return Step("joints", traj, note=note or f"tool spline through {k} keyframe(s) in "
                f"{traj.duration:.2f} s")
