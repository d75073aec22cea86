"""Bounded, expiring notes by client label: what a served arm tells each client in its state.

A refusal (why a streaming target was not taken) or an error that stopped a stream is kept
for the client to read in the next states, but not forever and not for any number of
clients: at most ``limit`` notes (the oldest goes first), each for ``ttl`` s after it was
last written, each cut to :data:`~armctl.remote.door.MAX_TEXT` characters. So the state
stays small whatever clients send.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable

from armctl.remote.door import short


class Notes:
    """Notes by client label (see module doc); ``now`` returns seconds (monotonic)."""

    def __init__(self, *, limit: int, ttl: float,
                 now: Callable[[], float] = time.monotonic) -> None:
        self.limit = int(limit)
        self.ttl = float(ttl)
        self._now = now
        self._items: OrderedDict[str, tuple[float, object]] = OrderedDict()

    def put(self, label: str, value: object) -> None:
        """Note ``value`` (a text, or a dict whose ``message`` is cut) for ``label``."""
        if isinstance(value, str):
            value = short(value)
        elif isinstance(value, dict) and isinstance(value.get("message"), str):
            value = dict(value, message=short(value["message"]))
        self._items.pop(label, None)
        self._items[label] = (self._now(), value)
        while len(self._items) > self.limit:
            self._items.popitem(last=False)

    def pop(self, label: str) -> None:
        self._items.pop(label, None)

    def get(self, label: str) -> object:
        self._expire()
        item = self._items.get(label)
        return None if item is None else item[1]

    def snapshot(self) -> dict[str, object]:
        """The live notes, by label (for the state message)."""
        self._expire()
        return {label: value for label, (_, value) in self._items.items()}

    def __len__(self) -> int:
        self._expire()
        return len(self._items)

    def _expire(self) -> None:
        cutoff = self._now() - self.ttl
        while self._items and next(iter(self._items.values()))[0] < cutoff:
            self._items.popitem(last=False)
