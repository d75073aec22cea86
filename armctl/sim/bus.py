"""SimBus: a chain of virtual servos on one half-duplex line.

The bus takes the bytes a host transmits, finds the instruction packets in them (as each
servo's receiver would), lets every addressed servo execute them, and returns the status
packets the servos put back on the line, with their timing: ``exchange`` returns
``Reply`` objects (bytes + when they start, relative to the end of the host's
transmission). Ports (``sim://``, the pty bridge) turn that into a byte stream.

Bus rules implemented (from the protocol manuals):

* A servo only hears the host when its baud rate matches the line's (within 3 %, the
  UART tolerance); a servo at another baud rate stays silent.
* Broadcast (0xFE): executed by all, no status, except PING (every servo answers, in ID
  order). Sync / bulk reads: each servo answers with its own status, in parameter order
  (2.0 FAST variants: one combined status packet).
* An ID nobody has: silence. A corrupt packet: silence. Two servos with one ID: their
  replies collide on the line (the bytes are AND-ed, as on an open-collector line).
* Status return level and return delay time are honoured; ID and baud changes take
  effect after the status of the write that made them.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

from armctl.clock import Clock, SimClock
from armctl.errors import ArgumentError
from armctl.protocol.families import FAMILIES, ProtocolFamily, family
from armctl.protocol.tables import get_model, normalise_protocol
from armctl.sim import wire
from armctl.sim.servo import CHECKSUM, DATA_LENGTH, DATA_RANGE, INSTRUCTION, OK, VirtualServo

if TYPE_CHECKING:
    from armctl.sim.physics.world import PhysicsWorld

_BAUD_TOLERANCE = 0.03

_NO_BULK_READ = {"AX-12A"}
# A Protocol 1.0 / Feetech status carries at most 253 data bytes (LEN is one byte: data + 2)
_V1_MAX_DATA = 253  # Protocol 1.0 BULK READ is an MX-series feature



def group_instructions(fam: ProtocolFamily) -> frozenset[str]:
    """The broadcast group instructions protocol ``fam`` has, from its record (others are
    ignored: silence); Protocol 1.0's BULK READ is MX-only, checked per servo."""
    has = {"sync_write": True, "sync_read": fam.sync_read, "fast_sync_read": fam.fast_sync_read,
           "bulk_read": fam.bulk_read, "bulk_write": fam.bulk_write,
           "fast_bulk_read": fam.fast_bulk_read}
    return frozenset(kind for kind, there in has.items() if there)


GROUP_INSTRUCTIONS = {name: group_instructions(fam) for name, fam in FAMILIES.items()}


@dataclass
class Reply:
    """Bytes one servo puts on the line, starting ``offset`` s after the host's last byte.

    ``late`` marks a reply delayed by a fault: a port delivers it only when the clock
    really reaches it (it never advances a stepped clock on its own for it).
    """

    data: bytes
    offset: float
    late: bool = False


