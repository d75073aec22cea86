"""Dynamixel buses (Protocol 1.0 and 2.0) over ``dynamixel_sdk``.

Fixes over the SDK (see "SDK quirks and bugs" in the protocol reference):

1. Protocol 2.0 transmit byte stuffing: the SDK computes the stuffed packet and throws it
   away, so data containing ``FF FF FD`` goes out unstuffed with a wrong LEN and CRC.
   :class:`Protocol2Handler` sends the stuffed packet.
2. Protocol 2.0 receive unstuffing compacts in place and loses a byte on
   ``FF FF FD FD FF FD FD``; :class:`Protocol2Handler` unstuffs correctly.
3. Protocol 1.0 GroupBulkRead crashes (TypeError): armctl frames BULK READ itself and
   parses the replies through the SDK's receiver.
4./5. Replies are parsed by :func:`armctl.servos._sdk.receive` (error bytes kept, length
   checked, any order accepted), never by ``read{1,2,4}Byte*`` or the group classes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any  # Any: pyserial's port and dynamixel_sdk's objects (untyped)

import dynamixel_sdk as dxl
from dynamixel_sdk import protocol2_packet_handler as p2

from armctl.errors import ArgumentError, BusError
from armctl.protocol import framing
from armctl.protocol import instructions as inst
from armctl.servos._sdk import PortMixin, ReplyMatcher, SdkFailure, Status, call
from armctl.servos.bus import ServoBus
from armctl.servos.link import Link, sdk_packet
from armctl.servos.packets import Packets


class DxlPort(PortMixin, dxl.PortHandler):
    """dynamixel_sdk PortHandler with armctl's port opening, input flush and timeouts."""


class Protocol2Handler(p2.Protocol2PacketHandler):
    """Protocol 2.0 handler whose transmit really stuffs and whose receive unstuffs right."""

    def txPacket(self, port: Any, txpacket: list[int]) -> int:
        if port.is_using:
            return dxl.COMM_PORT_BUSY
        port.is_using = True
        length = txpacket[p2.PKT_LENGTH_L] | (txpacket[p2.PKT_LENGTH_H] << 8)
        body = framing.stuff(bytes(txpacket[p2.PKT_INSTRUCTION:p2.PKT_INSTRUCTION + length - 2]))
        new_length = len(body) + 2
        if new_length + 7 > p2.TXPACKET_MAX_LEN:
            port.is_using = False
            return dxl.COMM_TX_ERROR
        head = bytes((0xFF, 0xFF, 0xFD, 0x00, txpacket[p2.PKT_ID], new_length & 0xFF,
                      new_length >> 8))
        packet = head + body
        crc = framing.crc16(packet)
        packet += bytes((crc & 0xFF, crc >> 8))
        txpacket[:] = list(packet)  # callers look at ID/INST in place afterwards
        port.clearPort()
        if port.writePort(packet) != len(packet):
            port.is_using = False
            return dxl.COMM_TX_FAIL
        return dxl.COMM_SUCCESS

    def removeStuffing(self, packet: list[int]) -> list[int]:
        length = packet[p2.PKT_LENGTH_L] | (packet[p2.PKT_LENGTH_H] << 8)
        body = bytes(packet[p2.PKT_INSTRUCTION:p2.PKT_INSTRUCTION + length - 2])
        plain = framing.unstuff(body)
        if len(plain) == len(body):
            return packet
        crc = packet[p2.PKT_INSTRUCTION + length - 2:p2.PKT_INSTRUCTION + length]
        new_length = len(plain) + 2
        return [*packet[:p2.PKT_LENGTH_L], new_length & 0xFF, new_length >> 8, *plain, *crc]


