"""Feetech buses (STS/SMS and SCS series) over ``scservo_sdk`` (feetech-servo-sdk).

Fixes over the SDK (see "SDK quirks and bugs" in the protocol reference):

8. ``scservo_sdk.PacketHandler(e)`` sets a *module-global* byte order, so the last handler
   created decides it for every handler in the process. armctl never calls it: it makes
   the handler object directly and packs every word itself in the series' byte order
   (STS little-endian, SCS big-endian), so STS and SCS buses can live side by side.
9. ``clearPort()`` only flushes output, so stale input is parsed as the reply: the
   armctl port handler discards input before every transmit.
10. GroupSyncRead stops at the first failure and serves stale data afterwards: armctl
    parses each sync-read reply itself, fresh every call.
11. ``ping()`` reads the "model number" from address 3 (servo version bytes): armctl does
    the same two exchanges, decoding the word in the series' byte order.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any  # Any: pyserial's port and scservo_sdk's objects (untyped)

import scservo_sdk as scs
from scservo_sdk.protocol_packet_handler import protocol_packet_handler

from armctl.errors import ArgumentError
from armctl.protocol.families import FAMILIES
from armctl.servos._sdk import PortMixin
from armctl.servos.bus import ServoBus
from armctl.servos.link import Link
from armctl.servos.packets import Packets
from armctl.servos.settings import Settings

FEETECH_SERIES = tuple(f.name for f in FAMILIES.values() if f.vendor == "feetech")


class ScsPort(PortMixin, scs.PortHandler):
    """scservo_sdk PortHandler with armctl's port opening, input discard and timeouts."""


class FeetechLink(Link):
    """The link over ``scservo_sdk``: its port and packet handlers."""

    sdk_module = scs
    success = scs.COMM_SUCCESS
    timeout_code = scs.COMM_RX_TIMEOUT

    def _open_port(self, port: Any, margin_ms: float | None, latency_ms: float | None) -> None:
        name = port if isinstance(port, str) else "port-object"
        self.port_handler = ScsPort(name)
        self.port_handler.configure(port, margin_ms=margin_ms, latency_ms=latency_ms)
        self.port_handler.baudrate = self.baudrate
        # Not scs.PacketHandler(...): that would set the SDK's global byte order (quirk 8).
        self.packet_handler = protocol_packet_handler()


class FeetechPackets(Packets):
    """Feetech's SYNC READ (scservo_sdk's call takes no "fast" flag)."""

    def send_sync_read(self, addr: int, size: int, ids: list[int]) -> None:
        self.link.tx(self.link.packet_handler.syncReadTx, addr, size, list(ids), len(ids))


class FeetechSettings(Settings):
    """Settings behind Feetech's EEPROM lock register: opened before, closed after."""

    def eeprom_write(self, servo_id: int, name: str, value: int, data: bytes,
                     accept_ids: Iterable[int] = ()) -> None:
        """Open the lock register, write, close it again (at the new id after an id change);
        ``data`` was encoded before the lock opened, so a bad value never leaves it open."""
        roster, io = self.roster, self.io
        model = roster.model(servo_id)
        if not model.has("lock") or not model.register(name).eeprom:
            super().eeprom_write(servo_id, name, value, data, accept_ids)
            return
        io.write(servo_id, "lock", 0)
        super().eeprom_write(servo_id, name, value, data, accept_ids)
        after = int(value) if name == "id" else servo_id
        if name == "id" and after not in roster.models:
            roster.add_servo(after, model)
        io.write(after, "lock", 1)

    def change_baudrate(self, servo_id: int, baudrate: int) -> None:
        """Baud change that persists: unlock, write the code, close the lock at the new rate."""
        data = self._baud_data(servo_id, baudrate)
        self._torque_off(servo_id)
        self.io.write(servo_id, "lock", 0)
        self._switch_baud(servo_id, data, baudrate)
        self.io.write(servo_id, "lock", 1)


class FeetechBus(ServoBus):
    """A Feetech chain: ``series="sts"`` (STS3215...) or ``series="scs"`` (SCS0009...).

    SCS has no SYNC READ (treated as unsupported): ``sync_read`` reads servo by servo.
    Neither series has a reboot instruction in this SDK.
    """

    link_class = FeetechLink
    packets_class = FeetechPackets
    settings_class = FeetechSettings

    def __init__(self, port: Any, baudrate: int = 1_000_000,
                 servos: Mapping[int, str] | None = None, *, series: str = "sts", **kw: Any):
        if series not in FEETECH_SERIES:
            raise ArgumentError(f"Feetech series must be 'sts' or 'scs', got {series!r}")
        self.protocol = series
        super().__init__(port, baudrate, servos, **kw)
