"""The jog's status figures: the status line (a code and words), the last refusal, and the
counters the screen and the benchmarks read (goals sent, key-to-goal latencies, ticks)."""

from __future__ import annotations

from collections import deque

from armctl.clock import Clock
from armctl.jog.state import Refusal

LATENCY_WINDOW = 4096  # key-to-goal latencies kept


class JogStatus:
    """Status and counters of one jog controller (loop thread only; times on ``clock``, s)."""

    def __init__(self, clock: Clock) -> None:
        self.clock = clock
        self.code = "OK"
        self.message = ""
        self.last_refusal: Refusal | None = None
        self.goals_sent = 0
        self.latencies: deque[float] = deque(maxlen=LATENCY_WINDOW)  # key event -> goal sent, s
        self.ticks = 0
        self._waiting: float | None = None  # when the key event whose goal is not sent came

    def set(self, code: str, message: str) -> None:
        self.code = code
        self.message = message

    def refuse(self, code: str, message: str) -> None:
        """A refusal now: the status says it, :attr:`last_refusal` keeps it."""
        self.refusal(Refusal(code, message, self.clock.now()))

    def refusal(self, r: Refusal) -> None:
        self.last_refusal = r
        self.set(r.code, r.message)

    def awaiting(self, t: float | None) -> None:
        """A key event at ``t`` started a motion (its latency runs until the next goal);
        None: that motion ended unserved."""
        self._waiting = t

    def sent(self) -> None:
        """One goal went to the arm: count it, and the latency of the event it serves."""
        self.goals_sent += 1
        if self._waiting is not None:
            self.latencies.append(self.clock.now() - self._waiting)
            self._waiting = None
