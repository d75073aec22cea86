"""Why a target cannot be reached: one diagnosis, shared by every place that says no.

When an IK solve fails, :func:`explain` finds the *first* thing that is in the way, checking
the parts of the target from the coarsest to the finest:

1. **out of reach** / **dead zone** — the position is farther from the shoulder than the links
   reach, or closer than they fold (by how much, m);
2. **joint limit** — the position (or the whole target) is reachable with the joints free, but
   a joint would have to go past its limit (which joint, what value, its limits);
3. **pitch** — the position is reachable, but not at the asked approach pitch (and which pitch
   ranges are possible there, scanned every 5°);
4. **orientation** — position and approach pitch are reachable, but an arm with fewer than six
   joints cannot also take the rest of the rotation (which part: the approach axis turned out
   of the arm's vertical plane, or the roll about the approach axis);
5. **not converged** — none of the above: a numeric solver gave up (try another seed).

A full pose on a 5-DOF arm is therefore never blamed on its position when the position alone
(or position and pitch) can be reached. The diagnosis is a :class:`Diagnosis` (structured
fields plus one sentence); :func:`armctl.kinematics.ik.solve_ik` attaches it to a failed
:class:`IKResult` as ``result.diagnosis`` and leads its ``message`` with the sentence.
Units: m and rad inside, the sentence prints mm and degrees with their units.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from armctl.kinematics.ik.model import KinModel
from armctl.kinematics.ik.tasks import IKTarget, Task, make_task, needed
from armctl.kinematics.spatial import rotation_angle_of

if TYPE_CHECKING:  # pragma: no cover
    from armctl.kinematics.chain import ChainLike
    from armctl.kinematics.ik.numeric import Params
    from armctl.kinematics.ik.solve import IKResult, Solver
    from armctl.kinematics.ik.tasks import IKTargetLike

__all__ = ["REASONS", "Diagnosis", "diagnose"]

REASONS = ("out_of_reach", "dead_zone", "joint_limit", "pitch", "orientation", "not_converged")
PITCH_STEP_DEG = 5  # resolution of the scan of possible approach pitches
_DIAG_RESTARTS = 8  # restarts of the numeric checks (each check is one more solve)


@dataclass(frozen=True)
class Diagnosis:
    """Why a target cannot be reached (SI units; see the module doc).

    Attributes:
        reason: one of :data:`REASONS`.
        message: one sentence for a person, with units.
        task: the task that failed ("pose", "position+pitch", ...).
        distance: out_of_reach / dead_zone: m beyond the reach or inside the dead zone.
        joint: joint_limit: the joint in the way; ``joint_value`` what it would need and
            ``joint_limits`` its (min, max) (rad, or m for a prismatic joint).
        pitch: the approach pitch asked for (rad), when it matters.
        pitches: pitch / orientation: (min, max) ranges of approach pitch (rad) that work at
            this position (empty when not scanned).
        part: orientation: "sideways" (the approach axis would leave the arm's vertical
            plane), "roll" (the roll about the approach axis) or "axis"; ``angle`` by how much
            (rad).
        serves: a lesser task this arm can serve at the target ("position+pitch", "position").
    """

    reason: str
    message: str
    task: str
    distance: float | None = None
    joint: str | None = None
    joint_value: float | None = None
    joint_limits: tuple[float, float] | None = None
    pitch: float | None = None
    pitches: tuple[tuple[float, float], ...] = ()
    part: str | None = None
    angle: float | None = None
    serves: str | None = None

    def as_dict(self) -> dict[str, object]:
        """JSON-ready fields (SI), e.g. for ``armctl ik --json``."""
        d = asdict(self)
        d["pitches"] = [list(r) for r in self.pitches]
        d["joint_limits"] = None if self.joint_limits is None else list(self.joint_limits)
        return d


# ------------------------------------------------------------------------ words
def _deg(x: float) -> str:
    return f"{math.degrees(x):.0f}°"


def _mm(p: np.ndarray) -> str:
    return f"({p[0] * 1000:.0f}, {p[1] * 1000:.0f}, {p[2] * 1000:.0f}) mm"


def _value(model: KinModel, i: int, v: float) -> str:
    if model.prismatic[i]:
        return f"{v * 1000:.1f} mm"
    return f"{v:.3f} rad ({math.degrees(v):.1f}°)"


def pitch_ranges_words(ranges: tuple[tuple[float, float], ...]) -> str:
    """'-35°..60° or 120°..150°' (degrees with their unit)."""
    return " or ".join(_deg(a) if abs(a - b) < 1e-9 else f"{_deg(a)}..{_deg(b)}"
                       for a, b in ranges)


# ------------------------------------------------------------------------ checks
def _sub(solver: Solver, task: Task, target: IKTargetLike, kind: str, seed: np.ndarray, prm: Params,
         relaxed: bool = False) -> IKResult:
    """One plain solve (no diagnosis) of ``target`` as task ``kind``, same seed and weights."""
    from armctl.kinematics.ik.solve import solve_plain

    s = _relaxed(solver) if relaxed else solver
    return solve_plain(s, target, kind, seed, prm, _DIAG_RESTARTS)


def _relaxed(solver: Solver) -> Solver:
    """The same chain with the joint limits opened (a full turn for every revolute joint,
    the stroke again on both sides for a prismatic one), built once per solver."""
    from armctl.kinematics.ik.solve import Solver

    r = solver._relaxed_solver
    if r is None:
        m = solver.model
        mid = 0.5 * (m.lower + m.upper)
        stroke = m.upper - m.lower
        lim = np.where(m.revolute[:, None],
                       np.stack([mid - math.pi - 1e-3, mid + math.pi + 1e-3], 1),
                       np.stack([m.lower - stroke, m.upper + stroke], 1))
        r = Solver(KinModel(m.F, m.prismatic, lim, m.names))
        solver._relaxed_solver = r
    return r


def _reach(solver: Solver) -> float:
    """The arm's reach (m): the one figure every command prints
    (:func:`armctl.kinematics.reach.arm_reach`), or the IK's bound without a chain."""
    chain = getattr(solver, "chain", None)
    if chain is None:
        return solver.reach.outer
    from armctl.kinematics.reach import arm_reach

    return arm_reach(chain)


