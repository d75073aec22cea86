"""The control loop: stream goals at a fixed rate, watch the arm follow, stop on trouble.

One :meth:`Executor.tick` is one control cycle: filter the wanted joints through the
safety chain (soft limits, rate limit, step limit), check the tool stays in the
workspace, sync-write the goals, sync-read present positions, check the following error
and, every few ticks, temperature and voltage. :meth:`Executor.run` ticks along a
trajectory at ``control_rate_hz`` until it has arrived and settled, is cancelled, or
reaches its bound (``duration + settle_timeout``; :mod:`armctl.motion.outcome`). The plan's
time advances one control period per cycle run, never faster than the clock: a busy host
(fewer cycles a second) slows the motion down on its planned path and never cuts it short.

Faults stop the arm (goal = present, a category-2 stop) and raise, naming the servo:
:class:`ServoFaultError` (hardware error, over-temperature, bad voltage),
:class:`CommError` (more consecutive failed cycles than ``max_consecutive_failures``),
:class:`SafetyError` (a joint not following: collision or stall), and
:class:`HeldShortError` (a safety rule held a goal short of the plan too long).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from armctl.clock import Rate
from armctl.errors import BusError, CommError, HeldShortError, SafetyError, ServoFaultError
from armctl.motion.gripper_axis import GripperAxis
from armctl.motion.outcome import STOPPING, HeldShortWatch, describe, held_message, judge
from armctl.motion.safety import (
    Clamp,
    FollowingErrorMonitor,
    GoalFilter,
    HealthMonitor,
    LimitPolicy,
    RateLimiter,
    Scene,
    SoftLimits,
    StepLimiter,
    Workspace,
)

if TYPE_CHECKING:  # pragma: no cover
    from armctl.clock import Clock
    from armctl.config_types import ArmConfig
    from armctl.kinematics.trajectory import Trajectory
    from armctl.motion.driver import ServoDriver
    from armctl.motion.plan import PlanChange
    from armctl.servos.calibration import Clamp as TickClamp  # the servo layer's clamp

log = logging.getLogger("armctl.arm")


@dataclass
class TickResult:
    """What one control cycle did: the goal written, the present read, what was clamped."""

    goal: np.ndarray
    present: np.ndarray
    clamps: list[Clamp]
    refused: str | None = None  # why the wanted goal was not taken (workspace, collision)
    warnings: list[str] = field(default_factory=list)
    refused_rule: str | None = None  # which workspace rule refused it ("table", ...)
    gripper: float | None = None  # the gripper's present (SI) when this cycle moved it


@dataclass
class MotionStats:
    """Summary of one executed motion (times in s, errors in rad/m). ``ticks``: the control
    cycles run (a loop tick, by the field's historic name; not encoder steps).

    How it ended (see :mod:`armctl.motion.outcome`): ``settled`` (every joint within the
    settle tolerance of the end), ``final_error`` (the largest, rad/m) and ``final_errors``
    (per joint name, |end - present|), ``held`` (joint name -> the rule that held it short:
    empty when settled), ``reason`` (the same in words) and ``bound`` (s: the planned
    duration plus ``settle_timeout``, the longest the motion may run, in plan time: one
    control period per cycle run, so on a busy host ``duration`` (s of the clock) may
    exceed it)
    """

    ticks: int = 0
    duration: float = 0.0
    max_following_error: float = 0.0
    clamps: int = 0
    cancelled: bool = False
    settled: bool = False
    final_error: float = 0.0
    warnings: list[str] = field(default_factory=list)
    changes: tuple[PlanChange, ...] = ()  # what the planner changed of what was asked
    bound: float = 0.0
    final_errors: dict[str, float] = field(default_factory=dict)
    held: dict[str, str] = field(default_factory=dict)
    reason: str = ""


class Executor:
    """Runs motions on a :class:`armctl.motion.driver.ServoDriver` (see module doc).

    ``clock`` has ``now()`` and ``sleep(dt)`` (a stepped SimClock advances on sleep, so
    tests run faster than real time and deterministically). ``fk`` maps joints to the
    4x4 tool pose (for the workspace check). ``lock`` serialises bus access with other
    threads (``Arm.state()`` while a move runs in the background).
    """

    def __init__(self, driver: ServoDriver, cfg: ArmConfig, clock: Clock, *,
                 fk: Callable[[np.ndarray], np.ndarray],
                 lock: threading.RLock | None = None):
        self.driver = driver
        self.cfg = cfg
        self.clock = clock
        self.fk = fk
        self.lock = lock or threading.RLock()
        s = cfg.safety
        self.rate_hz = float(s.control_rate_hz)
        self.dt = 1.0 / self.rate_hz
        names = [j.name for j in cfg.joints]
        types = [j.type for j in cfg.joints]
        lo = np.array([j.soft_limits[0] for j in cfg.joints], dtype=float)
        hi = np.array([j.soft_limits[1] for j in cfg.joints], dtype=float)
        self.v_max = np.array([j.max_velocity for j in cfg.joints], dtype=float)
        self.a_max = np.array([j.max_acceleration for j in cfg.joints], dtype=float)
        self.soft = SoftLimits(names, lo, hi, types)
        max_step = np.array([s.max_step_per_tick if t == "revolute" else
                             max(s.max_step_per_tick * 0.1, 1e-4) for t in types])
        # Never allow a step bigger than max velocity * dt either (a slow joint's own limit).
        self.step_limit = np.minimum(max_step, self.v_max * self.dt * 1.0001)
        self.filter = GoalFilter(self.soft, RateLimiter(names, self.v_max, self.a_max, self.dt),
                                 StepLimiter(names, self.step_limit))
        self.following = FollowingErrorMonitor(names, s.following_error, ticks=3)
        self.health = HealthMonitor(s.warn_temperature_c, s.max_temperature_c,
                                    getattr(s, "min_voltage_v", None),
                                    getattr(s, "max_voltage_v", None))
        self.workspace = Workspace.from_safety(s)
        self.scene = Scene(cfg)  # obstacles and the arm's own shapes (Arm.scene)
        self.policy = LimitPolicy(self.soft, self.workspace, self.scene)  # the jog's rules too
        self.types = types
        self.names = names
        self.max_failures = int(getattr(s, "max_consecutive_failures", 3))
        self.health_every = max(1, round(self.rate_hz / 4))  # 4 health reads a second
        self.goal: np.ndarray | None = None
        self.present: np.ndarray | None = None
        self.failures = 0
        self.gripper_failures = 0  # the gripper's own run of failed cycles
        self._cycle_count = 0
        self.last_cycle_at = -float("inf")  # clock time of the last control cycle
        # s past a motion's planned end (and the longest a rule may hold a goal short)
        self.settle_timeout = float(getattr(s, "settle_timeout", 1.0))
        # clock time by which the motion now running ends if each cycle left comes on time
        # (for watchdogs: a motion ticking past it is a hang)
        self.deadline: float | None = None
        g = getattr(cfg, "gripper", None)
        # The gripper is one more axis of this loop (see armctl.motion.gripper_axis).
        self.gripper: GripperAxis | None = (
            GripperAxis(driver, g, self.dt, s.following_error)
            if g is not None and getattr(driver, "gripper_entry", None) is not None else None)
        self._warned: set[str] = set()
        self.on_tick: Callable[[TickResult], None] | None = None  # observer (tests, UIs)

    # -- state ------------------------------------------------------------------------
    def sync(self, present: np.ndarray | None = None) -> np.ndarray:
        """Forget any motion in progress: the goal is the present position (read now when
        not given), at rest; the following-error and failure counters start again."""
        with self.lock:
            if present is None:
                present = self.driver.read_q()
            q = np.asarray(present, dtype=float)
            self._rebuild(q)
        return np.copy(q, order="C")  # ndarray.copy() is typed Any by numpy's stubs

    def _rebuild(self, q: np.ndarray, present: np.ndarray | None = None) -> None:
        """Goal, filter state and counters := ``q`` at rest (after a stop or a sync); the
        present := ``present`` (the last read) when given, else ``q`` (just read)."""
        self.present = (q if present is None else present).copy()
        self.goal = q.copy()
        self.filter.reset(q.copy())
        self.following.reset()
        self.failures = 0

    def forget(self) -> None:
        """The arm moved without us (by hand, torque off, a lost link): the next motion
        starts from the present position read back then, never from the old goal."""
        with self.lock:
            self.goal = None
            self.present = None
            self.following.reset()
            self.failures = 0

    def rest(self) -> None:
        """The goal stood still for a while: the commanded velocity is zero now, so the
        next tick accelerates again from rest (rather than resume the old speed at once)."""
        with self.lock:
            if self.filter.last is not None:
                self.filter.rate.reset(self.filter.last.copy())

    def hold(self) -> np.ndarray | None:
        """Stop now: goal = present for every joint, and the executor's goal, filters and
        counters rebuilt from that present read back, so the next motion starts where the
        arm is. Never raises (used on the way out): when the present cannot be read, the
        goal is forgotten and the next motion reads it first."""
        with self.lock:
            try:
                q = self.driver.hold()
            except BusError:
                self.forget()
                return None
            self._rebuild(q)
            return q

    # -- one cycle ----------------------------------------------------------------------
    def _refused_rule(self, goal: np.ndarray, prev: np.ndarray) -> str:
        """Which rule refused ``goal`` from ``prev``: a workspace rule, else the collision
        clearance (the two checks of LimitPolicy.goal_violation). A shape of the arm at the
        table is the table's rule, as the tool at it: one stop, one name, one advice."""
        rule = None
        if self.workspace.active:
            rule = self.workspace.rule_of(self.fk(goal)[:3, 3], self.fk(prev)[:3, 3])
        if rule is None and self.policy.collision_on_table(goal, prev):
            rule = "table"
        return rule or "collision"

    def tick(self, wanted: np.ndarray, *, scale: float = 1.0, brake: bool = True) -> TickResult:
        """One control cycle toward ``wanted`` (see module doc). Raises on faults."""
        if self.goal is None:
            self.sync()
        with self.lock:
            last = self.filter.last
            prev = self.sync() if last is None else last.copy()  # None only before a goal
            prev_v = self.filter.rate.velocity.copy()
            goal, clamps = self.filter.filter(np.asarray(wanted, dtype=float), scale, brake=brake)
            refused = refused_rule = None
            if self.workspace.active or self.scene.active:
                # "may only move away": no goal takes the tool further out than it was, nor
                # two shapes of the arm or the scene closer than the clearance
                why = self.policy.goal_violation(goal, prev, self.fk)
                if why:
                    # Keep the last good goal; decelerating there is the rate limiter's job
                    # next tick, but a workspace boundary is a wall: stop on it.
                    refused = why
                    refused_rule = self._refused_rule(goal, prev)
                    goal = prev
                    self.filter.rate.reset(prev, np.zeros_like(prev_v))
            try:
                written = self.driver.write_q(goal)
                if written:
                    goal = self._apply_servo_clamps(goal, written)
            except ServoFaultError:
                self._stop_quietly()
                raise
            except CommError as exc:
                self._count_failure(exc)
            self.goal = goal
            try:
                present = self.driver.read_q()
                self.failures = 0
            except ServoFaultError:
                self._stop_quietly()
                raise
            except CommError as exc:
                self._count_failure(exc)
                present = self.present if self.present is not None else goal
            else:
                self.present = present
                bad = self.following.update(goal, present)
                if bad is not None:
                    msg = self.following.error_message(bad, goal, present, self.types[bad])
                    self._stop_quietly()
                    raise SafetyError(msg)
            self._gripper_cycle()
            warnings = self._health_check()
            self._cycle_count += 1
            self.last_cycle_at = self.clock.now()
        grip = self.gripper.present if self.gripper is not None else None
        result = TickResult(goal.copy(), np.asarray(present).copy(), clamps, refused, warnings,
                            refused_rule, grip)
        if self.on_tick is not None:
            self.on_tick(result)
        return result

    def tick_gripper(self) -> list[str]:
        """A control cycle for the gripper alone (nothing else is ticking): its goal, its
        present, the health reads and the same fault stops. Returns new warnings."""
        with self.lock:
            self._gripper_cycle()
            warnings = self._health_check()
            self._cycle_count += 1
            self.last_cycle_at = self.clock.now()
        return warnings

    def idle_for(self) -> float:
        """Seconds since the last control cycle (of any kind)."""
        return self.clock.now() - self.last_cycle_at

    def _gripper_cycle(self) -> None:
        g = self.gripper
        if g is None or not g.active:
            return
        now = self.clock.now()
        try:
            goal = g.next_goal(now)
            if goal is None:
                return
            self.driver.write_gripper(goal)
            present = self.driver.read_gripper()
        except ServoFaultError:
            self._stop_quietly()
            raise
        except CommError as exc:
            # a silent gripper stops the arm as a silent joint does, counted on its own
            self.gripper_failures += 1
            self._count_failure(exc, self.gripper_failures)
            return
        self.gripper_failures = 0
        g.wrote(goal, present, now)

    def _apply_servo_clamps(self, goal: np.ndarray, clamps: list[TickClamp]) -> np.ndarray:
        """The servo layer clamped some goals to its calibrated limits (a joint that
        started outside them): what was written is the goal now, at rest there."""
        goal = goal.copy()
        velocity = self.filter.rate.velocity.copy()
        for c in clamps:
            if c.joint in self.names:
                i = self.names.index(c.joint)
                goal[i] = float(c.applied)
                velocity[i] = 0.0
        self.filter.rate.reset(goal.copy(), velocity)
        return goal

    def _count_failure(self, exc: CommError, failures: int | None = None) -> None:
        """One more failed cycle (``failures``: a run counted elsewhere, the gripper's);
        ``max_consecutive_failures`` in a row stop the motion with a CommError."""
        if failures is None:
            self.failures += 1
            failures = self.failures
        if failures >= self.max_failures:
            self._stop_quietly()
            who = self.driver.name_of(exc.servo_id) if exc.servo_id is not None else "the bus"
            raise CommError(
                f"lost communication with servo {exc.servo_id} ({who}) for {failures} "
                f"consecutive control cycles: motion stopped. Last error: {exc}",
                joint=exc.joint or who, servo_id=exc.servo_id, register=exc.register,
                result=exc.result, tries=exc.tries) from exc

    def _stop_quietly(self) -> None:
        """A stop of any kind (fault, following error, lost link, Ctrl-C): hold, and
        rebuild goal, filters and counters from the present read back (see :meth:`hold`).
        A gripper motion ends too; its goal is read back before it moves again."""
        self.hold()
        if self.gripper is not None:
            self.gripper.forget()

    def _health_check(self) -> list[str]:
        if self._cycle_count % self.health_every:
            return []
        # Alternate temperature and voltage so one cycle never carries both reads.
        kind = "temperature" if (self._cycle_count // self.health_every) % 2 == 0 else "voltage"
        try:
            values = self.driver.read_si("present_temperature" if kind == "temperature"
                                         else "supply_voltage", self.driver.all_ids)
        except ServoFaultError:
            self._stop_quietly()
            raise
        except CommError:
            return []  # counted by the position reads; health is best effort
        out = []
        for sid, v in values.items():
            joint = self.driver.name_of(sid)
            try:
                rep = (self.health.check(sid, joint, temperature_c=v) if kind == "temperature"
                       else self.health.check(sid, joint, voltage_v=v))
            except ServoFaultError:
                self._stop_quietly()
                raise
            for w in rep.warnings:
                if w not in self._warned:
                    self._warned.add(w)
                    log.warning("%s", w)
                    out.append(w)
        return out

    # -- a whole motion -----------------------------------------------------------------
    def run(self, traj: Trajectory, *, cancel: threading.Event | None = None,
            settle_tolerance: float = 0.004, settle_timeout: float | None = None,
            each_tick: Callable[[float], None] | None = None) -> MotionStats:
        """Follow ``traj`` (``duration``, ``sample(t)``, ``end``) until arrived and settled,
        and never longer than its bound, ``duration + settle_timeout`` s.

        ``each_tick(t)`` runs once per control cycle (``t`` s into the motion), under the
        bus lock: a second channel such as the gripper during a replay.

        ``settle_tolerance`` (rad/m): how close the present must come to the end before
        the move counts as finished. ``settle_timeout`` (s, default
        ``safety.settle_timeout``): at the bound the motion ends wherever it is, holding
        there (``stats.settled`` False; ``stats.held`` names what kept each joint short,
        ``stats.final_errors`` by how much) - a sagging or blocked joint is not a fault
        unless it trips the following-error check. A goal that a safety rule holds more
        than a control step short of the plan for longer than ``settle_timeout`` stops
        the motion with :class:`HeldShortError` naming the joint and the rule (see
        :mod:`armctl.motion.outcome`).
        """
        stats = MotionStats()
        self._begin()
        limit = self.settle_timeout if settle_timeout is None else float(settle_timeout)
        t0 = self.clock.now()
        end = np.asarray(traj.end, dtype=float)
        duration = float(traj.duration)
        stats.bound = duration + limit
        self.deadline = t0 + stats.bound
        watch = HeldShortWatch(self.names, self.step_limit, self.dt, limit)
        rate = Rate(self.rate_hz, self.clock)
        res: TickResult | None = None
        now = t0
        try:
            while True:
                if cancel is not None and cancel.is_set():
                    self.hold()
                    stats.cancelled = True
                    break
                clock_now = self.clock.now()
                # the plan's time: a period per cycle run, never ahead of the clock (a late
                # cycle does not skip a stretch of the plan, so the rate limits never cut
                # its corners and the bound counts the cycles that moved the arm)
                t = min(clock_now - t0, stats.ticks * self.dt)
                now = t0 + t  # the plan's clock time: the bound and the held-short watch
                self.deadline = clock_now + stats.bound - t
                wanted = traj.sample(min(t, duration))
                at_end = t >= duration
                res = self.tick(wanted, brake=at_end)
                if each_tick is not None:
                    with self.lock:
                        each_tick(t)
                stats.ticks += 1
                stats.clamps += sum(1 for c in res.clamps if c.rule != "rate")
                stats.warnings += res.warnings
                err = float(np.max(np.abs(res.goal - res.present)))
                stats.max_following_error = max(stats.max_following_error, err)
                watch.update(now, wanted, res)
                if at_end and np.max(np.abs(res.goal - end)) < 1e-9 and \
                        float(np.max(np.abs(res.present - end))) <= settle_tolerance:
                    stats.settled = True
                    break
                if t >= stats.bound:
                    break  # the bound: end wherever it is (judged below)
                late = watch.overdue(now)
                if late is not None:
                    self._held_short(stats, late, now - watch.since[late], wanted, res, end,
                                     settle_tolerance, watch, t0, now)
                rate.sleep()
        except BaseException:
            # Ctrl-C, a fault, anything: the arm holds where it is before we leave.
            self._stop_quietly()
            raise
        finally:
            self.deadline = None
        stats.duration = self.clock.now() - t0
        if res is not None:
            judge(stats, self.names, end, res, settle_tolerance, watch, now)
            if stats.cancelled:
                stats.held, stats.reason = {}, "cancelled"
            else:
                stats.settled = stats.settled or not stats.held
                if not stats.settled:
                    self._ended_short(stats, watch, now)
        return stats

    def _begin(self) -> None:
        """A motion begins from the goal the servos hold (a sagging joint stays held up by
        it: starting from the present would lower it by its sag once more), or from the
        present read now when no goal is held; at rest, counters cleared."""
        with self.lock:
            if self.goal is None:
                self.sync(self.present)
            else:
                self._rebuild(self.goal.copy(), self.present)  # the present: the last read

    def _ended_short(self, stats: MotionStats, watch: HeldShortWatch, now: float) -> None:
        """The bound came before the end, and say why. A joint only slow or short of its
        goal (``blocked``: sag, or an obstacle pushed within the following-error limit;
        ``rate``) keeps the goal it was given: goal = present would let a sagging arm sink by
        its sag at every move. A rule holding the goal short is a stop (HeldShortError): the
        arm holds where it is."""
        stats.reason = describe(stats, self.names, self.types)
        log.warning("%s", stats.reason)
        stats.warnings.append(stats.reason)
        stopping = [n for n, r in stats.held.items() if r in STOPPING]
        if not stopping:
            self._begin()  # the goal stays, at rest
            return
        self._stop_quietly()
        name = stopping[0]
        i = self.names.index(name)
        since = watch.since.get(i)
        held_for = stats.duration if since is None else now - since
        raise HeldShortError(
            held_message(name, self.types[i], stats.held[name], stats.final_errors[name],
                         held_for, watch.limit_s, watch.why),
            joint=name, rule=stats.held[name], stats=stats)

    def _held_short(self, stats: MotionStats, i: int, held_for: float, wanted: np.ndarray,
                    res: TickResult, end: np.ndarray, tolerance: float,
                    watch: HeldShortWatch, t0: float, now: float) -> None:
        """A rule has held joint ``i`` short of the plan for ``settle_timeout`` (by the
        plan's clock ``now``): stop."""
        stats.duration = self.clock.now() - t0
        judge(stats, self.names, end, res, tolerance, watch, now)
        name = self.names[i]
        rule = watch.rule[i]
        stats.held[name] = rule
        stats.reason = held_message(name, self.types[i], rule,
                                    float(abs(wanted[i] - res.goal[i])), held_for,
                                    watch.limit_s, watch.why)
        stats.warnings.append(stats.reason)
        raise HeldShortError(stats.reason, joint=name, rule=rule, stats=stats)
