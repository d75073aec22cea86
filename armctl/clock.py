"""The one clock interface shared by the simulator, the control loop and the jog.

A clock has ``now()`` (seconds as a float, from an arbitrary start) and ``sleep(dt)``
(wait ``dt`` seconds of that clock's time). Three kinds:

* :class:`WallClock`: real time (monotonic) for real hardware.
* :class:`RealTimeClock`: real time scaled by ``speed`` (the simulator run faster or slower).
* :class:`SimClock`: stepped; ``now()`` only changes when ``advance(dt)`` (or ``sleep``) is
  called, so tests are deterministic and never depend on the machine's speed.

``stepped`` tells which kind a clock is (a stepped clock must be advanced by someone).
This module imports only armctl's errors: it sits below every layer that keeps time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from armctl.errors import ConfigError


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
            raise ConfigError(f"SimClock.advance: dt must be >= 0 s, got {dt}")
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
            raise ConfigError(f"RealTimeClock: speed must be > 0, got {speed}")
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


class _CallableClock:
    """A clock around a bare ``() -> seconds`` function (the jog's older interface)."""

    stepped = False

    def __init__(self, fn: Callable[[], float]) -> None:
        self._fn = fn

    def now(self) -> float:
        return float(self._fn())

    __call__ = now  # still callable, as the function it wraps was

    def sleep(self, dt: float) -> None:
        if dt > 0:
            time.sleep(dt)


def as_clock(clock: Any) -> Clock:
    """``clock`` as a :class:`Clock`: a clock as it is, None as a WallClock, and a bare
    ``() -> seconds`` function (the older jog interface) wrapped so it keeps working."""
    if clock is None:
        return WallClock()
    if hasattr(clock, "now"):
        return clock  # type: ignore[no-any-return]
    if callable(clock):
        return _CallableClock(clock)
    raise ConfigError(f"a clock needs now() and sleep(dt), got {clock!r}")
