"""Protocol families as data: one record per bus protocol, asked instead of its name.

Every fact that differs between Dynamixel Protocol 1.0 (``"dxl1"``), Dynamixel Protocol 2.0
(``"dxl2"``), Feetech STS/SMS (``"sts"``) and Feetech SCS (``"scs"``) lives in one
:class:`ProtocolFamily` here: framing, byte order, where EEPROM ends, the highest id, baud
codes, which instructions exist, how a latched fault is cleared, the SDK that speaks it,
and what the firmware does that the simulator copies (status errors, locks, modes, present
value encodings, the position loop). Code asks the record (``family(protocol).sync_read``),
never compares protocol strings (tests/sim/test_sim_asks_the_family.py holds armctl.sim
to it).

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
    # ---- how the firmware behaves (what armctl.sim copies; the manual in each comment) ----
    # status ERR value per kind of instruction error ("access", "data_range", "crc", ...: the
    # kinds of armctl.sim.servo); empty: the ERR byte carries hardware flags only, and the
    # firmware answers nothing to what it cannot do (a corrupt packet, an unknown
    # instruction, a reply too long for a packet) (FEETECH memory table: status bits)
    status_errors: Mapping[str, int] = field(default_factory=dict)
    # a read or write of bytes the table cannot serve whole (undefined, read-only, part of a
    # register, a value out of range) is refused with an error status; False: the firmware
    # serves what it can (zero bytes past the table, skipped bytes) (Feetech)
    checks_access: bool = True
    factory_reset: bool = False  # FACTORY RESET instruction (e-manual: Instruction 0x06)
    # the lowest Status Return Level at which a read / every instruction is answered
    # (e-manual: 0 ping only, 1 reads, 2 all; FEETECH: 0 reads only, 1 all)
    read_answer_level: int = 1
    all_answer_level: int = 2
    # hardware error name (armctl.sim.faults.HARDWARE_ERRORS) -> its bit in the error
    # register / status byte
    hardware_error_bits: Mapping[str, int] = field(default_factory=dict)
    # the register whose bits say which hardware errors drop torque, and its factory value
    # where a table lacks it
    shutdown_mask: tuple[str, int] = ("shutdown", 0)
    eeprom_needs_torque_off: bool = False  # EEPROM writable only with torque off (X series)
    lock_refuses_eeprom: bool = False  # Lock = 1 refuses EEPROM writes until power cycle (1.0)
    # Lock = 1 lets EEPROM writes act but not survive a power cycle (Feetech: Lock 55)
    lock_keeps_eeprom_volatile: bool = False
    alert_refuses_torque: bool = False  # with a hardware error Torque Enable = 1 fails (X)
    # goal register -> the limit register it may not exceed (X: Data Limit Error)
    goal_limits: Mapping[str, str] = field(default_factory=dict)
    # position limits are the CW / CCW Angle Limits, both 0 meaning wheel mode, a goal
    # outside them an Angle Limit Error, Present Position 0..resolution-1 (Protocol 1.0)
    angle_limits: bool = False
    default_operating_mode: int = 0  # Operating Mode's factory value
    # operating modes without a goal position: the horn turns (X: current 0, velocity 1,
    # PWM 16; Feetech: wheel 1), and the one of them that turns at the goal velocity
    turning_modes: tuple[int, ...] = ()
    velocity_mode: int | None = None
    wheel_speed_register: str = ""  # the goal velocity of the turning modes
    # multi-turn modes: no position limits, goals within +-multi_turn_goal_limit (X: 4, 5)
    multi_turn_modes: tuple[int, ...] = ()
    multi_turn_goal_limit: int = 0
    # the mode in which Present Position resets into one turn on torque on, on a change into
    # it and on a change of direction (X: Position Control Mode 3)
    one_turn_mode: int | None = None
    # Max Position Limit <= Min Position Limit means no limits (Feetech: 0 / 0 multi-turn)
    position_limits_optional: bool = False
    # Present Position read into one turn in this mode (Feetech: position mode 0)
    present_wraps_in_mode: int | None = None
    # direction bits of Present Speed / Present Load the firmware writes where the table
    # names no signed encoding (1.0: bit 10 both; Feetech: bit 15 speed, bit 10 load)
    present_speed_sign_bit: int | None = None
    present_load_sign_bit: int | None = None
    # Present Speed is a whole count (Feetech steps/s: its sign is the rounded count's);
    # else the direction bit follows the motion even below one unit (1.0)
    present_speed_whole: bool = False
    present_load_full_scale: int = 1000  # Present Load at 100 % (X, Feetech 0.1 %; 1.0: 1023)
    # Present Current at full load where the table has no Current Limit (register units,
    # a kinematic stand-in: STS3215 400 x 6.5 mA = 2.6 A, its stall current)
    full_load_current: int = 1000
    # the firmware's position loop (armctl.sim.physics.drive): term ("p", "i", "d", "ff1",
    # "ff2") -> (gain register, divisor) (X e-manual: KPP = P/128, KPI = I/65536, KPD = D/16,
    # KFF = FF/4); empty: proportional, full output at 1/4 turn of error (1.0, assumed)
    position_loop: Mapping[str, tuple[str, float]] = field(default_factory=dict)
    # the loop's full output (X: 885 = full PWM; Feetech 4096, assumed: FEETECH do not
    # publish it; 1.0: assumed as X)
    loop_full_output: float = 885.0
    # Torque Limit at full torque (1.0: 1023, Feetech: 1000); None: the output is capped by
    # PWM Limit / Goal PWM and Current Limit (X)
    torque_limit_full: int | None = None
    current_based_mode: int | None = None  # Goal Current caps the torque (X: mode 5)
    # overload: above Overload Torque % for Protection Time x 10 ms (Feetech); else the
    # output held at its limit
    overload_registers: bool = False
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
    def reports_instruction_errors(self) -> bool:
        """Whether a status can say an instruction failed (see ``status_errors``)."""
        return bool(self.status_errors)

    def status_error(self, kind: str) -> int:
        """The status ERR value of an instruction error ``kind`` ("ok": 0); 0 where the
        firmware reports no such error."""
        return self.status_errors.get(kind, 0)

    @property
    def latch_clears_by(self) -> str:
        """What clears a latched hardware error: "reboot" or "power cycle"."""
        return "reboot" if self.reboot else "power cycle"


def _kinds(numbers: Mapping[int, str]) -> Mapping[str, int]:
    """Error kind -> ERR number, from a table of numbers named "<kind>_error"."""
    return MappingProxyType({name.removesuffix("_error"): n for n, name in numbers.items()})


# Protocol 2.0 status ERR numbers (e-manual: Protocol 2.0, Status Packet, Error)
_DXL2_ERROR_NUMBERS = MappingProxyType({
    1: "result_fail", 2: "instruction_error", 3: "crc_error", 4: "data_range_error",
    5: "data_length_error", 6: "data_limit_error", 7: "access_error"})
# Protocol 1.0 status error bits (e-manual: Protocol 1.0, Status Packet): 1 Angle Limit,
# 3 Range (armctl's every refused access), 4 Checksum, 6 Instruction
_DXL1_ERROR_BITS = MappingProxyType({
    "angle_limit": 0x02, "data_limit": 0x08, "data_range": 0x08, "data_length": 0x08,
    "access": 0x08, "result_fail": 0x08, "crc": 0x10, "instruction": 0x40})
_V1_DIRECTION_BIT = 10  # Protocol 1.0: bit 10 of Moving / Present Speed, Present Load


def _feetech(name: str, title: str, byte_order: str, sync_read: bool, sdk_protocol: int,
             aliases: tuple[str, ...]) -> ProtocolFamily:
    """A Feetech family: STS/SMS and SCS differ in byte order, SYNC READ and the SDK's
    protocol_end (FEETECH memory tables; "EPROM" 0..39, SRAM from Torque Enable (40))."""
    return ProtocolFamily(
        name=name, title=title, vendor="feetech", framing=1, byte_order=byte_order,
        eeprom_end=40, max_id=253, sync_read=sync_read, fast_sync_read=False, bulk_read=False,
        model_number_addr=3, homing_offset_wraps=True, checks_access=False,
        read_answer_level=0, all_answer_level=1,
        # Status (65): 0 voltage, 1 angle sensor, 2 temperature, 3 current, 5 overload
        hardware_error_bits=MappingProxyType({
            "input_voltage": 0, "angle_sensor": 1, "motor_encoder": 1, "overheating": 2,
            "overcurrent": 3, "overload": 5}),
        shutdown_mask=("unloading_condition", 44), lock_keeps_eeprom_volatile=True,
        turning_modes=(1,), wheel_speed_register="goal_speed", position_limits_optional=True,
        present_wraps_in_mode=0, present_speed_sign_bit=15, present_load_sign_bit=10,
        present_speed_whole=True, full_load_current=400,
        position_loop=MappingProxyType({"p": ("p_coefficient", 1.0), "i": ("i_coefficient", 1.0),
                                        "d": ("d_coefficient", 1.0)}),
        loop_full_output=4096.0, torque_limit_full=1000, overload_registers=True,
        sdk_module="scservo_sdk", sdk_protocol=sdk_protocol, aliases=aliases,
        operating_modes=MappingProxyType({"position": 0, "velocity": 1, "wheel": 1,
                                          "pwm": 2, "step": 3}))


FAMILIES: Mapping[str, ProtocolFamily] = MappingProxyType({f.name: f for f in (
    # Protocol 1.0 AX/MX: EEPROM 0..23, RAM from Torque Enable (24); BULK READ on MX only.
    ProtocolFamily(
        name="dxl1", title="Dynamixel Protocol 1.0", vendor="dynamixel", framing=1,
        byte_order="little", eeprom_end=24, max_id=253, sync_read=False,
        fast_sync_read=False, bulk_read=True, bulk_read_models=("MX",),
        speed_load_sign_bit=_V1_DIRECTION_BIT, baud_formula_base=2_000_000,
        special_baud_codes=MappingProxyType({2_250_000: 250, 2_500_000: 251, 3_000_000: 252}),
        baud_tolerance=0.03,
        # codes 1, 3, 4, 7, 9, 16, 34, 103, 207 and MX 250-252
        scan_baud_rates=(1_000_000, 500_000, 400_000, 250_000, 200_000, 117_647, 57_142,
                         19_230, 9_615, 2_250_000, 2_500_000, 3_000_000),
        status_errors=_DXL1_ERROR_BITS, factory_reset=True,
        # status error bits: 0 Input Voltage, 2 Overheating, 5 Overload
        hardware_error_bits=MappingProxyType({"input_voltage": 0, "overheating": 2,
                                              "overload": 5}),
        shutdown_mask=("shutdown", 36), lock_refuses_eeprom=True, angle_limits=True,
        wheel_speed_register="moving_speed", present_speed_sign_bit=_V1_DIRECTION_BIT,
        present_load_sign_bit=_V1_DIRECTION_BIT, present_load_full_scale=1023,
        torque_limit_full=1023,
        sdk_module="dynamixel_sdk", sdk_protocol=1.0, aliases=("dynamixel1", "protocol1")),
    # Protocol 2.0 X series: EEPROM 0..63, RAM from Torque Enable (64).
    ProtocolFamily(
        name="dxl2", title="Dynamixel Protocol 2.0", vendor="dynamixel", framing=2,
        byte_order="little", eeprom_end=64, max_id=252, sync_read=True,
        fast_sync_read=True, bulk_read=True, bulk_write=True, fast_bulk_read=True, reboot=True,
        clear_multi_turn=True, secondary_id=True, broadcast_ping=True, status_overhead=11,
        alert_bit=0x80, error_numbers=_DXL2_ERROR_NUMBERS,
        status_errors=_kinds(_DXL2_ERROR_NUMBERS), factory_reset=True,
        # Hardware Error Status (70): 0 Input Voltage, 2 Overheating, 3 Motor Encoder,
        # 4 Electrical Shock, 5 Overload
        hardware_error_bits=MappingProxyType({
            "input_voltage": 0, "overheating": 2, "motor_encoder": 3, "electrical_shock": 4,
            "overload": 5}),
        shutdown_mask=("shutdown", 52), eeprom_needs_torque_off=True,
        alert_refuses_torque=True,
        goal_limits=MappingProxyType({"goal_velocity": "velocity_limit",
                                      "goal_current": "current_limit",
                                      "goal_pwm": "pwm_limit"}),
        # Operating Mode (11): 0 current, 1 velocity, 3 position (factory), 4 extended
        # position (+-256 rev), 5 current-based position, 16 PWM
        default_operating_mode=3, turning_modes=(0, 1, 16), velocity_mode=1,
        wheel_speed_register="goal_velocity", multi_turn_modes=(4, 5),
        multi_turn_goal_limit=1_048_575, one_turn_mode=3, current_based_mode=5,
        position_loop=MappingProxyType({
            "p": ("position_p_gain", 128.0), "i": ("position_i_gain", 65536.0),
            "d": ("position_d_gain", 16.0), "ff1": ("feedforward_1st_gain", 4.0),
            "ff2": ("feedforward_2nd_gain", 4.0)}),
        sdk_module="dynamixel_sdk", sdk_protocol=2.0, aliases=("dynamixel2", "protocol2")),
    _feetech("sts", "Feetech STS/SMS", "little", sync_read=True, sdk_protocol=0,
             aliases=("feetech_sts",)),
    # SYNC READ treated as unsupported on SCS (see the protocol notes)
    _feetech("scs", "Feetech SCS", "big", sync_read=False, sdk_protocol=1,
             aliases=("feetech_scs",)),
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

