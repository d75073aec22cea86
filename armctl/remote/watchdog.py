"""Who drives a served arm, and the watchdog that stops it when that client goes silent.

One client moves an arm at a time (the *driver*); any number may watch. A client becomes
the driver with its first moving command when nobody drives, or when the driver has been
silent for longer than ``timeout`` s: every message the driver sends (command, streaming
target, heartbeat) counts as a sign of life. :meth:`Lease.expired` is asked at the
control rate and at :meth:`Lease.deadline`; when it names a client, the server holds the
arm (goal = present) and says so in its state. Pure logic on a monotonic clock, shared by
the Zenoh server and the dora node.

The lease is held by a secret *token* that only its holder knows (a served arm's client
makes one at random and sends it with every message; the state never shows it). What the
state shows of a client is its public label, :func:`public_label` of the token: it names
the driver without letting anyone who reads it drive, or release the driver.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable

from armctl.errors import MotionRefusedError

DEFAULT_WATCHDOG_PERIODS = 5  # control periods of silence before the arm holds (0.1 s at 50 Hz)
HEARTBEATS_PER_TIMEOUT = 4  # a client says it is alive this often within one watchdog time


def default_timeout(rate_hz: float) -> float:
    """The watchdog time (s) at control rate ``rate_hz``: a few control periods."""
    return DEFAULT_WATCHDOG_PERIODS / float(rate_hz)


def public_label(token: str) -> str:
    """What the state shows of the client holding ``token``: 12 hex digits of its SHA-256
    (the same client always has the same label; the label does not give the token)."""
    return hashlib.sha256(token.encode()).hexdigest()[:12]


class Lease:
    """The driving lease of one arm (see module doc). ``now`` returns seconds; ``label``
    turns a token into what messages may show of it (default: the token itself, for a
    caller whose tokens are not secret)."""

    def __init__(self, timeout: float, *, now: Callable[[], float] = time.monotonic,
                 label: Callable[[str], str] = str) -> None:
        if not timeout > 0:
            raise ValueError(f"watchdog timeout must be > 0 s, got {timeout}")
        self.timeout = float(timeout)
        self._now = now
        self._label = label
        self.owner: str | None = None  # the driver's token
        self._owner_seen = 0.0  # when the driver last said a word (only its silence matters)
        self.tripped: str | None = None  # why the watchdog last held the arm (until a new claim)

    @property
    def owner_label(self) -> str | None:
        """The driver's public label (None: nobody drives)."""
        return None if self.owner is None else self._label(self.owner)

    def seen(self, client: str | None) -> None:
        """A message from ``client`` arrived: if it drives, it is alive."""
        if client and client == self.owner:
            self._owner_seen = self._now()

    def silent_for(self, client: str) -> float:
        """Seconds since the last message of ``client`` if it drives (else inf)."""
        return self._now() - self._owner_seen if client == self.owner else float("inf")

    def deadline(self) -> float:
        """When (on ``now``'s clock) the driver's silence passes the watchdog time if it says
        nothing more; inf when nobody drives."""
        return float("inf") if self.owner is None else self._owner_seen + self.timeout

    def claim(self, client: str | None) -> bool:
        """Make ``client`` the driver, or raise MotionRefusedError if another one drives
        and is alive. True when ``client`` did not drive before (see :meth:`give_back`)."""
        if not client:
            raise MotionRefusedError("a moving command needs a client id (use Arm.remote)")
        if self.owner == client:
            self.seen(client)
            return False
        if self.owner is not None and self.silent_for(self.owner) <= self.timeout:
            raise MotionRefusedError(
                f"another client ({self._label(self.owner)}) drives this arm: one client "
                f"moves it at a time. Watching is fine; to drive, wait until it closes or is "
                f"silent for {self.timeout:.2f} s (the watchdog time)")
        self.tripped = None
        self.owner = client
        self.seen(client)
        return True

    def give_back(self, client: str, tripped: str | None) -> None:
        """Undo a :meth:`claim` that made ``client`` the driver for a command that was then
        refused (nobody drives again; the watchdog's last word is ``tripped`` again)."""
        if self.owner == client:
            self.owner = None
            self.tripped = tripped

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
        self.tripped = (f"watchdog: client {self._label(gone)} silent for more than "
                        f"{self.timeout:.2f} s: the arm holds where it is (goal = present)")
        return gone
