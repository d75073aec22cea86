"""Pseudo-terminal bridge (POSIX): a SimBus behind a device path any program can open.

    bridge = PtyBridge(bus, link="/tmp/ttyARM")
    bridge.start()           # serves in a background thread
    print(bridge.path)       # e.g. /dev/pts/7; the SDK opens it with plain serial.Serial
    ...
    bridge.stop()

The slave side is put in raw mode. The baud rate the client sets on the terminal, standard
or custom (250000, 128000, ...), is the line's baud rate: servos at another rate stay
silent, as on a real bus. Only where the OS cannot tell the rate (no termios2 and an
unknown speed code) is the bus's own rate used. Bytes of a packet that stops arriving for
``inter_byte_timeout`` seconds are dropped (a servo's receiver does the same).

Time is the bus clock's. Without wire timing, replies are written at once (a reply a fault
delays, when the clock reaches it). With the bus's ``wire_timing`` the line is half duplex
and busy while bytes are on it, in both directions: the host's bytes go out when the line
is free (after the previous packet and its replies), take 10 bits per byte at the line's
rate, reach the servos when their last byte has arrived, and each reply reaches the client
when its own last byte has. On a real-time clock the bridge waits for those moments; on a
stepped clock it advances the clock to them (timing figures exact and deterministic).

Output flushes: a client that discards its output buffer (``tcflush(TCOFLUSH)``, pyserial's
``reset_output_buffer``) can lose bytes it has just written, because the kernel drops what it
has not yet handed to the bridge's side, before any reader can see it (see docs/sim.md).
The bridge notices each such flush (packet mode, ``TIOCPKT``): ``output_flushes`` counts
them and ``on_output_flush`` is called.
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
from collections import deque
from collections.abc import Callable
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
_TIOCPKT = getattr(termios, "TIOCPKT", None)
_FLUSHWRITE = getattr(termios, "TIOCPKT_FLUSHWRITE", 0x02)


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


def _packet_mode(fd: int) -> bool:
    """Put the master side in packet mode (flush notices); False where the OS has none."""
    if _TIOCPKT is None:
        return False
    try:
        fcntl.ioctl(fd, _TIOCPKT, array.array("i", [1]))
    except OSError:
        return False
    return True


class _Transmission:
    """Host bytes on their way to the servos: received at ``t_rx`` (clock s)."""

    __slots__ = ("baud", "data", "end", "fresh", "t_rx")

    def __init__(self, t_rx: float, data: bytes, baud: int, fresh: bool) -> None:
        self.t_rx, self.data, self.baud, self.fresh = t_rx, data, baud, fresh
        self.end: float | None = None  # when the last byte reaches the servos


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
        self.packet_mode = _packet_mode(self._master)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._tx: deque[_Transmission] = deque()  # host bytes not yet at the servos
        self._out: list[tuple[float, int, bytes]] = []  # (due clock time, seq, bytes)
        self._seq = 0
        self._line_free = 0.0  # clock time the line is next idle (wire timing)
        self._last_rx = -1e9  # wall time of the last bytes from the client
        self._gap = True  # the line was quiet for inter_byte_timeout before the next bytes
        self.exchanges = 0
        self.output_flushes = 0
        self.on_output_flush: Callable[[int], None] | None = None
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

    # ---- time ---------------------------------------------------------------------------
    @property
    def _stepped(self) -> bool:
        return bool(getattr(self.bus.clock, "stepped", False))

    def _now(self) -> float:
        return self.bus.clock.now()

    def _wall(self, clock_seconds: float) -> float:
        """Real seconds until ``clock_seconds`` of bus-clock time have passed."""
        return max(0.0, clock_seconds) / float(getattr(self.bus.clock, "speed", 1.0))

    # ---- serving ------------------------------------------------------------------------
    def start(self) -> PtyBridge:
        self._thread = threading.Thread(target=self.serve_forever, name="armctl-pty",
                                        daemon=True)
        self._thread.start()
        return self

    def join(self, timeout: float | None = None) -> None:
        """Wait for the serving thread (started by ``start()``) to end."""
        if self._thread is not None:
            self._thread.join(timeout)

    def serve_forever(self) -> None:
        """Serve until ``stop()`` (or the master side fails)."""
        while not self._stop.is_set():
            timeout = 0.05
            due = self._next_event()
            if due is not None and not self._stepped:
                timeout = min(timeout, self._wall(due - self._now()))
            try:
                ready, _, _ = select.select([self._master], [], [], timeout)
            except (OSError, ValueError):
                break
            if not ready and time.monotonic() - self._last_rx >= self.inter_byte_timeout:
                # Quiet while the bridge was waiting (not merely slow to read): a gap on
                # the line, so a packet cut short by it is dropped by the receivers.
                self._gap = True
            if ready:
                try:
                    data = os.read(self._master, 4096)
                except OSError:
                    data = b""  # no client attached at the moment (EIO on Linux)
                    time.sleep(0.01)
                if data:
                    self._receive(data)
            self._pump()

    def _receive(self, data: bytes) -> None:
        if self.packet_mode:
            status, data = data[0], data[1:]
            if status and status & _FLUSHWRITE:
                self.output_flushes += 1
                if self.on_output_flush is not None:
                    self.on_output_flush(self.output_flushes)
            if not data:
                return
        self._last_rx = time.monotonic()
        fresh, self._gap = self._gap, False
        self._tx.append(_Transmission(self._now(), data, self.line_baudrate(), fresh))

    def _next_event(self) -> float | None:
        times = [self._out[0][0]] if self._out else []
        if self._tx and self._tx[0].end is not None:
            times.append(self._tx[0].end)
        return min(times) if times else None

    def _pump(self) -> None:
        """Move bytes along the line up to now: host bytes to the servos, replies out."""
        timing = self.bus.wire_timing
        while self._tx:
            tx = self._tx[0]
            end = tx.end
            if end is None:
                byte_t = self.bus.byte_time(tx.baud) if timing else 0.0
                start = max(tx.t_rx, self._line_free) if timing else tx.t_rx
                end = tx.end = start + len(tx.data) * byte_t
                self._line_free = max(self._line_free, end)
                self.bus.wait_until(end)
            if end > self._now():
                break
            self._tx.popleft()
            self._deliver(tx, end)
        self._flush_due()

    def _deliver(self, tx: _Transmission, end: float) -> None:
        """The last byte of ``tx`` reached the servos at ``end`` (clock s): they act,
        replies are scheduled."""
        timing = self.bus.wire_timing
        if tx.fresh:
            self.bus.reset_receiver()
        replies = self.bus.exchange(tx.data, baudrate=tx.baud)
        self.exchanges += 1
        byte_t = self.bus.byte_time(tx.baud) if timing else 0.0
        for r in replies:
            arrives = end + (r.offset if (timing or r.late) else 0.0) + len(r.data) * byte_t
            if not r.late:
                self._line_free = max(self._line_free, arrives)
                self.bus.wait_until(arrives)  # the host waits for it
            self._seq += 1
            heapq.heappush(self._out, (arrives, self._seq, r.data))

    def _flush_due(self) -> None:
        now = self._now()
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
