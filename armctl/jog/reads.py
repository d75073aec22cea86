"""What the jog reads back from the arm, and when: the present joints and the servos' health.

The present joints are read on a schedule of their own (:attr:`PresentReads.hz` while the arm
moves; the screen's :data:`STATE_READ_HZ` while it stands still, since a read then costs the bus a
round trip the goal stream does not make). A read is due on the schedule, not one period after
the last read, so a tick's jitter never skips one (25 Hz on a 50 Hz loop reads every 2nd or 3rd
tick). Health takes several bus reads per servo: it waits for a tick without motion, up to
:data:`HEALTH_MAX_AGE`. All calls come from the loop thread.
"""

from __future__ import annotations

import math

import numpy as np

from armctl.jog.jogged_arm import JoggedArm, JointHealth

STATE_READ_HZ = 25.0  # present-position reads per second for the screen
HEALTH_READ_HZ = 1.0  # temperature / load / error reads (several bus reads each)
HEALTH_MAX_AGE = 3.0  # s: while jogging, health waits for an idle tick up to this long


class PresentReads:
    """The read schedule and its latest results: ``q`` (present joints, rad / m, chain order)
    and ``health`` (one :class:`JointHealth` per joint)."""

    def __init__(self, q0: np.ndarray, dof: int) -> None:
        # present-position reads per second while moving (a panel publishing faster raises it)
        self.hz = STATE_READ_HZ
        self.q = np.array(q0, dtype=float)
        self.health: tuple[JointHealth, ...] = tuple(JointHealth() for _ in range(dof))
        self._next_q = 0.0  # s on the controller's clock
        self._next_health = 0.0
        self._last_health = -math.inf

    def tick(self, jogged: JoggedArm, now: float, *, moving: bool, period: float) -> None:
        """The reads due at ``now`` (s); ``period``: the loop's (s), half of it is early enough."""
        hz = self.hz if moving else min(self.hz, STATE_READ_HZ)
        if now >= self._next_q - 0.5 * period:
            self._next_q = max(self._next_q, now) + 1.0 / hz
            self.q = np.asarray(jogged.read_joints(), dtype=float)
        if now >= self._next_health and (not moving or now - self._last_health > HEALTH_MAX_AGE):
            self._next_health = now + 1.0 / HEALTH_READ_HZ
            self._last_health = now
            self.health = tuple(jogged.read_health())

    def read_now(self, jogged: JoggedArm) -> np.ndarray:
        """Read the present joints at once (off the schedule: after a stop, torque, resume)."""
        self.q = np.asarray(jogged.read_joints(), dtype=float)
        return self.q.copy()
