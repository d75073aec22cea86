"""The jog's terminal going away: noticed within a fraction of a second, never a hang.

A closed window, a dropped SSH link or a killed tmux leave the TUI with a hung-up terminal:
reads return nothing, writes fail with EIO (EPIPE for a pipe). Textual's writer thread would
die on the first failed write and the UI thread would then block forever on its full queue,
holding the arm and its port lock. So:

* :func:`guarded_driver` gives Textual an output that never raises: a failed write reports
  the terminal gone instead.
* :class:`TerminalWatch` polls stdin, stdout and stderr (without reading) every
  :data:`POLL_PERIOD` s from its own thread and reports them gone once.

Either calls ``on_gone()`` once; the jog then quits as on SIGHUP (the exit policy runs).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import IO, Any  # Any: Textual's driver arguments and the wrapped stream's attributes

from armctl.endings import gone_fds

POLL_PERIOD = 0.2  # s: a terminal gone is noticed within this (well inside the 1 s promised)


class Once:
    """``callback`` called on the first call only (from whichever thread comes first)."""

    def __init__(self, callback: Callable[[], None]) -> None:
        self._callback = callback
        self._lock = threading.Lock()
        self.done = False

    def __call__(self) -> None:
        with self._lock:
            if self.done:
                return
            self.done = True
        self._callback()


class SafeOutput:
    """A text file whose write and flush never raise OSError: the failure calls ``on_fail``
    and the text is dropped (nobody can see it any more)."""

    def __init__(self, file: IO[str], on_fail: Callable[[], None]) -> None:
        self._file = file
        self._on_fail = on_fail

    def write(self, text: str) -> int:
        try:
            return self._file.write(text)
        except OSError:
            self._on_fail()
            return len(text)

    def flush(self) -> None:
        try:
            self._file.flush()
        except OSError:
            self._on_fail()

    def __getattr__(self, name: str) -> Any:  # fileno, isatty, encoding...
        return getattr(self._file, name)


def guarded_driver(base: type, on_gone: Callable[[], None]) -> type:
    """Textual's driver ``base`` (the app's ``driver_class``), writing through
    :class:`SafeOutput`."""

    class GuardedDriver(base):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            out = getattr(self, "_file", None)  # Textual's output stream
            if out is not None:
                self._file = SafeOutput(out, on_gone)

    return GuardedDriver


class TerminalWatch:
    """Calls ``on_gone()`` once, from its own thread, when any of ``fds`` went away."""

    def __init__(self, on_gone: Callable[[], None], fds: tuple[int, ...] = (0, 1, 2)) -> None:
        self._on_gone = on_gone
        self._fds = fds
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="armctl-terminal-watch",
                                        daemon=True)

    def start(self) -> TerminalWatch:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2 * POLL_PERIOD + 1.0)

    def _run(self) -> None:
        while not self._stop.wait(POLL_PERIOD):
            if gone_fds(self._fds):
                self._on_gone()
                return
