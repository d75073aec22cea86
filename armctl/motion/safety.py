"""Safety rules of the Arm as pure, testable pieces (no bus, no clock).

Each piece takes numbers and returns numbers plus a report of what it changed; the
executor (``armctl.motion.executor``) applies them in this order on every control tick:

1. :class:`SoftLimits` - clamp the wanted joint values into the soft limits (reported).
2. :class:`RateLimiter` - limit the change of the goal per tick by each joint's velocity
   and acceleration limits, braking in time to stop at the target (no overshoot).
3. :class:`StepLimiter` - the last guard: no goal moves more than ``max_step_per_tick``
   (rad or m) from the previous goal, whatever happened above.
4. :class:`SoftLimits` again, so the number written is always inside the soft limits.

Plus checks that stop motion: :class:`Workspace` (tool box, table plane and the keep-out around
the arm's own base), :class:`FollowingErrorMonitor` (a joint not following its goal: stall or
collision) and :class:`HealthMonitor` (temperature and voltage thresholds). Units: SI (rad, m, s).

**One limit policy** (:class:`LimitPolicy`) serves the Arm and the jog alike: the soft limits and
the workspace, judged either *strictly* (no start given: a target, a planned path) or *from a
start* ("may only move away from the limit": a goal that starts outside a limit may move back or
stay, never further out; a goal inside may not cross).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from armctl.errors import JointLimitError, SafetyError, ServoFaultError
from armctl.kinematics.geometry import Body, CollisionModel, HalfSpace, posed

if TYPE_CHECKING:
    from armctl.armlike import GuardedScene
    from armctl.config_types import ArmConfig, KeepOut, Obstacle, SafetyConfig
    from armctl.kinematics.chain import Chain
    from armctl.kinematics.geometry import Shape


@dataclass(frozen=True)
class Clamp:
    """One change a safety rule made to one joint's goal on one tick."""

    joint: str
    rule: str  # "soft_limit" | "rate" | "step"
    requested: float
    applied: float

    def __str__(self) -> str:
        return f"{self.joint}: {self.rule} {self.requested:+.4f} -> {self.applied:+.4f}"


def _fmt(joint_type: str, value: float) -> str:
    if joint_type == "prismatic":
        return f"{value * 1000.0:.1f} mm"
    return f"{math.degrees(value):.1f} deg"


def format_joints(types: Sequence[str], q: Sequence[float] | np.ndarray) -> str:
    """Joint values (SI) as the user reads them: ``(5.7 deg, -90.0 deg, 12.0 mm)``."""
    return "(" + ", ".join(_fmt(t, float(v)) for t, v in zip(types, q)) + ")"


def format_mm(p: Sequence[float] | np.ndarray) -> str:
    """A position (m) in millimetres: ``(200.0, 0.0, -57.8) mm``."""
    return "(" + ", ".join(f"{float(v) * 1000.0:.1f}" for v in p) + ") mm"


class SoftLimits:
    """Per-joint soft limits (SI) with clamping that is reported, never silent."""

    def __init__(self, names: Sequence[str], lower: Sequence[float] | np.ndarray,
                 upper: Sequence[float] | np.ndarray, types: Sequence[str] | None = None):
        self.names = tuple(names)
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.types = tuple(types) if types is not None else ("revolute",) * len(self.names)
        if np.any(self.lower > self.upper):
            bad = [n for n, lo, hi in zip(self.names, self.lower, self.upper) if lo > hi]
            raise ValueError(f"soft limits: min above max for {bad}")

    def clamp(self, q: np.ndarray) -> tuple[np.ndarray, list[Clamp]]:
        """``q`` clamped into the limits, and one :class:`Clamp` per joint that moved."""
        q = np.asarray(q, dtype=float)
        out = np.clip(q, self.lower, self.upper)
        clamps = [Clamp(self.names[i], "soft_limit", float(q[i]), float(out[i]))
                  for i in np.flatnonzero(out != q)]
        return out, clamps

    def excess(self, q: np.ndarray) -> np.ndarray:
        """How far (rad / m, >= 0) each joint of ``q`` is outside its soft limits."""
        q = np.asarray(q, dtype=float)
        return np.maximum(self.lower - q, 0.0) + np.maximum(q - self.upper, 0.0)

    def worse(self, q: np.ndarray, start: np.ndarray) -> int | None:
        """"May only move away" mode: the first joint that ``q`` puts further outside its soft
        limits than ``start`` was (by more than 1e-9), else None."""
        out_new, out_old = self.excess(q), self.excess(start)
        bad = np.flatnonzero((out_new > 1e-9) & (out_new > out_old + 1e-12))
        return int(bad[0]) if bad.size else None

    def clamp_from(self, q: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, list[Clamp]]:
        """"May only move away" clamp: ``q`` inside the soft limits, except that a joint which
        starts outside them may stay where it is or move back inward (never jump to the limit)."""
        q = np.asarray(q, dtype=float)
        start = np.asarray(start, dtype=float)
        out = np.clip(q, np.minimum(self.lower, start), np.maximum(self.upper, start))
        clamps = [Clamp(self.names[i], "soft_limit", float(q[i]), float(out[i]))
                  for i in np.flatnonzero(out != q)]
        return out, clamps

    def violations(self, q: np.ndarray, tol: float = 1e-9) -> list[int]:
        """Indices of joints outside the limits by more than ``tol``."""
        q = np.asarray(q, dtype=float)
        return [int(i) for i in np.flatnonzero((q < self.lower - tol) | (q > self.upper + tol))]

    def check(self, q: np.ndarray, what: str = "target", tol: float = 1e-9) -> None:
        """Raise JointLimitError naming the first joint outside the limits."""
        bad = self.violations(q, tol)
        if bad:
            i = bad[0]
            t = self.types[i]
            raise JointLimitError(
                f"{what}: joint {self.names[i]} = {_fmt(t, float(q[i]))} is outside its soft "
                f"limits [{_fmt(t, float(self.lower[i]))}, {_fmt(t, float(self.upper[i]))}]",
                joint=self.names[i], value=float(q[i]),
                limits=(float(self.lower[i]), float(self.upper[i])),
            )


