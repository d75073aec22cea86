"""ServoBus: one interface to a chain of serial bus servos, over the vendor SDKs.

Registers are addressed by *name* (the snake_case names of the control tables); values are
raw register units, sign-decoded where the register is signed. SI units live one layer up
(:mod:`armctl.servos.calibration`).

Policy owned here, not by call sites:

* retries: reads and idempotent writes are retried (``RetryPolicy``, default 2 retries);
  an id or baud change, a reboot and anything else with a side effect is tried once;
* every transmit starts from an input buffer emptied of stale bytes;
* every failure is a :class:`~armctl.errors.BusError` subclass naming joint, servo id,
  register, the SDK result in words and the number of tries;
* every status packet's error byte is checked, in sync and bulk reads too.

Backends (:mod:`.dynamixel`, :mod:`.feetech`) only say which SDK classes to use and what
the protocol lacks. Settings (EEPROM, id/baud, modes, profiles) live in :mod:`.settings`,
health/recovery/handshake in :mod:`.upkeep`; both are mixed into :class:`ServoBus`.
``open_bus`` itself sends nothing: every packet belongs to a call.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

from armctl.endings import deferred
from armctl.errors import BusError, CommError, ConfigError, IdClashError, ServoFaultError
from armctl.protocol import instructions as inst
from armctl.protocol import tables
from armctl.protocol.families import ProtocolFamily, family
from armctl.protocol.tables import Register, RegisterError
from armctl.servos._sdk import Layout, SdkFailure, Status, call, receive
from armctl.servos.settings import SettingsMixin
from armctl.servos.upkeep import UpkeepMixin

# Registers whose write changes how the servo is addressed: never retried blindly.
NOT_IDEMPOTENT = frozenset({"id", "baud_rate"})
# Registers that follow the joint's direction (mirrored for a "mirrored" shadow servo).
DIRECTIONAL = frozenset({"goal_position"})
SIGNED_DIRECTIONAL = frozenset({"goal_velocity", "goal_speed", "goal_current", "goal_pwm"})

# Registers whose direction bit the family may name (ProtocolFamily.speed_load_sign_bit).
_SPEED_LOAD = frozenset({"present_speed", "present_load"})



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


@dataclass(frozen=True)
class ServoInfo:
    """A servo found by ping or scan."""

    servo_id: int
    model_number: int
    model: str | None
    firmware: int | None
    baudrate: int
    protocol: str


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


class ServoBus(SettingsMixin, UpkeepMixin):
    """Base class of the SDK-backed buses. Use :func:`armctl.servos.open_bus`."""

    protocol: str = ""  # set by the backend before ServoBus.__init__; the rest follows
    family: ProtocolFamily
    layout: Layout
    has_sync_read: bool
    has_reboot: bool

    # set by the backend constructor
    port_handler: Any
    packet_handler: Any
    success: int
    timeout_code: int

    def __init__(self, port: Any, baudrate: int = 1_000_000,
                 servos: Mapping[int, str] | None = None, *,
                 retries: int | RetryPolicy | None = None, timeout: float | None = None,
                 joints: Mapping[int, str] | None = None, shadows: Mapping[int, Any] | None = None,
                 latency_ms: float | None = None):
        self.family = family(self.protocol)
        self.layout = Layout(self.family.framing)
        self.has_sync_read = self.family.sync_read
        self.has_reboot = self.family.reboot
        self.baudrate = int(baudrate)
        if isinstance(retries, RetryPolicy):
            self.retry = retries
        elif retries is None:
            self.retry = RetryPolicy()
        else:
            self.retry = RetryPolicy(int(retries), int(retries))
        self.models: dict[int, tables.ModelTable] = {}
        self.names: dict[int, str] = dict(joints or {})
        self.shadows: dict[int, Any] = {}
        self.stats = BusStats()
        self._torque: dict[int, bool] = {}
        self._lock = threading.RLock()
        for sid, model in (servos or {}).items():
            self.add_servo(sid, model)
        for primary, shadow in (shadows or {}).items():
            self.add_shadow(primary, shadow)
        self._open_port(port, None if timeout is None else timeout * 1000.0, latency_ms)
        self.port_name = self.port_handler.port_name
        self._open = False

    # -- servo list ------------------------------------------------------------------
    def add_servo(self, servo_id: int, model: str | tables.ModelTable) -> None:
        """Declare servo ``servo_id`` as ``model`` (a name as in the control tables)."""
        table = model if isinstance(model, tables.ModelTable) else tables.get_model(str(model))
        if table.protocol != self.protocol:
            raise ConfigError(f"servo {servo_id}: model {table.name} speaks {table.protocol}, "
                              f"this bus is {self.protocol}")
        if int(servo_id) not in self.family.ids:
            raise ConfigError(f"servo id {servo_id} out of range for {self.protocol}")
        self.models[int(servo_id)] = table

    def add_shadow(self, primary: int, shadow: Any) -> None:
        """Make ``shadow`` (``.id``, ``.model``, ``.direction``, ``.mode``) follow ``primary``."""
        mode = getattr(shadow, "mode", "mirrored")
        if mode not in ("mirrored", "secondary-id"):
            raise ConfigError(f"shadow of servo {primary}: mode {mode!r} is not "
                              "'mirrored' or 'secondary-id'")
        if mode == "secondary-id" and not self.family.secondary_id:
            raise ConfigError(f"shadow of servo {primary}: the secondary-id mechanism exists only "
                              "on Dynamixel Protocol 2.0; use mode = 'mirrored'")
        self.add_servo(int(shadow.id), shadow.model)
        self.shadows[int(primary)] = shadow
        self.names.setdefault(int(shadow.id), f"{self.names.get(int(primary), primary)} (shadow)")

    def model(self, servo_id: int) -> tables.ModelTable:
        try:
            return self.models[int(servo_id)]
        except KeyError:
            raise ConfigError(f"servo id {servo_id} is not declared on this bus (declared: "
                              f"{sorted(self.models)}); pass it in servos={{id: model}}") from None

    def register(self, servo_id: int, name: str) -> Register:
        """The named register of ``servo_id``'s model (with Protocol 1.0 sign fixes)."""
        model = self.model(servo_id)
        try:
            reg = model.register(name)
        except RegisterError as exc:
            raise RegisterError(f"servo {servo_id} ({model.name}): {exc}") from None
        bit = self.family.speed_load_sign_bit
        if bit is not None and reg.name in _SPEED_LOAD and reg.signed is None:
            reg = replace(reg, signed=("sm", bit))
        return reg

    def common_register(self, name: str, ids: Iterable[int]) -> Register:
        """The register ``name`` shared by all ``ids``; RegisterError if addresses differ."""
        ids = list(ids)
        regs = {i: self.register(i, name) for i in ids}
        places = {(r.addr, r.size) for r in regs.values()}
        if len(places) > 1:
            detail = ", ".join(f"id {i} ({self.models[i].name}) at {r.addr}/{r.size} B"
                               for i, r in regs.items())
            raise RegisterError(f"one sync operation cannot span register {name!r} at different "
                                f"addresses or sizes: {detail}; split it by model")
        return regs[ids[0]]

    def _who(self, servo_id: int | None) -> str:
        if servo_id is None:
            return "bus"
        name = self.names.get(servo_id)
        return f"servo {servo_id}" + (f" ({name})" if name else "")

    # -- port ------------------------------------------------------------------------
    def _open_port(self, port: Any, margin_ms: float | None, latency_ms: float | None) -> None:
        raise NotImplementedError

    def open(self) -> ServoBus:
        """Open the port (no packet is sent). Called by ``open_bus``."""
        if not self._open:
            try:
                ok = self.port_handler.setBaudRate(self.baudrate)
            except SdkFailure as exc:
                raise CommError(f"cannot open {self.port_name}: {exc.words}",
                                result=exc.words) from None
            if not ok:
                raise CommError(f"port {self.port_name} refused baud rate {self.baudrate}",
                                result="baud rate refused")
            self._open = True
        return self

    def close(self) -> None:
        """Close the port (torque is left as it is: the Arm decides the safe state)."""
        if self._open:
            self._open = False
            self.port_handler.closePort()

    def __enter__(self) -> ServoBus:
        return self.open()

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def set_baudrate(self, baudrate: int) -> None:
        """Change the host side's baud rate (servos are not told)."""
        self.baudrate = int(baudrate)
        if not self.port_handler.setBaudRate(self.baudrate):
            raise CommError(f"port {self.port_name} refused baud rate {self.baudrate}",
                            result="baud rate refused")

    # -- error decoding ----------------------------------------------------------------
    sdk_module: ClassVar[Any] = None

    def _result_words(self, code: int) -> str:
        """An SDK result code in words, e.g. "COMM_RX_TIMEOUT (There is no status packet)"."""
        text = (self.packet_handler.getTxRxResult(code) or "").replace("[TxRxResult] ", "")
        names = [n for n in dir(self.sdk_module) if n.startswith("COMM_")
                 and getattr(self.sdk_module, n) == code] if self.sdk_module else []
        name = names[0] if names else f"result {code}"
        return f"{name} ({text.rstrip('!')})" if text else name

    def error_flags(self, servo_id: int, error: int) -> list[str]:
        """Names of what a status packet's error byte says: one flag per bit, or (2.0) the
        Alert flag ("hardware_alert") and the error number's name."""
        alert = self.family.alert_bit
        if alert is None:
            names = self.model(servo_id).error_bits
            return [names.get(b, f"bit{b}") for b in range(8) if error & (1 << b)]
        flags = ["hardware_alert"] if error & alert else []
        number = error & ~alert & 0xFF
        if number:
            flags.append(self.family.error_numbers.get(number, f"error_number_{number}"))
        return flags

    def hardware_error_flags(self, servo_id: int, value: int) -> list[str]:
        """Names of the bits set in a hardware error status (Dynamixel 70, Feetech 65)."""
        model = self.model(servo_id)
        bits = model.hardware_error_bits or model.error_bits
        return [bits.get(b, f"bit{b}") for b in range(8) if int(value) & (1 << b)]

    def _fault(self, servo_id: int, register: str | None, flags: list[str], tries: int,
               value: Any = None) -> ServoFaultError:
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
        exc = ServoFaultError(f"{self._who(servo_id)} {register or ''}: servo reports "
                              f"{', '.join(flags)}{hint}", flags=flags,
                              joint=self.names.get(servo_id), servo_id=servo_id,
                              register=register, result="status error: " + ", ".join(flags),
                              tries=tries)
        exc.value = value
        return exc

    def _comm_error(self, failure: SdkFailure, servo_id: int | None, register: str | None,
                    tries: int, what: str, clash: SdkFailure | None = None) -> CommError:
        if clash is not None:
            return self._clash_error(clash, servo_id, register, tries, what)
        extra = ""
        if failure.foreign:
            extra = (f"; answers came from id(s) {failure.foreign} instead: two servos may share "
                     "an id, or the configured id is wrong (`armctl scan`)")
        elif failure.kind == "timeout":
            extra = (f"; check power, cable, id and baud rate (bus at {self.baudrate} bit/s): "
                     f"`armctl scan --port {self.port_name}`")
        return CommError(f"{self._who(servo_id)} {register or ''}: {what} failed after {tries} "
                         f"{'try' if tries == 1 else 'tries'}: {failure.words}{extra}",
                         joint=self.names.get(servo_id) if servo_id is not None else None,
                         servo_id=servo_id, register=register, result=failure.words, tries=tries)

    def _clash_error(self, clash: SdkFailure, servo_id: int | None, register: str | None,
                     tries: int, what: str) -> IdClashError:
        ids = clash.clash
        who = ", ".join(self._who(i) for i in ids)
        sid = ids[0] if len(ids) == 1 else servo_id
        return IdClashError(
            f"{what} of {register or 'status'}: replies do not match the servos asked "
            f"({clash.words}): no data of that exchange is used. {who}: two servos may share "
            f"id {', '.join(map(str, ids))}, or one answers with another's id; power them one "
            f"at a time and `armctl scan --port {self.port_name}` to find the double",
            ids=ids, joint=self.names.get(sid) if sid is not None else None, servo_id=sid,
            register=register, result="id clash: " + clash.words, tries=tries)

    def _note_stray(self, servo_id: int, why: str) -> None:
        self.stats.stray_replies += 1
        self.stats.stray_ids[servo_id] = self.stats.stray_ids.get(servo_id, 0) + 1

    # -- the retry loop ----------------------------------------------------------------
    def _begin(self, attempt: int, servo_id: int | None, register: str | None, what: str) -> None:
        """Before every try: the port must be open; clear the SDK's stuck "in use" flag."""
        if not self._open:
            raise CommError(f"{what}: the bus is not open (use `with open_bus(...)`)",
                            servo_id=servo_id, register=register, result="port closed", tries=0)
        # A failed exchange can leave the SDK's "port in use" flag set: clear it.
        self.port_handler.is_using = False
        self.stats.exchanges += 1
        if attempt > 1:
            self.stats.retries += 1
            if self.retry.backoff_s:
                time.sleep(self.retry.backoff_s)

    def _attempt(self, fn: Callable[[], Any], *, servo_id: int | None, register: str | None,
                 what: str, attempts: int) -> Any:
        last: SdkFailure | None = None
        clash: SdkFailure | None = None
        # one exchange at a time (packets of two threads must not interleave), and a signal
        # waits for its end: a write is never cut from its reply
        with self._lock, deferred():
            for attempt in range(1, attempts + 1):
                self._begin(attempt, servo_id, register, what)
                try:
                    return fn()
                except SdkFailure as failure:
                    last = failure
                    if failure.kind == "clash":
                        self.stats.id_clashes += 1
                        clash = failure
        self.stats.failures += 1
        assert last is not None
        raise self._comm_error(last, servo_id, register, attempts, what, clash)

    def _tx(self, fn: Callable[..., int], *args: Any) -> None:
        result = call(fn, self.port_handler, *args)
        if result != self.success:
            self.port_handler.is_using = False
            raise SdkFailure(self._result_words(result), kind="tx")

    def _rx(self, ids: list[int], restart: Callable[[], None] | None = None, *,
            strict: bool = True) -> dict[int, Status]:
        """Status packets of ``ids``, matched strictly (see :class:`ReplyMatcher`).
        Strays are counted in ``stats``, except for a broadcast (``strict=False``), where
        answers from anyone are expected."""
        return receive(self.port_handler, self.packet_handler, self.layout, ids,
                       self._result_words, self.success, self.timeout_code, restart,
                       strict=strict,
                       on_stray=self._note_stray if strict else None)

    def _check(self, servo_id: int, status: Status, register: str | None, tries: int,
               size: int | None) -> None:
        """Raise for a status error byte, or for data of the wrong length (SDK quirk 4)."""
        if status.error:
            raise self._fault(servo_id, register, self.error_flags(servo_id, status.error), tries)
        if size is not None and len(status.data) != size:
            raise SdkFailure(f"status packet carries {len(status.data)} data byte(s), "
                             f"expected {size}", kind="corrupt")

    # -- byte-level primitives (backends provide the SDK calls) ---------------------------
    def _send_read(self, servo_id: int, addr: int, size: int) -> None:
        self._tx(self.packet_handler.readTx, servo_id, addr, size)

    def _send_write(self, servo_id: int, addr: int, data: bytes) -> None:
        self._tx(self.packet_handler.writeTxOnly, servo_id, addr, len(data), list(data))
        self.port_handler.setPacketTimeout(self.status_bytes(0))

    def status_bytes(self, data_len: int) -> int:
        return data_len + self.family.status_overhead

    def _read_bytes(self, servo_id: int, addr: int, size: int, register: str,
                    *, check: bool = True, attempts: int | None = None) -> Status:
        tries = attempts or self.retry.attempts(idempotent=True, read=True)

        def once() -> Status:
            self._send_read(servo_id, addr, size)
            status = self._rx([servo_id])[servo_id]
            if len(status.data) != size and not status.error:
                raise SdkFailure(f"status packet carries {len(status.data)} data byte(s), "
                                 f"expected {size}", kind="corrupt")
            return status

        status = self._attempt(once, servo_id=servo_id, register=register, what="read",
                               attempts=tries)
        if check:
            self._check(servo_id, status, register, tries, size)
        return status

    def _decode(self, servo_id: int, reg: Register, data: bytes) -> int:
        return tables.decode_value(reg, tables.unpack(data, self.model(servo_id).byte_order))

    def encode(self, servo_id: int, name: str, value: int) -> bytes:
        """Bytes of ``value`` for register ``name`` of ``servo_id`` (checked to fit)."""
        reg = self.register(servo_id, name)
        if not reg.writable:
            raise RegisterError(f"{self._who(servo_id)}: register {name} is read-only")
        try:
            raw = tables.encode_value(reg, int(value))
        except RegisterError as exc:
            raise RegisterError(f"{self._who(servo_id)}: {exc}") from None
        if reg.range is not None and not tables.check_range(reg, int(value)):
            raise RegisterError(f"{self._who(servo_id)}: {name} = {value} is outside the "
                                f"documented range {reg.range[0]}..{reg.range[1]}")
        return tables.pack(raw, reg.size, self.model(servo_id).byte_order)

    # -- public API: single servo ----------------------------------------------------------
    def ping(self, servo_id: int) -> int:
        """Model number of ``servo_id`` (CommError if it does not answer)."""
        return self.identify(servo_id).model_number

    def identify(self, servo_id: int, *, attempts: int | None = None) -> ServoInfo:
        """Ping ``servo_id``: model number, model name, firmware (where the ping gives it)."""
        tries = attempts or self.retry.attempts(idempotent=True, read=True)
        number, firmware = self._attempt(lambda: self._ping_once(servo_id), servo_id=servo_id,
                                         register=None, what="ping", attempts=tries)
        try:
            name = tables.model_by_number(self.protocol, number).name
        except tables.UnknownModelError:
            name = None
        return ServoInfo(servo_id, number, name, firmware, self.baudrate, self.protocol)

    def _ping_once(self, servo_id: int) -> tuple[int, int | None]:
        """Protocol 1.0 framing (Dynamixel 1.0, Feetech): PING (no data), then READ the
        model number -- two exchanges, as the SDKs' ping() makes (a 2.0 backend
        overrides this: its PING reply carries the number)."""
        return self._ping_v1(servo_id, self.family.model_number_addr, self.family.byte_order)

    def _ping_v1(self, servo_id: int, model_addr: int, byte_order: str) -> tuple[int, None]:
        """PING, then READ the 2-byte model number at ``model_addr`` in ``byte_order``."""
        packet = sdk_packet(1, servo_id, inst.PING)
        self._tx(self.packet_handler.txPacket, packet)
        self.port_handler.setPacketTimeout(self.status_bytes(0))
        self._rx([servo_id])
        self._send_read(servo_id, model_addr, 2)
        status = self._rx([servo_id])[servo_id]
        if len(status.data) != 2:
            raise SdkFailure(f"model number reply carries {len(status.data)} byte(s)",
                             kind="corrupt")
        return tables.unpack(status.data, byte_order), None

    def read(self, servo_id: int, name: str) -> int:
        """Register ``name`` of ``servo_id``, sign-decoded (raw units)."""
        reg = self.register(servo_id, name)
        status = self._read_bytes(servo_id, reg.addr, reg.size, name)
        return self._decode(servo_id, reg, status.data)

    def read_with_status(self, servo_id: int, names: Iterable[str]
                         ) -> tuple[dict[str, int], list[str]]:
        """Several registers in one READ of their span, and the error flags of the reply.

        Unlike :meth:`read` a status error does not raise (a faulted servo still answers
        with valid data): the flags are returned beside the values.
        """
        regs = [self.register(servo_id, n) for n in names]
        start = min(r.addr for r in regs)
        size = max(r.end for r in regs) - start
        status = self._read_bytes(servo_id, start, size, ",".join(r.name for r in regs),
                                  check=False)
        flags = self.error_flags(servo_id, status.error) if status.error else []
        if len(status.data) != size:
            raise self._fault(servo_id, regs[0].name, flags or ["no data"], 1)
        values = {r.name: self._decode(servo_id, r, status.data[r.addr - start:r.end - start])
                  for r in regs}
        return values, flags

    def read_regs(self, servo_id: int, names: Iterable[str]) -> dict[str, int]:
        """Several registers of one servo in a single READ of their address span."""
        values, flags = self.read_with_status(servo_id, list(names))
        if flags:
            raise self._fault(servo_id, ",".join(values), flags, 1, value=values)
        return values

    def write(self, servo_id: int, name: str, value: int) -> None:
        """Write ``value`` (raw units, signed where the register is) and wait for the status.

        A "mirrored" shadow of ``servo_id`` gets the same write (mirrored where the register
        follows the joint direction) in its own packet.
        """
        data = self.encode(servo_id, name, value)
        self._write_bytes(servo_id, name, data)
        shadow = self.shadows.get(int(servo_id))
        if shadow is not None and shadow.mode == "mirrored":
            sid = int(shadow.id)
            self._write_bytes(sid, name, self.encode(sid, name, self.mirror(servo_id, name, value)))
        if name == "torque_enable":
            self._torque[int(servo_id)] = bool(value)

    def _write_bytes(self, servo_id: int, name: str, data: bytes, *,
                     attempts: int | None = None, accept_ids: Iterable[int] = ()) -> None:
        tries = attempts or self.retry.attempts(idempotent=name not in NOT_IDEMPOTENT, read=False)
        status = self._write_status(servo_id, name, data, tries, accept_ids)
        self._check(status.servo_id, status, name, tries, None)

    def _write_status(self, servo_id: int, name: str, data: bytes, tries: int,
                      accept_ids: Iterable[int] = ()) -> Status:
        """WRITE and its status, error byte unchecked (the caller decides)."""
        reg = self.register(servo_id, name)

        def once() -> Status:
            self._send_write(servo_id, reg.addr, data)
            return self._rx_one_of([servo_id, *accept_ids])

        return self._attempt(once, servo_id=servo_id, register=name, what="write",
                             attempts=tries)

    def write_with_status(self, servo_id: int, name: str, value: int) -> list[str]:
        """Write ``value`` and return the error flags of the reply instead of raising on
        them (a servo with a latched fault still takes writes, and says so)."""
        tries = self.retry.attempts(idempotent=name not in NOT_IDEMPOTENT, read=False)
        status = self._write_status(servo_id, name, self.encode(servo_id, name, value), tries)
        if name == "torque_enable":
            self._torque[int(servo_id)] = bool(value)
        return self.error_flags(servo_id, status.error) if status.error else []

    def _rx_one_of(self, ids: list[int]) -> Status:
        """One status from any of ``ids`` (an id write may be answered by the new id)."""
        if len(ids) == 1:
            return self._rx(ids)[ids[0]]
        try:
            self._rx(ids)
        except SdkFailure as failure:
            if failure.partial:
                return next(iter(failure.partial.values()))
            raise
        raise SdkFailure("two answers to one write", kind="corrupt")

    def mirror(self, primary: int, name: str, value: int) -> int:
        """The value a mirrored shadow of ``primary`` gets for a write of ``value``."""
        shadow = self.shadows[int(primary)]
        if int(shadow.direction) == 1:
            return int(value)
        if name in DIRECTIONAL:
            return 2 * self.model(int(shadow.id)).centre - int(value)
        if name in SIGNED_DIRECTIONAL:
            return -int(value)
        return int(value)

    # -- public API: many servos ------------------------------------------------------------
    def sync_write(self, name: str, values: Mapping[int, int]) -> None:
        """One SYNC WRITE of ``name`` to every id in ``values`` (no status packets).

        Mirrored shadows ride along in the same packet.
        """
        if not values:
            return
        values = {int(k): int(v) for k, v in values.items()}
        for primary in list(values):
            shadow = self.shadows.get(primary)
            if shadow is not None and shadow.mode == "mirrored" and int(shadow.id) not in values:
                values[int(shadow.id)] = self.mirror(primary, name, values[primary])
        reg = self.common_register(name, values)
        param: list[int] = []
        for sid, value in values.items():
            param.append(sid)
            param.extend(self.encode(sid, name, value))
        tries = self.retry.attempts(idempotent=True, read=False)
        self._attempt(lambda: self._send_sync_write(reg.addr, reg.size, param), servo_id=None,
                      register=name, what="sync write", attempts=tries)
        if name == "torque_enable":
            self._torque.update({sid: bool(v) for sid, v in values.items()})

    def _send_sync_write(self, addr: int, size: int, param: list[int]) -> None:
        self._tx(self.packet_handler.syncWriteTxOnly, addr, size, param, len(param))

    def sync_read(self, name: str, ids: Iterable[int]) -> dict[int, int]:
        """``name`` of every id, as ``{id: value}``: one SYNC READ where the protocol has it,
        else a bulk read (Protocol 1.0 MX) or reads one by one -- the caller cannot tell.

        Ids whose reply is lost are read again (a sync read of just those), within the
        retry budget; error bytes inside the replies are checked for every id.
        """
        ids = [int(i) for i in ids]
        if not ids:
            return {}
        reg = self.common_register(name, ids)
        if not self.has_sync_read:
            return self._sync_read_fallback(name, reg, ids)

        def exchange(missing: list[int]) -> dict[int, Status]:
            self._send_sync_read(reg.addr, reg.size, missing)
            return self._rx(missing)

        return self._read_until_all({i: self.register(i, name) for i in ids}, "sync read",
                                    exchange)

    def _read_until_all(self, regs: Mapping[int, Register], what: str,
                        exchange: Callable[[list[int]], Mapping[int, Status]]) -> dict[int, int]:
        """Run a multi-servo read ``exchange(ids)`` until every id of ``regs`` (id ->
        register asked) has answered.

        Only the ids still silent are asked again, within the read retry budget; what a
        failed exchange did receive (``SdkFailure.partial``) is kept, unless its replies
        clashed (then nothing of it is). A reply without an error whose data is not the
        register's size counts as not received. Decodes the replies (error bytes checked
        per id) or raises CommError naming the missing ids -- IdClashError when replies
        clashed on the way.
        """
        ids = list(regs)
        name = ",".join(dict.fromkeys(r.name for r in regs.values()))
        tries = self.retry.attempts(idempotent=True, read=True)
        got: dict[int, Status] = {}
        missing = ids
        last: SdkFailure | None = None
        clash: SdkFailure | None = None
        for attempt in range(1, tries + 1):
            with self._lock:
                self._begin(attempt, None, name, what)
                try:
                    fresh = dict(exchange(missing))
                except SdkFailure as failure:
                    # keep what arrived; only the silent ids are asked again
                    fresh = dict(failure.partial)
                    last = failure
                    if failure.kind == "clash":
                        self.stats.id_clashes += 1
                        clash = failure
            for i in [i for i, st in fresh.items() if not st.error
                      and len(st.data) != regs[i].size]:
                last = SdkFailure(f"status packet of id {i} carries {len(fresh.pop(i).data)} "
                                  f"data byte(s), expected {regs[i].size}", kind="corrupt")
            got.update(fresh)
            missing = [i for i in ids if i not in got]
            if not missing:
                return self._decode_many(regs, got, tries, what)
            if last is None:
                last = SdkFailure(f"no reply from id(s) {missing}", kind="timeout")
        self.stats.failures += 1
        last.words = f"{last.words}; missing id(s) {missing}"
        raise self._comm_error(last, missing[0] if len(missing) == 1 else None, name, tries,
                               what, clash)

    def _send_sync_read(self, addr: int, size: int, ids: list[int]) -> None:
        raise NotImplementedError

    def _decode_many(self, regs: Mapping[int, Register], got: Mapping[int, Status],
                     tries: int, what: str) -> dict[int, int]:
        faults = {i: self.error_flags(i, got[i].error) for i in regs if got[i].error}
        if faults:
            first = next(iter(faults))
            exc = self._fault(first, regs[first].name,
                              sorted({f for fl in faults.values() for f in fl}), tries)
            exc.faults = faults
            raise exc
        out = {}
        for i, r in regs.items():
            if len(got[i].data) != r.size:  # a faulted reply is refused above; never here
                raise self._comm_error(SdkFailure(f"reply carries {len(got[i].data)} byte(s), "
                                                  f"expected {r.size}", kind="corrupt"),
                                       i, r.name, tries, what)
            out[i] = self._decode(i, r, got[i].data)
        return out

    def _sync_read_fallback(self, name: str, reg: Register, ids: list[int]) -> dict[int, int]:
        return {i: self.read(i, name) for i in ids}

    def bulk_read(self, requests: Mapping[int, str]) -> dict[int, int]:
        """A different register per id in one BULK READ (Protocol 2.0; MX on 1.0), else
        one read per id. ``{id: register name}`` -> ``{id: value}``."""
        reqs = {int(k): v for k, v in requests.items()}
        if not self._can_bulk_read(list(reqs)):
            return {i: self.read(i, n) for i, n in reqs.items()}
        regs = {i: self.register(i, n) for i, n in reqs.items()}

        def exchange(missing: list[int]) -> dict[int, Status]:
            self._send_bulk_read([(i, regs[i].addr, regs[i].size) for i in missing])
            return self._rx(missing)

        return self._read_until_all(regs, "bulk read", exchange)

    def _can_bulk_read(self, ids: list[int]) -> bool:
        return False

    def _send_bulk_read(self, items: list[tuple[int, int, int]]) -> None:
        raise NotImplementedError

    # -- higher-level operations ----------------------------------------------------------
    def torque(self, ids: Iterable[int], on: bool) -> None:
        """Torque on/off for all ``ids`` (and their shadows) in one SYNC WRITE packet."""
        self.sync_write("torque_enable", {int(i): int(bool(on)) for i in ids})

    def torque_state(self) -> dict[int, bool]:
        """Torque state as last commanded through this bus."""
        return dict(self._torque)

    def reg_write(self, servo_id: int, name: str, value: int) -> None:
        """REG WRITE: the servo stores ``value`` and applies it at the next ACTION."""
        reg = self.register(servo_id, name)
        data = self.encode(servo_id, name, value)

        def once() -> Status:
            self._tx(self.packet_handler.regWriteTxOnly, servo_id, reg.addr, len(data),
                     list(data))
            self.port_handler.setPacketTimeout(self.status_bytes(0))
            return self._rx([servo_id])[servo_id]

        tries = self.retry.attempts(idempotent=True, read=False)
        status = self._attempt(once, servo_id=servo_id, register=name, what="reg write",
                               attempts=tries)
        self._check(servo_id, status, name, tries, None)

    def action(self, servo_id: int = inst.BROADCAST_ID) -> None:
        """ACTION: apply the registered writes, all servos at once (broadcast, the default)
        or one. A single servo answers with a status, which is read here (SDK quirk 12:
        the 2.0 SDK leaves it in the input buffer)."""
        packet = sdk_packet(self.family.framing, servo_id, inst.ACTION)

        def once() -> None:
            self._tx(self.packet_handler.txPacket, packet)
            if servo_id != inst.BROADCAST_ID:
                self.port_handler.setPacketTimeout(self.status_bytes(0))
                status = self._rx([servo_id])[servo_id]
                self._check(servo_id, status, None, 1, None)

        self._attempt(once, servo_id=None if servo_id == inst.BROADCAST_ID else servo_id,
                      register=None, what="action", attempts=1)

    def reboot(self, servo_id: int) -> None:
        """REBOOT ``servo_id`` (Protocol 2.0 only; clears a latched hardware error)."""
        if not self.has_reboot:
            raise BusError(f"{self._who(servo_id)}: {self.protocol} has no reboot instruction "
                           "(power-cycle the servo)", servo_id=servo_id, result="not available")
        self._attempt(lambda: self._reboot_once(servo_id), servo_id=servo_id, register=None,
                      what="reboot", attempts=1)
        self._torque[int(servo_id)] = False

    def _reboot_once(self, servo_id: int) -> None:
        raise NotImplementedError

    def scan(self, ids: Iterable[int] | None = None,
             progress: Callable[[int], None] | None = None) -> list[ServoInfo]:
        """Every servo answering at the current baud rate (every id of the protocol by
        default)."""
        ids = list(self.family.ids) if ids is None else list(ids)
        found = []
        for sid in ids:
            if progress is not None:
                progress(sid)
            try:
                found.append(self.identify_unknown(sid))
            except (CommError, ServoFaultError):
                continue
        return found

    def anyone_there(self) -> bool:
        """Broadcast PING (Protocol 1.0 framing): did any byte at all come back?

        Several servos answering at once collide, so the answers are not parsed: this only
        tells a scan whether an id-by-id sweep at this baud rate is worth it.
        """
        packet = sdk_packet(1, inst.BROADCAST_ID, inst.PING)

        def once() -> bool:
            self._tx(self.packet_handler.txPacket, packet)
            self.port_handler.setPacketTimeout(self.status_bytes(0) * 4)
            try:
                self._rx([inst.BROADCAST_ID], strict=False)
            except SdkFailure as failure:
                return bool(failure.partial) or failure.kind != "timeout" or bool(failure.foreign)
            return True

        return bool(self._attempt(once, servo_id=None, register=None, what="broadcast ping",
                                  attempts=1))

    def identify_unknown(self, servo_id: int) -> ServoInfo:
        """Ping an id whose model is not declared (one try; used by scans)."""
        number, firmware = self._attempt(lambda: self._ping_once(servo_id), servo_id=servo_id,
                                         register=None, what="ping", attempts=1)
        try:
            name = tables.model_by_number(self.protocol, number).name
        except tables.UnknownModelError:
            name = None
        return ServoInfo(servo_id, number, name, firmware, self.baudrate, self.protocol)
