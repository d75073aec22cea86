"""Fault knobs of one virtual servo: misbehaviour a test turns on, on purpose.

Each knob applies to every instruction or only to the named ones, and either forever
or for the next ``count`` matching replies::

    servo.faults.drop("read", count=1)      # next READ: executed, but no status arrives
    servo.faults.corrupt()                  # every status has a wrong checksum / CRC
    servo.faults.error(0x07, "read")        # a status carrying this error byte, no data
    servo.faults.noise(b"\x00\xff")          # garbage on the line before the status
    servo.faults.truncate(3, "read")        # last 3 bytes of READ replies never arrive
    servo.faults.delay(0.2)                 # replies arrive 0.2 s late (past SDK timeouts)
    servo.faults.wrong_id(7, "read")        # a well-formed reply, but from ID 7
    servo.faults.hardware_error("overload") # latched alert, torque dropped as on hardware
    servo.faults.unplug(); servo.faults.plug()
    servo.faults.clear()

Instruction names: ping, read, write, reg_write, action, factory_reset, reboot, clear,
sync_read, sync_write, fast_sync_read, bulk_read, bulk_write, fast_bulk_read.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from armctl.errors import ArgumentError

INSTRUCTIONS = (
    "ping", "read", "write", "reg_write", "action", "factory_reset", "reboot", "clear",
    "sync_read", "sync_write", "fast_sync_read", "bulk_read", "bulk_write", "fast_bulk_read",
)

# the instructions a knob applies to: one name, several, or None for all
Instructions = str | Iterable[str] | None

# names accepted by hardware_error(); mapped to bits per protocol family by the servo
HARDWARE_ERRORS = ("input_voltage", "overheating", "overload", "motor_encoder",
                   "electrical_shock", "angle_sensor", "overcurrent")


@dataclass
class FaultRule:
    """One active knob: ``kind`` on ``instructions`` (None = all), ``remaining`` uses."""

    kind: str
    instructions: frozenset[str] | None
    remaining: int | None
    value: object = None

    def matches(self, instruction: str) -> bool:
        return self.instructions is None or instruction in self.instructions


def _names(instruction: Instructions) -> frozenset[str] | None:
    if instruction is None:
        return None
    names = {instruction} if isinstance(instruction, str) else set(instruction)
    unknown = names - set(INSTRUCTIONS)
    if unknown:
        raise ArgumentError(
            f"unknown instruction name(s) {sorted(unknown)} (known: {', '.join(INSTRUCTIONS)})"
        )
    return frozenset(names)


class Faults:
    """The knobs of one servo. ``on_hardware_error`` is the servo's latch callback."""

    def __init__(self, on_hardware_error: Callable[[str], None]) -> None:
        self._rules: list[FaultRule] = []
        self._pending_hw: list[FaultRule] = []
        self._on_hw = on_hardware_error
        self.unplugged = False

    # ---- knobs ------------------------------------------------------------------------
    def _add(self, kind: str, instruction: Instructions, count: int | None,
             value: object = None) -> FaultRule:
        if count is not None and count < 1:
            raise ArgumentError(f"fault count must be >= 1 or None, got {count}")
        rule = FaultRule(kind, _names(instruction), count, value)
        self._rules.append(rule)
        return rule

    def drop(self, instruction: Instructions = None, count: int | None = None) -> FaultRule:
        """The instruction is executed but its status packet never arrives."""
        return self._add("drop", instruction, count)

    def corrupt(self, instruction: Instructions = None, count: int | None = None, *, byte: int = -1,
                xor: int = 0xFF) -> FaultRule:
        """The status packet arrives with one byte flipped (default: the last checksum /
        CRC byte, XOR 0xFF); ``byte`` is an index into the packet (negative from the end)."""
        if not 0 < xor <= 0xFF:
            raise ArgumentError(f"corrupt: xor must be 1..255, got {xor}")
        return self._add("corrupt", instruction, count, (int(byte), int(xor)))

    def error(self, error_byte: int, instruction: Instructions = None, count: int | None = None, *,
              keep_data: bool = False) -> FaultRule:
        """Answer with this raw status error byte (and no data unless ``keep_data``).

        For statuses no healthy servo sends on its own (a read refused with no data, an
        error byte with bit 7 set on Protocol 1.0): receiver robustness tests.
        """
        if not 0 <= error_byte <= 0xFF:
            raise ArgumentError(f"error: error byte must be 0..255, got {error_byte}")
        return self._add("error", instruction, count, (int(error_byte), bool(keep_data)))

    def noise(self, prefix: bytes, instruction: Instructions = None,
              count: int | None = None) -> FaultRule:
        """Line noise: ``prefix`` bytes arrive just before the status packet."""
        if not prefix:
            raise ArgumentError("noise: prefix must be at least one byte")
        return self._add("noise", instruction, count, bytes(prefix))

    def truncate(self, nbytes: int = 2, instruction: Instructions = None,
                 count: int | None = None) -> FaultRule:
        """The last ``nbytes`` bytes of the status packet never arrive."""
        if nbytes < 1:
            raise ArgumentError(f"truncate: nbytes must be >= 1, got {nbytes}")
        return self._add("truncate", instruction, count, int(nbytes))

    def delay(self, seconds: float = 0.1, instruction: Instructions = None,
              count: int | None = None) -> FaultRule:
        """The status packet arrives ``seconds`` late (simulated time)."""
        if seconds <= 0:
            raise ArgumentError(f"delay: seconds must be > 0, got {seconds}")
        return self._add("delay", instruction, count, float(seconds))

    def wrong_id(self, servo_id: int, instruction: Instructions = None,
                 count: int | None = None) -> FaultRule:
        """A well-formed status packet, but carrying ``servo_id`` instead of the servo's ID."""
        return self._add("wrong_id", instruction, count, int(servo_id))

    def hardware_error(self, kind: str = "overload", instruction: Instructions = None) -> FaultRule:
        """Latch a hardware error now, or when ``instruction`` next arrives.

        Sets the alert bit (Protocol 2.0) / status error bit (1.0, Feetech) and the
        hardware error register, and drops torque when the servo's shutdown mask says
        so, as the real servo does. Only a reboot or power cycle clears it.
        """
        if kind not in HARDWARE_ERRORS:
            known = ", ".join(HARDWARE_ERRORS)
            raise ArgumentError(f"unknown hardware error {kind!r} (known: {known})")
        rule = FaultRule("hardware_error", _names(instruction), 1, kind)
        if rule.instructions is None:
            self._on_hw(kind)
        else:
            self._pending_hw.append(rule)
        return rule

    def unplug(self) -> None:
        """The servo leaves the bus: it neither executes nor answers anything."""
        self.unplugged = True

    def plug(self) -> None:
        """Plug the servo back in (a power cycle, as on a real bus)."""
        self.unplugged = False

    def clear(self) -> None:
        """Remove every knob (latched hardware errors stay until reboot)."""
        self._rules.clear()
        self._pending_hw.clear()
        self.unplugged = False

    @property
    def active(self) -> list[FaultRule]:
        return list(self._rules) + list(self._pending_hw)

    # ---- used by the servo/bus ----------------------------------------------------------
    def before(self, instruction: str) -> None:
        """Trigger hardware errors armed for ``instruction`` (before it executes)."""
        for rule in list(self._pending_hw):
            if rule.matches(instruction):
                self._pending_hw.remove(rule)
                self._on_hw(str(rule.value))

    def take(self, instruction: str) -> dict[str, object]:
        """The knobs that apply to this reply: {kind: value}; uses up counted rules."""
        if not self._rules:
            return {}
        hits: dict[str, object] = {}
        for rule in list(self._rules):
            if rule.kind in hits or not rule.matches(instruction):
                continue
            hits[rule.kind] = rule.value
            if rule.remaining is not None:
                rule.remaining -= 1
                if rule.remaining <= 0:
                    self._rules.remove(rule)
        return hits
