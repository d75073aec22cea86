"""Who drives a served arm, and the watchdog that stops it when that client goes silent.

One client moves an arm at a time (the *driver*); any number may watch. A client becomes
the driver with its first moving command when nobody drives, or when the driver has been
silent for longer than ``timeout`` s: every message a client sends (command, streaming
target, heartbeat) counts as a sign of life. :meth:`Lease.expired` is asked once per
control tick; when it names a client, the server holds the arm (goal = present) and says
so in its state. Pure logic on a monotonic clock, shared by the Zenoh server and the dora
node.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from armctl.errors import MotionRefusedError

DEFAULT_WATCHDOG_PERIODS = 5  # control periods of silence before the arm holds (0.1 s at 50 Hz)
HEARTBEATS_PER_TIMEOUT = 4  # a client says it is alive this often within one watchdog time


def default_timeout(rate_hz: float) -> float:
    """The watchdog time (s) at control rate ``rate_hz``: a few control periods."""
    return DEFAULT_WATCHDOG_PERIODS / float(rate_hz)


class Lease:
    """The driving lease of one arm (see module doc). ``now`` returns seconds."""

    def __init__(self, timeout: float, *, now: Callable[[], float] = time.monotonic) -> None:
        if not timeout > 0:
            raise ValueError(f"watchdog timeout must be > 0 s, got {timeout}")
        self.timeout = float(timeout)
        self._now = now
        self.owner: str | None = None
        self._seen: dict[str, float] = {}
        self.tripped: str | None = None  # why the watchdog last held the arm (until a new claim)

    def seen(self, client: str | None) -> None:
        """A message from ``client`` arrived: it is alive."""
        if client:
            self._seen[client] = self._now()
            if len(self._seen) > 256:  # forget clients silent for long (bounded memory)
                cutoff = self._now() - 60.0
                self._seen = {c: t for c, t in self._seen.items() if t > cutoff}

    def silent_for(self, client: str) -> float:
        """Seconds since the last message of ``client`` (inf if never heard)."""
        t = self._seen.get(client)
        return float("inf") if t is None else self._now() - t

    def claim(self, client: str | None) -> None:
        """Make ``client`` the driver, or raise MotionRefusedError if another one drives
        and is alive."""
        if not client:
            raise MotionRefusedError("a moving command needs a client id (use Arm.remote)")
        self.seen(client)
        other = self.owner is not None and self.owner != client
        if other and self.silent_for(self.owner) <= self.timeout:
            raise MotionRefusedError(
                f"another client ({self.owner}) drives this arm: one client moves it at a "
                f"time. Watching is fine; to drive, wait until it closes or is silent for "
                f"{self.timeout:.2f} s (the watchdog time)")
        if self.owner != client:
            self.tripped = None
        self.owner = client

    def release(self, client: str | None) -> bool:
        """``client`` stops driving (it closed); True if it was the driver."""
        if client and self.owner == client:
            self.owner = None
            return True
        return False

    def expired(self) -> str | None:
        """The driver, if it has just been silent longer than the watchdog time (it then
        no longer drives and :attr:`tripped` says why); else None."""
        if self.owner is None:
            return None
        silent = self.silent_for(self.owner)
        if silent <= self.timeout:
            return None
        gone, self.owner = self.owner, None
        self.tripped = (f"watchdog: client {gone} silent for more than {self.timeout:.2f} s: "
                        "the arm holds where it is (goal = present)")
        return gone
