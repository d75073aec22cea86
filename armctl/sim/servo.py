"""One virtual servo: register memory with the real semantics, a motion model, faults.

Register memory is a byte array laid out exactly as the model's control table, values
stored in the model's byte order, so a READ returns the very bytes a real servo would.
Semantics (per family, from the manuals):

* EEPROM area (below ``table.eeprom_end``) survives reboot / power cycle; RAM returns to
  its power-on values. Dynamixel X refuses EEPROM writes while torque is on (access
  error). Protocol 1.0 ``lock`` = 1 refuses EEPROM writes until power cycle. Feetech
  ``lock`` = 1 (power-on value) lets EEPROM writes take effect now but not persist;
  ``lock`` = 0 persists them.
* Read-only registers and undefined addresses: access error (2.0), range error (1.0),
  ignored (Feetech). A write covering only part of a register: data length error (2.0).
  Values outside a register's range: data limit error (2.0), range / angle limit error
  (1.0); Feetech clamps in the motion model instead.
* ID and baud-rate changes take effect after the status packet of that write is sent.
* Drive Mode's reverse bit (Dynamixel X, bit 0): the servo counts and turns the other way
  round (CW positive); Present Position = reversed actual position + Homing Offset, the
  offset keeping its sign. Only a write over the wire (torque off: EEPROM) re-counts the
  horn where it is; ``set``/``poke`` store the bit as a servo that was always mounted so.
* Torque on: goal position is set to present position (nothing lurches), then present
  moves toward goal under profile velocity / acceleration (Dynamixel X, also time-based
  profiles), moving speed / goal acceleration (1.0) or goal speed / acceleration
  (Feetech), clamped to the position limits. Torque off: ``move_by_hand``.
* Hardware errors latch the alert bit / status error bits and drop torque where the
  shutdown (Dynamixel) / unloading condition (Feetech) mask has the bit.

Units inside: positions in ticks (float), velocities ticks/s, accelerations ticks/s^2,
times seconds, temperature degC, voltage V.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable
from typing import Concatenate, Literal, ParamSpec, TypeVar

from armctl.errors import ArgumentError
from armctl.protocol.families import family
from armctl.protocol.tables import (
    ModelTable,
    Register,
    decode_value,
    encode_value,
    get_model,
)
from armctl.sim.faults import Faults
from armctl.sim.motion import MotionModel
from armctl.sim.physics import physics

# results of a register operation, the kinds of error the family record maps to a status
# ERR value (ProtocolFamily.status_errors, asked by error_byte())
OK = "ok"
ACCESS = "access"
DATA_LIMIT = "data_limit"
DATA_LENGTH = "data_length"
DATA_RANGE = "data_range"
ANGLE_LIMIT = "angle_limit"
INSTRUCTION = "instruction"
RESULT_FAIL = "result_fail"
CHECKSUM = "crc"  # a packet whose checksum / CRC is wrong


_P = ParamSpec("_P")
_R = TypeVar("_R")


def _locked(method: Callable[Concatenate[VirtualServo, _P], _R],
            ) -> Callable[Concatenate[VirtualServo, _P], _R]:
    """Run a test-backdoor method under the bus lock (a control loop may be mid-exchange)."""
    @functools.wraps(method)
    def wrapper(self: VirtualServo, /, *args: _P.args, **kwargs: _P.kwargs) -> _R:
        with self._lock:
            return method(self, *args, **kwargs)
    return wrapper


class VirtualServo(MotionModel):
    """A simulated servo of ``model`` answering as ``servo_id``.

    Tests reach inside with ``get``/``set`` (decoded register values, no wire),
    ``move_by_hand`` (torque off only), ``power_cycle`` and ``faults``.
    """

    def __init__(self, model: str | ModelTable, servo_id: int = 1, *,
                 position: float | None = None, baud_code: int | None = None,
                 now: float = 0.0, lock: threading.RLock | None = None) -> None:
        self._lock = lock if lock is not None else threading.RLock()
        self.table = model if isinstance(model, ModelTable) else get_model(model)
        self.model = self.table.name
        self.protocol = self.table.protocol
        self.fam = family(self.protocol)  # the protocol's facts: what this servo does
        self.physics = physics(self.model)
        self.faults = Faults(self._latch_hardware_error)
        self.supply_voltage = self.physics.voltage_v
        self._regs = self.table.registers
        self._reverse_mask = self.table.drive_mode_mask("reverse")
        self._order: Literal["little", "big"] = \
            "big" if self.table.byte_order == "big" else "little"
        self.mem = bytearray(self.table.memory_size)
        self._ticks_per_rev = 2 * math.pi / self.table.radians_per_tick
        self._power_on_eeprom(servo_id, baud_code)
        self._stored_eeprom = bytes(self.mem[:self.table.eeprom_end])
        self._power_on_ram()
        self.position = float(self.table.centre if position is None else position)
        self.velocity = 0.0
        self.temperature = self.physics.ambient_c
        self._accel = 0.0
        self._t = float(now)
        self._pending: tuple[int, bytes] | None = None
        self._profile: tuple[float, float] | None = None  # time-based profile (vmax, amax)
        self._target = self.position
        self._dirty = True

    # ---- identity -----------------------------------------------------------------
    @property
    def id(self) -> int:
        return self.mem[self._regs["id"].addr]

    @property
    def baud_code(self) -> int:
        return self.mem[self._regs["baud_rate"].addr]

    @property
    def baudrate(self) -> int | None:
        """Bit/s the servo listens at (None for an invalid code)."""
        return self.table.baudrate(self.baud_code)

    @property
    def secondary_id(self) -> int | None:
        reg = self._regs.get("secondary_id")
        if reg is None:
            return None
        value = self.mem[reg.addr]
        return value if value <= 252 else None

    @property
    def return_delay_s(self) -> float:
        reg = self._regs.get("return_delay_time")
        return 2e-6 * self.mem[reg.addr] if reg else 0.0

    @property
    def torque(self) -> bool:
        return bool(self.mem[self._regs["torque_enable"].addr])

    @property
    def unplugged(self) -> bool:
        return self.faults.unplugged

    @property
    def reversed(self) -> bool:
        """Drive Mode's reverse bit is set: the servo counts (and turns) CW positive."""
        return bool(self._val("drive_mode") & self._reverse_mask)

    @property
    def horn_position(self) -> float:
        """Where the horn points, 0 <= ticks < one turn, as the servo would count it with
        the reverse bit clear and no homing offset (CCW positive). ``position`` is what
        Present Position reads."""
        offset = self._val("homing_offset")
        if self.fam.homing_offset_wraps:  # present = actual - offset, one turn
            return (self.position + offset) % self.table.resolution
        actual = self.position - offset
        return (-actual if self.reversed else actual) % self.table.resolution

    def __repr__(self) -> str:
        return (f"VirtualServo({self.model!r}, id={self.id}, position={self.position:.1f}, "
                f"torque={'on' if self.torque else 'off'})")

    # ---- raw memory helpers ---------------------------------------------------------
    def _raw(self, reg: Register) -> int:
        return int.from_bytes(self.mem[reg.addr:reg.end], self._order)

    def _put(self, reg: Register, raw: int) -> None:
        self.mem[reg.addr:reg.end] = int(raw).to_bytes(reg.size, self._order)

    def _val(self, name: str, default: int = 0) -> int:
        reg = self._regs.get(name)
        return default if reg is None else decode_value(reg, self._raw(reg))

    def _store(self, name: str, value: float) -> None:
        """Write a decoded value, clamped into what the register can hold."""
        reg = self._regs.get(name)
        if reg is None:
            return
        bits = 8 * reg.size
        v = round(value)
        if reg.signed is None:
            v = min(max(v, 0), (1 << bits) - 1)
        elif reg.signed == "twos":
            v = min(max(v, -(1 << (bits - 1))), (1 << (bits - 1)) - 1)
        elif isinstance(reg.signed, tuple):  # ("sm", bit): sign-magnitude
            lim = (1 << reg.signed[1]) - 1
            v = min(max(v, -lim), lim)
        self._put(reg, encode_value(reg, v))

    # ---- power-on state ---------------------------------------------------------------
    def _defaults(self, eeprom: bool) -> dict[str, int]:
        values: dict[str, int] = {}
        for reg in self._regs.values():
            if reg.eeprom == eeprom and reg.default is not None:
                values[reg.name] = reg.default
        for name, value in self.physics.power_on.items():
            known = self._regs.get(name)
            if known is not None and known.eeprom == eeprom:
                values[name] = value
        return values

    def _power_on_eeprom(self, servo_id: int, baud_code: int | None) -> None:
        for name, value in self._defaults(eeprom=True).items():
            self._store(name, value)
        self._store("model_number", self.table.model_number)
        self._store("firmware_version", self.physics.firmware)
        self._store("id", servo_id)
        if baud_code is not None:
            self._store("baud_rate", baud_code)
        # optional limits with no factory upper one: the servo shows the whole turn
        if self.fam.position_limits_optional and "max_position_limit" in self._regs \
                and self._val("max_position_limit") == 0:
            self._store("max_position_limit", self.table.resolution - 1)

    def _power_on_ram(self) -> None:
        eeprom_end = self.table.eeprom_end
        self.mem[eeprom_end:] = bytes(len(self.mem) - eeprom_end)
        for name, value in self._defaults(eeprom=False).items():
            self._store(name, value)
        self._hw_bits = 0

    @_locked
    def power_cycle(self) -> None:
        """Power off and on: RAM to power-on values, EEPROM as last persisted, torque off."""
        self.generation += 1
        self.mem[:self.table.eeprom_end] = self._stored_eeprom
        self._power_on_ram()
        self.velocity = 0.0
        self._accel = 0.0
        self._pending = None
        self._profile = None
        self._target = self.position
        self.faults.unplugged = False
        self._store("goal_position", self.position)
        self._dirty = True

    def reboot(self) -> None:
        """The REBOOT instruction (Protocol 2.0): the same as a power cycle."""
        self.power_cycle()

    def factory_reset(self, option: int = 0xFF) -> None:
        """Control table back to factory values (option 0xFF all, 0x01 keep ID,
        0x02 keep ID and baud rate), then restart."""
        keep_id, keep_baud = self.id, self.baud_code
        for name, value in self._defaults(eeprom=True).items():
            self._store(name, value)
        if option in (0x01, 0x02):
            self._store("id", keep_id)
        if option == 0x02:
            self._store("baud_rate", keep_baud)
        self._stored_eeprom = bytes(self.mem[:self.table.eeprom_end])
        self.power_cycle()

    # ---- test backdoor ------------------------------------------------------------------
    @_locked
    def get(self, name: str) -> int:
        """Decoded value of register ``name`` (signed where the table says so)."""
        reg = self.table.register(name)
        self._refresh()
        return decode_value(reg, self._raw(reg))

    @_locked
    def set(self, name: str, value: int) -> None:
        """Set register ``name`` to a decoded value, bypassing the wire and access rules.

        Present-value registers change the simulated state they report (present_position
        moves the servo, present_temperature heats it, the voltage register sets the
        supply); EEPROM values also persist.
        """
        reg = self.table.register(name)
        self.poke(reg.addr, int(encode_value(reg, value)).to_bytes(reg.size, self._order))

    @_locked
    def poke(self, addr: int, data: bytes) -> None:
        """Write raw bytes into register memory, bypassing every rule (a test backdoor).

        Present values stay as poked until the motion model next moves the servo.
        """
        if addr < 0 or addr + len(data) > len(self.mem):
            raise ArgumentError(f"poke: bytes {addr}..{addr + len(data) - 1} outside the "
                             f"{self.model} control table (0..{len(self.mem) - 1})")
        self.generation += 1
        self._refresh()
        self.mem[addr:addr + len(data)] = bytes(data)
        end = addr + len(data)
        if addr < self.table.eeprom_end:
            self._stored_eeprom = bytes(self.mem[:self.table.eeprom_end])
        for reg in self._regs.values():
            if reg.addr >= addr and reg.end <= end:
                self._sync_state(reg)
        self._dirty = False  # keep exactly what was poked

    def _sync_state(self, reg: Register) -> None:
        value = decode_value(reg, self._raw(reg))
        name = reg.name
        if name == "present_position":
            if self.drive is not None:
                self.drive.hand_to(float(value))
            self.position = float(value)
            if not self.torque:
                self._target = self.position
        elif name == "present_temperature":
            self.temperature = float(value)
        elif name in ("present_input_voltage", "present_voltage"):
            self.supply_voltage = value / 10.0
        elif name == "torque_enable":
            if value:  # as on the wire: torque on holds where the servo is
                self._store("goal_position", self.position)
                self._target = self.position
            else:
                self._torque_off()
        elif name == "goal_position":
            self._retarget()

    @_locked
    def move_by_hand(self, ticks: float) -> None:
        """Turn the horn by hand to ``ticks`` (present position frame). Torque must be off."""
        if self.torque:
            raise RuntimeError(
                f"servo {self.id}: torque is on; a hand cannot move it (turn torque off first)"
            )
        if self.drive is not None:
            self.drive.hand_to(float(ticks))
        self.position = float(ticks)
        self.velocity = 0.0
        self._target = self.position
        self._dirty = True

    @_locked
    def set_supply_voltage(self, volts: float) -> None:
        """Change the supply voltage; outside the voltage limits latches an input voltage error."""
        self.generation += 1
        self.supply_voltage = float(volts)
        self._check_voltage()
        self._dirty = True

    # ---- errors -------------------------------------------------------------------------
    def _latch_hardware_error(self, kind: str) -> None:
        self.generation += 1
        bits = self.fam.hardware_error_bits
        if kind not in bits:
            raise ArgumentError(f"{self.model} has no hardware error {kind!r} "
                                f"(it reports: {', '.join(sorted(bits))})")
        bit = 1 << bits[kind]
        self._hw_bits |= bit
        shown_in = self.table.resolve("error_status")  # none on Protocol 1.0: status only
        if shown_in is not None:
            self._store(shown_in, self._val(shown_in) | bit)
        if self._val(*self.fam.shutdown_mask) & bit:
            self._torque_off()
        self._dirty = True

    @property
    def hardware_error(self) -> int:
        """Latched hardware error bits (family layout); 0 when healthy."""
        return self._hw_bits

    def error_byte(self, result: str = OK) -> int:
        """The status packet's error byte for an operation ``result``."""
        alert = self.fam.alert_bit  # None: one flag per latched error
        hardware = self._hw_bits if alert is None else (alert if self._hw_bits else 0)
        return self.fam.status_error(result) | hardware

    def answers(self, kind: str) -> bool:
        """Whether the status return level lets this servo answer instruction ``kind``."""
        if kind == "ping":
            return True
        level = self._val("status_return_level", 2)
        is_read = kind in ("read", "sync_read", "bulk_read", "fast_sync_read", "fast_bulk_read")
        return level >= (self.fam.read_answer_level if is_read else self.fam.all_answer_level)

    # ---- READ -----------------------------------------------------------------------------
    def read(self, addr: int, length: int) -> tuple[str, bytes | None]:
        """Bytes at ``addr``..``addr+length`` (result, data or None on error)."""
        if length <= 0 or addr + length > len(self.mem):
            if not self.fam.checks_access:
                # zero-padded, but never more than one status packet can carry (LEN <= 255)
                length = min(max(length, 0), 253)
                data = bytes(self.mem[addr:addr + length])
                return OK, data + bytes(length - len(data))
            return (DATA_LENGTH if length <= 0 else ACCESS), None
        self._refresh()
        return OK, bytes(self.mem[addr:addr + length])

    # ---- WRITE ----------------------------------------------------------------------------
    def check_write(self, addr: int, data: bytes) -> tuple[str, list[tuple[Register, int]]]:
        """Validate a write without applying it: (result, [(register, raw value)])."""
        end = addr + len(data)
        if not data:
            return DATA_LENGTH, []
        plan: list[tuple[Register, int]] = []
        pos = addr
        while pos < end:
            reg = self.table.covering(pos)
            if reg is None or not reg.writable:
                if not self.fam.checks_access:
                    pos += 1
                    continue
                return ACCESS, []
            if reg.addr < pos or reg.end > end:
                if not self.fam.checks_access:
                    pos = reg.end
                    continue
                return DATA_LENGTH, []
            raw = int.from_bytes(data[reg.addr - addr:reg.end - addr], self._order)
            plan.append((reg, raw))
            pos = reg.end
        for reg, raw in plan:
            result = self._check_value(reg, raw, plan)
            if result != OK:
                return result, []
        if not self.fam.checks_access:
            # FEETECH firmware reports no range errors; an impossible ID or baud code is
            # simply not taken (keeps a fuzzed write from turning a servo into ID 254)
            plan = [(reg, raw) for reg, raw in plan
                    if reg.range is None or reg.name == "goal_position"
                    or reg.range[0] <= decode_value(reg, raw) <= reg.range[1]]
        return OK, plan

    def _check_value(self, reg: Register, raw: int, plan: list[tuple[Register, int]]) -> str:
        value = decode_value(reg, raw)
        fam = self.fam
        if reg.eeprom:
            if fam.eeprom_needs_torque_off and self.torque:
                return ACCESS
            if fam.lock_refuses_eeprom and self._val("lock"):
                return ACCESS
        if not fam.checks_access:
            return OK
        if reg.name == "torque_enable" and value and self._hw_bits and fam.alert_refuses_torque:
            return RESULT_FAIL
        if reg.name == "goal_position":
            return self._check_goal(value, plan)
        limit = fam.goal_limits.get(reg.name)
        if limit is not None:
            cap = self._val(limit, 1 << 30) if limit in self._regs else 1 << 30
            return OK if abs(value) <= cap else DATA_LIMIT
        if reg.range is not None and not reg.range[0] <= value <= reg.range[1]:
            return DATA_LIMIT
        return OK

    def _planned(self, plan: list[tuple[Register, int]], name: str) -> int:
        for reg, raw in plan:
            if reg.name == name:
                return decode_value(reg, raw)
        return self._val(name)

    def _check_goal(self, value: int, plan: list[tuple[Register, int]]) -> str:
        fam = self.fam
        if fam.angle_limits:  # outside the CW/CCW angle limits is an angle limit error
            cw = self._planned(plan, "cw_angle_limit")
            ccw = self._planned(plan, "ccw_angle_limit")
            if cw == 0 and ccw == 0:  # wheel mode: goal position is unused
                return OK
            if not 0 <= value <= self.table.resolution - 1:
                return DATA_RANGE
            return OK if cw <= value <= ccw else ANGLE_LIMIT
        if self._planned(plan, "operating_mode") in fam.multi_turn_modes:
            reach = fam.multi_turn_goal_limit
            return OK if -reach <= value <= reach else DATA_LIMIT
        lo = self._planned(plan, "min_position_limit")
        hi = self._planned(plan, "max_position_limit")
        return OK if lo <= value <= hi else DATA_LIMIT

    def write(self, addr: int, data: bytes) -> str:
        """The WRITE instruction: validate, then apply every register or none."""
        result, plan = self.check_write(addr, bytes(data))
        if result == OK:
            self._apply(plan)
        return result

    def _apply(self, plan: list[tuple[Register, int]]) -> None:
        self.generation += 1
        self.update_to(self._t)
        persist = False
        for reg, raw in plan:
            old = self._raw(reg)
            self._put(reg, raw)
            name = reg.name
            if reg.eeprom:
                persist = True
            if name == "torque_enable":
                if raw and not old:
                    self._into_one_turn()
                    self._store("goal_position", self.position)
                    self._target = self.position
                    self._profile = None
                elif not raw:
                    self._torque_off()
            elif name == "homing_offset":
                delta = decode_value(reg, raw) - decode_value(reg, old)
                if self.fam.homing_offset_wraps:  # present = actual - offset, one turn
                    self.position = (self.position - delta) % self.table.resolution
                else:
                    self.position += delta
                self._target = self.position
            elif name == "operating_mode":
                self._into_one_turn()
                self._target = self.position
                self.velocity = 0.0
            elif name == "drive_mode" and (raw ^ old) & self._reverse_mask:
                self._count_the_other_way()
        if persist and not (self.fam.lock_keeps_eeprom_volatile and self._val("lock")):
            self._stored_eeprom = bytes(self.mem[:self.table.eeprom_end])
        if any(reg.name in ("goal_position", "profile_velocity", "profile_acceleration")
               for reg, _ in plan):
            self._retarget()
        self._dirty = True

    def _count_the_other_way(self) -> None:
        """The reverse bit changed (with torque off): the horn stays where it is and its
        count turns round zero; in Position Control Mode it stays within one turn (what the
        servo reports there), elsewhere it goes on as a multi-turn count."""
        offset = self._val("homing_offset")
        self.position = -(self.position - offset) + offset
        self._into_one_turn()
        self._target = self.position

    def _into_one_turn(self) -> None:
        """Dynamixel X in Position Control Mode: Present Position resets to the absolute
        position within one turn, plus the homing offset (e-manual: when torque goes on,
        when the mode becomes Position Control, and after a change of direction here)."""
        mode = self.fam.one_turn_mode
        if mode is None or self._val("operating_mode", self.fam.default_operating_mode) != mode:
            return
        offset = self._val("homing_offset")
        self.position = (self.position - offset) % self.table.resolution + offset

    def reg_write(self, addr: int, data: bytes) -> str:
        """REG WRITE: validate now, apply at ACTION."""
        result, _plan = self.check_write(addr, bytes(data))
        if result == OK:
            self._pending = (addr, bytes(data))
            self._store("registered_instruction", 1)
            self._store("registered", 1)
        return result

    def action(self) -> str:
        """ACTION: apply the registered write (instruction error when there is none)."""
        if self._pending is None:
            return INSTRUCTION
        addr, data = self._pending
        self._pending = None
        self._store("registered_instruction", 0)
        self._store("registered", 0)
        result, plan = self.check_write(addr, data)
        if result == OK:
            self._apply(plan)
        return result

    def clear_multi_turn(self, params: bytes) -> str:
        """CLEAR (2.0) option 0x01 + 44 58 4C 22: fold the multi-turn position into one turn."""
        if params != bytes.fromhex("01 44 58 4C 22"):
            return DATA_RANGE
        self.update_to(self._t)
        if abs(self.velocity) > 1e-9 or abs(self._target - self.position) > 0.5:
            return RESULT_FAIL
        res = self.table.resolution
        self.position %= res
        self._target = self.position
        self._store("goal_position", round(self.position) % res)
        self._dirty = True
        return OK