class DxlLink(Link):
    """The link over ``dynamixel_sdk``: its port handler, and the packet handler of the
    protocol (armctl's stuffing-correct one for 2.0)."""

    sdk_module = dxl
    success = dxl.COMM_SUCCESS
    timeout_code = dxl.COMM_RX_TIMEOUT

    def _open_port(self, port: Any, margin_ms: float | None, latency_ms: float | None) -> None:
        name = port if isinstance(port, str) else "port-object"
        self.port_handler = DxlPort(name)
        self.port_handler.configure(port, margin_ms=margin_ms, latency_ms=latency_ms)
        self.port_handler.baudrate = self.baudrate
        if self.layout.version == 2:
            self.packet_handler = Protocol2Handler()
        else:
            self.packet_handler = dxl.Protocol1PacketHandler()


class DxlPackets(Packets):
    """Dynamixel's own packets: the 2.0 PING and REBOOT, SYNC READ, and the BULK READ of
    both protocols (1.0 framed here)."""

    def ping_once(self, servo_id: int) -> tuple[int, int | None]:
        link = self.link
        if link.layout.version == 1:
            return super().ping_once(servo_id)
        packet = sdk_packet(2, servo_id, inst.PING)
        link.tx(link.packet_handler.txPacket, packet)
        link.port_handler.setPacketTimeout(link.status_bytes(3))
        status = link.rx([servo_id])[servo_id]
        if len(status.data) != 3:
            raise SdkFailure(f"ping reply carries {len(status.data)} byte(s), expected 3",
                             kind="corrupt")
        return status.data[0] | (status.data[1] << 8), status.data[2]

    def send_sync_read(self, addr: int, size: int, ids: list[int]) -> None:
        self.link.tx(self.link.packet_handler.syncReadTx, addr, size, list(ids), len(ids), False)

    def can_bulk_read(self, ids: list[int]) -> bool:
        # Protocol 1.0: BULK READ exists on the MX series only (not AX).
        return self.link.family.can_bulk_read([self.roster.model(i).name for i in ids])

    def send_bulk_read(self, items: list[tuple[int, int, int]]) -> None:
        link = self.link
        if link.layout.version == 2:
            param: list[int] = []
            for sid, addr, size in items:
                param += [sid, addr & 0xFF, addr >> 8, size & 0xFF, size >> 8]
            link.tx(link.packet_handler.bulkReadTx, param, len(param), False)
            return
        # SDK quirk 3: GroupBulkRead/bulkReadTx crash on Protocol 1.0, so frame it here:
        # FF FF FE LEN 92 00 (L, ID, ADDR)*N CHK with LEN = 3N + 3.
        params = [0x00]
        for sid, addr, size in items:
            params += [size, sid, addr]
        packet = sdk_packet(1, inst.BROADCAST_ID, inst.BULK_READ, params)
        link.tx(link.packet_handler.txPacket, packet)
        link.port_handler.setPacketTimeout(sum(link.status_bytes(size) for _, _, size in items))

    def reboot_once(self, servo_id: int) -> None:
        link = self.link
        packet = sdk_packet(2, servo_id, inst.REBOOT)
        link.tx(link.packet_handler.txPacket, packet)
        link.port_handler.setPacketTimeout(link.status_bytes(0))
        status = link.rx([servo_id])[servo_id]
        if status.error & ~(link.family.alert_bit or 0) & 0xFF:  # an error number, not the alert
            raise link.fault(servo_id, None, self.roster.error_flags(servo_id, status.error), 1)


