"""The instruction packets of a protocol, as its SDK sends them.

:class:`Packets` puts READ, WRITE, SYNC WRITE and the PING (with the model number read of
Protocol 1.0 framing) on the wire through the link, each with the reply timeout its status
needs. What a protocol lacks or frames its own way (SYNC READ, BULK READ, the 2.0 PING,
REBOOT) a backend's subclass says (:mod:`.dynamixel`, :mod:`.feetech`).
"""

from __future__ import annotations

from armctl.protocol import instructions as inst
from armctl.protocol import tables
from armctl.servos._sdk import SdkFailure
from armctl.servos.link import Link, sdk_packet
from armctl.servos.roster import Roster


class Packets:
    """One packet each: sent through the link (the caller runs the exchange)."""

    def __init__(self, link: Link, roster: Roster) -> None:
        self.link = link
        self.roster = roster

    def send_read(self, servo_id: int, addr: int, size: int) -> None:
        self.link.tx(self.link.packet_handler.readTx, servo_id, addr, size)

    def send_write(self, servo_id: int, addr: int, data: bytes) -> None:
        link = self.link
        link.tx(link.packet_handler.writeTxOnly, servo_id, addr, len(data), list(data))
        link.port_handler.setPacketTimeout(link.status_bytes(0))

    def send_sync_write(self, addr: int, size: int, param: list[int]) -> None:
        self.link.tx(self.link.packet_handler.syncWriteTxOnly, addr, size, param, len(param))

    def send_sync_read(self, addr: int, size: int, ids: list[int]) -> None:
        raise NotImplementedError

    def can_bulk_read(self, ids: list[int]) -> bool:
        """Whether one BULK READ can ask all ``ids`` (a model and protocol fact)."""
        return False

    def send_bulk_read(self, items: list[tuple[int, int, int]]) -> None:
        raise NotImplementedError

    def ping_once(self, servo_id: int) -> tuple[int, int | None]:
        """Protocol 1.0 framing (Dynamixel 1.0, Feetech): PING (no data), then READ the
        2-byte model number in the family's byte order -- two exchanges, as the SDKs'
        ping() makes (a 2.0 backend overrides this: its PING reply carries the number)."""
        link = self.link
        packet = sdk_packet(1, servo_id, inst.PING)
        link.tx(link.packet_handler.txPacket, packet)
        link.port_handler.setPacketTimeout(link.status_bytes(0))
        link.rx([servo_id])
        self.send_read(servo_id, link.family.model_number_addr, 2)
        status = link.rx([servo_id])[servo_id]
        if len(status.data) != 2:
            raise SdkFailure(f"model number reply carries {len(status.data)} byte(s)",
                             kind="corrupt")
        return tables.unpack(status.data, link.family.byte_order), None

    def reboot_once(self, servo_id: int) -> None:
        raise NotImplementedError
