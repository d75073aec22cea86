"""What holds the jog until the user acts: a latched stop, torque off, a tripped key.

A stop (STOP, the Arm's safety stop, a bus fault, a joint held back) latches until ``r``; with
torque off nothing moves until it is on again. The key whose motion tripped a safety stop is
remembered while it stays held (autorepeats no more than ``command_timeout`` apart): holding it
on after ``r`` must not push into the obstacle again, only a fresh press of it moves.
"""

from __future__ import annotations

MotionKey = tuple[str, int, int, bool]  # (space "cart"|"joint"|"aim", axis or joint, sign, coarse)

TORQUE_OFF = ("TORQUE_OFF", "torque is off: press ! to turn it on")


class SafetyLatch:
    """The latched stop (``stopped``, ``reason``: a status code and words), ``torque_on`` and the
    tripped key of one jog controller (loop thread only)."""

    def __init__(self, command_timeout: float) -> None:
        self.command_timeout = command_timeout  # s, the deadman's
        self.stopped = False
        self.reason = ("STOPPED", "")
        self.torque_on = True
        self._tripped: tuple[MotionKey, float] | None = None  # (key, time of its last event)

    def latch(self, code: str, message: str) -> tuple[str, str]:
        """Stop until resumed; returns the reason (the status to show)."""
        self.stopped = True
        self.reason = (code, message)
        return self.reason

    def blocked(self) -> tuple[str, str] | None:
        """Why motion is refused now (a status code and words), or None."""
        if self.stopped:
            return self.reason
        if not self.torque_on:
            return TORQUE_OFF
        return None

    def trip(self, key: MotionKey, last_event: float) -> None:
        """The motion of ``key`` (last event at ``last_event``, s) pushed into what stopped us."""
        self._tripped = (key, last_event)

    def still_held(self, key: MotionKey, t: float) -> bool:
        """Whether an event of ``key`` at ``t`` is the tripped key, still held: then it is
        ignored, before and after `r`, until the key is released and pressed again."""
        if self._tripped is None:
            return False
        tripped_key, last = self._tripped
        if key != tripped_key or t - last > self.command_timeout:
            self._tripped = None  # another key, or released and pressed again: a new motion
            return False
        self._tripped = (key, t)
        return True
