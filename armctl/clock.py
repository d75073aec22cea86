"""The one clock interface shared by the simulator, the control loop and the jog.

A clock has ``now()`` (seconds as a float, from an arbitrary start) and ``sleep(dt)``
(wait ``dt`` seconds of that clock's time). Three kinds:

* :class:`WallClock`: real time (monotonic) for real hardware.
* :class:`RealTimeClock`: real time scaled by ``speed`` (the simulator run faster or slower).
* :class:`SimClock`: stepped; ``now()`` only changes when ``advance(dt)`` (or ``sleep``) is
  called, so tests are deterministic and never depend on the machine's speed.

``stepped`` tells which kind a clock is (a stepped clock must be advanced by someone).

:class:`Rate` is the one fixed-rate loop pacing of armctl (the executor, recording, following,
the jog, the LeRobot stream and the remote loops): it owns the schedule, the overrun policy and
the clock it waits on, so a loop runs stepped in tests as it runs in real time.
This module imports only armctl's errors: it sits below every layer that keeps time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Protocol, runtime_checkable

from armctl.errors import ArgumentError


@runtime_checkable
class Clock(Protocol):
    """What every armctl clock provides (seconds, monotonic)."""

    stepped: bool

    def now(self) -> float: ...

    def sleep(self, dt: float) -> None: ...


class SimClock:
    """A stepped clock: ``now()`` only changes when ``advance(dt)`` is called."""

    stepped = True

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)

    def now(self) -> float:
        """Current simulated time in seconds."""
        return self._t

    def advance(self, dt: float) -> float:
        """Move time forward by ``dt`` seconds (dt >= 0); returns the new time."""
        if dt < 0:
            raise ArgumentError(f"SimClock.advance: dt must be >= 0 s, got {dt}")
        self._t += float(dt)
        return self._t

    def advance_to(self, t: float) -> float:
        """Move time forward to ``t`` (no-op when ``t`` is in the past)."""
        if t > self._t:
            self._t = float(t)
        return self._t

    def sleep(self, dt: float) -> None:
        """Waiting on a stepped clock is advancing it."""
        self.advance(max(0.0, dt))

    def __repr__(self) -> str:
        return f"SimClock(t={self._t:.6f})"


class RealTimeClock:
    """Wall-clock time (monotonic), scaled by ``speed`` (1.0 = real time)."""

    stepped = False

    def __init__(self, speed: float = 1.0) -> None:
        if not speed > 0:
            raise ArgumentError(f"RealTimeClock: speed must be > 0, got {speed}")
        self.speed = float(speed)
        self._start = time.monotonic()

    def now(self) -> float:
        """Seconds of simulated time since the clock was made."""
        return (time.monotonic() - self._start) * self.speed

    def advance(self, dt: float) -> float:
        """Real time cannot be stepped; waits ``dt`` simulated seconds instead."""
        self.sleep(dt)
        return self.now()

    def advance_to(self, t: float) -> float:
        remaining = t - self.now()
        if remaining > 0:
            self.sleep(remaining)
        return self.now()

    def sleep(self, dt: float) -> None:
        if dt > 0:
            time.sleep(dt / self.speed)

    def __repr__(self) -> str:
        return f"RealTimeClock(speed={self.speed})"


class WallClock:
    """Real time for real hardware: ``now()`` monotonic seconds, ``sleep(dt)``."""

    stepped = False

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, dt: float) -> None:
        if dt > 0:
            time.sleep(dt)

    def __repr__(self) -> str:
        return "WallClock()"


def as_clock(clock: Clock | None) -> Clock:
    """``clock`` as a :class:`Clock`: a clock as it is, None as a WallClock."""
    if clock is None:
        return WallClock()
    if hasattr(clock, "now") and hasattr(clock, "sleep"):
        return clock
    raise ArgumentError(f"a clock needs now() and sleep(dt), got {clock!r}")


class Rate:
    """The pacing of a fixed-rate loop: ``hz`` ticks a second on ``clock``.

    Call :meth:`sleep` once per cycle, after its work: it waits until the next tick of the
    schedule ``start + k / hz``. The overrun policy, the one of every armctl loop: a cycle
    that ends late by less than a period starts the next at once and the schedule stays
    (a little jitter is made up); one that ends a whole period or more late (a stall: a slow
    read, a GC pause, a suspended process) drops the missed ticks and re-anchors the
    schedule at now, so a loop never bursts to catch up (a recording after a stall has no
    samples a few microseconds apart; the servos get no volley of goals). Each late cycle
    counts in :attr:`overruns`, each re-anchoring in :attr:`skipped` (the ticks dropped).

    ``clock`` is any :class:`Clock` (None: the wall clock): on a stepped clock
    :meth:`sleep` advances it, so the loop runs deterministically in tests.
    """

    def __init__(self, hz: float, clock: Clock | None = None) -> None:
        hz = float(hz)
        if not (math.isfinite(hz) and hz > 0):
            raise ArgumentError(f"a loop rate must be a frequency > 0 Hz, got {hz:g} Hz")
        self.hz = hz
        self.period = 1.0 / hz  # s
        self.clock: Clock = as_clock(clock)
        self.overruns = 0  # cycles that ended after their tick
        self.skipped = 0  # ticks dropped by re-anchoring after a stall
        self.reset()

    def reset(self) -> float:
        """Anchor the schedule at now (the next tick is a period away); returns now (s)."""
        self._start = self.clock.now()
        self._k = 0
        return self._start

    @property
    def start(self) -> float:
        """When the current schedule was anchored (s on :attr:`clock`)."""
        return self._start

    def elapsed(self) -> float:
        """Seconds on :attr:`clock` since the schedule was anchored."""
        return self.clock.now() - self._start

    def next_tick(self) -> float:
        """The time of the tick the next :meth:`sleep` waits for (s on :attr:`clock`)."""
        return self._start + (self._k + 1) * self.period

    def sleep(self, wait: Callable[[float], bool] | None = None) -> bool:
        """Wait for the next tick (see the class doc for a late cycle).

        ``wait(seconds)`` (real clocks only) replaces the plain sleep: it waits up to that
        long and returns True when it was woken early for something urgent (a key press, a
        stop); the schedule then re-anchors at now. Returns True when woken early.
        """
        self._k += 1
        deadline = self._start + self._k * self.period
        now = self.clock.now()
        if now > deadline:
            self.overruns += 1
            if now - deadline >= self.period:  # a stall: drop the missed ticks, never burst
                self.skipped += int((now - deadline) / self.period)
                self._start, self._k = now, 0
            return False
        if wait is None or self.clock.stepped:
            self.clock.sleep(deadline - now)
            return False
        if wait(deadline - now):
            self.reset()
            return True
        return False

    def __repr__(self) -> str:
        return f"Rate({self.hz:g} Hz, {self.clock!r})"
