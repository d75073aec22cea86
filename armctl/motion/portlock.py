"""One writer per port: an advisory lock file per serial port (or sim:// URL).

Two programs streaming goals to the same servos fight each other, so the Arm takes an
exclusive ``flock`` on ``<lock dir>/<port>.lock`` before it opens the bus and keeps it
until it closes. The lock dies with the process (the OS drops it), so a crash never
leaves a stale lock. The lock file holds the owner's pid, to name it in the refusal.

Lock directory: ``$ARMCTL_LOCK_DIR``, else ``$XDG_RUNTIME_DIR/armctl``, else
``<tempdir>/armctl-locks``. On systems without ``fcntl`` (Windows) the serial port's own
exclusive open is the only guard.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from pathlib import Path

from armctl.errors import PortBusyError

if sys.platform == "win32":  # pragma: no cover - no fcntl there
    fcntl = None
else:
    import fcntl


def lock_dir() -> Path:
    env = os.environ.get("ARMCTL_LOCK_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_RUNTIME_DIR")
    if xdg and os.path.isdir(xdg):
        return Path(xdg) / "armctl"
    return Path(tempfile.gettempdir()) / "armctl-locks"


def lock_path(port: str) -> Path:
    """The lock file for ``port`` (a device's real path, so symlinks share one lock)."""
    key = port
    if "://" not in port and os.path.exists(port):
        key = os.path.realpath(port)
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", key).strip("_") or "port"
    return lock_dir() / f"{safe}.lock"


class PortLock:
    """An exclusive advisory lock on one port; ``acquire()`` raises PortBusyError."""

    def __init__(self, port: str):
        self.port = port
        self.path = lock_path(port)
        self._fd: int | None = None

    def acquire(self) -> PortLock:
        if fcntl is None:  # pragma: no cover
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                owner = os.read(fd, 64).decode(errors="replace").strip() or "unknown"
            finally:
                os.close(fd)
            raise PortBusyError(
                f"port {self.port} is already driven by another armctl program (pid {owner}); "
                "only one program may send goals to an arm at a time: close the other one "
                f"first (lock file {self.path})", result="port busy") from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            fd, self._fd = self._fd, None
            try:
                os.ftruncate(fd, 0)
                if self.port.startswith("sim://"):
                    # A simulator's name is unique to this process: do not leave one lock
                    # file behind per simulated session.
                    with contextlib.suppress(OSError):
                        os.unlink(self.path)
                fcntl.flock(fd, fcntl.LOCK_UN)
            finally:
                os.close(fd)

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> PortLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