class SimBus:
    """A simulated bus speaking ``protocol`` ("dxl1" | "dxl2" | "sts" | "scs").

    ``clock`` (default a stepped ``SimClock``) drives the motion model; ``wire_timing``
    makes ports deliver replies after the bytes' transmission time (10 bits per byte at
    the line's baud rate) plus each servo's return delay. ``answer_corrupt``: Dynamixel
    servos answer a corrupt packet addressed to them with a checksum / CRC error status
    instead of staying silent.
    """

    def __init__(self, protocol: str, *, baudrate: int = 1_000_000, clock: Clock | None = None,
                 wire_timing: bool = False, answer_corrupt: bool = False) -> None:
        self.protocol = normalise_protocol(protocol)
        self.fam = family(self.protocol)
        self.version = self.fam.framing
        self.baudrate = int(baudrate)
        self.clock = clock if clock is not None else SimClock()
        self.wire_timing = bool(wire_timing)
        self._servos: list[VirtualServo] = []
        # Silence on a corrupt packet is the default; with answer_corrupt a Dynamixel servo
        # whose ID a well-framed packet names answers it with a checksum / CRC error status
        # (the error bit / number the manuals define for that case).
        self.answer_corrupt = bool(answer_corrupt)
        self._reader = wire.PacketReader(self.version, keep_corrupt=self.answer_corrupt)
        self._lock = threading.RLock()
        self.exchanges = 0
        # the PhysicsWorld that moves the servos (armctl.sim.physics.world), None: kinematic
        self.world: PhysicsWorld | None = None

    # ---- servos ---------------------------------------------------------------------
    def add_servo(self, servo_id: int, model: str, *, position: float | None = None,
                  baudrate: int | None = None, **registers: int) -> VirtualServo:
        """Put a servo of ``model`` on the bus, answering as ``servo_id``.

        It listens at ``baudrate`` (default: the bus's), starts at ``position`` ticks
        (default: the centre tick), with any further register values given by name
        (decoded units, written as EEPROM/RAM contents, e.g. ``return_delay_time=0``).
        """
        table = get_model(model)
        if table.protocol != self.protocol:
            raise ArgumentError(
                f"servo {servo_id}: {table.name} speaks {table.protocol}, but this simulated "
                f"bus is {self.protocol}"
            )
        limit = 253 if self.version == 1 else 252
        if not 0 <= int(servo_id) <= limit:
            raise ArgumentError(f"servo id {servo_id} outside 0..{limit} for {self.protocol}")
        code = table.baud_code(baudrate or self.baudrate)
        with self._lock:
            servo = VirtualServo(table, int(servo_id), position=position, baud_code=code,
                                 now=self.clock.now(), lock=self._lock)
            for name, value in registers.items():
                servo.set(name, value)
            self._servos.append(servo)
        return servo

    def remove_servo(self, servo: VirtualServo | int) -> None:
        with self._lock:
            target = self.servo(servo) if isinstance(servo, int) else servo
            self._servos.remove(target)

    @property
    def servos(self) -> dict[int, VirtualServo]:
        """Servos by their present ID (a duplicated ID shows the last one added)."""
        return {s.id: s for s in self._servos}

    def all_servos(self) -> list[VirtualServo]:
        return list(self._servos)

    @property
    def lock(self) -> threading.RLock:
        """The bus's lock: hold it to change servos or knobs while a port is serving."""
        return self._lock

    def servo(self, servo_id: int) -> VirtualServo:
        for s in self._servos:
            if s.id == servo_id:
                return s
        raise KeyError(f"no simulated servo with id {servo_id} on this {self.protocol} bus")

    def __getitem__(self, servo_id: int) -> VirtualServo:
        return self.servo(servo_id)

    def move_by_hand(self, servo_id: int, ticks: float) -> None:
        """Turn servo ``servo_id`` by hand to ``ticks`` (its torque must be off)."""
        with self._lock:
            self._advance()
            self.servo(servo_id).move_by_hand(ticks)

    # ---- time ---------------------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Advance a stepped clock by ``dt`` seconds and move the servos accordingly."""
        with self._lock:
            if isinstance(self.clock, SimClock):  # the one stepped clock
                self.clock.advance(dt)
            else:
                self.clock.sleep(dt)
            self._advance()

    def wait_until(self, t: float) -> None:
        """The host waits for bytes on the line until clock time ``t`` (s): a stepped clock
        moves on to it; a real clock gets there by itself."""
        if isinstance(self.clock, SimClock):
            self.clock.advance_to(t)

    def _advance(self) -> None:
        now = self.clock.now()
        for s in self._servos:
            s.update_to(now)

    def byte_time(self, baudrate: int | None = None) -> float:
        """Seconds one byte takes on the line (start + 8 data + stop bits)."""
        return 10.0 / float(baudrate or self.baudrate)

    # ---- the wire -----------------------------------------------------------------------
    def exchange(self, data: bytes, *, baudrate: int | None = None) -> list[Reply]:
        """Bytes from the host in, replies out (with offsets, see ``Reply``)."""
        baud = int(baudrate or self.baudrate)
        with self._lock:
            self._advance()
            replies: list[Reply] = []
            for packet in self._reader.feed(bytes(data)):
                self.exchanges += 1
                replies.extend(self._dispatch(packet, baud))
            return self._schedule(replies, baud)

    def transact(self, data: bytes, *, baudrate: int | None = None) -> bytes | None:
        """Convenience for tests: every reply's bytes concatenated (None when silent)."""
        replies = self.exchange(data, baudrate=baudrate)
        if not replies:
            return None
        return b"".join(r.data for r in replies)

    def reset_receiver(self) -> None:
        """Forget a partial packet (an inter-byte timeout on every servo)."""
        with self._lock:
            self._reader.reset()

    def _schedule(self, replies: list[Reply], baud: int) -> list[Reply]:
        """Lay replies end to end: each starts after the previous one plus its return delay."""
        if not replies:
            return replies
        byte_t = self.byte_time(baud)
        t = 0.0
        for r in replies:
            start = t + r.offset
            if not r.late:  # a late reply does not hold back the ones after it
                t = start + len(r.data) * byte_t
            r.offset = start
        return replies

    def _listeners(self, baud: int) -> list[VirtualServo]:
        out = []
        for s in self._servos:
            rate = s.baudrate
            if s.unplugged or rate is None:
                continue
            if abs(rate - baud) <= _BAUD_TOLERANCE * baud:
                out.append(s)
        return out

    def _dispatch(self, pkt: wire.Packet, baud: int) -> list[Reply]:
        servos = self._listeners(baud)
        if not servos:
            return []
        kind = wire.INSTRUCTION_NAMES.get(pkt.code)
        if not pkt.valid:
            return self._corrupt_reply(pkt, kind, servos)
        if pkt.id == wire.BROADCAST_ID:
            return self._broadcast(pkt, kind, servos)
        addressed = [s for s in servos if s.id == pkt.id]
        shadows = [s for s in servos if s.secondary_id == pkt.id and s.id != pkt.id]
        replies: list[Reply] = []
        for s in shadows:  # a secondary ID executes silently (Protocol 2.0)
            self._execute(s, pkt, kind)
        for s in addressed:
            reply = self._execute(s, pkt, kind)
            if reply is not None:
                replies.append(reply)
        if len(replies) > 1:
            return [_collide(replies)]
        return replies

    def _corrupt_reply(self, pkt: wire.Packet, kind: str | None,
                       servos: list[VirtualServo]) -> list[Reply]:
        out = []
        for s in servos:
            if s.id == pkt.id and pkt.id != wire.BROADCAST_ID \
                    and s.fam.reports_instruction_errors:
                status = wire.status(self.version, s.id, s.error_byte(CHECKSUM))
                out.append(Reply(status, s.return_delay_s))
        return [_collide(out)] if len(out) > 1 else out

    def _broadcast(self, pkt: wire.Packet, kind: str | None,
                   servos: list[VirtualServo]) -> list[Reply]:
        if kind == "ping":
            out = []
            for s in sorted(servos, key=lambda s: s.id):
                reply = self._execute(s, pkt, kind)
                if reply is not None:
                    out.append(reply)
            return out
        if kind in ("sync_read", "bulk_read", "fast_sync_read", "fast_bulk_read",
                    "sync_write", "bulk_write"):
            if kind not in GROUP_INSTRUCTIONS[self.protocol]:
                return []
            if kind.endswith("write"):
                self._group_write(pkt, kind, servos)
                return []
            return self._group_read(pkt, kind, servos)
        if kind == "factory_reset" and self.version == 2 and pkt.params[:1] == b"\xff":
            return []  # firmware 42+ ignores a broadcast reset-everything
        for s in servos:
            self._execute(s, pkt, kind, silent=True)
        return []

    # ---- per-servo execution ---------------------------------------------------------------
    def _execute(self, s: VirtualServo, pkt: wire.Packet, kind: str | None,
                 silent: bool = False) -> Reply | None:
        """Run one instruction on one servo; its status reply (or None)."""
        s.faults.before(kind or "")
        v2 = self.version == 2
        p = pkt.params
        data = b""
        result = OK
        after = None
        if kind == "ping":
            if v2:
                mn = s.get("model_number")
                data = bytes((mn & 0xFF, mn >> 8, s.get("firmware_version")))
        elif kind == "read":
            if len(p) != (4 if v2 else 2):
                result = _length_error(self.version)
            else:
                addr, length = _addr_len(p, v2)
                if not v2 and length > _V1_MAX_DATA:
                    if not s.fam.reports_instruction_errors:
                        return None  # an answer it cannot frame: silence
                    result = DATA_RANGE
                else:
                    result, got = s.read(addr, length)
                    data = got or b""
        elif kind in ("write", "reg_write"):
            if len(p) < (3 if v2 else 2):
                result = _length_error(self.version)
            else:
                addr = p[0] | (p[1] << 8) if v2 else p[0]
                payload = p[2:] if v2 else p[1:]
                op = s.write if kind == "write" else s.reg_write
                result = op(addr, payload)
        elif kind == "action":
            result = s.action()  # (FEETECH status bytes carry no instruction errors)
        elif kind == "reboot" and self.fam.reboot:
            after = s.reboot
        elif kind == "factory_reset" and s.fam.factory_reset:
            option = p[0] if (v2 and p) else 0xFF
            after = functools.partial(s.factory_reset, option)
        elif kind == "clear" and self.fam.clear_multi_turn:
            result = s.clear_multi_turn(p)
        else:
            if not s.fam.reports_instruction_errors:
                return None  # FEETECH firmware ignores what it does not know
            result = INSTRUCTION
        if silent:
            if after is not None:
                after()
            return None
        status = None
        if s.answers(kind or ""):
            sid = s.id if pkt.id == wire.BROADCAST_ID else pkt.id  # the ID the packet was sent to
            status = wire.status(self.version, sid, s.error_byte(result), data)
        if after is not None:
            after()
        if status is None:
            return None
        return _apply_faults(s, kind or "", status, self.version)

    def _group_read(self, pkt: wire.Packet, kind: str, servos: list[VirtualServo]) -> list[Reply]:
        requests = _parse_group_read(pkt, kind, self.version)
        if requests is None:
            return []
        by_id: dict[int, list[VirtualServo]] = {}
        for s in servos:
            by_id.setdefault(s.id, []).append(s)
        fast = kind.startswith("fast")
        blocks: list[tuple[int, int, bytes]] = []
        replies: list[Reply] = []
        for sid, addr, length in requests:
            for s in by_id.get(sid, []):
                if kind == "bulk_read" and s.model in _NO_BULK_READ:
                    continue
                if self.version == 1 and length > _V1_MAX_DATA:
                    continue  # the answer would not fit a 1.0 status packet: silence
                s.faults.before(kind)
                result, got = s.read(addr, length)
                err = s.error_byte(result)
                if fast:
                    # one combined reply: a servo whose part is dropped simply leaves it out
                    if "drop" not in s.faults.take(kind):
                        blocks.append((err, sid, got or bytes(length)))
                elif s.answers(kind):
                    status = wire.status(self.version, sid, err, got or b"")
                    reply = _apply_faults(s, kind, status, self.version)
                    if reply is not None:
                        replies.append(reply)
        if fast and blocks:
            replies.append(Reply(wire.fast_status_v2(blocks), _delay_of(servos, blocks)))
        return replies

    def _group_write(self, pkt: wire.Packet, kind: str, servos: list[VirtualServo]) -> None:
        writes = _parse_group_write(pkt, kind, self.version)
        if writes is None:
            return
        for sid, addr, data in writes:
            for s in servos:
                if s.id == sid or (s.secondary_id == sid and self.version == 2):
                    s.faults.before(kind)
                    s.write(addr, data)


