"""What other threads hand the jog's loop thread: key intents with their times, and the exit.

The UI thread (or a page's) puts; the loop thread takes once per tick. The exit request is one
flag; a second request sets :attr:`Inbox.abort` (a park under way holds where it is).
"""

from __future__ import annotations

import threading
from collections import deque

from armctl.jog.keymap import KeyAction


class Inbox:
    """Queued intents and the exit state of one jog controller."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._events: deque[tuple[float, KeyAction]] = deque()
        self.exit_requested = False
        self.abort = threading.Event()  # a second exit request: stop a park under way
        self.exit_done = False  # the exit policy has run: the loop may end
        self.exit_message = ""  # what the exit policy did

    def put(self, t: float, action: KeyAction) -> None:
        """Queue ``action`` (any thread); ``t``: when it came (s, the controller's clock)."""
        with self._lock:
            self._events.append((t, action))

    def take(self) -> list[tuple[float, KeyAction]]:
        """Everything queued, oldest first (loop thread)."""
        with self._lock:
            events = list(self._events)
            self._events.clear()
        return events

    def request_exit(self) -> None:
        if self.exit_requested:
            self.abort.set()
        self.exit_requested = True

    @property
    def exit_pending(self) -> bool:
        return self.exit_requested and not self.exit_done

    def urgency(self) -> bool | None:
        """True when a STOP is queued, None when nothing is, False otherwise."""
        with self._lock:
            if not self._events:
                return None
            return any(a.kind == "stop" for _t, a in self._events)
