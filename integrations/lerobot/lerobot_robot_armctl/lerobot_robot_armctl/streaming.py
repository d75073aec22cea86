"""armctl's control loop on its own thread: LeRobot's loop only sets the target.

LeRobot calls ``send_action`` at its own frame rate (30 fps by default) and may stall on
cameras or dataset writes. Streaming one armctl control cycle per call made the follower lag
(measured with a prototype: 12 deg behind a 20 deg target). Here :class:`ArmStreamer` runs
:meth:`armctl.arm.Arm.stream_goal` at the arm's ``safety.control_rate_hz`` on a thread of its
own, toward the latest target, so every goal still passes armctl's soft limits, rate and
step limits and workspace checks, and LeRobot's calls never touch the bus. The gripper goes
with the joints in the same cycle (``stream_goal(q, gripper=...)``): the Arm's own gripper
axis, at no more than the gripper's ``max_velocity``.

A fault (a servo error, a lost link, the following-error stop) ends the loop with the arm
holding; the next :meth:`set_target` or :meth:`latest` raises it.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armctl import Rate
from armctl.errors import best_effort

log = logging.getLogger("lerobot_robot_armctl")


@dataclass
class LoopStats:
    """How well the loop kept its rate (periods in s, measured on the arm's clock)."""

    ticks: int = 0
    overruns: int = 0  # cycles that ended after their tick (armctl.Rate's count)
    started: float | None = None
    last: float | None = None
    periods: list[float] = field(default_factory=list)

    @property
    def rate_hz(self) -> float:
        if self.started is None or self.last is None or self.ticks < 2:
            return 0.0
        return (self.ticks - 1) / max(self.last - self.started, 1e-9)

    def percentile_ms(self, p: float) -> float:
        return float(np.percentile(self.periods, p) * 1e3) if self.periods else 0.0


@dataclass
class Snapshot:
    """The latest cycle: present and goal joints (SI), gripper present (SI), arm time."""

    present: np.ndarray
    goal: np.ndarray
    gripper: float | None
    time: float
    clamped: tuple[str, ...] = ()
    refused: str | None = None


class ArmStreamer:
    """Streams the latest target to ``arm`` at its control rate (see the module docstring)."""

    def __init__(self, arm: Any) -> None:
        self.arm = arm
        self.dt = 1.0 / float(arm.cfg.safety.control_rate_hz)
        self.stats = LoopStats()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        q = np.asarray(arm.joints(), dtype=float)
        grip = arm.read_gripper()
        self._target = q.copy()
        self._grip_target = grip
        self._snapshot = Snapshot(q.copy(), q.copy(), grip, arm.clock.now())

    # -- the caller's side
    def set_target(self, q: np.ndarray, gripper: float | None = None) -> None:
        """The joints (SI, chain order) and gripper (SI) to move toward; returns at once."""
        self._raise_error()
        with self._lock:
            self._target = np.asarray(q, dtype=float).copy()
            if gripper is not None:
                self._grip_target = float(gripper)

    @property
    def gripper_target(self) -> float | None:
        return self._grip_target

    def latest(self) -> Snapshot:
        self._raise_error()
        with self._lock:
            return self._snapshot

    def _raise_error(self) -> None:
        if self.error is not None:
            raise self.error

    # -- the loop
    def step(self) -> Snapshot:
        """One control cycle toward the target (the thread calls it; tests may too)."""
        with self._lock:
            target = self._target.copy()
            grip_target = self._grip_target
        # the gripper rides in the same control cycle, through the Arm's own loop
        result = self.arm.stream_goal(target, gripper=grip_target)
        grip = result.gripper if result.gripper is not None else self._snapshot.gripper
        now = self.arm.clock.now()
        snap = Snapshot(np.asarray(result.present, dtype=float).copy(),
                        np.asarray(result.goal, dtype=float).copy(), grip, now,
                        tuple(c.joint for c in result.clamps), result.refused)
        with self._lock:
            self._snapshot = snap
        s = self.stats
        if s.last is not None:
            s.periods.append(now - s.last)
            if len(s.periods) > 20_000:
                del s.periods[:10_000]
        s.started = now if s.started is None else s.started
        s.last = now
        s.ticks += 1
        return snap

    def _run(self) -> None:
        rate = Rate(1.0 / self.dt, self.arm.clock)
        while not self._stop.is_set():
            try:
                self.step()
            except BaseException as exc:  # the arm holds already; the caller learns why
                self.error = exc
                with best_effort("stopping the arm", log, "the error that ended the "
                                 "loop is raised at the next call"):
                    self.arm.stop()
                return
            rate.sleep()  # a stall drops ticks, never bursts goals
            self.stats.overruns = rate.overruns

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="armctl-lerobot-stream",
                                            daemon=True)
            self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """End the loop (the arm keeps holding its last goal)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def wait_ticks(self, n: int, timeout: float = 5.0) -> None:
        """Block until ``n`` more cycles ran (for callers that need a fresh reading)."""
        goal = self.stats.ticks + n
        end = time.monotonic() + timeout
        while self.stats.ticks < goal and self.error is None and time.monotonic() < end:
            time.sleep(self.dt / 4)