# ---------------------------------------------------------------------------------------
# helpers


def _length_error(version: int) -> str:
    return DATA_LENGTH if version == 2 else INSTRUCTION


def _addr_len(p: bytes, v2: bool) -> tuple[int, int]:
    if v2:
        return p[0] | (p[1] << 8), p[2] | (p[3] << 8)
    return p[0], p[1]


def _parse_group_read(pkt: wire.Packet, kind: str,
                      version: int) -> list[tuple[int, int, int]] | None:
    """[(id, addr, length)] of a sync/bulk read, or None when malformed."""
    p = pkt.params
    if kind in ("sync_read", "fast_sync_read"):
        if version == 2:
            if len(p) < 5:
                return None
            addr, length = p[0] | (p[1] << 8), p[2] | (p[3] << 8)
            ids = p[4:]
        else:
            if len(p) < 3:
                return None
            addr, length, ids = p[0], p[1], p[2:]
        return [(sid, addr, length) for sid in ids]
    if version == 2:  # bulk read: (id, addr16, len16) * N
        if len(p) < 5 or len(p) % 5:
            return None
        return [(p[i], p[i + 1] | (p[i + 2] << 8), p[i + 3] | (p[i + 4] << 8))
                for i in range(0, len(p), 5)]
    # Protocol 1.0 bulk read: 0x00, (len, id, addr) * N
    if len(p) < 4 or (len(p) - 1) % 3:
        return None
    return [(p[i + 1], p[i + 2], p[i]) for i in range(1, len(p), 3)]