class StepLimiter:
    """No goal may move more than ``max_step`` (per joint, SI) from the previous goal."""

    def __init__(self, names: Sequence[str], max_step: float | Sequence[float]):
        self.names = tuple(names)
        self.max_step = np.broadcast_to(np.asarray(max_step, dtype=float), (len(self.names),))

    def limit(self, previous: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, list[Clamp]]:
        previous = np.asarray(previous, dtype=float)
        goal = np.asarray(goal, dtype=float)
        out = previous + np.clip(goal - previous, -self.max_step, self.max_step)
        clamps = [Clamp(self.names[i], "step", float(goal[i]), float(out[i]))
                  for i in np.flatnonzero(np.abs(out - goal) > 1e-12)]
        return out, clamps


class RateLimiter:
    """Per-joint velocity and acceleration limiter for a stream of goals at period ``dt``.

    State: the last goal sent and its velocity. Each call moves the goal toward the wanted
    value no faster than ``v_max``, changes the velocity by at most ``a_max * dt`` per
    tick, and never faster than allows braking to a stop at the wanted value
    (v <= sqrt(2 a d)), so a far target is approached smoothly and not overshot.
    """

    def __init__(self, names: Sequence[str], v_max: Sequence[float] | np.ndarray,
                 a_max: Sequence[float] | np.ndarray, dt: float):
        self.names = tuple(names)
        self.v_max = np.asarray(v_max, dtype=float)
        self.a_max = np.asarray(a_max, dtype=float)
        self.dt = float(dt)
        self.position: np.ndarray | None = None
        self.velocity = np.zeros(len(self.names))

    def reset(self, position: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Start from ``position`` (the goal now held), at rest unless told otherwise."""
        self.position = np.asarray(position, dtype=float).copy()
        self.velocity = (np.zeros_like(self.position) if velocity is None
                         else np.asarray(velocity, dtype=float).copy())

    def limit(self, wanted: np.ndarray, scale: float = 1.0, *, brake: bool = True
              ) -> tuple[np.ndarray, list[Clamp]]:
        """The next goal toward ``wanted``; ``scale`` (0..1] scales both limits.

        ``brake=True`` treats ``wanted`` as a target to stop at (jog, a final approach);
        ``brake=False`` tracks a moving reference that is already within the limits (a
        planned trajectory), where braking early would only make the goal lag.
        """
        wanted = np.asarray(wanted, dtype=float)
        if self.position is None:
            self.reset(wanted)
            return wanted.copy(), []
        dt = self.dt
        vmax = self.v_max * scale
        amax = self.a_max * max(scale, 1e-6)
        err = wanted - self.position
        # Speed that still lets the joint stop at the wanted value with a_max:
        # discrete form of sqrt(2 a d) so the last ticks do not overshoot.
        dist = np.abs(err)
        # Brake on a curve using 80 % of a_max: the margin lets the accel clip follow it
        # exactly, so the last tick never needs a harder stop than a_max.
        ab = 0.8 * amax
        v_brake = ab * dt * (np.sqrt(0.25 + 2.0 * dist / (ab * dt * dt)) - 0.5)
        if not brake:
            v_brake = np.full_like(dist, np.inf)
        v_want = np.sign(err) * np.minimum.reduce([dist / dt, vmax, v_brake])
        v = self.velocity + np.clip(v_want - self.velocity, -amax * dt, amax * dt)
        v = np.clip(v, -vmax, vmax)
        step = v * dt
        # Do not pass the wanted value when it lies within this tick's reach.
        # (Only when stopping there is within the acceleration limit; otherwise the joint
        # overshoots a little and comes back, as a real limited axis must.)
        passing = (np.sign(err) != 0) & (np.abs(step) > dist) & (np.sign(step) == np.sign(err))
        can_stop = np.abs(err / dt - self.velocity) <= amax * dt + 1e-12
        step = np.where(passing & can_stop, err, step)
        out = self.position + step
        self.velocity = step / dt
        self.position = out
        clamps = [Clamp(self.names[i], "rate", float(wanted[i]), float(out[i]))
                  for i in np.flatnonzero(np.abs(out - wanted) > 1e-9)]
        return out.copy(), clamps

    @property
    def at_rest(self) -> bool:
        return bool(np.all(np.abs(self.velocity) < 1e-9))


@dataclass
class Workspace:
    """Where the tool may go (base frame, m): an axis-aligned ``box`` ``(min_xyz, max_xyz)``,
    the table plane ``table_z`` (the tool stays above it) and ``keepout``, a vertical cylinder
    around the arm's own base (:class:`armctl.config_types.KeepOut`); each may be None.

    :meth:`violation` judges one point strictly, or with ``start`` in "may only move away"
    mode; both measure each rule's *excess* (how far the point is past it) the same way.
    """

    box: tuple[np.ndarray, np.ndarray] | None = None
    table_z: float | None = None
    keepout: KeepOut | None = None

    @classmethod
    def from_safety(cls, safety: SafetyConfig) -> Workspace:
        """The workspace of a config's ``[safety]`` (:class:`~armctl.config_types.SafetyConfig`)."""
        box = getattr(safety, "workspace", None)
        return cls((np.asarray(box[0], float), np.asarray(box[1], float)) if box is not None
                   else None, getattr(safety, "table_z", None),
                   getattr(safety, "base_keepout", None))

    def excess(self, p: np.ndarray) -> np.ndarray:
        """How far (m, >= 0) ``p`` is past each rule: [table, x/y/z below the box, x/y/z above
        it, into the base keep-out]."""
        p = np.asarray(p, dtype=float)
        out = np.zeros(8)
        if self.table_z is not None:
            out[0] = max(self.table_z - p[2], 0.0)
        if self.box is not None:
            lo, hi = (np.asarray(b, dtype=float) for b in self.box)
            out[1:4] = np.maximum(lo - p, 0.0)
            out[4:7] = np.maximum(p - hi, 0.0)
        k = self.keepout
        if k is not None:
            r = math.hypot(p[0] - k.center[0], p[1] - k.center[1])
            out[7] = max(min(k.radius - r, k.top - p[2]), 0.0)
        return out

    def violation(self, p: np.ndarray, start: np.ndarray | None = None) -> str | None:
        """Why the tool position ``p`` (m, base frame) is not allowed, or None if it is.

        Strict without ``start``; with ``start`` (where the tool is now) only a rule that ``p``
        breaks further than ``start`` does counts, so moving back in is always allowed.
        """
        rule = self._broken(p, start)
        return None if rule is None else self._words(rule, np.asarray(p, dtype=float))

    # the config key of each entry of :meth:`excess` (how a held-short motion names it)
    RULES = ("table",) + ("workspace_box",) * 6 + ("base_keepout",)

    def rule_of(self, p: np.ndarray, start: np.ndarray | None = None) -> str | None:
        """The rule :meth:`violation` finds broken, by name (:attr:`RULES`), or None."""
        rule = self._broken(p, start)
        return None if rule is None else self.RULES[rule]

    def _broken(self, p: np.ndarray, start: np.ndarray | None) -> int | None:
        over = self.excess(p)
        if start is None:
            bad = np.flatnonzero(over > 1e-9)
        else:
            bad = np.flatnonzero((over > 1e-9) & (over > self.excess(start) + 1e-12))
        return int(bad[0]) if bad.size else None

    def _words(self, rule: int, p: np.ndarray) -> str:
        # a rule has an excess only when it is set (see excess)
        table, keepout, box = self.table_z, self.keepout, self.box
        if rule == 0 and table is not None:
            return (f"tool at z = {p[2] * 1000:.1f} mm is below the table plane "
                    f"z = {table * 1000:.1f} mm")
        if rule == 7 and keepout is not None:
            r = math.hypot(p[0] - keepout.center[0], p[1] - keepout.center[1])
            return (f"tool {r * 1000:.1f} mm from the base axis at z = {p[2] * 1000:.1f} mm is "
                    f"inside the keep-out around the base (radius {keepout.radius * 1000:.1f} "
                    f"mm, up to z = {keepout.top * 1000:.1f} mm)")
        if box is None:
            return f"tool at {format_mm(p)} breaks the workspace rule {self.RULES[rule]}"
        k = (rule - 1) % 3
        lo, hi = (np.asarray(b, dtype=float) for b in box)
        return (f"tool {'xyz'[k]} = {p[k] * 1000:.1f} mm is outside the workspace box "
                f"({'xyz'[k]} bound [{lo[k] * 1000:.1f}, {hi[k] * 1000:.1f}] mm)")

    def check_points(self, points: np.ndarray, what: str = "path",
                     where: Callable[[int], str] | None = None) -> None:
        """Raise SafetyError at the first point outside: ``what`` (the user's input the path
        serves: it comes first), then ``where(k)`` (where point ``k`` lies on the path;
        default "point k of n"), then why.

        ``points`` is a path in order. A path that starts outside (an arm switched on
        resting a millimetre below the table plane, or tucked into the base keep-out) may
        move back in: while it is still outside, each point is judged in the "may only move
        away" mode against the point before it; once inside, strictly."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        start = pts[0] if len(pts) > 1 and self.violation(pts[0]) else None
        for k, p in enumerate(pts):
            why = self.violation(p, start)
            if why:
                at = where(k) if where is not None else f"point {k} of {len(pts)}"
                raise SafetyError(f"{what}: refused at {at}: {why}")
            if start is not None:
                start = p if self.violation(p) else None

    def check_target(self, p: np.ndarray, start: np.ndarray, what: str) -> None:
        """Raise SafetyError if the target ``p`` of a path starting at ``start`` (both tool
        points, m) is outside: strictly, or no further out than ``start`` when that is
        outside already (as :meth:`check_points`). ``what`` names the target."""
        why = self.violation(p, start if self.violation(start) else None)
        if why:
            raise SafetyError(f"{what} refused: {why}")

    @property
    def active(self) -> bool:
        return self.box is not None or self.table_z is not None or self.keepout is not None


@dataclass
class LimitPolicy:
    """The one rule set for joint soft limits and the tool's workspace, in two modes.

    * strict (``start=None``): nothing outside (targets, planned paths; the Arm's checks);
    * "may only move away from the limit" (``start`` = where the goal is now): no joint and no
      tool position further outside than it starts; back in is always allowed (the jog's
      guard, the Arm's per-tick filter).
    """

    soft: SoftLimits
    workspace: Workspace
    scene: GuardedScene | None = None  # the arm against itself and its obstacles (None: unchecked)

    def joint_violation(self, q: np.ndarray, start: np.ndarray | None = None) -> int | None:
        """The first joint of ``q`` that breaks the soft limits (see the modes), else None."""
        if start is None:
            bad = self.soft.violations(q)
            return bad[0] if bad else None
        return self.soft.worse(q, start)

    def clamp(self, q: np.ndarray, start: np.ndarray | None = None
              ) -> tuple[np.ndarray, list[Clamp]]:
        """``q`` brought within the soft limits (see the modes), with the clamps reported."""
        return self.soft.clamp(q) if start is None else self.soft.clamp_from(q, start)

    def tool_violation(self, p: np.ndarray, start: np.ndarray | None = None) -> str | None:
        """Why the tool at ``p`` (m, base frame) breaks the workspace (see the modes)."""
        return self.workspace.violation(p, start)

    def collision_violation(self, q: np.ndarray, start: np.ndarray | None = None) -> str | None:
        """Why joints ``q`` bring two shapes within the clearance (see the modes), else None."""
        guard = None if self.scene is None else self.scene.guard
        return None if guard is None else guard.violation(q, start)

    def collision_on_table(self, q: np.ndarray, start: np.ndarray | None = None) -> bool:
        """Whether the collision refusal of joints ``q`` is a shape at the table: the table's
        rule, as the tool at the table plane (one stop, one name, one advice)."""
        guard = None if self.scene is None else self.scene.guard
        return guard is not None and guard.on_table(q, start)

    def goal_violation(self, q: np.ndarray, start: np.ndarray,
                       fk: Callable[[np.ndarray], np.ndarray]) -> str | None:
        """One control tick's goal ``q`` from the goal ``start`` held ("may only move away"):
        the tool (``fk``: joints -> 4x4 pose in the base frame) in the workspace, and no two
        shapes closer than the clearance (unless already, and then not closer)."""
        if self.workspace.active:
            why = self.tool_violation(fk(q)[:3, 3], fk(start)[:3, 3])
            if why:
                return why
        return self.collision_violation(q, start)


@dataclass
class FollowingErrorMonitor:
    """Detects a joint that stops following its goal (a collision, a stall, a dead servo).

    The error |goal - present| must exceed ``threshold`` (SI) for ``ticks`` consecutive
    ticks; a single noisy read does not trip it.
    """

    names: Sequence[str]
    threshold: float | Sequence[float]
    ticks: int = 3
    _count: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._count = np.zeros(len(self.names), dtype=int)
        self._thr = np.broadcast_to(np.asarray(self.threshold, dtype=float), (len(self.names),))

    def reset(self) -> None:
        self._count[:] = 0

    def update(self, goal: np.ndarray, present: np.ndarray) -> int | None:
        """Feed one tick; returns the index of a joint that tripped, else None."""
        err = np.abs(np.asarray(goal, dtype=float) - np.asarray(present, dtype=float))
        over = err > self._thr
        self._count = np.where(over, self._count + 1, 0)
        tripped = np.flatnonzero(self._count >= self.ticks)
        return int(tripped[0]) if tripped.size else None

    def error_message(self, i: int, goal: np.ndarray, present: np.ndarray,
                      joint_type: str = "revolute") -> str:
        e = float(goal[i] - present[i])
        return (f"joint {self.names[i]} is not following its goal: error {_fmt(joint_type, e)} "
                f"> {_fmt(joint_type, float(self._thr[i]))} for {self.ticks} ticks "
                f"(goal {_fmt(joint_type, float(goal[i]))}, present "
                f"{_fmt(joint_type, float(present[i]))}): collision or stall, motion stopped")


@dataclass(frozen=True)
class HealthReport:
    """Warnings (keep going) found by :meth:`HealthMonitor.check`."""

    warnings: tuple[str, ...] = ()


@dataclass
class HealthMonitor:
    """Temperature (deg C) and voltage (V) thresholds: warn, then stop with the servo named."""

    warn_temperature_c: float = 55.0
    max_temperature_c: float = 65.0
    min_voltage_v: float | None = None
    max_voltage_v: float | None = None

    def check(self, servo_id: int, joint: str, *, temperature_c: float | None = None,
              voltage_v: float | None = None) -> HealthReport:
        """Raise ServoFaultError past a stop threshold; return warnings otherwise."""
        warnings: list[str] = []
        if temperature_c is not None:
            if temperature_c >= self.max_temperature_c:
                raise ServoFaultError(
                    f"servo {servo_id} ({joint}) is at {temperature_c:.0f} C, at or above the "
                    f"{self.max_temperature_c:.0f} C limit: motion stopped",
                    flags=["over_temperature"], joint=joint, servo_id=servo_id,
                    register="present_temperature")
            if temperature_c >= self.warn_temperature_c:
                warnings.append(f"servo {servo_id} ({joint}) is warm: {temperature_c:.0f} C "
                                f"(stop at {self.max_temperature_c:.0f} C)")
        if voltage_v is not None:
            lo, hi = self.min_voltage_v, self.max_voltage_v
            if (lo is not None and voltage_v < lo) or (hi is not None and voltage_v > hi):
                raise ServoFaultError(
                    f"servo {servo_id} ({joint}) supply is {voltage_v:.1f} V, outside "
                    f"[{lo if lo is not None else '-'}, {hi if hi is not None else '-'}] V: "
                    "motion stopped", flags=["input_voltage"], joint=joint,
                    servo_id=servo_id, register="present_voltage")
        return HealthReport(tuple(warnings))


@dataclass
class GoalFilter:
    """The per-tick chain soft limits -> rate limiter -> step limiter -> soft limits.

    ``filter(wanted)`` returns the goal to write and every :class:`Clamp` applied. The
    result is guaranteed inside the soft limits and within ``max_step`` of the previous
    goal (the last two stages cannot be bypassed).
    """

    soft: SoftLimits
    rate: RateLimiter
    step: StepLimiter

    def reset(self, position: np.ndarray) -> None:
        self.rate.reset(position)

    @property
    def last(self) -> np.ndarray | None:
        return self.rate.position

    def filter(self, wanted: np.ndarray, scale: float = 1.0, *, brake: bool = True
               ) -> tuple[np.ndarray, list[Clamp]]:
        prev = None if self.rate.position is None else self.rate.position.copy()
        q, clamps = self.soft.clamp(wanted)
        q, c_rate = self.rate.limit(q, scale, brake=brake)
        clamps += c_rate
        if prev is not None:
            q, c_step = self.step.limit(prev, q)
            clamps += c_step
        if prev is None:
            q, c_soft = self.soft.clamp(q)
        else:
            # Recovery: a joint that starts outside its soft limits may only move inward,
            # never jump to the limit ("may only move away" mode of the one policy).
            q, c_soft = self.soft.clamp_from(q, prev)
        clamps += c_soft
        # Keep the limiter's state equal to what is really commanded.
        if prev is not None:
            self.rate.velocity = (q - prev) / self.rate.dt
        self.rate.position = q.copy()
        return q, clamps


# ----------------------------------------------------------------------------- collisions
def collision_bodies(cfg: ArmConfig, obstacles: Sequence[Obstacle] = ()) -> list[Body]:
    """The bodies of an arm and its scene (world frame): the config's ``[[link]]`` shapes, each
    on its joint's frame (index into ``Chain.fk_frames``: 0 base, 1.. joints, last the TCP), the
    table (a half space at ``[safety].table_z``, base frame) and ``obstacles`` (base frame)."""
    chain = cfg.chain
    index = {"base": 0, **{n: i + 1 for i, n in enumerate(chain.joint_names)},
             "tool": chain.dof + 1}
    bodies = [Body(lk.name, lk.shapes, index[lk.joint]) for lk in cfg.collision.links]
    if not bodies:
        return []
    base = chain.base
    table_z = getattr(cfg.safety, "table_z", None)
    if table_z is not None:
        bodies.append(Body(TABLE, (posed(HalfSpace((0.0, 0.0, 1.0), float(table_z)), base),)))
    bodies += [Body(ob.name, (posed(ob.shape, base),)) for ob in obstacles]
    return bodies


TABLE = "table"  # the name of the table plane among the collision bodies
_FIRST_BAR = 0.01  # m: the first bar of the compiled nearest pairs (raised fourfold ...
_LAST_BAR = 100.0  # m: ... until n pairs are under it; past this, numpy measures them all)


@dataclass
class CollisionGuard:
    """The arm against itself and its scene: every checked pair keeps ``clearance`` (m).

    ``model``: the :class:`~armctl.kinematics.geometry.CollisionModel` (links posed by
    ``frames`` of the chain: ``Chain.model.frames`` / ``frames_batch``). Two modes, as the
    :class:`LimitPolicy`: strict (a planned path, a target) or "may only move away" from a
    start (a pair closer than the clearance at the start may not come closer; the others may
    not enter it)."""

    model: CollisionModel
    chain: Chain
    clearance: float

    def __post_init__(self) -> None:
        # the "may only move away" rule is judged per pair of bodies (the closest of their
        # shapes): a link leaving another may turn one of its capsules a little deeper
        names = [self.model.pair_bodies(p) for p in range(len(self.model.pairs))]
        ids = {n: i for i, n in enumerate(dict.fromkeys(names))}
        bp = np.array([ids[n] for n in names], dtype=int)
        self._order = np.argsort(bp, kind="stable")
        self._starts = np.flatnonzero(np.r_[True, np.diff(bp[self._order]) != 0])
        self._body_pair = bp
        self.model.screen_at(self.chain.model)  # now, not on the first tick

    def _by_bodies(self, d: np.ndarray) -> np.ndarray:
        """(k, B) the least distance of each pair of bodies, from (k, P) pair distances."""
        return np.minimum.reduceat(d[:, self._order], self._starts, axis=1)

    @classmethod
    def from_config(cls, cfg: ArmConfig, obstacles: Sequence[Obstacle] | None = None
                    ) -> CollisionGuard | None:
        """The guard of a config (its ``[[obstacle]]`` unless ``obstacles`` given); None when
        the config declares no link shapes."""
        obs = cfg.collision.obstacles if obstacles is None else obstacles
        bodies = collision_bodies(cfg, obs)
        if not bodies:
            return None
        # the base's own shapes never move against the table or the obstacles (an obstacle
        # inside the base is refused when it is declared)
        on_base = [b.name for b in bodies if b.frame == 0]
        fixed = [b.name for b in bodies if b.frame is None]
        allowed = [p.links for p in cfg.collision.allowed]
        allowed += [(a, b) for a in on_base for b in fixed]
        model = CollisionModel(bodies, allowed)
        return cls(model, cfg.chain, float(cfg.collision.clearance))

    def distances(self, qs: np.ndarray, below: float | None = None) -> np.ndarray:
        """(k, P) signed distances (m) of the checked pairs at joint vectors ``qs`` (k, dof);
        with ``below`` (m) exact only under it, a lower bound >= it elsewhere
        (:meth:`CollisionModel.distances`)."""
        return self._near(qs, below)[0]

    def _near(self, qs: np.ndarray, below: float | None, frames: np.ndarray | None = None
              ) -> tuple[np.ndarray, bool]:
        """:meth:`distances`, and whether any is under ``below`` (always True without one);
        ``frames``: the chain's at ``qs`` when made already (the numpy screen's)."""
        Q = np.atleast_2d(np.asarray(qs, dtype=float))
        if below is not None and frames is None:  # FK and check in one compiled call, loaded
            hit = self.model.compiled_at(self.chain.model, Q, below)
            if hit is not None:
                return hit
        d = self.model.distances(self._frames(Q) if frames is None else frames, below)
        return d, below is None or bool(np.any(d < below))

    def _frames(self, qs: np.ndarray) -> np.ndarray:
        """(k, F, 4, 4) the chain's frames at joint vectors ``qs`` (k, dof): a tick's one
        through the chain's ``frames`` (compiled once loaded), more vectorised."""
        Q = np.atleast_2d(np.asarray(qs, dtype=float))
        if len(Q) == 1:
            return self.chain.model.frames(Q[0])[None]
        return self.chain.model.frames_batch(Q)

    def clear_mask(self, qs: np.ndarray) -> np.ndarray:
        """(k,) True where joint vectors ``qs`` (k, dof) keep every pair the clearance apart."""
        return self.distances(qs, self.clearance).min(axis=1) >= self.clearance

    def nearest(self, q: np.ndarray, n: int = 1) -> list[tuple[str, str, float]]:
        """The ``n`` closest checked pairs at ``q``: (shape, shape, signed distance m)."""
        found = self._nearest_compiled(q, n)
        order, d = found if found is not None else self.model.nearest(self._frames(q)[0], n)
        return [(*self.model.pair_names(int(p)), float(v)) for p, v in zip(order, d)]

    def _nearest_compiled(self, q: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray] | None:
        """:meth:`nearest` by the compiled check under a rising bar: once ``n`` pairs are under
        it, they are exact and every other pair is farther than the bar (None while the kernels
        are not loaded)."""
        Q = np.atleast_2d(np.asarray(q, dtype=float))
        n = min(int(n), len(self.model.pairs))
        bar = max(self.clearance, _FIRST_BAR)
        while n > 0 and bar < _LAST_BAR:
            hit = self.model.compiled_at(self.chain.model, Q, bar)
            if hit is None:
                return None
            d = hit[0][0]
            under = np.flatnonzero(d < bar)
            if under.size >= n:
                order = under[np.argsort(d[under], kind="stable")[:n]]
                return order, d[order]
            bar *= 4.0
        return None

    def words(self, p: int, d: float, where: str = "") -> str:
        """A refusal in words: the two shapes, how close, and where (``" at t = 1.20 s"``)."""
        a, b = self.model.pair_names(p)
        how = (f"within {d * 1000:.1f} mm of" if d > 0 else
               f"touching ({-d * 1000:.1f} mm into)" if d > -1e-4 else
               f"{-d * 1000:.1f} mm into")
        return (f"{a} {how} {b}{where} (keep {self.clearance * 1000:.1f} mm apart, "
                "[collision].clearance)")

    def refused_pair(self, q: np.ndarray, start: np.ndarray | None = None
                     ) -> tuple[int, float] | None:
        """The closest pair (index, signed distance m) that refuses joints ``q`` (strict, or
        may only move away from ``start``), else None."""
        proved, frames = self.model.screened(self.chain.model, q, self.clearance)
        if proved:
            return None  # the common tick: nothing near, no distances made
        D, near = self._near(q, self.clearance, frames)
        if not near:
            return None  # clear: where it started does not matter (the common tick)
        d = D[0]
        if start is None:
            p = int(np.argmin(d))  # the nearest pair is under the clearance (near), and the
            if d[p] < self.clearance:  # first of the nearest, as the general rule below picks
                return p, float(d[p])
        close = d < self.clearance
        if start is None:
            bad = np.flatnonzero(close)
        else:
            both = np.vstack([d, self.distances(start, self.clearance)[0]])
            body = self._by_bodies(both)
            worse = (body[0] < self.clearance) & (body[0] < body[1] - 1e-9)
            bad = np.flatnonzero(close & worse[self._body_pair])
        if not bad.size:
            return None
        p = int(bad[np.argmin(d[bad])])
        return p, float(d[p])

    def violation(self, q: np.ndarray, start: np.ndarray | None = None) -> str | None:
        """Why joints ``q`` are refused (strict, or may only move away from ``start``)."""
        hit = self.refused_pair(q, start)
        return None if hit is None else self.words(*hit)

    def table_distance(self, qs: np.ndarray) -> np.ndarray:
        """(k,) the least signed distance (m) of the arm's checked shapes to the table plane at
        joints ``qs`` (k, dof), +inf without a table: where the arm itself, not only its TCP,
        meets the table."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        pairs = [p for p in range(len(self.model.pairs)) if TABLE in self.model.pair_bodies(p)]
        if not pairs:
            return np.full(len(qs), np.inf)
        return self.distances(qs)[:, pairs].min(axis=1)

    def on_table(self, q: np.ndarray, start: np.ndarray | None = None) -> bool:
        """Whether what refuses joints ``q`` (as :meth:`violation`) is a shape at the table:
        the same stop as the tool at the table plane."""
        hit = self.refused_pair(q, start)
        return hit is not None and TABLE in self.model.pair_bodies(hit[0])

    def check_path(self, qs: np.ndarray, what: str, times: np.ndarray | None = None) -> None:
        """Raise SafetyError at the first sample of a path (k, dof) that comes within the
        clearance. A path that starts closer than the clearance may only move away: such a pair
        may not come closer than it was at the start, until it is clear."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        d = self.distances(qs, self.clearance)
        close = d < self.clearance
        if not np.any(close):
            return
        bad = close.copy()
        body = self._by_bodies(d)
        start = body[0] < self.clearance
        if np.any(start):
            # "may only move away": a pair of bodies close at the start may not come closer
            # than it was there while it stays close; once it has cleared, strictly
            cleared = np.maximum.accumulate(body >= self.clearance, axis=0)
            worse = np.where(start & ~cleared, body < body[0] - 1e-9, body < self.clearance)
            bad = close & worse[:, self._body_pair]
        rows = np.flatnonzero(bad.any(axis=1))
        if not rows.size:
            return
        k = int(rows[0])
        p = int(np.flatnonzero(bad[k])[np.argmin(d[k, bad[k]])])
        where = (f" at t = {float(times[k]):.2f} s" if times is not None
                 else f" at sample {k} of {len(qs)}")
        raise SafetyError(f"{what} refused: {self.words(p, float(d[k, p]), where)}")


class Scene:
    """The fixed objects around one arm (base frame, m) and the collision guard they make with
    the arm's own shapes: the config's ``[[obstacle]]`` to start with, then
    :meth:`add_box`, :meth:`add_cylinder`, :meth:`add_sphere`, :meth:`remove`. Every motion
    planned afterwards, and every tick, is checked against what is here then.

    An obstacle inside the arm's base (overlapping a shape carried by the base, or the base
    keep-out) or with a bad size is refused with a :class:`~armctl.errors.ArgumentError`."""

    def __init__(self, cfg: ArmConfig) -> None:
        self.cfg = cfg
        col = getattr(cfg, "collision", None)
        self._obstacles: dict[str, Obstacle] = {o.name: o for o in getattr(col, "obstacles", ())}
        self.guard: CollisionGuard | None = None
        self._rebuild()

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles now in the scene (base frame)."""
        return tuple(self._obstacles.values())

    @property
    def active(self) -> bool:
        """Whether collisions are checked at all (the config declares link shapes)."""
        return self.guard is not None

    def _rebuild(self) -> None:
        if getattr(getattr(self.cfg, "collision", None), "links", ()):
            self.guard = CollisionGuard.from_config(self.cfg, self.obstacles)

    def add(self, name: str, shape: Shape) -> None:
        """Add (or replace) obstacle ``name``: a geometry shape in the base frame (m)."""
        from armctl.config_types import Obstacle, base_overlap
        from armctl.errors import ArgumentError, KinematicsError
        from armctl.kinematics.geometry import check_shape

        links = {lk.name for lk in self.cfg.collision.links}
        if not isinstance(name, str) or not name or name in links | {TABLE}:
            raise ArgumentError(f"obstacle name {name!r}: give a name that is not a link's or "
                              "'table'", key="scene")
        try:
            check_shape(shape)
        except KinematicsError as exc:
            raise ArgumentError(f"obstacle {name!r}: {exc}", key="scene") from None
        why = base_overlap(shape, self.cfg.collision.links, self.cfg.safety)
        if why:
            raise ArgumentError(f"obstacle {name!r} is inside the base ({why}): move it away "
                              "from the arm's base", key="scene")
        self._obstacles[name] = Obstacle(name, shape)
        self._rebuild()

    def add_box(self, name: str, size: Sequence[float], center: Sequence[float],
                rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """A box of full ``size`` (m) at ``center`` (m, base frame), turned by ``rpy`` (rad)."""
        from armctl.kinematics.geometry import Box

        self.add(name, Box(_vec3(center), _vec3(size), _rotation(rpy)))

    def add_cylinder(self, name: str, radius: float, length: float, center: Sequence[float],
                     rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """A cylinder (m) at ``center`` (base frame), its axis the z axis turned by ``rpy``."""
        from armctl.kinematics.geometry import Cylinder

        self.add(name, Cylinder(_vec3(center), float(radius), float(length), _rotation(rpy)))

    def add_sphere(self, name: str, radius: float, center: Sequence[float]) -> None:
        """A sphere of ``radius`` (m) at ``center`` (m, base frame)."""
        from armctl.kinematics.geometry import Sphere

        self.add(name, Sphere(_vec3(center), float(radius)))

    def remove(self, name: str) -> None:
        """Take obstacle ``name`` out (an ArgumentError naming the known ones if absent)."""
        from armctl.errors import ArgumentError

        if name not in self._obstacles:
            raise ArgumentError(f"no obstacle named {name!r} (known: "
                              f"{', '.join(self._obstacles) or 'none'})", key="scene")
        del self._obstacles[name]
        self._rebuild()

    def clear(self) -> None:
        """Take every obstacle out (the table and the arm's own shapes stay)."""
        self._obstacles.clear()
        self._rebuild()


def _vec3(v: Sequence[float]) -> tuple[float, float, float]:
    from armctl.errors import ArgumentError

    try:
        out = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        raise ArgumentError(f"expected 3 numbers (m), got {v!r}", key="scene") from None
    if len(out) != 3:
        raise ArgumentError(f"expected 3 numbers (m), got {len(out)}", key="scene")
    return out


def _rotation(rpy: Sequence[float]) -> tuple[tuple[float, ...], ...]:
    from armctl.kinematics.spatial import rpy_to_matrix

    r = _vec3(rpy)
    if not all(math.isfinite(x) for x in r):
        from armctl.errors import ArgumentError

        raise ArgumentError(f"rpy must be finite numbers (rad), got {list(r)}", key="scene")
    return tuple(map(tuple, rpy_to_matrix(*r)))
