"""Teach and replay on a live arm: record by hand, play back, follow a leader, run keyframes.

The file formats live in :mod:`armctl.teach`; this module drives the Arm with them. Each
function is reached through the Arm method of the same name.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armctl.errors import ConfigError, MotionRefusedError
from armctl.kinematics.trajectory import plan_keyframes
from armctl.motion.executor import MotionStats
from armctl.motion.playback import plan_playback
from armctl.teach import (
    KeyframeSequence,
    Recording,
    RecordingWriter,
    blendable,
    group_keyframes,
    load_recording,
    load_sequence,
)

if TYPE_CHECKING:  # pragma: no cover
    from armctl.arm import Arm


def _gripper_fraction(arm: Arm) -> float | None:
    g = arm.cfg.gripper
    if g is None or arm.driver.gripper_entry is None:
        return None
    q = arm.driver.read_gripper()
    span = g.open - g.closed
    return None if q is None or span == 0 else float((q - g.closed) / span)


# --------------------------------------------------------------------------- record


def record(arm: Arm, path: str | Path, *, rate_hz: float = 50.0, duration: float | None = None,
           stop: threading.Event | None = None,
           on_sample: Callable[[int, float, np.ndarray], None] | None = None) -> Recording:
    """See :meth:`armctl.arm.Arm.record`."""
    from armctl.kinematics.spatial import pose_to_xyz_rpy

    if not 1.0 <= rate_hz <= 1000.0:
        raise ConfigError(f"record rate must be 1..1000 Hz, got {rate_hz}", key="rate_hz")
    arm.stop()
    with arm._lock:
        arm.driver.torque(False)
    arm._torque_on = False
    dt = 1.0 / rate_hz
    writer = RecordingWriter(path, arm=arm.cfg.name, joints=arm.names, joint_types=arm.types,
                             rate_hz=rate_hz)
    t0 = arm.clock.now()
    next_t = t0
    k = 0
    try:
        while True:
            t = arm.clock.now() - t0
            if duration is not None and t > duration + 1e-9:
                break
            if stop is not None and stop.is_set():
                break
            with arm._lock:
                q = arm.driver.read_q()
                grip = _gripper_fraction(arm)
            xyz, rpy = pose_to_xyz_rpy(arm._base_pose_of(q))
            writer.add(t, q, xyz=xyz, rpy=rpy, gripper=grip)
            if on_sample is not None:
                on_sample(k, t, q)
            k += 1
            next_t += dt
            now = arm.clock.now()
            arm.clock.sleep(max(0.0, next_t - now))
    except KeyboardInterrupt:
        pass  # Ctrl-C ends a recording; what was recorded is already on disk
    finally:
        writer.close()
    arm.executor.goal = None  # the arm moved by hand: the next move starts from present
    return load_recording(path)


# --------------------------------------------------------------------------- play


def play(arm: Arm, recording: Any, *, speed: float = 1.0, on_limit: str = "slow",
         approach_speed: float = 0.25) -> MotionStats:
    """See :meth:`armctl.arm.Arm.play`."""
    rec = recording if isinstance(recording, Recording) else load_recording(recording)
    if on_limit not in ("refuse", "slow"):
        raise ConfigError(f"on_limit must be 'refuse' or 'slow', got {on_limit!r}",
                          key="on_limit")
    if tuple(rec.joint_names) != arm.names:
        raise ConfigError(f"recording is for joints {list(rec.joint_names)}, this arm has "
                          f"{list(arm.names)}", path=str(rec.path or ""))
    if len(rec) < 2:
        raise ConfigError("recording has fewer than 2 samples", path=str(rec.path or ""))
    # Fit the hand-made samples (jitter, tick noise, lost samples) and time the fitted
    # curve under the limits: all of it before anything moves.
    plan = plan_playback(rec.t, rec.q, arm.names, arm.v_max, arm.a_max, arm.soft_lower,
                         arm.soft_upper, speed=speed, joint_types=arm.types)
    if plan.slowdown > 1.0 and on_limit == "refuse":
        raise MotionRefusedError(f"{plan.message}: refused before moving (play it at speed "
                                 f"{speed / plan.slowdown:.2f} or with on_limit='slow')")
    arm._require_torque()
    arm.move_joints(plan.trajectory.start, speed=approach_speed)
    times = (rec.t - rec.t[0]) * plan.trajectory.time_scale
    stats = arm.executor.run(plan.trajectory, each_tick=_gripper_track(arm, rec, times))
    if plan.slowdown > 1.0:
        stats.warnings.append(plan.message)
    return stats


def _gripper_track(arm: Arm, rec: Recording, times: np.ndarray
                   ) -> Callable[[float], None] | None:
    """Per-tick gripper goals replaying the recorded opening, at most the gripper's
    max velocity per tick (None when there is nothing to replay)."""
    g = arm.cfg.gripper
    if rec.gripper is None or g is None or arm.driver.gripper_entry is None:
        return None
    ok = ~np.isnan(rec.gripper)
    if ok.sum() < 2:
        return None
    t_ok, frac = times[ok], np.clip(rec.gripper[ok], 0.0, 1.0)
    lo, hi = sorted((g.closed, g.open))
    step = g.max_velocity * arm.executor.dt
    last = {"q": arm.driver.read_gripper()}

    def each_tick(t: float) -> None:
        want = g.closed + (g.open - g.closed) * float(np.interp(t, t_ok, frac))
        q = float(np.clip(last["q"] + np.clip(want - last["q"], -step, step), lo, hi))
        arm.driver.write_gripper(q)
        last["q"] = q

    return each_tick


# --------------------------------------------------------------------------- follow


@dataclass
class FollowStatus:
    """Live numbers of a leader-follower session (rate in Hz, lag in s and rad)."""

    t: float
    ticks: int
    rate_hz: float
    lag_rad: float
    lag_s: float
    clamped: list[str] = field(default_factory=list)


MAPPINGS = ("auto", "joints", "pose")


def same_kinematics(a: Arm, b: Arm, samples: int = 5, tol: float = 1e-3) -> bool:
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


def joint_map(leader: Arm, follower: Arm, mapping: str = "auto"
              ) -> Callable[[np.ndarray], np.ndarray]:
    """Leader joints -> follower joints.

    ``"joints"``: joint to joint (by name when both have the same names, else by order);
    ``"pose"``: the leader's tool pose through the follower's IK (full pose on 6+ DOF
    followers, position + approach pitch on smaller ones, position only as a fallback;
    an unreachable pose keeps the last good goal); ``"auto"``: joints when both arms have
    the same kinematics (a leader and follower of one design), else pose.
    """
    if mapping not in MAPPINGS:
        raise ConfigError(f"mapping must be one of {MAPPINGS}, got {mapping!r}", key="mapping")
    if mapping == "auto":
        mapping = "joints" if same_kinematics(leader, follower) else "pose"
    if mapping == "joints":
        if leader.dof != follower.dof:
            raise ConfigError(f"joint-to-joint mapping needs the same number of joints "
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
            targets: list[Any] = [T, T[:3, 3]]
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


def follow(arm: Arm, leader: Arm, *, duration: float | None = None,
           stop: threading.Event | None = None, approach_speed: float = 0.25,
           on_status: Callable[[FollowStatus], None] | None = None,
           mapping: str = "auto") -> FollowStatus:
    """The follower ``arm`` mirrors the hand-moved ``leader`` live.

    ``mapping`` (see :func:`joint_map`): joint to joint for two arms of one design, else
    through the leader's fk and the follower's IK. First a slow approach to the
    leader's pose (no jump), then one goal per control tick through the follower's soft
    limits, rate and step limits.
    ``on_status`` gets a :class:`FollowStatus` about 5 times a second. Ends after
    ``duration`` s, when ``stop`` is set, or on Ctrl-C (the follower holds).
    """
    if leader is arm:
        raise ConfigError("an arm cannot follow itself")
    if leader.torque_enabled:
        raise MotionRefusedError(
            "the leader arm has torque on: a leader is moved by hand, open it with "
            "Arm.open(..., torque=False) (turning torque off here could drop it)")
    mapping_fn = joint_map(leader, arm, mapping)
    arm._require_torque()
    target = np.clip(mapping_fn(leader.joints()), arm.soft_lower, arm.soft_upper)
    arm.move_joints(target, speed=approach_speed)
    ex = arm.executor
    ex.sync(ex.goal)
    dt = ex.dt
    t0 = arm.clock.now()
    next_t = t0
    ticks = 0
    status = FollowStatus(0.0, 0, 0.0, 0.0, 0.0)
    report_every = max(1, round(ex.rate_hz / 5))
    history: list[tuple[float, np.ndarray]] = []
    try:
        while True:
            t = arm.clock.now() - t0
            if (duration is not None and t >= duration) or (stop is not None and stop.is_set()):
                break
            wanted = mapping_fn(leader.joints())
            res = ex.tick(wanted, brake=True)
            ticks += 1
            history.append((t, wanted))
            if len(history) > 200:
                del history[:100]
            if ticks % report_every == 0:
                elapsed = max(arm.clock.now() - t0, 1e-9)
                lag = float(np.max(np.abs(wanted - res.present)))
                status = FollowStatus(t, ticks, (ticks - 1) / elapsed, lag,
                                      _time_lag(history, res.present),
                                      sorted({c.joint for c in res.clamps if c.rule != "rate"}))
                if on_status is not None:
                    on_status(status)
            next_t += dt
            now = arm.clock.now()
            if next_t < now - dt:
                next_t = now
            arm.clock.sleep(max(0.0, next_t - now))
    except KeyboardInterrupt:
        pass
    finally:
        with contextlib.suppress(Exception):
            ex.hold()
    elapsed = max(arm.clock.now() - t0, 1e-9)
    status.ticks = ticks
    status.rate_hz = ticks / elapsed
    status.t = elapsed
    return status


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


def _keyframe_q(arm: Arm, kf: Any, seed: np.ndarray) -> np.ndarray:
    from armctl.kinematics.ik import IKTarget
    from armctl.kinematics.spatial import rpy_to_matrix

    where = f"keyframe[{kf.index}]"
    if kf.kind == "pose":
        poses = arm.cfg.poses or {}
        if kf.pose not in poses:
            raise ConfigError(f"no pose named {kf.pose!r} in the arm config (has: "
                              f"{', '.join(sorted(poses)) or 'none'})", key=f"{where}.pose")
        q = np.asarray(poses[kf.pose], dtype=float)
    elif kf.kind == "joints":
        if kf.joints.size != arm.dof:
            raise ConfigError(f"expected {arm.dof} joint values", key=f"{where}.joints")
        q = kf.joints
    else:
        T = np.eye(4)
        T[:3, 3] = kf.xyz
        if kf.rpy is not None:
            T[:3, :3] = rpy_to_matrix(*kf.rpy)
        Tw = arm.chain.base @ T
        target: Any = Tw if kf.rpy is not None else (
            IKTarget(position=Tw[:3, 3], pitch=kf.pitch) if kf.pitch is not None else Tw[:3, 3])
        q = arm.solve(target, seed=seed)
    arm.executor.soft.check(q, where)
    return q


def run_sequence(arm: Arm, sequence: Any, *, speed: float | None = None,
                 on_step: Callable[[str], None] | None = None) -> list[str]:
    """See :meth:`armctl.arm.Arm.run_sequence`. Every keyframe is resolved (IK
    included) and checked before the arm moves; then runs are executed in order."""
    seq = sequence if isinstance(sequence, KeyframeSequence) else load_sequence(
        sequence, dof=arm.dof, joint_types=arm.types)
    arm._require_torque()
    s = arm._speed(speed)
    # Resolve everything first: a bad keyframe refuses the whole sequence before moving.
    plan: list[tuple[str, Any]] = []
    seed = arm._start()
    for run in group_keyframes(seq):
        kf = run[0]
        if blendable(kf):
            qs = []
            for k in run:
                seed = _keyframe_q(arm, k, seed)
                qs.append(seed)
            plan.append(("spline", (run, np.array(qs))))
        elif kf.kind in ("pose", "joints") or (kf.kind == "cartesian" and kf.path == "joint"):
            seed = _keyframe_q(arm, kf, seed)
            plan.append(("joint", (kf, seed)))
        elif kf.kind == "cartesian":
            plan.append(("line", kf))
        else:
            plan.append((kf.kind, kf))
    log: list[str] = []

    def say(text: str) -> None:
        log.append(text)
        if on_step is not None:
            on_step(text)

    for _ in range(seq.repeat):
        for kind, item in plan:
            if kind == "spline":
                run, qs = item
                start = arm._start()
                knots = np.vstack([start, qs])
                times = np.concatenate([[0.0], np.cumsum([k.time for k in run])])
                traj = plan_keyframes(knots, times, arm.v_max * s, arm.a_max * s)
                arm._check_workspace(traj.sample(np.linspace(0, traj.duration, 100)),
                                     f"keyframes {run[0].index}..{run[-1].index}")
                arm.executor.run(traj)
                note = (f" (slowed x{traj.scale:.2f} to stay within limits)"
                        if traj.scale > 1 else "")
                say(f"keyframes {run[0].index}..{run[-1].index}: spline through {len(run)} "
                    f"keyframes in {traj.duration:.2f} s{note}")
            elif kind == "joint":
                kf, q = item
                arm.move_joints(q, speed=kf.speed or s)
                say(f"keyframe {kf.index}: joint move")
            elif kind == "line":
                kf = item
                arm.move_to(kf.xyz, rpy=kf.rpy, pitch=kf.pitch, path="line", speed=kf.speed or s)
                mm = np.round(kf.xyz * 1000, 1).tolist()
                say(f"keyframe {kf.index}: straight line to {mm} mm")
            elif kind == "gripper":
                arm.gripper(item.gripper)
                say(f"keyframe {item.index}: gripper {item.gripper:.2f}")
            else:
                arm.clock.sleep(item.time or 0.0)
                say(f"keyframe {item.index}: wait {item.time:.2f} s")
    return log
