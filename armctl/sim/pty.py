"""Pseudo-terminal bridge (POSIX): a SimBus behind a device path any program can open.

    bridge = PtyBridge(bus, link="/tmp/ttyARM")
    bridge.start()           # serves in a background thread
    print(bridge.path)       # e.g. /dev/pts/7; the SDK opens it with plain serial.Serial
    ...
    bridge.stop()

The slave side is put in raw mode. The baud rate the client sets on the terminal, standard
or custom (250000, 128000, ...), is the line's baud rate: servos at another rate stay
silent, as on a real bus. Only where the OS cannot tell the rate (no termios2 and an
unknown speed code) is the bus's own rate used. Bytes of a packet that
stops arriving for ``inter_byte_timeout`` seconds are dropped (a servo's receiver does the
same). Replies are written when their bytes would have arrived when the bus has wire
timing on, else at once; replies delayed by a fault are written late.
"""

from __future__ import annotations

import array
import contextlib
import heapq
import os
import select
import sys
import threading
import time
from pathlib import Path

from armctl.sim.bus import SimBus

if sys.platform == "win32":  # pragma: no cover - documented: the pty bridge is POSIX only
    raise ImportError("armctl.sim.pty needs a POSIX system (use sim:// URLs on Windows)")

import fcntl
import termios
import tty

# termios speed codes -> bit/s (every Bnnn the platform defines)
_SPEEDS = {getattr(termios, name): int(name[1:]) for name in dir(termios)
           if name[:1] == "B" and name[1:].isdigit()}
# Linux: TCGETS2 reads struct termios2, whose c_ospeed holds any rate (pyserial sets a
# non-standard one, e.g. 250000, with BOTHER + TCSETS2). The request code is the same on
# x86, ARM and RISC-V (pyserial uses it too); c_ospeed is the 11th int of the struct.
_TCGETS2 = 0x802C542A
_TERMIOS2_OSPEED = 10


def _termios2_speed(fd: int) -> int | None:
    """The output rate in bit/s from Linux's termios2 (None where that is unavailable)."""
    if not sys.platform.startswith("linux"):
        return None
    buf = array.array("i", [0] * 64)
    try:
        fcntl.ioctl(fd, _TCGETS2, buf, True)
    except OSError:
        return None
    rate = buf[_TERMIOS2_OSPEED]
    return rate if rate > 0 else None


def terminal_baudrate(fd: int) -> int | None:
    """The baud rate a client set on the terminal ``fd`` (None when it cannot be told).

    Linux: termios2's c_ospeed (standard and custom rates alike). Elsewhere: the
    termios speed code, which on macOS and the BSDs is the rate itself.
    """
    rate = _termios2_speed(fd)
    if rate is not None:
        return rate
    try:
        code = termios.tcgetattr(fd)[5]
    except termios.error:
        return None
    if code in _SPEEDS:
        return _SPEEDS[code]
    if sys.platform.startswith(("darwin", "freebsd", "openbsd", "netbsd")) and code > 0:
        return int(code)  # BSD termios: the speed value is the bit rate
    return None


class PtyBridge:
    """Serve ``bus`` on a new pseudo-terminal (see module doc)."""

    def __init__(self, bus: SimBus, *, link: str | os.PathLike | None = None,
                 follow_baud: bool = True, inter_byte_timeout: float = 0.02) -> None:
        self.bus = bus
        self.link = Path(link) if link else None
        self.follow_baud = follow_baud
        self.inter_byte_timeout = float(inter_byte_timeout)
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.path = os.ttyname(self._slave)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._out: list[tuple[float, int, bytes]] = []  # (due monotonic, seq, bytes)
        self._seq = 0
        self.exchanges = 0
        if self.link is not None:
            if self.link.is_symlink() or self.link.exists():
                self.link.unlink()
            self.link.symlink_to(self.path)

    def line_baudrate(self) -> int:
        """The baud rate the client configured on the terminal (or the bus's)."""
        if not self.follow_baud:
            return self.bus.baudrate
        rate = terminal_baudrate(self._slave)
        return self.bus.baudrate if rate is None else rate

    def start(self) -> PtyBridge:
        self._thread = threading.Thread(target=self.serve_forever, name="armctl-pty",
                                        daemon=True)
        self._thread.start()
        return self

    def serve_forever(self) -> None:
        """Serve until ``stop()`` (or the master side fails)."""
        last_rx = 0.0
        while not self._stop.is_set():
            timeout = 0.05
            if self._out:
                timeout = max(0.0, min(timeout, self._out[0][0] - time.monotonic()))
            try:
                ready, _, _ = select.select([self._master], [], [], timeout)
            except (OSError, ValueError):
                break
            now = time.monotonic()
            if ready:
                try:
                    data = os.read(self._master, 4096)
                except OSError:
                    data = b""  # no client attached at the moment (EIO on Linux)
                    time.sleep(0.01)
                if data:
                    if now - last_rx > self.inter_byte_timeout:
                        self.bus.reset_receiver()
                    last_rx = now
                    self._handle(data, now)
            self._flush_due()

    def _handle(self, data: bytes, now: float) -> None:
        baud = self.line_baudrate()
        replies = self.bus.exchange(data, baudrate=baud)
        self.exchanges += 1
        timing = self.bus.wire_timing
        tx_end = now + (len(data) * self.bus.byte_time(baud) if timing else 0.0)
        for r in replies:
            due = tx_end + (r.offset if (timing or r.late) else 0.0)
            if r.late and getattr(self.bus.clock, "stepped", False):
                continue  # a stepped clock never reaches it on its own: the reply is lost
            self._seq += 1
            heapq.heappush(self._out, (due, self._seq, r.data))

    def _flush_due(self) -> None:
        now = time.monotonic()
        while self._out and self._out[0][0] <= now:
            _due, _seq, data = heapq.heappop(self._out)
            try:
                os.write(self._master, data)
            except OSError:
                return

    def stop(self) -> None:
        """Stop serving, close the terminal, remove the link."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):  # already closed
                os.close(fd)
        if self.link is not None and self.link.is_symlink():
            self.link.unlink()

    def __enter__(self) -> PtyBridge:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
