"""Protocol families as data: one record per bus protocol, asked instead of its name.

Every fact that differs between Dynamixel Protocol 1.0 (``"dxl1"``), Dynamixel Protocol 2.0
(``"dxl2"``), Feetech STS/SMS (``"sts"``) and Feetech SCS (``"scs"``) lives in one
:class:`ProtocolFamily` here: framing, byte order, where EEPROM ends, the highest id, baud
codes, which instructions exist, how a latched fault is cleared, the SDK that speaks it.
Code asks the record (``family(protocol).sync_read``), never compares protocol strings.

Sources: the protocol reference of the project (ROBOTIS e-manual, FEETECH memory tables);
see ``control_tables.json`` for the per-model facts.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from armctl.errors import ConfigError


@dataclass(frozen=True)
class ProtocolFamily:
    """The facts of one bus protocol (see the module doc)."""

    name: str  # armctl's short name: "dxl1" | "dxl2" | "sts" | "scs"
    title: str  # for people: "Dynamixel Protocol 2.0"
    vendor: str  # "dynamixel" | "feetech"
    framing: int  # packet layout: 1 (FF FF ID LEN ...) or 2 (FF FF FD 00 ID LEN_L LEN_H ...)
    byte_order: str  # multi-byte register words: "little" | "big"
    eeprom_end: int  # first RAM address (everything below is EEPROM)
    max_id: int  # highest servo id (0xFE is broadcast; 2.0 also reserves 0xFD)
    sync_read: bool  # SYNC READ, each servo answering with its own status
    fast_sync_read: bool  # FAST SYNC READ (one combined status)
    bulk_read: bool  # BULK READ (a different register per servo) ...
    bulk_read_models: tuple[str, ...] = ()  # ... only on models named so (empty: every model)
    bulk_write: bool = False
    fast_bulk_read: bool = False  # FAST BULK READ (one combined status)
    reboot: bool = False  # REBOOT clears a latched hardware error; without it a power cycle
    clear_multi_turn: bool = False  # CLEAR instruction (multi-turn count)
    secondary_id: bool = False  # a servo can obey a second id (shadows)
    broadcast_ping: bool = False  # every servo answers a broadcast PING in its own slot
    status_overhead: int = 6  # bytes of a status packet carrying no data
    # status ERR byte: None = one flag per bit (names in the model's table); else this bit
    # is the Alert flag and the other bits an error number named by ``error_numbers``
    alert_bit: int | None = None
    error_numbers: Mapping[int, str] = field(default_factory=dict)
    # where the 2-byte model number sits (what a ping reads when the reply does not carry
    # it: Protocol 1.0 framing); Feetech keeps its version bytes there
    model_number_addr: int = 0
    # bit 10 of present speed/load is the direction (sign-magnitude) where the table says
    # nothing (Protocol 1.0)
    speed_load_sign_bit: int | None = None
    # baud register: bps = baud_formula_base / (code + 1) for codes 0..249 (Protocol 1.0),
    # plus the listed special codes; None: only the codes of the control table
    baud_formula_base: int | None = None
    special_baud_codes: Mapping[int, int] = field(default_factory=dict)  # bps -> code
    baud_tolerance: float = 0.0  # a rate within this fraction of a code's rate takes it
    scan_baud_rates: tuple[int, ...] = ()  # rates a scan tries (empty: the tables' rates)
    # homing offset: present = actual - offset, wrapped into one turn (Feetech); without
    # wrapping (Dynamixel X adds it) an offset cannot move the encoder seam
    homing_offset_wraps: bool = False
    # operating-mode names for models whose table lists none (Feetech register note)
    operating_modes: Mapping[str, int] = field(default_factory=dict)
    sdk_module: str = ""  # the vendor SDK's import name
    sdk_protocol: float | int = 0  # its PacketHandler argument (2.0 / 1.0, protocol_end 0 / 1)
    aliases: tuple[str, ...] = ()  # other spellings (data file, older configs)

    def can_bulk_read(self, model_names: list[str]) -> bool:
        """Whether one BULK READ can serve servos of these models."""
        if not self.bulk_read:
            return False
        prefixes = tuple(p.upper() for p in self.bulk_read_models)
        return not prefixes or all(n.upper().startswith(prefixes) for n in model_names)

    @property
    def ids(self) -> range:
        """Every servo id of this protocol."""
        return range(0, self.max_id + 1)

    @property
    def latch_clears_by(self) -> str:
        """What clears a latched hardware error: "reboot" or "power cycle"."""
        return "reboot" if self.reboot else "power cycle"


_FEETECH = {"vendor": "feetech", "framing": 1, "eeprom_end": 40, "max_id": 253,
            "model_number_addr": 3,
            "bulk_read": False, "fast_sync_read": False, "homing_offset_wraps": True,
            "sdk_module": "scservo_sdk",
            "operating_modes": MappingProxyType({"position": 0, "velocity": 1, "wheel": 1,
                                                 "pwm": 2, "step": 3})}

FAMILIES: Mapping[str, ProtocolFamily] = MappingProxyType({f.name: f for f in (
    # Protocol 1.0 AX/MX: EEPROM 0..23, RAM from Torque Enable (24); BULK READ on MX only.
    ProtocolFamily(
        name="dxl1", title="Dynamixel Protocol 1.0", vendor="dynamixel", framing=1,
        byte_order="little", eeprom_end=24, max_id=253, sync_read=False,
        fast_sync_read=False, bulk_read=True, bulk_read_models=("MX",),
        speed_load_sign_bit=10, baud_formula_base=2_000_000,
        special_baud_codes=MappingProxyType({2_250_000: 250, 2_500_000: 251, 3_000_000: 252}),
        baud_tolerance=0.03,
        # codes 1, 3, 4, 7, 9, 16, 34, 103, 207 and MX 250-252
        scan_baud_rates=(1_000_000, 500_000, 400_000, 250_000, 200_000, 117_647, 57_142,
                         19_230, 9_615, 2_250_000, 2_500_000, 3_000_000),
        sdk_module="dynamixel_sdk", sdk_protocol=1.0, aliases=("dynamixel1", "protocol1")),
    # Protocol 2.0 X series: EEPROM 0..63, RAM from Torque Enable (64).
    ProtocolFamily(
        name="dxl2", title="Dynamixel Protocol 2.0", vendor="dynamixel", framing=2,
        byte_order="little", eeprom_end=64, max_id=252, sync_read=True,
        fast_sync_read=True, bulk_read=True, bulk_write=True, fast_bulk_read=True, reboot=True,
        clear_multi_turn=True, secondary_id=True, broadcast_ping=True, status_overhead=11,
        alert_bit=0x80, error_numbers=MappingProxyType({
            1: "result_fail", 2: "instruction_error", 3: "crc_error", 4: "data_range_error",
            5: "data_length_error", 6: "data_limit_error", 7: "access_error"}),
        sdk_module="dynamixel_sdk", sdk_protocol=2.0, aliases=("dynamixel2", "protocol2")),
    # Feetech ("EPROM" 0..39, SRAM from Torque Enable (40)): STS/SMS words little-endian,
    # SCS big-endian; SYNC READ treated as unsupported on SCS (see the protocol notes).
    ProtocolFamily(name="sts", title="Feetech STS/SMS", byte_order="little", sync_read=True,
                   sdk_protocol=0, aliases=("feetech_sts",), **_FEETECH),
    ProtocolFamily(name="scs", title="Feetech SCS", byte_order="big", sync_read=False,
                   sdk_protocol=1, aliases=("feetech_scs",), **_FEETECH),
)})

# armctl's protocol names, in the order they are listed to people
PROTOCOLS: tuple[str, ...] = tuple(FAMILIES)
# the order a scan or an "auto" protocol guess tries them: 2.0 first (broadcast ping),
# Protocol 1.0 last (Feetech servos also answer its packets, reading other bytes)
SCAN_ORDER: tuple[str, ...] = ("dxl2", "sts", "scs", "dxl1")

_BY_SPELLING = {spelling: f for f in FAMILIES.values() for spelling in (f.name, *f.aliases)}


def family(protocol: str | ProtocolFamily) -> ProtocolFamily:
    """The record of ``protocol`` ("dxl1" | "dxl2" | "sts" | "scs", or an alias such as
    the data file's "dynamixel2"); ConfigError naming the known ones otherwise."""
    if isinstance(protocol, ProtocolFamily):
        return protocol
    try:
        return _BY_SPELLING[str(protocol).strip().lower()]
    except KeyError:
        raise ConfigError(f"unknown bus protocol {protocol!r} (expected one of "
                          f"{', '.join(PROTOCOLS)})") from None