def _worst_joint(model: KinModel, q: np.ndarray) -> tuple[int, float, float]:
    """(joint index, value it needs, amount past its limit) of the worst violation of ``q``,
    a revolute joint taken at its 2π alias nearest its range."""
    best = (-1, 0.0, 0.0)
    for i, v in enumerate(q):
        lo, hi = float(model.lower[i]), float(model.upper[i])
        alias = [v] if model.prismatic[i] else [v + k * 2 * math.pi for k in (-1, 0, 1)]
        over, val = min((max(a - hi, lo - a, 0.0), a) for a in alias)
        if over > best[2]:
            best = (i, float(val), float(over))
    return best


def _limit_diag(solver: Solver, task: Task, target: IKTargetLike, kind: str, seed: np.ndarray,
                prm: Params, lead: str) -> Diagnosis | None:
    """A joint-limit diagnosis when the target solves with the limits opened, else None."""
    r = _sub(solver, task, target, kind, seed, prm, relaxed=True)
    if not r.success:
        return None
    model = solver.model
    i, v, over = _worst_joint(model, r.q)
    if i < 0 or over <= 1e-9:
        return None
    lo, hi = float(model.lower[i]), float(model.upper[i])
    msg = (f"{lead}a joint limit is in the way: {model.names[i]} would need {_value(model, i, v)}"
           f" (limits {_value(model, i, lo)} .. {_value(model, i, hi)})")
    return Diagnosis("joint_limit", msg, task.kind, joint=model.names[i], joint_value=v,
                     joint_limits=(lo, hi), pitch=task.pitch)


def _pitch_scan(solver: Solver, task: Task, seed: np.ndarray, prm: Params
                ) -> tuple[tuple[float, float], ...]:
    """Approach pitches (rad) that solve at the task's position, as merged ranges.

    A free wrist roll is held at the seed's (the closed form then answers each pitch at once,
    without its search over rolls)."""
    grid = np.radians(np.arange(-180, 180, PITCH_STEP_DEG))
    roll = task.roll
    g = solver.geometry
    if roll is None and g is not None and g.family == "yaw_planar" and g.wrist:
        roll = float(seed[g.wrist[0]])
    ok = [_sub(solver, task, IKTarget(task.p, pitch=float(a), roll=roll), "position+pitch",
               seed, prm).success for a in grid]
    ranges: list[tuple[float, float]] = []
    start = None
    for k, good in enumerate([*ok, False]):
        if good and start is None:
            start = k
        elif not good and start is not None:
            ranges.append((float(grid[start]), float(grid[k - 1])))
            start = None
    if len(ranges) > 1 and ok[0] and ok[-1]:  # the range that wraps through ±180°
        first = ranges.pop(0)
        ranges[-1] = (ranges[-1][0], first[1] + 2 * math.pi)
    return tuple(ranges)


