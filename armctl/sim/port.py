"""A pyserial-compatible port onto a SimBus: ``serial.serial_for_url("sim://NAME")``.

Register a bus under a name, then open it by URL from anything that takes a pyserial
port (after ``import armctl.sim``, which adds ``armctl.sim`` to pyserial's
``protocol_handler_packages``)::

    bus = SimBus("dxl2"); bus.add_servo(1, "XL430-W250")
    register_bus("arm", bus)
    port = serial.serial_for_url("sim://arm", baudrate=1_000_000, timeout=0)

URL options: ``sim://NAME?timing=1`` turns wire timing on for this port (else the bus's
setting applies). Without a registered bus, ``sim://NAME?model=XL430-W250&ids=1,2,3``
builds one on the spot and registers it as NAME (options ``baud=`` default: the port's
baud rate, ``realtime=1`` for a real-time clock).

Timing: replies become readable at the time the bytes would have arrived. On a stepped
``SimClock`` with wire timing on, writing and reading advance the clock by the line time
(so timing figures are exact and deterministic); a reply delayed by a fault is never
pulled forward: it arrives only when the clock truly reaches it.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any  # Any: pyserial's constructor arguments (untyped)
from urllib.parse import parse_qs, urlsplit

from serial import PortNotOpenError, SerialException

from armctl.errors import ArgumentError
from armctl.sim.bus import SimBus
from armctl.sim.serialbase import UrlSerialBase

_BUSES: dict[str, SimBus] = {}
_REG_LOCK = threading.Lock()


def register_bus(name: str, bus: SimBus) -> str:
    """Make ``bus`` reachable as ``sim://<name>``; returns the URL."""
    if not name or "/" in name or "?" in name:
        raise ArgumentError(f"sim bus name {name!r}: must be non-empty, without '/' or '?'")
    with _REG_LOCK:
        _BUSES[name] = bus
    return f"sim://{name}"


def unregister_bus(name: str) -> None:
    """Forget the bus registered as ``name`` (no error when there is none)."""
    with _REG_LOCK:
        _BUSES.pop(name, None)


def get_bus(name: str) -> SimBus:
    """The bus registered as ``name`` (KeyError naming the registered ones otherwise)."""
    with _REG_LOCK:
        try:
            return _BUSES[name]
        except KeyError:
            known = ", ".join(sorted(_BUSES)) or "none"
            raise KeyError(f"no simulated bus registered as {name!r} (registered: {known})") \
                from None


def _bus_from_query(name: str, query: dict[str, list[str]], baudrate: int) -> SimBus:
    """Build (and register) a bus described by URL options."""
    from armctl.protocol.tables import get_model

    model = query["model"][-1]
    table = get_model(model)
    protocol = query.get("protocol", [table.protocol])[-1]
    baud = int(query.get("baud", [str(baudrate)])[-1])
    ids = [int(x) for x in ",".join(query.get("ids", ["1"])).split(",") if x.strip()]
    bus = SimBus(protocol, baudrate=baud)
    if query.get("realtime", ["0"])[-1] not in ("0", ""):
        from armctl.clock import RealTimeClock

        bus.clock = RealTimeClock()
    for sid in ids:
        bus.add_servo(sid, table.name)
    register_bus(name, bus)
    return bus


class _Chunk:
    __slots__ = ("byte_time", "data", "done", "late", "start")

    def __init__(self, start: float, data: bytes, byte_time: float, late: bool) -> None:
        self.start, self.data, self.byte_time, self.late = start, data, byte_time, late
        self.done = 0

    @property
    def end(self) -> float:
        return self.start + len(self.data) * self.byte_time

    def arrived(self, now: float) -> int:
        """How many bytes of this chunk have arrived by ``now``."""
        if now < self.start:
            return 0
        if self.byte_time <= 0:
            return len(self.data)
        return min(len(self.data), math.floor((now - self.start) / self.byte_time + 1e-9))


