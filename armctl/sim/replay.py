"""``replay://PATH`` : a pyserial port that plays a recorded trace back, strictly.

Every write must equal the next recorded ``tx`` (a write may come in pieces; each piece
must continue the expected bytes). Reads return the recorded ``rx`` of the exchanges
played so far. The first wrong byte raises ``armctl.errors.TraceMismatchError`` (an
AssertionError, never a BusError, so no retry loop swallows it) showing expected and
actual bytes, both decoded. Closing with exchanges left unplayed raises it too, unless
the URL says ``?partial=1``.

URLs: ``replay://trace.jsonl``, ``replay:///abs/path/trace.jsonl?partial=1``,
``replay://tests/fixtures/protocol/dynamixel2.json?case=read_present_position_id1``.
"""

from __future__ import annotations

from typing import Any  # Any: pyserial's constructor arguments (untyped)
from urllib.parse import parse_qs, urlsplit

from serial import PortNotOpenError, SerialException

from armctl.errors import ArmctlError, TraceMismatchError
from armctl.protocol.framing import to_hex
from armctl.sim.decode import describe
from armctl.sim.serialbase import UrlSerialBase
from armctl.sim.trace import Trace, load_exchanges


def parse_replay_url(url: str) -> tuple[str, bool, str | None]:
    """(path, partial, case) of a ``replay://`` URL."""
    parts = urlsplit(url)
    if parts.scheme.lower() != "replay":
        raise SerialException(f"expected a replay://PATH URL, got {url!r}")
    path = parts.netloc + parts.path
    query = parse_qs(parts.query)
    partial = query.get("partial", ["0"])[-1].lower() in ("1", "true", "yes")
    case = query.get("case", [None])[-1]
    if not path:
        raise SerialException(f"{url}: no trace path")
    return path, partial, case


class ReplaySerial(UrlSerialBase):
    """pyserial port serving a ``Trace`` (see module doc)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:  # pyserial's
        self.trace: Trace | None = None
        self.partial = False
        self._next = 0
        self._sent = bytearray()  # bytes of the current expected tx written so far
        self._rx = bytearray()
        self._failed = False  # a mismatch was raised: close() must not mask it
        super().__init__(*args, **kwargs)

    def open(self) -> None:
        if self._port is None:
            raise SerialException("port must be configured before it can be used")
        path, self.partial, case = parse_replay_url(str(self._port))
        try:
            self.trace = load_exchanges(path, case)
        except ArmctlError as exc:
            raise SerialException(f"{self._port}: {exc}") from None
        self._next = 0
        self._sent.clear()
        self._rx.clear()
        self.is_open = True

    @property
    def played(self) -> int:
        """Exchanges fully played so far."""
        return self._next

    @property
    def remaining(self) -> int:
        return len(self.trace.exchanges) - self._next if self.trace else 0

    def _loaded(self) -> Trace:
        """The trace being played (the port is open)."""
        if self.trace is None:
            raise PortNotOpenError()
        return self.trace

    def _where(self) -> str:
        trace = self._loaded()
        return f"{trace.source}: exchange {self._next + 1} of {len(trace.exchanges)}"

    def _mismatch(self, actual: bytes) -> TraceMismatchError:
        self._failed = True
        trace = self._loaded()
        version = trace.version
        if self._next >= len(trace.exchanges):
            return TraceMismatchError(
                f"{trace.source}: the driver wrote more than was recorded "
                f"({len(trace.exchanges)} exchange(s), all played)\n"
                f"  actual:   {describe(actual, version)}")
        expected = trace.exchanges[self._next].tx
        return TraceMismatchError(
            f"{self._where()}: the driver sent different bytes\n"
            f"  expected: {describe(expected, version)}\n"
            f"  actual:   {describe(actual, version)}")

    def write(self, data: bytes | bytearray | memoryview) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        data = bytes(data)
        exchanges = self._loaded().exchanges
        pos = 0
        while pos < len(data):
            if self._next >= len(exchanges):
                raise self._mismatch(bytes(self._sent) + data[pos:])
            expected = exchanges[self._next].tx
            need = len(expected) - len(self._sent)
            piece = data[pos:pos + need]
            if expected[len(self._sent):len(self._sent) + len(piece)] != piece:
                raise self._mismatch(bytes(self._sent) + data[pos:])
            self._sent += piece
            pos += len(piece)
            if len(self._sent) == len(expected):
                rx = exchanges[self._next].rx
                if rx:
                    self._rx += rx
                self._sent.clear()
                self._next += 1
        return len(data)

    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise PortNotOpenError()
        out = bytes(self._rx[:size])
        del self._rx[:size]
        return out

    def reset_input_buffer(self) -> None:
        self._rx.clear()

    def close(self) -> None:
        if not self.is_open:
            return
        self.is_open = False
        if self.trace is None or self.partial or self._failed:
            return
        if self._sent:
            expected = self.trace.exchanges[self._next].tx
            raise TraceMismatchError(
                f"{self._where()}: closed after a partial write {to_hex(bytes(self._sent))}\n"
                f"  expected: {describe(expected, self.trace.version)}")
        if self.remaining:
            nxt = self.trace.exchanges[self._next].tx
            raise TraceMismatchError(
                f"{self.trace.source}: closed with {self.remaining} recorded exchange(s) "
                f"unplayed (use ?partial=1 to allow that)\n"
                f"  next expected: {describe(nxt, self.trace.version)}")
