"""The instruction codes of the servo wire protocols and the broadcast id: written once.

From the protocol descriptions (ROBOTIS e-manual Protocol 1.0 / 2.0, FEETECH FT-SCS). Both
families share 0x01..0x06 and SYNC READ / SYNC WRITE (0x82 / 0x83); REBOOT, CLEAR, the
FAST and BULK reads are Dynamixel's (which protocol has which is :mod:`.families`' fact).
The host side (:mod:`armctl.servos`) sends them, the device side (:mod:`armctl.sim`) reads
them: both import them from here.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

BROADCAST_ID = 0xFE  # every servo on the bus listens; none answers but a PING (2.0)

PING, READ, WRITE, REG_WRITE, ACTION, FACTORY_RESET = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
REBOOT, CLEAR = 0x08, 0x10
SYNC_READ, SYNC_WRITE, FAST_SYNC_READ = 0x82, 0x83, 0x8A
BULK_READ, BULK_WRITE, FAST_BULK_READ = 0x92, 0x93, 0x9A
STATUS_INSTRUCTION = 0x55  # Protocol 2.0 status packets carry INST 0x55 then ERR

INSTRUCTION_NAMES: Mapping[int, str] = MappingProxyType({
    PING: "ping", READ: "read", WRITE: "write", REG_WRITE: "reg_write", ACTION: "action",
    FACTORY_RESET: "factory_reset", REBOOT: "reboot", CLEAR: "clear",
    SYNC_READ: "sync_read", SYNC_WRITE: "sync_write", FAST_SYNC_READ: "fast_sync_read",
    BULK_READ: "bulk_read", BULK_WRITE: "bulk_write", FAST_BULK_READ: "fast_bulk_read",
})
