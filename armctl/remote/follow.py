"""Leader-follower where the follower is a served arm: the targets stream over the link.

The same steps as :func:`armctl.motion.teach_ops.follow`: a slow approach to the leader's
pose first (a move on the server), then one target per control period, mapped joint to
joint or through the follower's IK; the server's stream runs every target through the
follower's own safety chain, and holds it if this loop stops (watchdog).
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from armctl.clock import WallClock
from armctl.motion.teach_ops import FollowStatus, _time_lag, follow_target


def plan_follow_remote(follower: Any, leader: Any, *, duration: float | None = None,
                       approach_speed: float = 0.25, mapping: str = "auto"
                       ) -> tuple[Any, Callable[[np.ndarray], np.ndarray]]:
    """Check a session of ``follower`` (a RemoteArm) mirroring ``leader`` and plan its
    approach on the server (reads only): ``(approach plan, leader joints -> follower
    joints)``."""
    target, mapping_fn = follow_target(follower, leader, duration=duration, mapping=mapping)
    return follower.plan_move_joints(target, speed=approach_speed), mapping_fn


def follow_remote(follower: Any, leader: Any, *, duration: float | None = None,
                  stop: threading.Event | None = None, approach_speed: float = 0.25,
                  on_status: Callable[[FollowStatus], None] | None = None,
                  mapping: str = "auto") -> FollowStatus:
    """``follower`` (a RemoteArm) mirrors ``leader`` (an Arm or RemoteArm opened with
    torque off). Ends after ``duration`` s, when ``stop`` is set or on Ctrl-C; the
    follower then holds. Returns a FollowStatus (rate in Hz, lag in rad and s).

    The loop runs on the leader's clock when the leader is a local Arm (the clock its
    samples are read on: stepped in tests, so a session is the same whatever the load),
    on wall time when it is served too."""
    clock = getattr(leader, "clock", None) or WallClock()
    plan, mapping_fn = plan_follow_remote(follower, leader, duration=duration,
                                          approach_speed=approach_speed, mapping=mapping)
    follower.execute(plan)
    period = 1.0 / follower.rate_hz
    report_every = max(1, round(follower.rate_hz / 5))
    t0 = clock.now()
    next_t = t0
    ticks = 0
    status = FollowStatus(0.0, 0, 0.0, 0.0, 0.0)
    history: list[tuple[float, np.ndarray]] = []  # (t, wanted): for the time lag
    try:
        while True:
            t = clock.now() - t0
            if (duration is not None and t >= duration) or (stop is not None and stop.is_set()):
                break
            wanted = mapping_fn(leader.joints())
            res = follower.stream_goal(wanted)
            ticks += 1
            history.append((t, wanted))
            if len(history) > 200:
                del history[:100]
            if ticks % report_every == 0:
                lag = float(np.max(np.abs(wanted - res.present)))
                status = FollowStatus(t, ticks, (ticks - 1) / max(t, 1e-9), lag,
                                      _time_lag(history, res.present), [])
                if on_status is not None:
                    on_status(status)
            next_t += period
            now = clock.now()
            if next_t < now - period:
                next_t = now
            clock.sleep(max(0.0, next_t - now))
    except KeyboardInterrupt:
        pass
    finally:
        with contextlib.suppress(Exception):
            follower.stop()
    elapsed = max(clock.now() - t0, 1e-9)
    status.ticks = ticks
    status.rate_hz = ticks / elapsed
    status.t = elapsed
    return status
