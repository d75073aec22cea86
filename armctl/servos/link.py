"""The link to the servos: one exchange at a time on the port, tried by policy, failed in words.

A :class:`Link` owns the port and the SDK's packet handler. Every exchange runs through
:meth:`Link.attempt`: under the bus lock and with signals deferred (a write is never cut
from its reply), the port checked open and the SDK's stuck "in use" flag cleared before
each try, retried as the caller's :class:`RetryPolicy` budget says, counted in
:class:`BusStats`, and a failure turned into a :class:`~armctl.errors.BusError` subclass
naming the joint, servo id, register, the SDK result in words and the number of tries.

A backend (:mod:`.dynamixel`, :mod:`.feetech`) subclasses the link to name its SDK: the
port and packet handler classes and the result codes. The instruction packets themselves
are :mod:`.packets`'.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar  # Any: the vendor SDKs and pyserial (untyped)

from armctl.endings import deferred
from armctl.errors import CommError, IdClashError, ServoFaultError
from armctl.servos._sdk import Layout, SdkFailure, Status, call, receive
from armctl.servos.roster import Roster

T = TypeVar("T")


def sdk_packet(framing: int, servo_id: int, inst: int, params: Iterable[int] = ()) -> list[int]:
    """An instruction packet as an SDK's ``txPacket`` takes it: ID, LEN, INST and the
    parameters in place; header and checksum / CRC bytes are left for it to fill in."""
    params = list(params)
    if framing == 2:
        length = len(params) + 3
        return [0, 0, 0, 0, servo_id, length & 0xFF, length >> 8, inst, *params, 0, 0]
    return [0, 0, servo_id, len(params) + 2, inst, *params, 0]


@dataclass(frozen=True)
class RetryPolicy:
    """How often a failed exchange is tried again (attempts = 1 + retries)."""

    read_retries: int = 2
    write_retries: int = 2
    backoff_s: float = 0.0

    def attempts(self, *, idempotent: bool, read: bool) -> int:
        if not idempotent:
            return 1
        return 1 + max(0, self.read_retries if read else self.write_retries)


@dataclass
class BusStats:
    """Counters a long-running loop can watch.

    ``stray_replies`` counts status packets never taken as data (an id nobody asked, a
    second answer for one id, an answer out of turn); ``stray_ids`` counts them by the id
    they carried; ``id_clashes`` counts exchanges thrown away because two statuses
    claimed one id or one came out of turn.
    """

    exchanges: int = 0
    retries: int = 0
    failures: int = 0
    stray_replies: int = 0
    id_clashes: int = 0
    stray_ids: dict[int, int] = field(default_factory=dict)


class Link:
    """The port, its packet handler and the retry loop (a backend subclasses it)."""

    # the vendor SDK module and its result codes (set by the backend)
    sdk_module: ClassVar[Any] = None
    success: ClassVar[int]
    timeout_code: ClassVar[int]
    # the SDK's PortHandler / PacketHandler (third-party objects), made by _open_port
    port_handler: Any
    packet_handler: Any

    def __init__(self, roster: Roster, port: Any, baudrate: int, retry: RetryPolicy, *,
                 margin_ms: float | None, latency_ms: float | None) -> None:
        self.roster = roster
        self.family = roster.family
        self.layout = Layout(self.family.framing)
        self.baudrate = int(baudrate)
        self.retry = retry
        self.stats = BusStats()
        self.lock = threading.RLock()
        self._open_port(port, margin_ms, latency_ms)
        self.port_name: str = self.port_handler.port_name
        self.is_open = False

    # -- the port ------------------------------------------------------------------------
    def _open_port(self, port: Any, margin_ms: float | None, latency_ms: float | None) -> None:
        raise NotImplementedError

    def open(self) -> None:
        """Open the port at the bus's baud rate (no packet is sent)."""
        if not self.is_open:
            try:
                ok = self.port_handler.setBaudRate(self.baudrate)
            except SdkFailure as exc:
                raise CommError(f"cannot open {self.port_name}: {exc.words}",
                                result=exc.words) from None
            if not ok:
                raise CommError(f"port {self.port_name} refused baud rate {self.baudrate}",
                                result="baud rate refused")
            self.is_open = True

    def close(self) -> None:
        if self.is_open:
            self.is_open = False
            self.port_handler.closePort()

    def set_baudrate(self, baudrate: int) -> None:
        """Change the host side's baud rate (servos are not told)."""
        self.baudrate = int(baudrate)
        if not self.port_handler.setBaudRate(self.baudrate):
            raise CommError(f"port {self.port_name} refused baud rate {self.baudrate}",
                            result="baud rate refused")

    # -- the retry loop ------------------------------------------------------------------
    def begin(self, attempt: int, servo_id: int | None, register: str | None, what: str) -> None:
        """Before every try: the port must be open; clear the SDK's stuck "in use" flag."""
        if not self.is_open:
            raise CommError(f"{what}: the bus is not open (use `with open_bus(...)`)",
                            servo_id=servo_id, register=register, result="port closed", tries=0)
        # A failed exchange can leave the SDK's "port in use" flag set: clear it.
        self.port_handler.is_using = False
        self.stats.exchanges += 1
        if attempt > 1:
            self.stats.retries += 1
            if self.retry.backoff_s:
                time.sleep(self.retry.backoff_s)

    def attempt(self, fn: Callable[[], T], *, servo_id: int | None, register: str | None,
                what: str, attempts: int) -> T:
        """``fn()`` (one exchange) tried up to ``attempts`` times; CommError (IdClashError
        when replies clashed) after the last failure."""
        last = SdkFailure("not tried", kind="comm")
        clash: SdkFailure | None = None
        # one exchange at a time (packets of two threads must not interleave), and a signal
        # waits for its end: a write is never cut from its reply
        with self.lock, deferred():
            for attempt in range(1, attempts + 1):
                self.begin(attempt, servo_id, register, what)
                try:
                    return fn()
                except SdkFailure as failure:
                    last = failure
                    if failure.kind == "clash":
                        self.stats.id_clashes += 1
                        clash = failure
        self.stats.failures += 1
        raise self.comm_error(last, servo_id, register, attempts, what, clash)

    def tx(self, fn: Callable[..., int], *args: Any) -> None:
        """Transmit through the SDK function ``fn`` (SdkFailure unless it succeeded)."""
        result = call(fn, self.port_handler, *args)
        if result != self.success:
            self.port_handler.is_using = False
            raise SdkFailure(self.result_words(result), kind="tx")

    def rx(self, ids: list[int], restart: Callable[[], None] | None = None, *,
           strict: bool = True) -> dict[int, Status]:
        """Status packets of ``ids``, matched strictly (see :class:`ReplyMatcher`).
        Strays are counted in ``stats``, except for a broadcast (``strict=False``), where
        answers from anyone are expected."""
        return receive(self.port_handler, self.packet_handler, self.layout, ids,
                       self.result_words, self.success, self.timeout_code, restart,
                       strict=strict,
                       on_stray=self.note_stray if strict else None)

    def rx_one_of(self, ids: list[int]) -> Status:
        """One status from any of ``ids`` (an id write may be answered by the new id)."""
        if len(ids) == 1:
            return self.rx(ids)[ids[0]]
        try:
            self.rx(ids)
        except SdkFailure as failure:
            if failure.partial:
                return next(iter(failure.partial.values()))
            raise
        raise SdkFailure("two answers to one write", kind="corrupt")

    def check(self, servo_id: int, status: Status, register: str | None, tries: int,
              size: int | None) -> None:
        """Raise for a status error byte, or for data of the wrong length (SDK quirk 4)."""
        if status.error:
            raise self.fault(servo_id, register,
                             self.roster.error_flags(servo_id, status.error), tries)
        if size is not None and len(status.data) != size:
            raise SdkFailure(f"status packet carries {len(status.data)} data byte(s), "
                             f"expected {size}", kind="corrupt")

    def note_stray(self, servo_id: int, why: str) -> None:
        self.stats.stray_replies += 1
        self.stats.stray_ids[servo_id] = self.stats.stray_ids.get(servo_id, 0) + 1

    def status_bytes(self, data_len: int) -> int:
        """Bytes of a status packet carrying ``data_len`` data bytes."""
        return data_len + self.family.status_overhead

    # -- failures in words ---------------------------------------------------------------
    def result_words(self, code: int) -> str:
        """An SDK result code in words, e.g. "COMM_RX_TIMEOUT (There is no status packet)"."""
        text = (self.packet_handler.getTxRxResult(code) or "").replace("[TxRxResult] ", "")
        names = [n for n in dir(self.sdk_module) if n.startswith("COMM_")
                 and getattr(self.sdk_module, n) == code] if self.sdk_module else []
        name = names[0] if names else f"result {code}"
        return f"{name} ({text.rstrip('!')})" if text else name

    def fault(self, servo_id: int, register: str | None, flags: list[str], tries: int,
              value: dict[str, int] | None = None) -> ServoFaultError:
        """The error for a servo whose status reports ``flags`` (with what to do)."""
        hints = []
        if "access_error" in flags:
            hints.append("EEPROM registers can only be written with torque off, and read-only "
                         "registers never")
        if "data_limit_error" in flags or "data_range_error" in flags:
            hints.append("the value is outside what the servo accepts (its limit registers)")
        if "hardware_alert" in flags:
            hints.append("the servo latched a hardware error: bus.health() names it, "
                         "bus.recover() reboots it")
        hint = f" ({'; '.join(hints)})" if hints else ""
        return ServoFaultError(f"{self.roster.who(servo_id)} {register or ''}: servo reports "
                               f"{', '.join(flags)}{hint}", flags=flags, value=value,
                               joint=self.roster.names.get(servo_id), servo_id=servo_id,
                               register=register, result="status error: " + ", ".join(flags),
                               tries=tries)

    def comm_error(self, failure: SdkFailure, servo_id: int | None, register: str | None,
                   tries: int, what: str, clash: SdkFailure | None = None
                   ) -> CommError | IdClashError:
        """The error for an exchange that failed ``tries`` times (``clash``: replies that
        cannot all be the asked servos' own)."""
        if clash is not None:
            return self.clash_error(clash, servo_id, register, tries, what)
        extra = ""
        if failure.foreign:
            extra = (f"; answers came from id(s) {failure.foreign} instead: two servos may share "
                     "an id, or the configured id is wrong (`armctl scan`)")
        elif failure.kind == "timeout":
            extra = (f"; check power, cable, id and baud rate (bus at {self.baudrate} bit/s): "
                     f"`armctl scan --port {self.port_name}`")
        names = self.roster.names
        return CommError(f"{self.roster.who(servo_id)} {register or ''}: {what} failed after "
                         f"{tries} {'try' if tries == 1 else 'tries'}: {failure.words}{extra}",
                         joint=names.get(servo_id) if servo_id is not None else None,
                         servo_id=servo_id, register=register, result=failure.words, tries=tries)

    def clash_error(self, clash: SdkFailure, servo_id: int | None, register: str | None,
                    tries: int, what: str) -> IdClashError:
        ids = clash.clash
        who = ", ".join(self.roster.who(i) for i in ids)
        sid = ids[0] if len(ids) == 1 else servo_id
        return IdClashError(
            f"{what} of {register or 'status'}: replies do not match the servos asked "
            f"({clash.words}): no data of that exchange is used. {who}: two servos may share "
            f"id {', '.join(map(str, ids))}, or one answers with another's id; power them one "
            f"at a time and `armctl scan --port {self.port_name}` to find the double",
            ids=ids, joint=self.roster.names.get(sid) if sid is not None else None,
            servo_id=sid, register=register, result="id clash: " + clash.words, tries=tries)