def _parse_group_write(pkt: wire.Packet, kind: str,
                       version: int) -> list[tuple[int, int, bytes]] | None:
    """[(id, addr, data)] of a sync/bulk write, or None when malformed."""
    p = pkt.params
    out: list[tuple[int, int, bytes]] = []
    if kind == "sync_write":
        if version == 2:
            if len(p) < 4:
                return None
            addr, length, body = p[0] | (p[1] << 8), p[2] | (p[3] << 8), p[4:]
        else:
            if len(p) < 2:
                return None
            addr, length, body = p[0], p[1], p[2:]
        if length == 0 or len(body) % (length + 1):
            return None
        for i in range(0, len(body), length + 1):
            out.append((body[i], addr, body[i + 1:i + 1 + length]))
        return out
    i = 0  # bulk write (2.0): (id, addr16, len16, data) * N
    while i < len(p):
        if i + 5 > len(p):
            return None
        sid, addr, length = p[i], p[i + 1] | (p[i + 2] << 8), p[i + 3] | (p[i + 4] << 8)
        if i + 5 + length > len(p):
            return None
        out.append((sid, addr, p[i + 5:i + 5 + length]))
        i += 5 + length
    return out


def _delay_of(servos: Iterable[VirtualServo], blocks: list[tuple[int, int, bytes]]) -> float:
    ids = {sid for _e, sid, _d in blocks}
    delays = [s.return_delay_s for s in servos if s.id in ids]
    return max(delays) if delays else 0.0


