"""The gripper as one more axis of the control loop.

The :class:`~armctl.motion.executor.Executor` advances this axis in every control cycle
it runs (a joint move, a stream tick, or a gripper-only cycle when nothing else runs), so
the gripper gets what the joints get: its goal is written and its present read back each
cycle, a servo fault or a lost link stops everything and raises, and the health reads
cover its servo.

Following error, the gripper's way: closing on an object is what a gripper is for, so a
gripper that cannot follow is not a fault. Its goal never runs more than
``following_error`` ahead of where the fingers are: on an object it stops there,
squeezing with that bounded offset, and the motion ends when its plan has; its result
(:class:`GripperResult`) says so (``held == "object"``). Units: the gripper joint's SI
unit (rad, or m if prismatic).
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, cast

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from armctl.config_types import GripperConfig
    from armctl.kinematics.trajectory import Trajectory
    from armctl.motion.driver import ServoDriver


class GripperResult(float):
    """Where a gripper motion ended: its last goal (SI; a float, as it always was), and how.

    ``target`` (SI): where it was sent; ``present`` (SI, None if unread): where the fingers
    are; ``final_error``: ``|target - present|`` (None if unread); ``held``: ``"object"``
    when its goal stopped short of the target (the fingers closed on something), else
    ``""``; ``settled``: the goal reached the target.
    """

    target: float
    present: float | None
    final_error: float | None
    held: str
    settled: bool

    def __new__(cls, goal: float, target: float, present: float | None) -> GripperResult:
        out = super().__new__(cls, goal)
        out.target = float(target)
        out.present = None if present is None else float(present)
        out.final_error = None if present is None else abs(float(target) - float(present))
        out.settled = abs(float(goal) - float(target)) <= 1e-6
        out.held = "" if out.settled else "object"
        return out

    def __reduce__(self) -> tuple:
        return (GripperResult, (float(self), self.target, self.present))


class GripperAxis:
    """One gripper servo driven cycle by cycle (see module doc).

    ``aim(traj, t0)`` starts a planned motion (a 1-D trajectory started at clock time
    ``t0``); ``track(q)`` sets the next goal directly (a replay), at most
    ``max_velocity`` per second; ``cancel()`` ends the motion where it is.
    """

    def __init__(self, driver: ServoDriver, gripper: GripperConfig, dt: float,
                 following_error: float) -> None:
        self.driver = driver
        self.name = str(gripper.name)
        # made for an arm whose gripper has a servo, so the span is set
        self.lower, self.upper = sorted(cast("tuple[float, float]", driver.gripper_span))
        self.max_step = float(gripper.max_velocity) * dt
        self.following_error = float(following_error)
        self.goal: float | None = None  # last goal written (SI)
        self.present: float | None = None  # last present read (SI)
        self.result: GripperResult | None = None  # where the last motion ended (SI)
        self._traj: Trajectory | None = None
        self._t0 = 0.0
        self._tracked: float | None = None
        self._done = threading.Event()
        self._done.set()

    @property
    def active(self) -> bool:
        """Whether a gripper motion is under way (planned or tracked)."""
        return not self._done.is_set()

    def aim(self, traj: Trajectory, t0: float) -> None:
        """Follow the 1-D trajectory ``traj`` from clock time ``t0``."""
        self._traj, self._t0, self._tracked = traj, float(t0), None
        self.result = None
        self._done.clear()

    def track(self, q: float) -> None:
        """Head for ``q`` now (rate-limited per cycle); the motion stays open until
        :meth:`finish` (a replay sets one goal per cycle)."""
        self._traj, self._tracked = None, float(q)
        self._done.clear()

    def finish(self) -> None:
        """End the motion where its goal is (a replay's last sample was sent)."""
        self._end()
        self._traj = self._tracked = None
        self._done.set()

    def _end(self) -> None:
        """``result`` := the goal now, with how it ended (see :class:`GripperResult`)."""
        if self.goal is None:
            self.result = None
            return
        if self._traj is not None:
            target = float(self._traj.end[0])
        else:
            target = self.goal if self._tracked is None else self._tracked
        self.result = GripperResult(self.goal, target, self.present)


    def forget(self) -> None:
        """After a stop: end any motion and rebuild from the present read next cycle."""
        self.finish()
        self.goal = self.present = None

    def wait(self, timeout: float | None = None) -> bool:
        return self._done.wait(timeout)

    def next_goal(self, now: float) -> float | None:
        """The goal to write this cycle (None: nothing to do)."""
        if not self.active:
            return None
        if self.goal is None:
            self.goal = self.present = self.driver.read_gripper()
        assert self.goal is not None
        if self._traj is not None:
            t = now - self._t0
            want = float(self._traj.sample(min(t, self._traj.duration))[0])
        else:
            assert self._tracked is not None
            want = self._tracked
            want = self.goal + float(np.clip(want - self.goal, -self.max_step, self.max_step))
        if self.present is not None:  # never run ahead of the fingers (an object in them)
            want = float(np.clip(want, self.present - self.following_error,
                                 self.present + self.following_error))
        return float(np.clip(want, self.lower, self.upper))

    def wrote(self, goal: float, present: float | None, now: float) -> None:
        """Record one cycle: ``goal`` written, ``present`` read (None: no answer)."""
        self.goal = goal
        if present is not None:
            self.present = present
        if self._traj is not None and now - self._t0 >= self._traj.duration:
            self._end()
            self._traj = None
            self._done.set()
