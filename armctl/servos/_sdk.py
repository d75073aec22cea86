"""Glue between armctl and the vendor SDKs' PortHandler / PacketHandler classes.

The SDKs frame and parse packets; armctl decides what a reply means. Where an SDK is wrong,
the fix lives here (numbers refer to "SDK quirks and bugs" in the protocol reference):

* :class:`PortMixin` -- ports are opened through :func:`armctl.servos.ports.open_port` (so
  ``sim://`` / ``replay://`` URLs and already-open port objects work), ``clearPort`` really
  discards stale input before every transmit (quirk 9: scservo's ``clearPort`` only flushes
  output), the reply timeout is armctl's own (wire time + adapter latency + margin instead
  of a hard-coded 16 ms latency timer), and any baud rate the port accepts can be set.
* :func:`receive` -- collects status packets for a set of ids, keeps every packet's error
  byte (quirk 5: the group classes drop it), and matches each status to the id it answers
  strictly (:class:`ReplyMatcher`): a misaddressed reply, a second answer for one id or an
  answer out of turn is never taken as data, and is reported instead of dropped silently.
* SDK exceptions (IndexError, TypeError...) and serial errors are turned into
  :class:`SdkFailure` here, so none escapes to the user (quirks 3, 4, 7).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any  # the vendor SDKs (dynamixel_sdk, scservo_sdk) and pyserial have no types

import serial

from armctl.servos.ports import open_port, physical_device, read_latency_timer


class SdkFailure(Exception):
    """A transmit or receive that did not complete (internal; the bus turns it into CommError)."""

    def __init__(self, words: str, *, kind: str = "comm", foreign: Iterable[int] = (),
                 partial: dict[int, Status] | None = None, clash: Iterable[int] = ()):
        self.words = words
        self.kind = kind  # "timeout" | "corrupt" | "tx" | "port" | "sdk" | "clash"
        self.foreign = sorted(set(foreign))
        self.partial = partial or {}
        self.clash = sorted(set(clash))  # ids claimed twice or out of turn
        super().__init__(words)


@dataclass(frozen=True)
class Status:
    """One status packet: who answered, its error byte and its data bytes."""

    servo_id: int
    error: int
    data: bytes


class PortMixin:
    """Mixed into each SDK's PortHandler (MRO: PortMixin first)."""

    # provided by the SDK's PortHandler the mixin is mixed into
    ser: Any
    baudrate: int
    getCurrentTime: Callable[[], float]
    tx_time_per_byte: float
    packet_start_time: float
    packet_timeout: float

    _last_tx = 0

    def configure(self, port: Any, *, margin_ms: float | None, latency_ms: float | None) -> None:
        """``port`` is a URL/device path or an open serial-like object."""
        self._given = None if isinstance(port, str) else port
        name = port if isinstance(port, str) else getattr(port, "port", None) or repr(port)
        self.port_name = name
        device = None if self._given is not None else physical_device(name)
        if latency_ms is None:
            # a real adapter holds replies up to its latency timer (FTDI default 16 ms);
            # a simulator or trace answers at once
            latency_ms = 0.0 if device is None else float(read_latency_timer(device) or 16)
        self.latency_ms = float(latency_ms)
        if margin_ms is None:
            margin_ms = 3.0 if device is None else 2.0
        self.margin_ms = float(margin_ms)

    # -- opening -----------------------------------------------------------------------
    def getCFlagBaud(self, baudrate: int) -> int:
        # The SDK lists allow only some rates (no 76800, 57142...); any positive rate the
        # port takes is fine for us.
        return int(baudrate) if int(baudrate) > 0 else -1

    def setupPort(self, cflag_baud: int) -> bool:
        if self.ser is not None and getattr(self.ser, "is_open", True):
            self.ser.baudrate = self.baudrate  # change speed without reopening
        elif self._given is not None:
            self.ser = self._given
            self.ser.baudrate = self.baudrate
        else:
            self.ser = open_port(self.port_name, self.baudrate)
        self.is_open = True
        self.clearPort()
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
        return True

    def closePort(self) -> None:
        if self.ser is not None:
            self.ser.close()
        self.is_open = False

    # -- fixes -------------------------------------------------------------------------
    def clearPort(self) -> None:
        """Discard every byte waiting in the input (stale replies), not just flush output."""
        ser = self.ser
        ser.reset_input_buffer()
        # Bytes still held by the adapter's latency buffer arrive after the reset: drain
        # what is already visible (bounded, never blocks: the port has timeout 0).
        for _ in range(4):
            waiting = getattr(ser, "in_waiting", 0)
            if not waiting:
                break
            ser.read(waiting)

    def writePort(self, packet: list[int]) -> int:
        self._last_tx = len(packet)
        return self.ser.write(bytes(packet))

    def setPacketTimeout(self, packet_length: int) -> None:
        # The wait starts when write() returns, before the instruction has left the UART:
        # count its wire time too (the SDK does not), then the reply's, latency and margin.
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = (self.tx_time_per_byte * (packet_length + self._last_tx)
                               + 2.0 * self.latency_ms + self.margin_ms)

    def wire_ms(self, nbytes: int) -> float:
        return self.tx_time_per_byte * nbytes


def call(fn: Callable[..., Any], *args: Any) -> Any:
    """Call an SDK function; SDK crashes and serial errors become SdkFailure."""
    try:
        return fn(*args)
    except serial.SerialException as exc:
        raise SdkFailure(f"serial port error: {exc}", kind="port") from None
    except OSError as exc:
        raise SdkFailure(f"serial port error: {exc}", kind="port") from None
    except (IndexError, TypeError, KeyError, ValueError, AttributeError) as exc:
        raise SdkFailure(f"the SDK failed inside {getattr(fn, '__name__', fn)}: "
                         f"{type(exc).__name__}: {exc}", kind="sdk") from None