class SimSerial(UrlSerialBase):
    """pyserial ``SerialBase`` implementation talking to a registered ``SimBus``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:  # pyserial's
        self._bus: SimBus | None = None
        self._rx = bytearray()
        self._chunks: list[_Chunk] = []
        self._timing: bool | None = None
        self._line_free = 0.0  # when the last transmission on the line ends (clock time)
        self.bus_name: str | None = None
        super().__init__(*args, **kwargs)

    # ---- open / close ---------------------------------------------------------------
    def open(self) -> None:
        if self._port is None:
            raise SerialException("port must be configured before it can be used")
        if self.is_open:
            raise SerialException("port already open")
        self._bus = self._bus_from_url(str(self._port))
        self._rx.clear()
        self._chunks.clear()
        self.is_open = True

    def _bus_from_url(self, url: str) -> SimBus:
        parts = urlsplit(url)
        if parts.scheme.lower() != "sim":
            raise SerialException(f"expected a sim://NAME URL, got {url!r}")
        name = (parts.netloc + parts.path).strip("/")
        query = parse_qs(parts.query)
        if "timing" in query:
            self._timing = query["timing"][-1] not in ("0", "false", "")
        self.bus_name = name
        try:
            return get_bus(name)
        except KeyError as exc:
            if "model" in query:
                try:
                    return _bus_from_query(name, query, int(self._baudrate))
                except (KeyError, ValueError) as bad:
                    raise SerialException(f"{url}: {bad}") from None
            raise SerialException(
                f"{url}: {exc.args[0]}; call armctl.sim.register_bus(name, bus) first"
            ) from None

    def close(self) -> None:
        self.is_open = False
        self._rx.clear()
        self._chunks.clear()

    @property
    def bus(self) -> SimBus:
        if self._bus is None:
            raise PortNotOpenError()
        return self._bus

    @property
    def wire_timing(self) -> bool:
        return self.bus.wire_timing if self._timing is None else self._timing

    # ---- data ------------------------------------------------------------------------
    def write(self, data: bytes | bytearray | memoryview) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        data = bytes(data)
        bus = self.bus
        clock = bus.clock
        baud = int(self._baudrate)
        timing = self.wire_timing
        byte_t = bus.byte_time(baud) if timing else 0.0
        now = clock.now()
        # half duplex: a transmission starts when the line is free (previous packet and
        # its replies done), and the servos act on the packet once it has fully arrived
        start = max(now, self._line_free) if timing else now
        tx_end = start + len(data) * byte_t
        if timing:
            bus.wait_until(tx_end)
        replies = bus.exchange(data, baudrate=baud)
        self._line_free = tx_end
        for r in replies:
            offset = r.offset if (timing or r.late) else 0.0
            chunk = _Chunk(tx_end + offset, r.data, byte_t, r.late)
            self._chunks.append(chunk)
            if not r.late:
                self._line_free = max(self._line_free, chunk.end)
        if len(self._chunks) > 1:
            self._chunks.sort(key=lambda c: c.start)
        return len(data)

    def _collect(self) -> None:
        if not self._chunks:
            return
        clock = self.bus.clock
        if getattr(clock, "stepped", False):
            on_time = [c.end for c in self._chunks if not c.late]
            if on_time:
                self.bus.wait_until(max(on_time))  # the host waits for what is on its way
        now = clock.now()
        keep: list[_Chunk] = []
        for c in self._chunks:
            n = c.arrived(now)
            if n > c.done:
                self._rx += c.data[c.done:n]
                c.done = n
            if c.done < len(c.data):
                keep.append(c)
        self._chunks = keep

    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        self._collect()
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise PortNotOpenError()
        self._collect()
        timeout = self._timeout
        clock = self.bus.clock
        if len(self._rx) < size and timeout != 0 and not getattr(clock, "stepped", False):
            deadline = None if timeout is None else time.monotonic() + timeout
            while len(self._rx) < size and self._chunks:
                if deadline is not None and time.monotonic() >= deadline:
                    break
                time.sleep(0.0002)
                self._collect()
            if len(self._rx) < size and deadline is not None:
                remaining = deadline - time.monotonic()
                if remaining > 0 and not self._chunks:
                    time.sleep(remaining)
        out = bytes(self._rx[:size])
        del self._rx[:size]
        return out

    def reset_input_buffer(self) -> None:
        if not self.is_open:
            raise PortNotOpenError()
        self._collect()
        self._rx.clear()
