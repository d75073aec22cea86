"""Packet traces: record what goes over any port, load traces and fixture files.

Format (JSON Lines, the contract shared with the rest of armctl)::

    {"protocol": "dxl2", "baudrate": 1000000, "port": "/dev/ttyUSB0"}
    {"t": 0.0012, "tx": "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15", "rx": "FF FF FD ..."}
    {"t": 0.0050, "tx": "FF FF FD 00 FE ...", "rx": null}

One line per exchange: ``tx`` is one write of the host, ``rx`` every byte that arrived
until the host's next write (``null`` when nothing did), ``t`` seconds since recording
began. Hex as in the protocol fixtures: uppercase, space separated.

``TraceRecorder(port, path)`` wraps any pyserial-like port (a real device, ``sim://``)
and passes everything through. ``load_exchanges(path, case=None)`` reads a trace, or one
case of a fixture file (``tests/fixtures/protocol/*.json``).
"""

from __future__ import annotations

import contextlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any  # Any: the wrapped pyserial port and its attributes (untyped)

from armctl.errors import ConfigError
from armctl.protocol.families import FAMILIES
from armctl.protocol.framing import from_hex, to_hex
from armctl.sim.decode import guess_version

# fixture file "protocol" values -> armctl protocol names
_FIXTURE_PROTOCOLS = {
    "dynamixel_protocol_1.0": "dxl1",
    "dynamixel_protocol_2.0": "dxl2",
    "feetech_sts": "sts",
    "feetech_scs": "scs",
}


@dataclass(frozen=True)
class Exchange:
    """One host write and what came back (None: nothing at all)."""

    tx: bytes
    rx: bytes | None
    t: float = 0.0


@dataclass(frozen=True)
class Trace:
    protocol: str | None
    baudrate: int | None
    port: str | None
    exchanges: tuple[Exchange, ...]
    source: str

    @property
    def version(self) -> int:
        fam = FAMILIES.get(self.protocol or "")
        if fam is not None:
            return fam.framing
        return guess_version(self.exchanges[0].tx) if self.exchanges else 1


class TraceRecorder:
    """Wrap ``port`` and write every exchange to ``path`` (JSON Lines, see module doc).

    ``protocol`` ("dxl1" | "dxl2" | "sts" | "scs") goes into the header; when omitted it
    is guessed from the first packet ("dxl2" or "v1"). Attribute access not defined here
    (``baudrate``, ``timeout``, ``port``...) goes to the wrapped port.
    """

    def __init__(self, port: Any, path: str | Path, *, protocol: str | None = None) -> None:
        self._port = port
        self.path = Path(path)
        self.protocol = protocol
        self._file = self.path.open("w", encoding="utf-8")
        self._start = time.monotonic()
        self._tx: bytes | None = None
        self._t = 0.0
        self._rx = bytearray()
        self._header_written = False
        self.count = 0

    # pass-through of everything else (settings, properties) to the real port
    def __getattr__(self, name: str) -> Any:
        return getattr(self._port, name)

    def __setattr__(self, name: str, value: Any) -> None:
        if name.startswith("_") or name in ("path", "protocol", "count"):
            object.__setattr__(self, name, value)
        else:
            setattr(self._port, name, value)

    @property
    def wrapped(self) -> Any:
        return self._port

    def _header(self, first_tx: bytes) -> None:
        if self._header_written:
            return
        proto = self.protocol or ("dxl2" if guess_version(first_tx) == 2 else "v1")
        head = {"protocol": proto, "baudrate": getattr(self._port, "baudrate", None),
                "port": str(getattr(self._port, "port", None) or getattr(self._port, "name", ""))}
        self._file.write(json.dumps(head) + "\n")
        self._header_written = True

    def _flush_exchange(self) -> None:
        if self._tx is None:
            return
        line = {"t": round(self._t, 6), "tx": to_hex(self._tx),
                "rx": to_hex(bytes(self._rx)) if self._rx else None}
        self._file.write(json.dumps(line) + "\n")
        self._file.flush()
        self.count += 1
        self._tx = None
        self._rx.clear()

    def _drain(self) -> None:
        """Attribute bytes that already arrived to the current exchange before discarding."""
        waiting = getattr(self._port, "in_waiting", 0)
        if waiting and self._tx is not None:
            self._rx += self._port.read(waiting)
            return
        if waiting:
            self._port.read(waiting)

    # ---- the port interface --------------------------------------------------------
    def write(self, data: bytes | bytearray | memoryview) -> int:
        data = bytes(data)
        self._flush_exchange()
        self._header(data)
        self._tx = data
        self._t = time.monotonic() - self._start
        return self._port.write(data)

    def read(self, size: int = 1) -> bytes:
        got = self._port.read(size)
        if got and self._tx is not None:
            self._rx += got
        return got

    def reset_input_buffer(self) -> None:
        self._drain()
        self._port.reset_input_buffer()

    def close(self) -> None:
        # the port may already be gone (unplugged adapter): keep the trace regardless
        with contextlib.suppress(OSError, ValueError):
            self._drain()
        self._flush_exchange()
        self._file.close()
        self._port.close()

    def __enter__(self) -> TraceRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------