@dataclass(frozen=True)
class Layout:
    """Where ID, LEN, ERR and the data sit in a status packet of one packet version."""

    version: int  # 1 (Dynamixel 1.0, Feetech) or 2 (Dynamixel 2.0)

    def parse(self, pkt: list[int]) -> Status:
        if self.version == 2:
            length = pkt[5] | (pkt[6] << 8)
            return Status(pkt[4], pkt[8], bytes(pkt[9:9 + length - 4]))
        length = pkt[3]
        return Status(pkt[2], pkt[4], bytes(pkt[5:5 + length - 2]))


class ReplyMatcher:
    """Match status packets to the ids asked, strictly (a reply is only its own servo's).

    A status is taken as data only when it carries an id that was asked and has not
    answered yet. Anything else is a *stray* and never data:

    * an id nobody asked -- a misaddressed reply (``foreign``);
    * a second status for one id -- two servos claim one id, or one answers with
      another's: no status of this exchange can be attributed, so :meth:`offer` raises
      ``SdkFailure(kind="clash")`` and nothing of the exchange is kept.

    Servos answer a sync or bulk read in parameter order, but a late reply may come after
    a later id's (the project accepts that order, SDK quirk 5). An exchange that came out
    of turn *and* lacks an answer is not trusted either (:meth:`trusted`): a misaddressed
    reply could then sit in the silent servo's place, so none of it is kept.

    ``on_stray(id, why)`` is told about every stray (the bus counts them). A broadcast
    PING, where every servo answers for itself, passes ``strict=False``: a second answer
    for one id is skipped (the first stays), not a clash.
    """

    def __init__(self, ids: Iterable[int], *, strict: bool = True,
                 on_stray: Callable[[int, str], None] | None = None):
        self.ids = list(ids)
        self._turn_of = {sid: n for n, sid in enumerate(self.ids)}
        self.strict = strict
        self.got: dict[int, Status] = {}
        self.foreign: list[int] = []
        self.out_of_turn = False
        self._turn = -1
        self._on_stray = on_stray

    @property
    def complete(self) -> bool:
        return len(self.got) == len(self._turn_of)

    def missing(self) -> list[int]:
        return [i for i in self.ids if i not in self.got]

    def offer(self, status: Status) -> bool:
        """Take ``status`` as its id's answer (True), skip it as a misaddressed reply
        (False), or raise ``SdkFailure(kind="clash")``."""
        sid = status.servo_id
        turn = self._turn_of.get(sid)
        if turn is None:
            self._stray(sid, "not asked")
            self.foreign.append(sid)
            return False
        if sid in self.got:
            self._stray(sid, "second answer")
            if not self.strict:
                return False
            self._clash(f"two status packets carry id {sid}", sid)
        self.out_of_turn |= turn < self._turn
        self.got[sid] = status
        self._turn = max(self._turn, turn)
        return True

    def trusted(self) -> dict[int, Status]:
        """The answers of an incomplete exchange that may be kept: all of them, unless
        they came out of turn (then none)."""
        return {} if self.out_of_turn and self.strict else dict(self.got)

    def _stray(self, sid: int, why: str) -> None:
        if self._on_stray is not None:
            self._on_stray(sid, why)

    def _clash(self, words: str, sid: int) -> None:
        raise SdkFailure(f"{words} (asked: ids {self.ids})", kind="clash", clash=[sid],
                         foreign=self.foreign)


def receive(port: Any, ph: Any, layout: Layout, ids: list[int], result_words: Callable[[int], str],
            success: int, timeout_code: int,
            restart: Callable[[], None] | None = None, *, strict: bool = True,
            on_stray: Callable[[int, str], None] | None = None) -> dict[int, Status]:
    """Collect one status packet per id in ``ids`` before the port's timeout, matched
    strictly by :class:`ReplyMatcher` (``strict=False`` for a broadcast PING).

    Raises SdkFailure when anything is missing, with the packets that may be kept in
    ``partial`` and misaddressed ids in ``foreign``; on a clash (two answers for one id)
    the rest of the exchange is drained and nothing is kept.
    """
    match = ReplyMatcher(ids, strict=strict, on_stray=on_stray)
    while not match.complete:
        pkt, result = _rx_packet(port, ph, layout)
        if result != success:
            kind = "timeout" if result == timeout_code else "corrupt"
            raise SdkFailure(f"{result_words(result)} (no valid answer from id(s) "
                             f"{match.missing()})", kind=kind, foreign=match.foreign,
                             partial=match.trusted())
        try:
            taken = match.offer(call(layout.parse, pkt))
        except SdkFailure as failure:
            if failure.kind == "clash":
                _drain(port, ph, layout, success, len(ids))
            raise
        if taken and restart is not None:  # wait afresh for the next answer (quiet line)
            restart()
    port.is_using = False
    return match.got


def _rx_packet(port: Any, ph: Any, layout: Layout) -> tuple[list[int], int]:
    if layout.version == 2:
        return call(ph.rxPacket, port, False)
    return call(ph.rxPacket, port)


def _drain(port: Any, ph: Any, layout: Layout, success: int, limit: int) -> None:
    """Read (and drop) what is still coming of this exchange, until the line is quiet, so
    none of it is taken for the next exchange's answer."""
    for _ in range(limit + 1):
        try:
            _pkt, result = _rx_packet(port, ph, layout)
        except SdkFailure:
            break
        if result != success:
            break
    port.is_using = False
