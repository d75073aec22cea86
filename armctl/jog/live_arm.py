"""The :class:`~armctl.jog.jogged_arm.JoggedArm` interface on a real (or simulated) :class:`Arm`.

Goals go through :meth:`Arm.stream_goal` — one control cycle each: the Arm's own soft-limit
clamp, rate limiter, step limit and workspace check, one goal packet, one present-position
read. The jog controller already keeps its goals inside those limits; the Arm's checks are the
second, independent line of defence. Every call comes from the jog loop thread.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

import numpy as np

from armctl.jog.jogged_arm import SIMULATED_LABEL, JointHealth

if TYPE_CHECKING:  # pragma: no cover
    from armctl.armlike import ArmLike
    from armctl.motion.executor import TickResult

SETTLE_TOLERANCE = 1e-5  # rad: the Arm's filtered goal counts as arrived within this


class LiveArm:
    """Drive ``arm`` from the jog loop (see module doc). ``label``: what the header calls the
    arm (default: SIMULATED for the simulator, else the port)."""

    def __init__(self, arm: ArmLike, label: str | None = None) -> None:
        self.arm = arm
        self.label = label or (SIMULATED_LABEL if arm.simulated else str(arm.port))
        self._present: np.ndarray | None = None
        self._wanted: np.ndarray | None = None  # last goal the controller asked for
        self.last_tick: TickResult | None = None  # the Arm's TickResult of the last stream cycle

    def read_joints(self) -> np.ndarray:
        if self._present is not None:  # the last stream cycle just read it
            q, self._present = self._present, None
            return q
        return np.asarray(self.arm.joints(), dtype=float)

    def send_goal(self, q: np.ndarray) -> None:
        self._wanted = np.array(q, dtype=float)
        self._stream()

    def idle(self) -> None:
        """A tick without a new goal: keep streaming until the Arm's rate limiter has
        arrived at the last goal (its acceleration limit may trail the jog by a few ticks)."""
        if self._wanted is None:
            return
        before = self.last_tick
        if before is not None and np.max(np.abs(before.goal - self._wanted)) <= SETTLE_TOLERANCE:
            self._wanted = None
            return
        self._stream()
        after = self.last_tick
        if before is not None and after is not None and np.array_equal(after.goal, before.goal):
            self._wanted = None  # no progress (the Arm clamped it): nothing more to stream

    def _stream(self) -> None:
        assert self._wanted is not None
        tick = self.arm.stream_goal(self._wanted)
        self.last_tick = tick
        self._present = np.asarray(tick.present, dtype=float)

    def stop(self) -> None:
        self._wanted = None
        self._present = None
        self.arm.stop()

    def set_torque(self, on: bool) -> None:
        self._wanted = None
        self._present = None
        # off only after the user confirmed on screen that the arm may drop: that is the force
        self.arm.torque(on, force=True)

    def set_gripper(self, fraction: float) -> None:
        self.arm.gripper(float(fraction), wait=False)

    def read_health(self) -> list[JointHealth]:
        st = self.arm.state()
        out = []
        for name in self.arm.names:
            out.append(JointHealth(st.temperatures.get(name), st.loads.get(name),
                                   st.errors.get(name)))
        return out

    def run_exit_policy(self, abort: threading.Event) -> str:
        self._wanted = None
        return str(self.arm.run_exit_policy(abort))