def _orientation_parts(model: KinModel, task: Task, q: np.ndarray) -> tuple[str, float]:
    """Which part of the target rotation the solution ``q`` (right position and pitch)
    misses: ("sideways", angle of the approach axes) or ("roll", angle about it)."""
    R = model.fk(q)[:3, :3]
    a_now, a_want = R @ model.approach, task.R @ model.approach
    swing = math.atan2(float(np.linalg.norm(np.cross(a_now, a_want))), float(a_now @ a_want))
    if swing > 1e-3:
        return "sideways", swing
    Rd = task.R @ R.T
    return "roll", rotation_angle_of(Rd)


# ------------------------------------------------------------------------ public
def explain(solver: Solver, task: Task, target: IKTargetLike, seed: np.ndarray, prm: Params,
            reach_why: str | None = None) -> Diagnosis:
    """The diagnosis of a failed solve of ``target`` (resolved as ``task``)."""
    model, p = solver.model, task.p
    where = f"target {_mm(p)}"
    near, far = solver.reach.distance_range(p)
    if reach_why is not None or near > solver.reach.outer + 1e-9:
        if near > solver.reach.outer:
            reach = _reach(solver)
            d = near - reach
            return Diagnosis("out_of_reach", f"{where} is out of reach: {d * 1000:.1f} mm beyond "
                             f"the arm's reach of {reach * 1000:.0f} mm from the shoulder",
                             task.kind, distance=d)
        d = solver.reach.inner - far
        return Diagnosis("dead_zone", f"{where} is too close to the shoulder: {d * 1000:.1f} mm "
                         f"inside the dead zone (it must be at least "
                         f"{solver.reach.inner * 1000:.0f} mm away)", task.kind, distance=d)
    pos = _sub(solver, task, p, "position", seed, prm) if task.kind != "position" else None
    if pos is None or not pos.success:
        lim = _limit_diag(solver, task, p, "position", seed, prm, f"{where}: ")
        if lim is not None:
            return lim
        if task.kind == "position" and _sub(solver, task, p, "position", seed, prm).success:
            return _not_converged(task, where)
        free = _sub(solver, task, p, "position", seed, prm, relaxed=True)
        d = free.position_error
        return Diagnosis("out_of_reach", f"{where} is out of reach: the tool gets no closer than "
                         f"{d * 1000:.1f} mm to it, even with the joint limits ignored",
                         task.kind, distance=d)
    # the position alone is reachable: the orientation part is what fails
    lead = f"{where} can be reached, but "
    if task.kind == "position+pitch":
        return _pitch_diag(solver, task, target, seed, prm, lead)
    if task.kind == "pose" and model.dof < 6:
        return _pose_on_a_short_arm(solver, task, target, seed, prm, where)
    lim = _limit_diag(solver, task, target, task.kind, seed, prm, f"{where}: ")
    if lim is not None:
        return lim
    if task.kind == "position+axis":
        ax = needed(task.axis, task.kind, "axis")
        return Diagnosis("orientation", f"{lead}not with the tool axis along "
                         f"({ax[0]:.2f}, {ax[1]:.2f}, {ax[2]:.2f}) there",
                         task.kind, part="axis", serves="position")
    return _not_converged(task, where)


def _not_converged(task: Task, where: str) -> Diagnosis:
    return Diagnosis("not_converged", f"{where}: the numeric solver found no solution from the "
                     "seed and its restarts, although nothing rules one out: try another seed "
                     "or more restarts", task.kind)


