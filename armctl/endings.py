"""How a program that holds an arm ends on a signal: one handler for SIGINT, SIGTERM, SIGHUP.

* SIGINT (Ctrl-C) raises ``KeyboardInterrupt``, SIGTERM and SIGHUP (the terminal or the
  SSH link went away) raise ``SystemExit(128 + signal number)``: 130, 143, 129, the
  shell's own convention. Either unwinds ``with Arm.open(...)`` blocks and ``finally``
  clauses, so the exit policy runs and the port lock is released.
* A signal that arrives inside :func:`deferred` (every bus exchange, the exit policy) waits
  for the end of the block: a packet is never cut between its write and its reply.
* Inside :func:`deferred` with an ``abort`` event (the exit policy), a signal sets the event
  instead: the policy holds at once (see :mod:`armctl.motion.exit_policy`) and the signal
  ends nothing more, since the program is ending already. The jog TUI absorbs signals the
  same way, into its own quit (its main thread is the UI's event loop).
* SIGHUP first points the standard streams that went away at /dev/null (:func:`gone_to_null`),
  so the last words and Python's final flush cannot fail on a dead terminal.

:class:`SignalGuard` installs the handler while an arm is open, from the main thread only,
and only over the default action of each signal: a program with its own handler keeps it,
and ``nohup`` (SIGHUP ignored) keeps working.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import threading
import time
from collections.abc import Callable, Iterator
from types import FrameType

from armctl.errors import EndedBySignal

# SIGHUP does not exist on Windows: the signals this platform has
ENDING_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))
_DEFAULTS = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL,
             getattr(signal, "SIGHUP", None): signal.SIG_DFL}


def signal_name(signum: int) -> str:
    """``SIGHUP`` for 1 (Ctrl-C is SIGINT)."""
    return signal.Signals(signum).name




def raise_for(signum: int) -> None:
    """End the program the way ``signum`` asks: KeyboardInterrupt (SIGINT) or
    :class:`EndedBySignal` (SystemExit(128 + n))."""
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise EndedBySignal(signum)


class _State:
    """What the handler needs: how deep the main thread is in deferred blocks, the signal
    that came meanwhile, what the blocks that absorb signals do with one (innermost last)."""

    def __init__(self) -> None:
        self.depth = 0
        self.pending: int | None = None
        self.absorbers: list[Callable[[int], None]] = []


_state = _State()


def gone_fds(fds: tuple[int, ...] = (0, 1, 2)) -> list[int]:
    """Those of ``fds`` that went away: a hung-up terminal (the window closed, the SSH link
    dropped), a pipe whose other end closed. Asks ``poll`` without reading or waiting (none
    where there is no ``poll``: Windows)."""
    if not hasattr(select, "poll"):
        return []
    gone = select.POLLHUP | select.POLLERR | select.POLLNVAL
    poller = select.poll()
    for fd in fds:
        poller.register(fd, 0)  # HUP, ERR and NVAL are reported whatever was asked
    return sorted(fd for fd, flags in poller.poll(0) if flags & gone)


def gone_to_null() -> list[int]:
    """Point those of stdin, stdout and stderr that went away at /dev/null, so the words
    printed while the program ends (the exit policy's line) and Python's last flush cannot
    fail with EIO or EPIPE and change the exit code. Returns the file descriptors moved."""
    moved = gone_fds()
    if moved:
        null = os.open(os.devnull, os.O_RDWR)
        try:
            for fd in moved:
                os.dup2(null, fd)
        finally:
            os.close(null)
    return moved


def on_signal(signum: int, frame: FrameType | None) -> None:
    """The one handler of SIGINT, SIGTERM and SIGHUP (runs on the main thread)."""
    if signum == getattr(signal, "SIGHUP", None):
        gone_to_null()
    if _state.absorbers:
        _state.absorbers[-1](signum)
        return
    if _state.depth:
        if _state.pending is None:
            _state.pending = signum
        return
    raise_for(signum)


class deferred:
    """While inside (main thread), a signal waits for the end of the block. With ``abort``
    (an Event, or a callable taking the signal number) it sets ``abort`` (calls it) and is
    absorbed. Other threads never receive signals: a no-op there."""

    __slots__ = ("_absorb", "_main")

    def __init__(self, abort: threading.Event | Callable[[int], None] | None = None) -> None:
        if isinstance(abort, threading.Event):
            event = abort
            self._absorb: Callable[[int], None] | None = lambda signum: event.set()
        else:
            self._absorb = abort
        self._main = False

    def __enter__(self) -> None:
        self._main = threading.get_ident() == threading.main_thread().ident
        if self._main:
            _state.depth += 1
            if self._absorb is not None:
                _state.absorbers.append(self._absorb)

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if not self._main:
            return
        if self._absorb is not None:
            _state.absorbers.remove(self._absorb)
        _state.depth -= 1
        if _state.depth == 0 and _state.pending is not None:
            signum, _state.pending = _state.pending, None
            # the signal wins over an error unwinding (which might be caught and handled),
            # not over an ending already under way
            if not (isinstance(exc_type, type) and issubclass(exc_type, (KeyboardInterrupt,
                                                                          SystemExit))):
                raise_for(signum)


class SignalGuard:
    """Installs :func:`on_signal` for SIGINT, SIGTERM and SIGHUP while any arm is open.

    Each signal is taken over only from its default action (a program with its own handler
    keeps it; SIGHUP ignored by ``nohup`` stays ignored), from the main thread only, and
    shared by every open arm: the handlers go back when the last arm that installed them
    closes.
    """

    _users = 0
    # signal number -> the handler it had (None: one not set from Python)
    _previous: dict[int, Callable[[int, FrameType | None], object] | int | None] = {}  # noqa: RUF012 - the one shared record, by design
    _lock = threading.Lock()

    def __init__(self) -> None:
        self._counted = False

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        cls = type(self)
        with cls._lock:
            if cls._users == 0:
                try:
                    cls._previous = {int(s): signal.signal(s, on_signal)
                                     for s in ENDING_SIGNALS if signal.getsignal(s) is _DEFAULTS[s]}
                except ValueError:  # not the main interpreter
                    return
            cls._users += 1
            self._counted = True

    def remove(self) -> None:
        if not self._counted:
            return
        cls = type(self)
        with cls._lock:
            self._counted = False
            cls._users -= 1
            if cls._users == 0 and threading.current_thread() is threading.main_thread():
                for signum, previous in cls._previous.items():
                    if previous is None:  # not set from Python: nothing here can put it back
                        continue
                    with contextlib.suppress(ValueError, TypeError):
                        signal.signal(signum, previous)
                cls._previous = {}


@contextlib.contextmanager
def ending_on_signals() -> Iterator[None]:
    """For a command's whole run: the handler installed as while an arm is open (so a
    signal before the arm opens, or after it closed, ends the command the same way)."""
    guard = SignalGuard()
    guard.install()
    try:
        yield
    finally:
        guard.remove()


def serve_until_stopped(done: Callable[[], str | None], poll_s: float = 0.2) -> tuple[str, int]:
    """Wait, for a command that serves until it is stopped (``serve``, ``panel``), until
    ``done()`` says why it ends (None: not yet; checked every ``poll_s`` s), Ctrl-C (its normal
    way to stop: exit 0) or SIGTERM / SIGHUP (exit 143 / 129). Returns (why, exit code)."""
    try:
        while (why := done()) is None:
            time.sleep(poll_s)
        return why, 0
    except KeyboardInterrupt:
        return "Ctrl-C", 0
    except EndedBySignal as ended:
        return signal_name(ended.signum), EndedBySignal.code_of(ended.signum)
