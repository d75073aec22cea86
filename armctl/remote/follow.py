"""Leader-follower where the follower is a served arm: the targets stream over the link.

The same steps as :func:`armctl.motion.teach_ops.follow`: a slow approach to the leader's
pose first (a move on the server), then one target per control period, mapped joint to
joint or through the follower's IK; the server's stream runs every target through the
follower's own safety chain, and holds it if this loop stops (watchdog). The loop is the
one leader-follower loop, :func:`armctl.motion.teach_ops.follow_loop`, whose "send one
goal" here is the follower's ``stream_goal`` over the link.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from armctl.clock import WallClock
from armctl.motion.teach_ops import FollowStatus, follow_loop, follow_target

if TYPE_CHECKING:  # pragma: no cover
    from armctl.armlike import ArmLike
    from armctl.remote.client import RemoteArm, RemotePlan


def plan_follow_remote(follower: RemoteArm, leader: ArmLike, *, duration: float | None = None,
                       approach_speed: float = 0.25, mapping: str = "auto"
                       ) -> tuple[RemotePlan, Callable[[np.ndarray], np.ndarray]]:
    """Check a session of ``follower`` (a RemoteArm) mirroring ``leader`` and plan its
    approach on the server (reads only): ``(approach plan, leader joints -> follower
    joints)``."""
    target, mapping_fn = follow_target(follower, leader, duration=duration, mapping=mapping)
    return follower.plan_move_joints(target, speed=approach_speed), mapping_fn


def follow_remote(follower: RemoteArm, leader: ArmLike, *, duration: float | None = None,
                  stop: threading.Event | None = None, approach_speed: float = 0.25,
                  on_status: Callable[[FollowStatus], None] | None = None,
                  mapping: str = "auto") -> FollowStatus:
    """``follower`` (a RemoteArm) mirrors ``leader`` (an Arm or RemoteArm opened with
    torque off). Ends after ``duration`` s, when ``stop`` is set or on Ctrl-C; the
    follower then holds. Returns a FollowStatus (rate in Hz, lag in rad and s).

    The loop runs on the leader's clock when the leader is a local Arm (the clock its
    samples are read on: stepped in tests, so a session is the same whatever the load),
    on wall time when it is served too (a RemoteArm has no clock of its own)."""
    clock = getattr(leader, "clock", None) or WallClock()
    plan, mapping_fn = plan_follow_remote(follower, leader, duration=duration,
                                          approach_speed=approach_speed, mapping=mapping)
    follower.execute(plan)
    return follow_loop(lambda: mapping_fn(leader.joints()), follower.stream_goal,
                       follower.stop, rate_hz=follower.rate_hz, clock=clock,
                       duration=duration, stop=stop, on_status=on_status)