def _pitch_diag(solver: Solver, task: Task, target: IKTargetLike, seed: np.ndarray, prm: Params,
                lead: str) -> Diagnosis:
    ranges = _pitch_scan(solver, task, seed, prm)
    asked = float(needed(task.pitch, task.kind, "pitch"))
    if any(a - 1e-9 <= x <= b + 1e-9 for a, b in ranges
           for x in (asked, asked + 2 * math.pi)):
        # between two grid points that work: most likely a joint limit, else a stall
        lim = _limit_diag(solver, task, target, "position+pitch", seed, prm, lead)
        return lim or _not_converged(task, lead.split(" can be")[0])
    where = (ranges and f"the approach pitch can be {pitch_ranges_words(ranges)} there") or \
        "only a pitch window narrower than the 5° scan works there"
    msg = f"{lead}not at approach pitch {_deg(asked)}: {where}"
    lim = _limit_diag(solver, task, target, "position+pitch", seed, prm, "")
    if lim is not None:
        msg += f" ({lim.message.replace('a joint limit is in the way: ', 'at that pitch ')})"
    return Diagnosis("pitch", msg, task.kind, pitch=asked, pitches=ranges,
                     joint=lim.joint if lim else None, serves="position",
                     joint_value=lim.joint_value if lim else None,
                     joint_limits=lim.joint_limits if lim else None)


def _pose_on_a_short_arm(solver: Solver, task: Task, target: IKTargetLike, seed: np.ndarray,
                         prm: Params, where: str) -> Diagnosis:
    """A pose an arm with < 6 joints cannot take at a position it reaches: the pitch of the
    pose first (and the pitches that work there), then which part of the rotation is left."""
    model, n = solver.model, solver.model.dof
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = task.R, task.p
    if "position+pitch" not in solver.analytic_tasks():
        lim = _limit_diag(solver, task, target, "pose", seed, prm, f"{where}: ")
        return lim or Diagnosis(
            "orientation", f"{where} can be reached, but this {n}-joint arm cannot also take "
            "the full orientation there; this arm can serve task 'position'", task.kind,
            part="axis", serves="position")
    pt = make_task(model, T, "position+pitch")
    pitch = needed(pt.pitch, pt.kind, "pitch")
    pr = _sub(solver, pt, IKTarget(task.p, pitch=pitch), "position+pitch", seed, prm)
    if not pr.success:
        d = _pitch_diag(solver, pt, IKTarget(task.p, pitch=pitch), seed, prm,
                        f"{where} can be reached, but ")
        if d.reason != "pitch":
            return d
        msg = d.message.replace(f"not at approach pitch {_deg(pitch)}",
                                f"not at the approach pitch of this pose ({_deg(pitch)})")
        return Diagnosis("pitch", f"{msg}; this arm can serve task 'position'", task.kind,
                         pitch=pitch, pitches=d.pitches, joint=d.joint,
                         joint_value=d.joint_value, joint_limits=d.joint_limits,
                         serves="position")
    part, angle = _orientation_parts(model, task, pr.q)
    if part == "roll" and solver.geometry is not None and solver.geometry.wrist:
        lim = _limit_diag(solver, task, target, "pose", seed, prm, f"{where}: ")
        if lim is not None:
            return lim
    if part == "sideways":
        what = (f"its approach axis would have to turn {_deg(angle)} sideways, out of the "
                "arm's vertical plane (the arm turns its tool only within that plane)")
    elif solver.geometry is not None and solver.geometry.wrist:
        what = f"the roll about the approach axis is {_deg(angle)} off"
    else:
        what = (f"the roll about the approach axis is {_deg(angle)} off and this arm has no "
                "wrist-roll joint")
    msg = (f"{where}: the position and approach pitch ({_deg(pitch)}) can be reached, but "
           f"this {n}-joint arm cannot also take the full orientation there: {what}; this arm "
           "can serve task 'position+pitch'")
    return Diagnosis("orientation", msg, task.kind, pitch=pitch, part=part, angle=angle,
                     serves="position+pitch")


def diagnose(chain: ChainLike | KinModel | Solver, target: IKTargetLike, *, task: str = "auto",
             seed: ArrayLike | None = None, weights: ArrayLike | None = None) -> Diagnosis | None:
    """Why ``target`` cannot be reached (None when it can): see the module doc.

    Same arguments as :func:`armctl.kinematics.ik.solve_ik`; this is what a failed
    ``solve_ik`` attaches as ``result.diagnosis``.
    """
    from armctl.kinematics.ik.solve import solve_ik

    res = solve_ik(chain, target, task=task, seed=seed, weights=weights)
    return None if res.success else res.diagnosis