# loading


def _load_jsonl(path: Path) -> Trace:
    lines = [ln for ln in path.read_text("utf-8").splitlines() if ln.strip()]
    if not lines:
        raise ConfigError("empty trace file (no header line)", path=str(path))
    try:
        head = json.loads(lines[0])
        rows = [json.loads(ln) for ln in lines[1:]]
    except json.JSONDecodeError as exc:
        raise ConfigError(f"not JSON Lines: {exc}", path=str(path)) from None
    if "tx" in head:
        raise ConfigError("first line must be the header {protocol, baudrate, port}",
                          path=str(path))
    exchanges = []
    for n, row in enumerate(rows, start=2):
        try:
            exchanges.append(Exchange(from_hex(row["tx"]) or b"", from_hex(row.get("rx")),
                                      float(row.get("t", 0.0))))
        except (KeyError, ValueError, TypeError) as exc:
            raise ConfigError(f"line {n}: bad exchange ({exc})", path=str(path)) from None
    return Trace(head.get("protocol"), head.get("baudrate"), head.get("port"),
                 tuple(exchanges), str(path))


def _load_fixture(path: Path, case: str | None) -> Trace:
    data = json.loads(path.read_text("utf-8"))
    cases = {c["name"]: c for c in data.get("cases", [])}
    if case is None:
        raise ConfigError(f"a fixture file holds many cases; pick one with ?case=NAME "
                          f"(cases: {', '.join(cases)})", path=str(path))
    if case not in cases:
        raise ConfigError(f"no case {case!r} (cases: {', '.join(cases)})", path=str(path))
    c = cases[case]
    if c.get("exchanges"):
        pairs = [(e["tx_hex"], e.get("rx_hex")) for e in c["exchanges"]]
    elif c.get("tx_hex"):
        pairs = [(c["tx_hex"], c.get("rx_hex"))]
    else:
        pairs = []  # the SDK sends nothing for this case
    exchanges = tuple(Exchange(from_hex(tx) or b"", from_hex(rx)) for tx, rx in pairs)
    protocol = _FIXTURE_PROTOCOLS.get(data.get("protocol", ""))
    return Trace(protocol, None, None, exchanges, f"{path}#{case}")


def load_exchanges(path: str | Path, case: str | None = None) -> Trace:
    """A JSONL trace, or one ``case`` of a fixture JSON file (ConfigError when unreadable)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("trace file not found", path=str(p))
    if p.suffix == ".json":  # fixture files are one JSON document; traces are .jsonl
        return _load_fixture(p, case)
    return _load_jsonl(p)
