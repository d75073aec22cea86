"""The calibration procedure, without any terminal I/O (the CLI drives it).

1. :meth:`CalibrationSession.begin` -- torque off for every servo (one packet);
2. :meth:`capture_zero` -- present ticks at the zero pose;
3. :meth:`sample`, called repeatedly while the user sweeps each joint through its range.
   Ticks are unwrapped sample to sample (a jump of more than half a turn is a crossing of
   the 0 <-> resolution-1 seam, not a motion), so a range that crosses the seam is seen
   for what it is;
4. :meth:`result` -- per joint the swept range, whether it crossed the seam, and the
   homing offset that puts the middle of the travel at the encoder centre (so the seam
   lies outside the travel), checked to fit the register (Feetech: 11-bit
   sign-magnitude, at most 2047 ticks);
5. :meth:`write_offsets` -- the EEPROM step, only when the caller has confirmation.

Homing offset conventions: Dynamixel X ``present = actual + offset``; Feetech STS
``present = actual - offset`` (then wrapped into one turn).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from armctl.errors import ArgumentError
from armctl.protocol import tables
from armctl.servos.bus import ServoBus
from armctl.servos.calibration_file import CalibrationFile, JointRecord

if TYPE_CHECKING:  # servos sits below config: the type only, never the import
    from armctl.config_types import ArmConfig

MIN_SWEEP_TICKS = 8  # a joint that moved less than this was probably not swept


@dataclass
class JointSpec:
    """One joint to calibrate: its name, servo, and joint value at the calibration pose."""

    name: str
    servo_id: int
    model: str
    pose_q: float = 0.0


@dataclass
class JointSweep:
    spec: JointSpec
    table: tables.ModelTable
    zero_raw: int = 0
    last_raw: int = 0
    position: float = 0.0  # unwrapped, starts at zero_raw
    lo: float = 0.0
    hi: float = 0.0
    old_offset: int = 0
    continuous: bool = False  # the servo reports multi-turn positions (no seam)

    def update(self, raw: int) -> None:
        res = self.table.resolution
        if self.continuous:
            step = raw - self.last_raw
        else:
            step = (raw - self.last_raw + res // 2) % res - res // 2
        self.position += step
        self.last_raw = raw
        self.lo = min(self.lo, self.position)
        self.hi = max(self.hi, self.position)


@dataclass
class JointResult:
    """What calibration found for one joint (ticks in the servo's present frame)."""

    spec: JointSpec
    zero_raw: int
    range_raw: tuple[int, int]  # unwrapped, current present frame
    wrapped: bool  # the travel crosses the encoder seam
    shift: int  # ticks the homing offset moves the present frame by
    homing_offset: int | None  # register value to write (None: model has no such register)
    problems: list[str] = field(default_factory=list)

    @property
    def span(self) -> int:
        return self.range_raw[1] - self.range_raw[0]

    def record(self, written: bool) -> JointRecord:
        """The calibration-file entry, in the frame the servo will report in."""
        shift = self.shift if written else 0
        return JointRecord(servo_id=self.spec.servo_id, model=self.spec.model,
                           zero_ticks=self.zero_raw + shift,
                           range_ticks=(self.range_raw[0] + shift, self.range_raw[1] + shift),
                           pose_q=self.spec.pose_q,
                           homing_offset=(self.homing_offset or 0) if written else 0,
                           homing_offset_written=written, wrapped=self.wrapped)


class CalibrationSession:
    """Drives one calibration over an open bus (see the module docstring)."""

    def __init__(self, bus: ServoBus, joints: list[JointSpec]):
        self.bus = bus
        self.sweeps = [JointSweep(j, bus.model(j.servo_id)) for j in joints]
        self.ids = [j.servo_id for j in joints]
        self.samples = 0

    def begin(self) -> None:
        """Torque off for every joint (one packet), so the user can move the arm by hand."""
        self.bus.torque(self.ids, False)
        for s in self.sweeps:
            sid = s.spec.servo_id
            if s.table.has("homing_offset"):
                s.old_offset = self.bus.read(sid, "homing_offset")
            if s.table.operating_modes and s.table.has("operating_mode"):
                s.continuous = s.table.operating_modes.get(
                    self.bus.read(sid, "operating_mode")) == "extended_position"

    def _read(self) -> dict[int, int]:
        return self.bus.sync_read("present_position", self.ids)

    def capture_zero(self) -> dict[int, int]:
        """Present ticks now are the calibration pose."""
        ticks = self._read()
        for s in self.sweeps:
            raw = int(ticks[s.spec.servo_id])
            raw = raw if s.continuous else raw % s.table.resolution
            s.zero_raw = s.last_raw = raw
            s.position = s.lo = s.hi = float(raw)
        return ticks

    def sample(self) -> dict[str, tuple[int, int, int]]:
        """One reading of every joint; ``{name: (present, min, max)}`` unwrapped ticks."""
        ticks = self._read()
        self.samples += 1
        out = {}
        for s in self.sweeps:
            raw = int(ticks[s.spec.servo_id])
            s.update(raw if s.continuous else raw % s.table.resolution)
            out[s.spec.name] = (int(s.position), int(s.lo), int(s.hi))
        return out

    def result(self) -> list[JointResult]:
        results = []
        for s in self.sweeps:
            res, centre = s.table.resolution, s.table.centre
            lo, hi = round(s.lo), round(s.hi)
            problems = []
            if hi - lo < MIN_SWEEP_TICKS:
                problems.append("did not move: sweep it through its whole range")
            if hi - lo >= res and not s.continuous:
                problems.append(f"moved {hi - lo} ticks, a full turn or more: a position-mode "
                                "servo cannot cover it (use extended position mode)")
            wrapped = not s.continuous and (lo < 0 or hi >= res)
            shift = centre - (lo + hi) // 2
            shift = (shift + res // 2) % res - res // 2  # the smallest equivalent shift
            offset, shift = _offset_for(s.table, s.old_offset, shift, problems)
            if wrapped and offset is None:
                fix = (f"switch it to extended position mode (operating_mode {_extended(s.table)})"
                       if _extended(s.table) is not None else "remount the horn a few teeth round")
                problems.append(f"its travel crosses the encoder seam (0/{res - 1}) and a "
                                f"position-mode {s.table.name} cannot cross it: {fix}")
            results.append(JointResult(s.spec, s.zero_raw, (lo, hi), wrapped, shift, offset,
                                       problems))
        return results

    def write_offsets(self, results: list[JointResult]) -> list[int]:
        """Write every joint's homing offset to EEPROM (torque is off). Returns the ids."""
        written = []
        for r in results:
            if r.homing_offset is None or r.problems:
                continue
            self.bus.write_eeprom(r.spec.servo_id, "homing_offset", r.homing_offset,
                                  torque_off=True)
            written.append(r.spec.servo_id)
        return written


def _extended(table: tables.ModelTable) -> int | None:
    """The model's extended-position operating-mode code (multi-turn), if it has one."""
    return next((code for code, name in table.operating_modes.items()
                 if name == "extended_position"), None)


def _offset_for(table: tables.ModelTable, old: int, shift: int, problems: list[str]
                ) -> tuple[int | None, int]:
    """Homing offset register value moving the present frame by ``shift`` ticks, and the
    shift it really gives (one tick less when the exact value does not fit)."""
    if not table.has("homing_offset") or not table.family.homing_offset_wraps:
        # Dynamixel X adds its homing offset without wrapping into one turn, so an offset
        # cannot move the seam out of a position-mode joint's travel: nothing to write.
        return None, 0
    reg = table.register("homing_offset")
    res = table.resolution
    limit = (1 << reg.signed[1]) - 1 if isinstance(reg.signed, tuple) else res // 2 - 1
    value = old - shift  # Feetech: present = actual - offset, wrapped into one turn
    value = (value + res // 2) % res - res // 2
    if abs(value) > limit:  # only -res/2 can land here: one tick less still centres it
        value += 1 if value < 0 else -1
        shift += 1 if value < 0 else -1
    if abs(value) > limit:
        problems.append(f"homing offset {value} does not fit the register (|offset| <= "
                        f"{limit}, sign-magnitude)")
        return None, 0
    return value, shift


def specs_from_config(cfg: ArmConfig, pose: str = "zero") -> list[JointSpec]:
    """The joints (and gripper) of an ArmConfig, with their joint value at ``pose``
    ("zero" = every joint at 0, or a named pose of the config)."""
    driven = [(j.name, j.servo) for j in cfg.joints if j.servo is not None]
    if pose == "zero":
        qs = [0.0] * len(cfg.joints)
    else:
        if pose not in cfg.poses:
            raise ArgumentError(f"no pose {pose!r} in the config (poses: "
                                f"{', '.join(sorted(cfg.poses)) or 'none'})", key="poses")
        qs = [float(v) for v in cfg.poses[pose]]
    by_name = dict(zip((j.name for j in cfg.joints), qs))
    specs = [JointSpec(name, int(s.id), s.model, by_name[name]) for name, s in driven]
    g = getattr(cfg, "gripper", None)
    if g is not None and g.servo is not None:
        q = 0.0 if g.limits[0] <= 0.0 <= g.limits[1] else float(g.closed)
        specs.append(JointSpec(g.name, int(g.servo.id), g.servo.model, q))
    return specs


def calibration_file(cfg_name: str, arm_id: str, results: list[JointResult],
                     written: set[int]) -> CalibrationFile:
    return CalibrationFile(config=cfg_name, arm_id=arm_id,
                           joints={r.spec.name: r.record(r.spec.servo_id in written)
                                   for r in results})
