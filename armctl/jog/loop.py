"""The fixed-rate control loop thread and its timing statistics.

The loop owns the bus: every call into the :class:`~armctl.jog.jogged_arm.JoggedArm` happens here.
Ticks are paced by :class:`armctl.clock.Rate` (absolute deadlines, so the rate does not drift;
its overrun policy: a little late, the next tick at once; a whole period late, re-anchored,
never a burst).
Input that should not wait — the first key of a motion while the arm stands still, STOP, quit —
wakes the loop at once; the schedule then continues from that tick (key-to-goal latency is the
compute time, not up to one period).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np

from armctl.clock import Rate, WallClock
from armctl.jog.params import JogParams

if TYPE_CHECKING:  # pragma: no cover
    from armctl.clock import Clock


class Ticked(Protocol):
    """What the loop ticks: a :class:`~armctl.jog.controller.JogController`, or the panel's
    driver in front of one."""

    wake: Callable[[], None] | None  # the loop sets it: called to tick early

    @property
    def p(self) -> JogParams: ...  # the rate: ``p.rate`` (Hz)

    @property
    def finished(self) -> bool: ...

    @property
    def wants_tick_now(self) -> bool: ...

    def tick(self) -> object: ...  # what it returns is not read here


class LoopStats:
    """Tick-to-tick periods and tick compute times (s) of the last ``window`` ticks."""

    def __init__(self, window: int = 1000) -> None:
        self.periods: deque[float] = deque(maxlen=window)
        self.busy: deque[float] = deque(maxlen=window)  # time spent inside tick()
        self.overruns = 0

    def add(self, period: float) -> None:
        self.periods.append(period)

    def percentile(self, pct: float, of: str = "periods") -> float:
        """Percentile (s) of the tick periods (or ``of="busy"``: compute times); nan if empty."""
        data = self.periods if of == "periods" else self.busy
        if not data:
            return float("nan")
        return float(np.percentile(np.fromiter(data, float), pct))

    @property
    def rate_hz(self) -> float:
        p50 = self.percentile(50)
        return 1.0 / p50 if p50 and p50 == p50 else float("nan")


class JogLoop:
    """Runs ``controller.tick()`` at the controller's rate in a daemon thread until stopped or
    finished (the rate lives in one place, :attr:`JogParams.rate`, since each tick's increment is
    speed × period). With a stepped ``clock`` (tests) there is no thread: :meth:`run_for` ticks."""

    def __init__(self, controller: Ticked, clock: Clock | None = None) -> None:
        self.controller = controller
        # a stepped clock (``clock.stepped``) runs no thread: :meth:`run_for` ticks and advances
        self.clock = clock if clock is not None and getattr(clock, "stepped", False) else None
        self.rate_hz = controller.p.rate
        self.period = 1.0 / self.rate_hz
        self.stats = LoopStats()
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._wake = threading.Event()
        controller.wake = self._wake.set  # a key press may serve itself before the next tick
        self._thread = threading.Thread(target=self._run, name="armctl-jog-loop", daemon=True)

    def start(self) -> JogLoop:
        if self.clock is None:  # on a stepped clock the caller ticks with run_for()
            self._thread.start()
        return self

    def run_for(self, seconds: float) -> int:
        """Stepped clock only: run ``seconds`` of control cycles, advancing the clock one period
        after each (deterministic, whatever the machine's speed). Returns the cycles run."""
        if self.clock is None:
            raise RuntimeError("run_for needs a stepped clock (the loop thread runs itself)")
        cycles = max(1, round(seconds * self.rate_hz))
        rate = Rate(self.rate_hz, self.clock)
        for _ in range(cycles):
            if self.controller.finished:
                break
            self.controller.tick()
            self.stats.add(self.period)
            rate.sleep()
        return cycles

    def stop(self, timeout: float = 2.0) -> None:
        """Ask the loop to end and wait for it (the current tick always completes)."""
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def join(self, timeout: float | None = None) -> None:
        self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def _wait(self, seconds: float) -> bool:
        """Wait up to ``seconds``; True when woken early for input that should not wait."""
        deadline = time.monotonic() + seconds
        while not self._stop.is_set():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return False
            if self._wake.wait(remaining):
                self._wake.clear()
                if self.controller.wants_tick_now:
                    return True
        return False

    def _run(self) -> None:
        rate = Rate(self.rate_hz, WallClock())
        clock = rate.clock.now
        last = None
        try:
            while not self._stop.is_set():
                now = clock()
                if last is not None:
                    self.stats.add(now - last)
                last = now
                self.controller.tick()
                self.stats.busy.append(clock() - now)
                if self.controller.finished:
                    break
                # input that should not wait (a key while idle, STOP, quit) wakes the wait: it
                # ticks now and the fixed rate goes on from there (that short period is no
                # loop period)
                if rate.sleep(self._wait):
                    last = None
                self.stats.overruns = rate.overruns
        except BaseException as exc:  # reported to the UI, never silently lost
            self.error = exc
            raise
