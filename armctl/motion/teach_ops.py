"""Teach and replay on a live arm: record by hand, play back, follow a leader, run keyframes.

The file formats live in :mod:`armctl.teach_files`; this module drives one arm's
:class:`~armctl.motion.core.MotionCore` with them. Each function is reached through the
Arm method of the same name, and each first checks everything and plans the whole
motion (files it writes included), with reads only; then it acts.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from armctl.clock import Rate
from armctl.errors import ArgumentError, ArmctlError, ConfigError, MotionRefusedError, best_effort
from armctl.kinematics.trajectory import SplineTrajectory, plan_keyframes
from armctl.motion.core import finite_number
from armctl.motion.executor import MotionStats
from armctl.motion.outcome import RULES, HeldShortWatch
from armctl.motion.plan import Plan, PlanChange, Step
from armctl.motion.playback import plan_playback
from armctl.motion.safety import format_mm
from armctl.teach_files import (
    Keyframe,
    KeyframeSequence,
    Recording,
    RecordingWriter,
    blendable,
    check_writable,
    group_keyframes,
    load_recording,
    load_sequence,
    tool_spline,
)

if TYPE_CHECKING:  # pragma: no cover
    from armctl.armlike import ArmLike, RecordingSource, SequenceSource
    from armctl.clock import Clock
    from armctl.kinematics.ik.tasks import IKTargetLike
    from armctl.kinematics.recording_fit import FittedRecording
    from armctl.motion.core import MotionCore
    from armctl.motion.executor import TickResult

log = logging.getLogger("armctl.arm")

_V = TypeVar("_V")


# --------------------------------------------------------------------------- record


def record(core: MotionCore, path: str | Path, *, rate_hz: float = 50.0,
           duration: float | None = None, stop: threading.Event | None = None,
           on_sample: Callable[[int, float, np.ndarray], None] | None = None,
           may_drop: Callable[[], None] | None = None) -> Recording:
    """See :meth:`armctl.arm.Arm.record`. The file is created (its folder checked)
    before torque changes: a bad path refuses with nothing written to the bus.
    ``may_drop`` raises when torque may not go off (a raised arm), after the arguments are
    checked and before the file is created."""
    from armctl.kinematics.spatial import pose_to_xyz_rpy

    rate_hz = finite_number(rate_hz, "record rate (Hz)")
    if not 1.0 <= rate_hz <= 1000.0:
        raise ArgumentError(f"record rate must be 1..1000 Hz, got {rate_hz:g} Hz", key="rate_hz")
    if duration is not None:
        duration = finite_number(duration, "record duration (s)")
        if duration < 0:
            raise ArgumentError(f"record duration is a time in seconds >= 0, got {duration:g} s",
                                key="duration")
    check_writable(path)
    if may_drop is not None:
        may_drop()
    writer = RecordingWriter(path, arm=core.cfg.name, joints=core.names,
                             joint_types=core.types, rate_hz=rate_hz)
    try:
        core.stop()
        core.torque_off()  # the arm moves by hand now; the next move reads where it is
    except BaseException:
        writer.close()
        raise
    rate = Rate(rate_hz, core.clock)  # a stall drops samples, never bursts them
    t0 = rate.start
    k = 0
    try:
        while True:
            t = core.clock.now() - t0
            if duration is not None and t > duration + 1e-9:
                break
            if stop is not None and stop.is_set():
                break
            with core.lock:
                q = core.driver.read_q()
                grip = core.gripper.fraction()
            xyz, rpy = pose_to_xyz_rpy(core.base_pose_of(q))
            writer.add(t, q, xyz=xyz.tolist(), rpy=rpy.tolist(), gripper=grip)
            if on_sample is not None:
                on_sample(k, t, q)
            k += 1
            rate.sleep()
    except KeyboardInterrupt:
        pass  # Ctrl-C ends a recording; what was recorded is already on disk
    finally:
        writer.close()
    core.forget_goal()  # the arm moved by hand: the next move starts from present
    return load_recording(path)


# --------------------------------------------------------------------------- play


def replay_trajectory(core: MotionCore, rec: Recording, *, speed: float = 1.0,
                      on_limit: str = "slow"
                      ) -> tuple[FittedRecording, np.ndarray, PlanChange | None, str | None]:
    """The one place a recording's samples become the joint trajectory to play
    (fitted and timed by :func:`armctl.motion.playback.plan_playback`):
    ``(trajectory, sample_times, slowed, message)`` where ``sample_times`` are the
    recorded samples' times on the played time base (for the gripper), ``slowed`` the
    :class:`PlanChange` (how much slower than asked it plays and why) and ``message`` its
    one-line warning (both None: played as asked). Refuses, before
    anything moves, what cannot be followed, and anything too fast with
    ``on_limit="refuse"``."""
    speed = finite_number(speed, "playback speed")
    if on_limit not in ("refuse", "slow"):
        raise ArgumentError(f"on_limit must be 'refuse' or 'slow', got {on_limit!r}",
                            key="on_limit")
    if tuple(rec.joint_names) != core.names:
        raise ConfigError(f"recording is for joints {list(rec.joint_names)}, this arm has "
                          f"{list(core.names)}", path=str(rec.path or ""))
    if len(rec) < 2:
        raise ConfigError("recording has fewer than 2 samples", path=str(rec.path or ""))
    # Fit the hand-made samples (jitter, tick noise, lost samples) and time the fitted
    # curve under the limits: all of it before anything moves.
    plan = plan_playback(rec.t, rec.q, core.names, core.v_max, core.a_max, core.soft_lower,
                         core.soft_upper, speed=speed, joint_types=core.types)
    if plan.slowdown > 1.0 and on_limit == "refuse":
        raise MotionRefusedError(f"{plan.message}: refused before moving (play it at speed "
                                 f"{speed / plan.slowdown:.2f} or with on_limit='slow')")
    times = (rec.t - rec.t[0]) * plan.trajectory.time_scale
    slowed = None
    if plan.slowdown > 1.0 and plan.bound is not None:
        traj = plan.trajectory
        slowed = core.limit_change("recording_slowed", f"recording at speed {speed:g}",
                                   traj.duration / plan.slowdown, traj.duration, plan.bound, 1.0)
    return plan.trajectory, times, slowed, plan.message if plan.slowdown > 1.0 else None


def plan_play(core: MotionCore, recording: RecordingSource, *, speed: float = 1.0,
              on_limit: str = "slow", approach_speed: float = 0.25) -> Plan:
    """Plan a replay: a slow approach to the start of the fitted recording, then the
    recording with its timing (and its gripper, if recorded). Checks everything
    before the arm moves."""
    rec = recording if isinstance(recording, Recording) else load_recording(recording)
    traj, times, slowed, message = replay_trajectory(core, rec, speed=speed, on_limit=on_limit)
    approach = core.joint_step(traj.start, speed=approach_speed, what="recording start")
    # the recorded samples first (what the user made), then the fitted path between them
    t_rec = rec.t - rec.t[0]
    named = f"recording {rec.path.name}" if rec.path is not None else "recording"
    core.checks.workspace(rec.q, named, lambda k: f"sample {k} of {len(rec)} "
                         f"(t = {t_rec[k]:.2f} s)")
    ts = np.linspace(0, traj.duration, 200)

    def near(k: int) -> str:
        j = int(np.argmin(np.abs(times - ts[k])))
        return f"its fitted path at t = {t_rec[j]:.2f} s, near sample {j} of {len(rec)}"

    core.checks.workspace(traj.sample(ts), named, near)
    replay = Step("joints", traj, each_tick=_gripper_track(core, rec, times),
                  after=core.gripper.axis.finish if core.gripper.axis else None,
                  changes=() if slowed is None else (slowed,))
    return core.checks.checked(Plan([approach, replay], np.asarray(traj.end, dtype=float),
                             [message] if message else []))


def play(core: MotionCore, recording: RecordingSource, *, speed: float = 1.0,
         on_limit: str = "slow", approach_speed: float = 0.25) -> MotionStats:
    """See :meth:`armctl.arm.Arm.play`."""
    plan = plan_play(core, recording, speed=speed, on_limit=on_limit,
                     approach_speed=approach_speed)
    return run_play(core, plan)


def run_play(core: MotionCore, plan: Plan) -> MotionStats:
    """Run a plan from :func:`plan_play`; returns the stats of the replay itself (the
    approach is only getting there)."""
    steps = plan.steps
    core.checks.collisions(plan)  # the replay too, before the approach writes anything
    core.execute(Plan(steps[:1], np.asarray(steps[0].trajectory.end),
                      checked_against=plan.checked_against))
    stats = core.execute(Plan(steps[1:], plan.end, plan.warnings,
                              checked_against=plan.checked_against))
    assert isinstance(stats, MotionStats)
    return stats


def _gripper_track(core: MotionCore, rec: Recording, times: np.ndarray
                   ) -> Callable[[float], None] | None:
    """Per-tick gripper goals replaying the recorded opening through the executor's
    gripper axis (at most its max velocity per tick); None when there is nothing to replay."""
    g = core.cfg.gripper
    axis = core.gripper.axis
    if rec.gripper is None or g is None or axis is None:
        return None
    ok = ~np.isnan(rec.gripper)
    if ok.sum() < 2:
        return None
    t_ok, frac = times[ok], np.clip(rec.gripper[ok], 0.0, 1.0)

    def each_tick(t: float) -> None:
        axis.track(core.gripper.q_at(float(np.interp(t, t_ok, frac))))

    return each_tick


# --------------------------------------------------------------------------- follow


@dataclass
class FollowStatus:
    """Live numbers of a leader-follower session (rate in Hz, lag in s and rad). ``ticks``:
    the control cycles run (the field's historic name; not encoder steps).

    ``held``: follower joint -> the rule (:mod:`armctl.motion.outcome`) that has held its
    goal short of the leader for longer than ``safety.settle_timeout``."""

    t: float
    ticks: int
    rate_hz: float
    lag_rad: float
    lag_s: float
    clamped: list[str] = field(default_factory=list)
    held: dict[str, str] = field(default_factory=dict)


MAPPINGS = ("auto", "joints", "pose")


def same_kinematics(a: MotionCore | ArmLike, b: MotionCore | ArmLike, samples: int = 5,
                    tol: float = 1e-3) -> bool:
    """Whether two arms have the same joints and the same fk (within ``tol`` m)."""
    if a.dof != b.dof or a.types != b.types:
        return False
    rng = np.random.default_rng(0)
    for _ in range(samples):
        q = rng.uniform(np.maximum(a.soft_lower, b.soft_lower),
                        np.minimum(a.soft_upper, b.soft_upper))
        if np.linalg.norm(a.fk(q)[:3, 3] - b.fk(q)[:3, 3]) > tol:
            return False
    return True


def joint_map(leader: ArmLike, follower: MotionCore | ArmLike, mapping: str = "auto"
              ) -> Callable[[np.ndarray], np.ndarray]:
    """Leader joints -> follower joints.

    ``"joints"``: joint to joint (by name when both have the same names, else by order);
    ``"pose"``: the leader's tool pose through the follower's IK (full pose on 6+ DOF
    followers, position + approach pitch on smaller ones, position only as a fallback;
    an unreachable pose keeps the last good goal); ``"auto"``: joints when both arms have
    the same kinematics (a leader and follower of one design), else pose.
    """
    if mapping not in MAPPINGS:
        raise ArgumentError(f"mapping must be one of {MAPPINGS}, got {mapping!r}", key="mapping")
    if mapping == "auto":
        mapping = "joints" if same_kinematics(leader, follower) else "pose"
    if mapping == "joints":
        if leader.dof != follower.dof:
            raise ArgumentError(f"joint-to-joint mapping needs the same number of joints "
                                f"({leader.cfg.name}: {leader.dof}, {follower.cfg.name}: "
                                f"{follower.dof}): use mapping='pose'")
        if set(leader.names) == set(follower.names):
            idx = [leader.names.index(n) for n in follower.names]
            return lambda q: np.asarray(q)[idx]
        return lambda q: np.asarray(q).copy()
    from armctl.kinematics.ik import IKTarget
    from armctl.motion.cartesian import approach_pitch

    state = {"seed": follower.joints()}

    def through_pose(q: np.ndarray) -> np.ndarray:
        T = leader.fk(q)
        if follower.dof >= 6:
            targets: list[IKTargetLike] = [T, T[:3, 3]]
        else:
            targets = [IKTarget(position=T[:3, 3], pitch=approach_pitch(leader, T)), T[:3, 3]]
        for target in targets:
            try:
                state["seed"] = follower.solve(target, seed=state["seed"])
                break
            except MotionRefusedError:
                continue  # try the next, simpler target; none: keep the last good goal
        return state["seed"]

    return through_pose


def plan_follow(core: MotionCore, leader: ArmLike, *, duration: float | None = None,
                approach_speed: float = 0.25, mapping: str = "auto"
                ) -> tuple[Plan, Callable[[np.ndarray], np.ndarray]]:
    """Check a leader-follower session and plan its approach (reads only):
    ``(approach plan, leader joints -> follower joints)``."""
    target, mapping_fn = follow_target(core, leader, duration=duration, mapping=mapping)
    approach = core.joint_step(target, speed=approach_speed, what="leader pose")
    return core.checks.checked(Plan([approach], target)), mapping_fn


def follow_target(follower: MotionCore | ArmLike, leader: ArmLike, *, duration: float | None = None,
                  mapping: str = "auto") -> tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]:
    """Check a leader-follower session (``follower``: a MotionCore or a served arm, anything
    with ``soft_lower``/``soft_upper``): ``(where the follower goes first, leader joints ->
    follower joints)``; refuses a leader with torque on and a duration that is no time."""
    if leader is follower or getattr(leader, "motion", None) is follower:
        raise ArgumentError("an arm cannot follow itself")
    if leader.torque_enabled:
        raise MotionRefusedError(
            "the leader arm has torque on: a leader is moved by hand, open it with "
            "Arm.open(..., torque=False) or serve it with `armctl serve ... --no-torque` "
            "(turning torque off here could drop it)")
    if duration is not None:
        duration = finite_number(duration, "follow duration (s)")
        if duration < 0:
            raise ArgumentError(f"follow duration is a time in seconds >= 0, got {duration:g} s",
                                key="duration")
    mapping_fn = joint_map(leader, follower, mapping)
    target = np.clip(mapping_fn(leader.joints()), follower.soft_lower, follower.soft_upper)
    return target, mapping_fn


def follow(core: MotionCore, leader: ArmLike, *, duration: float | None = None,
           stop: threading.Event | None = None, approach_speed: float = 0.25,
           on_status: Callable[[FollowStatus], None] | None = None,
           mapping: str = "auto") -> FollowStatus:
    """The follower (``core``) mirrors the hand-moved ``leader`` live.

    ``mapping`` (see :func:`joint_map`): joint to joint for two arms of one design, else
    through the leader's fk and the follower's IK. First a slow approach to the
    leader's pose (no jump), then one goal per control tick through the follower's soft
    limits, rate and step limits.
    ``on_status`` gets a :class:`FollowStatus` about 5 times a second. Ends after
    ``duration`` s, when ``stop`` is set, or on Ctrl-C (the follower holds).
    """
    plan, mapping_fn = plan_follow(core, leader, duration=duration,
                                   approach_speed=approach_speed, mapping=mapping)
    core.execute(plan)
    ex = core.executor
    ex.sync(ex.goal)
    watch = HeldShortWatch(core.names, ex.step_limit, ex.dt, ex.settle_timeout)
    held: dict[str, str] = {}

    def send(wanted: np.ndarray) -> TickResult:
        nonlocal held
        res = ex.tick(wanted, brake=True)
        now = core.clock.now()
        watch.update(now, wanted, res)
        held = _held_now(watch, now, held)
        return res

    return follow_loop(lambda: mapping_fn(leader.joints()), send, ex.hold,
                       rate_hz=ex.rate_hz, clock=core.clock, duration=duration, stop=stop,
                       on_status=on_status, held=lambda: held)


def follow_loop(wanted: Callable[[], np.ndarray], send: Callable[[np.ndarray], TickResult],
                hold: Callable[[], object], *, rate_hz: float, clock: Clock,
                duration: float | None = None, stop: threading.Event | None = None,
                on_status: Callable[[FollowStatus], None] | None = None,
                held: Callable[[], dict[str, str]] | None = None) -> FollowStatus:
    """The one leader-follower loop, local or remote: at ``rate_hz`` on ``clock`` (a
    :class:`armctl.clock.Rate`), ``send(wanted())`` (send one goal: the follower's joints,
    SI; it returns what the stream returns, with ``present`` and ``clamps``), until
    ``duration`` s passed, ``stop`` is set or Ctrl-C; then ``hold()`` (a failing hold is
    logged: the loop is ending already). ``on_status`` gets a :class:`FollowStatus` about 5
    times a second; ``held()`` names the joints held short (the local follower's watch)."""
    rate = Rate(rate_hz, clock)
    t0 = rate.start
    cycles = 0
    status = FollowStatus(0.0, 0, 0.0, 0.0, 0.0)
    report_every = max(1, round(rate_hz / 5))
    history: list[tuple[float, np.ndarray]] = []  # (t, wanted): for the time lag
    try:
        while True:
            t = clock.now() - t0
            if (duration is not None and t >= duration) or (stop is not None and stop.is_set()):
                break
            goal = wanted()
            res = send(goal)
            cycles += 1
            history.append((t, goal))
            if len(history) > 200:
                del history[:100]
            if cycles % report_every == 0:
                elapsed = max(clock.now() - t0, 1e-9)
                lag = float(np.max(np.abs(goal - res.present)))
                status = FollowStatus(t, cycles, (cycles - 1) / elapsed, lag,
                                      _time_lag(history, res.present),
                                      sorted({c.joint for c in res.clamps if c.rule != "rate"}),
                                      dict(held() if held is not None else {}))
                if on_status is not None:
                    on_status(status)
            rate.sleep()
    except KeyboardInterrupt:
        pass  # Ctrl-C ends a follow: the follower holds below
    finally:
        with best_effort("holding the follower", log, "the follow is ending already (a fault "
                         "stopped the arm, or the link is gone)"):
            hold()
    elapsed = max(clock.now() - t0, 1e-9)
    status.ticks = cycles
    status.rate_hz = cycles / elapsed
    status.t = elapsed
    status.held = dict(held() if held is not None else {})
    return status


def _held_now(watch: HeldShortWatch, now: float, before: dict[str, str]) -> dict[str, str]:
    """Follower joints held short longer than the watch's limit; each new one is logged."""
    held = {watch.names[i]: watch.rule[i] for i, t in watch.since.items()
            if now - t >= watch.limit_s - 1e-9}
    for name, rule in held.items():
        if before.get(name) != rule:
            log.warning("follow: %s held short of the leader by %s for %.1f s or longer",
                        name, RULES.get(rule, rule), watch.limit_s)
    return held


def _time_lag(history: list[tuple[float, np.ndarray]], present: np.ndarray) -> float:
    """How long ago the leader was where the follower is now (s): the follow delay."""
    if not history:
        return 0.0
    t_now = history[-1][0]
    best, best_t = math.inf, t_now
    for t, q in reversed(history[-100:]):
        d = float(np.max(np.abs(q - present)))
        if d < best:
            best, best_t = d, t
    return t_now - best_t


# --------------------------------------------------------------------------- keyframes


def _label(core: MotionCore, kf: Keyframe) -> str:
    """A keyframe as the user wrote it, to name it first in a refusal: its index and what it
    asks for (``keyframe[3] (xyz (200.0, 0.0, -57.8) mm)``)."""
    if kf.kind == "pose":
        asked = f"pose {kf.pose!r}"
    elif kf.kind == "joints" and kf.joints is not None:
        asked = f"joints {core.checks.describe(kf.joints)}"
    elif kf.kind == "cartesian" and kf.xyz is not None:
        asked = f"xyz {format_mm(kf.xyz)}"
    elif kf.kind == "gripper":
        asked = f"gripper {kf.gripper:g}"
    else:
        return f"keyframe[{kf.index}]"
    return f"keyframe[{kf.index}] ({asked})"


def _keyframe_q(core: MotionCore, kf: Keyframe, seed: np.ndarray) -> np.ndarray:
    from armctl.kinematics.ik import IKTarget
    from armctl.kinematics.spatial import rpy_to_matrix

    where = f"keyframe[{kf.index}]"
    label = _label(core, kf)
    if kf.kind == "pose":
        named = core.cfg.poses or {}
        name = _given(kf.pose, where, "pose")
        if name not in named:
            raise ConfigError(f"no pose named {name!r} in the arm config (has: "
                              f"{', '.join(sorted(named)) or 'none'})", key=f"{where}.pose")
        q = np.asarray(named[name], dtype=float)
    elif kf.kind == "joints":
        q = _given(kf.joints, where, "joints")
        if q.size != core.dof:
            raise ConfigError(f"expected {core.dof} joint values", key=f"{where}.joints")
    else:
        T = np.eye(4)
        T[:3, 3] = _given(kf.xyz, where, "xyz")
        if kf.rpy is not None:
            T[:3, :3] = rpy_to_matrix(*kf.rpy)
        Tw = core.chain.base @ T
        target: IKTargetLike = Tw if kf.rpy is not None else (
            IKTarget(position=Tw[:3, 3], pitch=kf.pitch) if kf.pitch is not None else Tw[:3, 3])
        q = _named(label, lambda: core.solve(target, seed=seed))
    core.checks.soft(q, label)
    return q


def _given(value: _V | None, where: str, part: str) -> _V:
    """A part a keyframe of its kind has (``load_sequence`` always sets it); a keyframe built
    by hand without it is refused naming the part."""
    if value is None:
        raise ConfigError(f"this keyframe needs its {part}", key=f"{where}.{part}")
    return value


def _named(where: str, fn: Callable[[], _V]) -> _V:
    """Run ``fn``; a refusal it raises names the keyframe it is about first."""
    try:
        return fn()
    except ArmctlError as exc:
        if str(exc).startswith(where.split(" (")[0]) or not exc.args:
            raise
        exc.args = (f"{where}: {exc}", *exc.args[1:])
        raise


def _plan_runs(core: MotionCore, seq: KeyframeSequence, s: float, start: np.ndarray
               ) -> tuple[list[Step], np.ndarray]:
    """One pass of the sequence from joints ``start``: every keyframe resolved (IK
    included), every move planned and checked. Returns the steps and where they end."""
    from armctl.motion.cartesian import pose_step, pose_target

    steps: list[Step] = []
    at = np.clip(np.asarray(start, dtype=float), core.soft_lower, core.soft_upper)
    for run in group_keyframes(seq):
        kf = run[0]
        if blendable(kf):
            qs = []
            seed = at
            for k in run:
                seed = _keyframe_q(core, k, seed)
                core.checks.tool_target(core.base_pose_of(seed)[:3, 3], at, _label(core, k))
                qs.append(seed)
            knots = np.vstack([at, np.array(qs)])
            times = np.concatenate([[0.0], np.cumsum([k.time for k in run])])
            span = f"keyframes {run[0].index}..{run[-1].index}"
            traj = _named(f"keyframe[{run[0].index}]", partial(
                plan_keyframes, knots, times, core.v_max * s, core.a_max * s))
            ts = np.linspace(0, traj.duration, 100)

            def between(i: int, run: list[Keyframe] = run, traj: SplineTrajectory = traj,
                        ts: np.ndarray = ts
                        ) -> str:
                seg = min(int(np.searchsorted(traj.times, ts[i], side="right")), len(run))
                before = "the start" if seg <= 1 else f"keyframe[{run[seg - 2].index}]"
                return (f"t = {ts[i]:.2f} s of the spline through them, between {before} and "
                        f"keyframe[{run[seg - 1].index}]")

            core.checks.workspace(traj.sample(ts), span, between)
            note = (f" (slowed x{traj.scale:.2f} to stay within limits)"
                    if traj.scale > 1 else "")
            slowed = () if traj.bound is None else (core.limit_change(
                "keyframes_slowed", span, float(times[-1]), traj.duration, traj.bound, s),)
            steps.append(Step("joints", traj, note=f"{span}: spline through {len(run)} "
                              f"keyframes in {traj.duration:.2f} s{note}", changes=slowed))
            at = np.asarray(traj.end, dtype=float)
        elif tool_spline(kf):
            span = (f"keyframes {run[0].index}..{run[-1].index}" if len(run) > 1
                    else f"keyframe {kf.index}")
            step = _named(f"keyframe[{kf.index}]", partial(_spline_run, core, run, at, span, s))
            steps.append(step)
            at = np.asarray(step.trajectory.end, dtype=float)
        elif kf.kind in ("pose", "joints") or (kf.kind == "cartesian" and kf.path == "joint"):
            q = _keyframe_q(core, kf, at)
            step = _named(f"keyframe[{kf.index}]", partial(
                core.joint_step, q, start=at, speed=kf.speed or s, what=_label(core, kf),
                target_named=True, note=f"keyframe {kf.index}: joint move"))
            steps.append(step)
            at = np.asarray(step.trajectory.end, dtype=float)
        elif kf.kind == "cartesian":
            mm = np.round(np.asarray(kf.xyz, dtype=float) * 1000, 1).tolist()

            def line(kf: Keyframe = kf, mm: list[float] = mm, at: np.ndarray = at) -> Step:
                xyz = _given(kf.xyz, f"keyframe[{kf.index}]", "xyz")
                Tw, rotation, pitch, axis = pose_target(core, xyz, kf.rpy, pitch=kf.pitch,
                                                        axis=None, frame="base", start=at)
                return pose_step(core, Tw, rotation=rotation, pitch=pitch, axis=axis,
                                 path="line", speed=kf.speed or s, start=at,
                                 note=f"keyframe {kf.index}: straight line to {mm} mm")

            step = _named(_label(core, kf), line)
            steps.append(step)
            at = np.asarray(step.trajectory.end, dtype=float)
        elif kf.kind == "gripper":
            gstep = _named(_label(core, kf), partial(core.gripper.step, kf.gripper))
            gstep.note = f"keyframe {kf.index}: gripper {kf.gripper:.2f}"
            steps.append(gstep)
        else:
            steps.append(Step("wait", seconds=float(kf.time or 0.0),
                              note=f"keyframe {kf.index}: wait {kf.time:.2f} s"))
    return steps, at


def _spline_run(core: MotionCore, run: list[Keyframe], at: np.ndarray, span: str, s: float
                ) -> Step:
    """One tool spline through a run of ``path = "spline"`` keyframes (base frame)."""
    from armctl.motion.cartesian import spline_step

    kinds = {("rpy" if k.rpy is not None else "pitch" if k.pitch is not None else "none")
             for k in run}
    if len(kinds) > 1:
        raise ConfigError("the keyframes of one tool spline must all give rpy, all give pitch, "
                          "or neither", key=f"keyframe[{run[0].index}]")
    rpys = [k.rpy for k in run] if kinds == {"rpy"} else None
    pitch = [k.pitch for k in run] if kinds == {"pitch"} else None
    speed = min((k.speed for k in run if k.speed is not None), default=s)
    step = spline_step(core, [k.xyz for k in run], rpys, pitch=pitch, frame="base",
                       speed=speed, start=at)
    step.note = (f"{span}: tool spline through {len(run)} keyframe(s) in "
                 f"{step.trajectory.duration:.2f} s")
    return step


def plan_sequence(core: MotionCore, sequence: SequenceSource, *, speed: float | None = None
                  ) -> Plan:
    """Plan a whole keyframe sequence (path or KeyframeSequence) from the held goal:
    parsed, every keyframe solved and every move checked, before anything moves. A
    refusal names the keyframe. Repeats are planned from where the previous pass ends."""
    seq = sequence if isinstance(sequence, KeyframeSequence) else load_sequence(
        sequence, dof=core.dof, joint_types=core.types)
    s = core.speed(speed)
    first, end = _plan_runs(core, seq, s, core.start())
    steps = list(first)
    if seq.repeat > 1:
        again, end = _plan_runs(core, seq, s, end)  # every later pass starts where it ends
        steps += again * (seq.repeat - 1)
    return core.checks.checked(Plan(steps, end))


def run_sequence(core: MotionCore, sequence: SequenceSource, *, speed: float | None = None,
                 on_step: Callable[[str], None] | None = None) -> list[str]:
    """See :meth:`armctl.arm.Arm.run_sequence`. Every keyframe is resolved (IK
    included) and every move planned and checked before the arm moves."""
    plan = plan_sequence(core, sequence, speed=speed)
    log: list[str] = []

    def say(text: str) -> None:
        log.append(text)
        if on_step is not None:
            on_step(text)

    core.execute(plan, on_step=say)
    return log
