"""Who answers on the bus: PING, the broadcast pings, scans, and the check of the config.

:class:`Presence` pings one id (model number, firmware where the ping carries it), sweeps
ids, asks a broadcast whether anyone is there at all, collects the answers of a Protocol
2.0 broadcast PING, and verifies that every declared servo answers as the model it was
declared as (shadows' secondary ids too).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from armctl.errors import CommError, ConfigError, NotFoundError, ServoFaultError
from armctl.protocol import instructions as inst
from armctl.protocol import tables
from armctl.servos._sdk import SdkFailure
from armctl.servos.link import Link, sdk_packet
from armctl.servos.packets import Packets
from armctl.servos.roster import Roster
from armctl.servos.servo_io import ServoIO

_BROADCAST_PING_IDS = 253  # ids 0..252 may answer a broadcast PING


@dataclass(frozen=True)
class ServoInfo:
    """A servo found by ping or scan."""

    servo_id: int
    model_number: int
    model: str | None
    firmware: int | None
    baudrate: int
    protocol: str


class Presence:
    """Pings, scans and the model check of a bus."""

    def __init__(self, link: Link, packets: Packets, roster: Roster, io: ServoIO) -> None:
        self.link = link
        self.packets = packets
        self.roster = roster
        self.io = io

    def _info(self, servo_id: int, number: int, firmware: int | None) -> ServoInfo:
        protocol = self.roster.protocol
        try:
            name: str | None = tables.model_by_number(protocol, number).name
        except tables.UnknownModelError:
            name = None
        return ServoInfo(servo_id, number, name, firmware, self.link.baudrate, protocol)

    def identify(self, servo_id: int, *, attempts: int | None = None) -> ServoInfo:
        """Ping ``servo_id``: model number, model name, firmware (where the ping gives it)."""
        link = self.link
        tries = attempts or link.retry.attempts(idempotent=True, read=True)
        number, firmware = link.attempt(lambda: self.packets.ping_once(servo_id), servo_id=servo_id,
                                        register=None, what="ping", attempts=tries)
        return self._info(servo_id, number, firmware)

    def identify_unknown(self, servo_id: int) -> ServoInfo:
        """Ping an id whose model is not declared (one try; used by scans)."""
        return self.identify(servo_id, attempts=1)

    def scan(self, ids: Iterable[int] | None = None,
             progress: Callable[[int], None] | None = None) -> list[ServoInfo]:
        """Every servo answering at the current baud rate (every id of the protocol by
        default)."""
        ids = list(self.link.family.ids) if ids is None else list(ids)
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
        link = self.link
        packet = sdk_packet(1, inst.BROADCAST_ID, inst.PING)

        def once() -> bool:
            link.tx(link.packet_handler.txPacket, packet)
            link.port_handler.setPacketTimeout(link.status_bytes(0) * 4)
            try:
                link.rx([inst.BROADCAST_ID], strict=False)
            except SdkFailure as failure:
                return bool(failure.partial) or failure.kind != "timeout" or bool(failure.foreign)
            return True

        return bool(link.attempt(once, servo_id=None, register=None, what="broadcast ping",
                                 attempts=1))

    def broadcast_ping(self, wait_s: float | None = None) -> dict[int, tuple[int, int]]:
        """Protocol 2.0 broadcast PING: ``{id: (model number, firmware)}`` of every answer."""
        link = self.link
        if not link.family.broadcast_ping:
            raise NotImplementedError("broadcast ping needs Protocol 2.0")
        packet = sdk_packet(link.family.framing, inst.BROADCAST_ID, inst.PING)
        found: dict[int, tuple[int, int]] = {}
        each = link.status_bytes(3)  # one answer: model number (2 bytes) and firmware

        def once() -> None:
            link.tx(link.packet_handler.txPacket, packet)
            ph = link.port_handler
            if wait_s is not None:
                ph.setPacketTimeoutMillis(wait_s * 1000.0)
            elif ph.latency_ms == 0:
                ph.setPacketTimeout(each)  # URL port: answers come back to back, see below
            else:
                ph.setPacketTimeout(each * _BROADCAST_PING_IDS)  # 253 answers plus margins
            # Real servos answer a broadcast ping one after another with id-dependent gaps,
            # so the whole window is waited for. A URL port (simulator, trace) has no
            # adapter latency: there a quiet line after the last answer ends the wait.
            restart = (lambda: ph.setPacketTimeout(each)) if ph.latency_ms == 0 else None
            try:
                got = link.rx(list(range(_BROADCAST_PING_IDS)), restart, strict=False)
            except SdkFailure as failure:
                got = failure.partial
            for sid, st in got.items():
                if len(st.data) == 3:
                    found[sid] = (st.data[0] | (st.data[1] << 8), st.data[2])

        link.attempt(once, servo_id=None, register=None, what="broadcast ping", attempts=1)
        return found

    def wait_alive(self, servo_id: int, timeout: float) -> None:
        """Ping ``servo_id`` until it answers (after a reboot), CommError after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                self.identify(servo_id, attempts=1)
                return
            except CommError:
                if time.monotonic() > deadline:
                    raise

    def verify(self, ids: Iterable[int] | None = None) -> dict[int, ServoInfo]:
        """Ping every declared servo (shadows too) and check its model number.

        NotFoundError lists the silent ids; ConfigError names a wrong model.
        """
        roster, link = self.roster, self.link
        found: dict[int, ServoInfo] = {}
        missing: list[int] = []
        wanted = [int(i) for i in (ids if ids is not None else roster.models)]
        for sid in wanted:
            try:
                found[sid] = self.identify(sid)
            except CommError:
                missing.append(sid)
        if missing:
            names = ", ".join(roster.who(i) for i in missing)
            raise NotFoundError(f"no answer from {names} on {link.port_name} at {link.baudrate} "
                                f"bit/s; `armctl scan --port {link.port_name}` shows what is there",
                                missing=missing, servo_id=missing[0],
                                joint=roster.names.get(missing[0]), result="no status packet")
        for sid, info in found.items():
            want = roster.model(sid)
            if info.model_number != want.model_number:
                raise ConfigError(f"{roster.who(sid)} is configured as {want.name} (model number "
                                  f"{want.model_number}) but answers model number "
                                  f"{info.model_number} ({info.model or 'unknown model'})")
        for primary, shadow in roster.shadows.items():
            if shadow.mode == "secondary-id":
                sec = self.io.read(int(shadow.id), "secondary_id")
                if sec != primary:
                    raise ConfigError(f"shadow servo {shadow.id} of {primary} has secondary_id "
                                      f"{sec}, expected {primary}: run bus.configure_shadows()")
        return found