class DynamixelBus(ServoBus):
    """A Dynamixel chain: ``protocol=2`` (X series...) or ``protocol=1`` (AX, MX)."""

    link_class = DxlLink
    packets_class = DxlPackets

    def __init__(self, port: Any, baudrate: int = 1_000_000,
                 servos: Mapping[int, str] | None = None, *, protocol: int = 2, **kw: Any):
        if protocol not in (1, 2):
            raise ArgumentError(f"Dynamixel protocol must be 1 or 2, got {protocol!r}")
        self.protocol = f"dxl{protocol}"
        super().__init__(port, baudrate, servos, **kw)

    def bulk_write(self, writes: dict[int, tuple[str, int]]) -> None:
        """Protocol 2.0 BULK WRITE: a different register per id, ``{id: (name, value)}``,
        in one packet (no status packets)."""
        link, roster = self._link, self._roster
        if not link.family.bulk_write:
            raise BusError(f"{self.protocol} has no BULK WRITE: use write() per servo",
                           result="not available")
        param: list[int] = []
        for sid, (name, value) in writes.items():
            reg = roster.register(sid, name)
            data = roster.encode(sid, name, value)
            param += [sid, reg.addr & 0xFF, reg.addr >> 8, reg.size & 0xFF, reg.size >> 8, *data]
        link.attempt(lambda: link.tx(link.packet_handler.bulkWriteTxOnly, param, len(param)),
                     servo_id=None, register=",".join(n for n, _ in writes.values()),
                     what="bulk write", attempts=link.retry.attempts(idempotent=True,
                                                                     read=False))

    def clear_multi_turn(self, servo_id: int) -> None:
        """Protocol 2.0 CLEAR: reset the multi-turn count (only while the servo is stopped)."""
        link = self._link
        if not link.family.clear_multi_turn:
            raise BusError(f"{self.protocol} has no CLEAR instruction", servo_id=servo_id,
                           result="not available")
        packet = sdk_packet(2, servo_id, inst.CLEAR, (0x01, 0x44, 0x58, 0x4C, 0x22))

        def once() -> None:
            link.tx(link.packet_handler.txPacket, packet)
            link.port_handler.setPacketTimeout(link.status_bytes(0))
            status = link.rx([servo_id])[servo_id]
            link.check(servo_id, status, None, 1, None)

        link.attempt(once, servo_id=servo_id, register=None, what="clear", attempts=1)

    def fast_sync_read(self, name: str, ids: list[int]) -> dict[int, int]:
        """Protocol 2.0 FAST SYNC READ (0x8A): one combined reply (id 0xFE) carrying an
        ``ERR ID DATA CRC`` block per servo, so fewer bytes on the wire than ``sync_read``.
        Needs a firmware that has it (the X series got it in later firmware). Error bytes
        are checked per block; lost blocks are asked again within the retry budget."""
        link = self._link
        if not link.family.fast_sync_read:
            raise BusError(f"{self.protocol} has no FAST SYNC READ", result="not available")
        ids = [int(i) for i in ids]
        reg = self._roster.common_register(name, ids)

        def exchange(missing: list[int]) -> dict[int, Status]:
            link.tx(link.packet_handler.syncReadTx, reg.addr, reg.size, missing,
                    len(missing), True)
            return _fast_blocks(link, reg.size, missing)

        return self._group.read_until_all({i: self._roster.register(i, name) for i in ids},
                                          "fast sync read", exchange)


def _fast_blocks(link: Link, size: int, ids: list[int]) -> dict[int, Status]:
    """The per-servo blocks of one combined FAST SYNC READ reply, matched to the ids
    asked as strictly as separate status packets are (:class:`ReplyMatcher`)."""
    pkt, result = call(link.packet_handler.rxPacket, link.port_handler, True)
    link.port_handler.is_using = False
    if result != link.success:
        kind = "timeout" if result == link.timeout_code else "corrupt"
        raise SdkFailure(link.result_words(result), kind=kind)
    if pkt[p2.PKT_ID] != inst.BROADCAST_ID:
        raise SdkFailure(f"fast sync read answered by id {pkt[p2.PKT_ID]}, not 0xFE",
                         kind="corrupt", foreign=[pkt[p2.PKT_ID]])
    length = pkt[p2.PKT_LENGTH_L] | (pkt[p2.PKT_LENGTH_H] << 8)
    # the SDK does not unstuff fast replies; the CRC was checked over the stuffed bytes
    body = framing.unstuff(bytes(pkt[p2.PKT_INSTRUCTION:p2.PKT_INSTRUCTION + length - 2]))
    match = ReplyMatcher(ids, on_stray=link.note_stray)
    i = 1  # after INST 0x55; blocks are ERR ID DATA, then CRC except for the last
    while i + 2 + size <= len(body):
        match.offer(Status(body[i + 1], body[i], body[i + 2:i + 2 + size]))
        i += 4 + size
    return match.got if match.complete else match.trusted()