def _apply_faults(s: VirtualServo, kind: str, status: bytes, version: int) -> Reply | None:
    knobs = s.faults.take(kind)
    delay = s.return_delay_s
    if not knobs:
        return Reply(status, delay)
    if "drop" in knobs:
        return None
    # each knob's value is what its Faults method stored (see armctl.sim.faults)
    if "error" in knobs:
        error_byte, keep_data = cast("tuple[int, bool]", knobs["error"])
        sid, err, data = _split_status(status, version)
        status = wire.status(version, sid, error_byte, data if keep_data else b"")
    if "wrong_id" in knobs:
        _sid, err, data = _split_status(status, version)
        status = wire.status(version, cast(int, knobs["wrong_id"]), err, data)
    if "corrupt" in knobs:
        index, xor = cast("tuple[int, int]", knobs["corrupt"])
        buf = bytearray(status)
        buf[index] ^= xor
        status = bytes(buf)
    if "truncate" in knobs:
        status = status[:max(0, len(status) - cast(int, knobs["truncate"]))]
    if "noise" in knobs:
        status = cast(bytes, knobs["noise"]) + status
    late = "delay" in knobs
    if late:
        delay += cast(float, knobs["delay"])
    return Reply(status, delay, late=late)


def _split_status(status: bytes, version: int) -> tuple[int, int, bytes]:
    """(id, error byte, data) of a status packet this bus built."""
    if version == 2:
        pkt = wire.PacketReader(2).feed(status)[0]
        return pkt.id, pkt.params[0], pkt.params[1:]
    return status[2], status[4], status[5:-1]


def _collide(replies: list[Reply]) -> Reply:
    """Two servos answering at once: an open-collector line ANDs their bits."""
    n = max(len(r.data) for r in replies)
    out = bytearray(b"\xff" * n)
    for r in replies:
        for i, b in enumerate(r.data):
            out[i] &= b
    return Reply(bytes(out), min(r.offset for r in replies))
