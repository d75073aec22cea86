"""The state's way out: serialised and published on a thread of its own, never the control's.

The control thread hands each state (a dict) to :meth:`Outbox.offer` and goes on: the slot
holds one state, the newest. The publishing thread takes it, turns it into bytes and puts
it on the link. If the network (Zenoh's fan-out to every watching client) is slower than the
control rate, the state waiting in the slot is replaced by the newer one and counted in
``stale``: clients get the latest state late rather than a growing queue of old ones, and
the control tick never waits for a send.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from armctl.remote import codec

log = logging.getLogger("armctl.remote")


class Outbox:
    """A latest-value slot and the thread that publishes it: ``send(message_bytes)`` runs
    on that thread (named ``name``); ``encode`` turns a state into bytes (there too)."""

    def __init__(self, send: Callable[[bytes], None], *, name: str = "armctl-remote-publish",
                 encode: Callable[[object], bytes] = codec.dumps) -> None:
        self._send = send
        self._encode = encode
        self._ready = threading.Condition()
        self._slot: object = None
        self._closed = False
        self.offered = 0  # states handed over by the control thread
        self.sent = 0  # states put on the link
        self.stale = 0  # states replaced by a newer one before they were sent
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def offer(self, state: object) -> None:
        """Publish ``state`` soon (never blocks: a state still waiting is dropped, counted)."""
        with self._ready:
            if self._slot is not None:
                self.stale += 1
            self._slot = state
            self.offered += 1
            self._ready.notify()

    def close(self, timeout: float = 2.0) -> None:
        """Send the state still waiting, if any, then end the thread (waits ``timeout`` s)."""
        with self._ready:
            self._closed = True
            self._ready.notify()
        self._thread.join(timeout)

    def _take(self) -> object:
        with self._ready:
            while self._slot is None and not self._closed:
                self._ready.wait()
            state, self._slot = self._slot, None
            return state

    def _run(self) -> None:
        last_error = None
        while True:
            state = self._take()
            if state is None:  # closed, nothing left to send
                return
            try:
                self._send(self._encode(state))
                self.sent += 1
                last_error = None
            except Exception as exc:  # a failed send must not end publishing: say it once
                text = f"{type(exc).__name__}: {exc}"
                if text != last_error:
                    log.error("armctl serve: publishing the state failed: %s", text)
                last_error = text
