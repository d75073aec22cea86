"""Keys from the terminal (not a global keyboard hook), named as armctl's jog key map names
them (Textual's spelling: "q", "Q", "up", "shift+up", "pageup", "plus", "space", ...).

A global hook (pynput) sees nothing under Wayland, over SSH or in a container; the terminal
LeRobot runs in does. :class:`TerminalKeys` puts that terminal in cbreak mode (Ctrl+C still
interrupts) on a thread of its own and restores it when stopped.
"""

from __future__ import annotations

import logging
import os
import select
import sys
import threading
from collections.abc import Callable
from typing import Any

log = logging.getLogger("lerobot_teleoperator_armctl")

_CSI = {"A": "up", "B": "down", "C": "right", "D": "left", "5~": "pageup", "6~": "pagedown"}
_CHARS = {" ": "space", "+": "plus", "=": "equals_sign", "-": "minus", "[": "left_square_bracket",
          "]": "right_square_bracket", "!": "exclamation_mark", "?": "question_mark",
          "\t": "tab", ";": "semicolon", ".": "full_stop"}


def decode_keys(data: bytes) -> list[str]:
    """Key names in ``data`` (bytes as a terminal sends them); unknown sequences are dropped."""
    text = data.decode("utf-8", errors="ignore")
    keys: list[str] = []
    i = 0
    while i < len(text):
        ch = text[i]
        if ch == "\x1b" and text[i + 1:i + 2] in ("[", "O"):
            j = i + 2
            while j < len(text) and not (text[j].isalpha() or text[j] == "~"):
                j += 1
            body = text[i + 2:j + 1]
            i = j + 1
            shift = body.startswith("1;2")
            name = _CSI.get(body[-1:] if shift else body) or _CSI.get(body[-1:])
            if name:
                keys.append(f"shift+{name}" if shift else name)
            continue
        if ch in _CHARS:
            keys.append(_CHARS[ch])
        elif ch.isprintable():
            keys.append(ch)
        i += 1
    return keys


class TerminalKeys:
    """Reads the controlling terminal's keys on a thread, passing each name to ``on_key``."""

    def __init__(self, on_key: Callable[[str], object], fd: int | None = None) -> None:
        self.on_key = on_key
        self.fd = sys.stdin.fileno() if fd is None else fd
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._saved: list[Any] | None = None  # termios attributes to restore

    @staticmethod
    def available() -> bool:
        try:
            return sys.stdin.isatty()
        except (ValueError, OSError):
            return False

    def start(self) -> None:
        import termios
        import tty

        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        self._thread = threading.Thread(target=self._run, name="armctl-keys", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _w, _x = select.select([self.fd], [], [], 0.05)
            if ready:
                data = os.read(self.fd, 64)
                for key in decode_keys(data):
                    self.on_key(key)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(1.0)
            self._thread = None
        if self._saved is not None:
            import termios

            try:
                termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            except (termios.error, OSError) as exc:  # the terminal is gone: nothing to restore
                log.debug("terminal settings not restored: %s", exc)
            self._saved = None
