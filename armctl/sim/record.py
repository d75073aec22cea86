"""``record://TRACE?port=DEVICE_OR_URL[&protocol=dxl2]`` : record any port as you use it.

Opens the inner port (a device path such as ``/dev/ttyUSB0`` or any pyserial URL) and
writes every exchange to TRACE (JSON Lines, see ``armctl.sim.trace``). Because it is a
URL, it works wherever armctl (or any pyserial program) takes a port:

    armctl scan --port "record://scan.jsonl?port=/dev/ttyUSB0"
"""

from __future__ import annotations

from typing import Any  # Any: pyserial's constructor arguments (untyped)
from urllib.parse import parse_qs, urlsplit

import serial
from serial import PortNotOpenError, SerialException

from armctl.sim.serialbase import UrlSerialBase
from armctl.sim.trace import TraceRecorder


def parse_record_url(url: str) -> tuple[str, str, str | None]:
    """(trace path, inner port, protocol) of a ``record://`` URL."""
    parts = urlsplit(url)
    if parts.scheme.lower() != "record":
        raise SerialException(f"expected a record://TRACE?port=... URL, got {url!r}")
    path = parts.netloc + parts.path
    query = parse_qs(parts.query)
    if not path or "port" not in query:
        raise SerialException(f"{url}: needs a trace path and ?port=DEVICE_OR_URL")
    return path, query["port"][-1], query.get("protocol", [None])[-1]


class RecordSerial(UrlSerialBase):
    """A pyserial port that forwards to an inner port through a ``TraceRecorder``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:  # pyserial's
        self._rec: TraceRecorder | None = None
        super().__init__(*args, **kwargs)

    def open(self) -> None:
        if self._port is None:
            raise SerialException("port must be configured before it can be used")
        path, inner_url, protocol = parse_record_url(str(self._port))
        inner = serial.serial_for_url(inner_url, baudrate=self._baudrate, timeout=self._timeout)
        self._rec = TraceRecorder(inner, path, protocol=protocol)
        self.is_open = True

    def _reconfigure_port(self) -> None:
        if self._rec is not None:
            self._rec.wrapped.baudrate = self._baudrate
            self._rec.wrapped.timeout = self._timeout

    def _live(self) -> TraceRecorder:
        if not self.is_open or self._rec is None:
            raise PortNotOpenError()
        return self._rec

    def write(self, data: bytes | bytearray | memoryview) -> int:
        return self._live().write(data)

    def read(self, size: int = 1) -> bytes:
        return self._live().read(size)

    @property
    def in_waiting(self) -> int:
        return self._live().wrapped.in_waiting

    def reset_input_buffer(self) -> None:
        self._live().reset_input_buffer()

    def reset_output_buffer(self) -> None:
        self._live().wrapped.reset_output_buffer()

    def flush(self) -> None:
        self._live().wrapped.flush()

    def close(self) -> None:
        if self.is_open and self._rec is not None:
            self._rec.close()
        self.is_open = False
