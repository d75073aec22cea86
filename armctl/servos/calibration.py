"""Joint angles <-> servo ticks, and raw servo readings -> SI units.

Per joint the mapping is (config contract, PREAMBLE "Config")::

    q = offset + direction * (ticks - centre) * radians_per_tick / gear_ratio

``centre`` is ``resolution // 2`` (2048 of 4096, 512 of 1024) and ``radians_per_tick`` comes
from the model's control table (AX-12A: 300 deg over 1024 ticks). ``q`` is in rad for a
revolute joint (for a prismatic joint ``offset`` and ``q`` are in m and ``radians_per_tick``
is read as "metres per tick at the output", i.e. gear_ratio carries the rad -> m factor).

Every goal is clamped to the joint's limits before it becomes ticks, and each clamp is
reported (returned as a :class:`Clamp`, passed to a callback or logged) -- never silent.

Encoder wrap: a joint whose travel crosses the 0 <-> resolution-1 seam reads ticks that jump
by a full turn. :meth:`JointCalibration.to_q` unwraps ticks into the window of one turn centred
on the middle of the joint's calibrated range, so such a joint still reads continuously.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from armctl.errors import ArgumentError, ConfigError
from armctl.units import REGISTER_UNITS, STEP_UNITS, split_register_unit

if TYPE_CHECKING:  # servos sits below config: the types only, never the import
    from armctl.config_types import ArmConfig, GripperConfig, ShadowConfig
    from armctl.protocol.tables import ModelTable
    from armctl.servos.bus import ServoBus
    from armctl.servos.calibration_file import CalibrationFile

log = logging.getLogger("armctl.servos.calibration")


@dataclass(frozen=True)
class Clamp:
    """A goal that was moved inside a joint's limits before it was written."""

    joint: str
    requested: float
    applied: float
    limits: tuple[float, float]

    def __str__(self) -> str:
        return (f"{self.joint}: goal {self.requested:.6g} clamped to {self.applied:.6g} "
                f"(limits {self.limits[0]:.6g} .. {self.limits[1]:.6g})")


def _model(model: ModelTable | str) -> ModelTable:
    """Accept a ModelTable or a model name (resolved through armctl.protocol.tables)."""
    if isinstance(model, str):
        from armctl.protocol.tables import get_model

        return get_model(model)
    return model


@dataclass
class JointCalibration:
    """Radians (or metres) <-> ticks for one joint driven by one servo model.

    ``limits`` are the joint limits in SI (rad or m); ``name`` only names the joint in
    clamp reports and errors. ``window_centre`` (ticks, may be None) is the middle of the
    calibrated encoder range, used to unwrap ticks across the encoder seam.
    """

    model: ModelTable  # a model name is accepted too: __post_init__ looks it up
    offset: float = 0.0
    direction: int = 1
    gear_ratio: float = 1.0
    limits: tuple[float, float] = (-math.pi, math.pi)
    name: str = "joint"
    window_centre: float | None = None
    resolution: int = field(init=False)
    centre: int = field(init=False)
    radians_per_tick: float = field(init=False)

    def __post_init__(self) -> None:
        self.model = _model(self.model)
        if self.direction not in (1, -1):
            raise ConfigError(f"direction must be +1 or -1, got {self.direction!r}",
                              key=f"{self.name}.direction")
        if not self.gear_ratio or not math.isfinite(self.gear_ratio):
            raise ConfigError("gear_ratio must be a finite non-zero number, got "
                              f"{self.gear_ratio!r}", key=f"{self.name}.gear_ratio")
        lo, hi = float(self.limits[0]), float(self.limits[1])
        if not lo <= hi:
            raise ConfigError(f"limits min {lo} must not exceed max {hi}",
                              key=f"{self.name}.limits")
        self.limits = (lo, hi)
        self.resolution = int(self.model.resolution)
        self.centre = int(getattr(self.model, "centre", self.resolution // 2))
        self.radians_per_tick = float(self.model.radians_per_tick)

    # -- the scale ---------------------------------------------------------------------
    @property
    def q_per_tick(self) -> float:
        """Joint units (rad or m) per tick, signed by direction."""
        return self.direction * self.radians_per_tick / self.gear_ratio

    def clamp(self, q: float) -> tuple[float, Clamp | None]:
        """``q`` moved inside the limits, and the clamp (None when nothing changed)."""
        lo, hi = self.limits
        if not math.isfinite(q):
            raise ArgumentError(f"goal for joint {self.name} is not a finite number: {q!r}")
        if q < lo or q > hi:
            applied = min(max(q, lo), hi)
            return applied, Clamp(self.name, float(q), applied, self.limits)
        return float(q), None

    def to_ticks(self, q: float, *, on_clamp: Callable[[Clamp], None] | None = None) -> int:
        """Goal ticks for joint value ``q`` (rad/m), clamped to the limits first.

        A clamp is passed to ``on_clamp`` when given, else logged as a warning.
        """
        applied, clamp = self.clamp(q)
        if clamp is not None:
            if on_clamp is not None:
                on_clamp(clamp)
            else:
                log.warning("%s", clamp)
        return self.ticks_unclamped(applied)

    def ticks_unclamped(self, q: float) -> int:
        """Ticks for ``q`` without the limit check (for display and tests only)."""
        return self.centre + round((q - self.offset) / self.q_per_tick)

    def ticks_exact(self, q: float) -> float:
        """Ticks, not rounded nor clamped, at which the joint reads ``q`` (rad/m): where
        ``q`` falls between two whole ticks."""
        return (q - self.offset) / self.q_per_tick + self.centre

    def linear(self) -> tuple[float, float]:
        """This scale as ``ticks = tick0 + k * q``: ``(tick0, k)`` (ticks, ticks per
        rad or m), for a model that drives the joint from the servo's ticks."""
        k = 1.0 / self.q_per_tick
        return self.centre - self.offset * k, k

    def offset_for(self, ticks: float, q: float) -> float:
        """The offset (rad/m) at which ``ticks`` read as ``q`` (a calibration's zero)."""
        return q - (ticks - self.centre) * self.q_per_tick

    def mirrored(self, model: ModelTable | str, direction: int) -> JointCalibration:
        """The calibration of a servo that mirrors this joint (a shadow, of ``model`` and
        turning ``direction``): this offset, gear ratio and limits, no seam window."""
        return replace(self, model=_model(model), direction=int(direction), window_centre=None)

    def unwrap(self, ticks: float) -> float:
        """Ticks moved by whole turns into the window centred on ``window_centre``."""
        if self.window_centre is None:
            return ticks
        half = self.resolution / 2.0
        turns = math.floor((ticks - (self.window_centre - half)) / self.resolution)
        return ticks - turns * self.resolution

    def to_q(self, ticks: float) -> float:
        """Joint value (rad/m) for present ``ticks`` (unwrapped across the seam if calibrated)."""
        return self.offset + (self.unwrap(ticks) - self.centre) * self.q_per_tick

    def within_limits(self, q: float, tol: float = 1e-9) -> bool:
        return self.limits[0] - tol <= q <= self.limits[1] + tol

    # -- other quantities, raw register units -> SI ---------------------------------------
    def velocity_to_si(self, raw: int, unit: str) -> float:
        """Joint velocity (rad/s or m/s) from a signed raw speed in the register's ``unit``."""
        return self.direction * unit_to_si(raw, unit, self.radians_per_tick) / self.gear_ratio

    def velocity_to_raw(self, velocity: float, unit: str) -> int:
        """Raw magnitude for a joint speed (rad/s or m/s), e.g. for profile registers."""
        per_unit = unit_to_si(1, unit, self.radians_per_tick)
        return round(abs(velocity) * self.gear_ratio / per_unit)


def unit_to_si(raw: float, unit: str, radians_per_tick: float = 2 * math.pi / 4096) -> float:
    """Convert ``raw`` register units to SI: rad/s, rad/s^2, fraction (of 1), degC, V, A, s.

    ``unit`` is the control table's unit string; ``radians_per_tick`` scales step-based units.
    """
    parts = split_register_unit(unit or "")
    if parts is None:
        raise ValueError(f"unknown register unit {unit!r}")
    scale, name = parts
    factor = radians_per_tick if name in STEP_UNITS else REGISTER_UNITS.get(name)
    if factor is None:
        raise ValueError(f"unknown register unit {unit!r}")
    return raw * scale * factor


@dataclass(frozen=True)
class GoalTicks:
    """Ticks per servo id for one arm goal, plus every clamp applied on the way."""

    ticks: dict[int, int]
    clamps: tuple[Clamp, ...]


@dataclass
class JointEntry:
    """One joint of an arm: its servo id and the joint calibration."""

    name: str
    servo_id: int
    model: str
    calibration: JointCalibration
    shadow: ShadowConfig | None = None


def _pair(limits: Iterable[float]) -> tuple[float, float]:
    """(low, high) of a joint's limits, as the tuple a JointCalibration holds."""
    low, high = limits
    return low, high


class Calibration:
    """The calibration of a whole arm: one :class:`JointCalibration` per servo-driven joint.

    Build it with :meth:`from_config` (config + optional calibration file). ``to_ticks`` and
    ``to_q`` work on joint vectors in chain order (SI), the way the Arm uses them.
    """

    def __init__(self, joints: Iterable[JointEntry], source: CalibrationFile | None = None):
        self.joints: tuple[JointEntry, ...] = tuple(joints)
        self.source = source  # the CalibrationFile it was made from, if any
        ids = [j.servo_id for j in self.joints]
        if len(set(ids)) != len(ids):
            raise ConfigError(f"two joints use the same servo id: {sorted(ids)}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(j.servo_id for j in self.joints)

    def __getitem__(self, name: str) -> JointEntry:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    def servo_models(self) -> dict[int, str]:
        """``{id: model}`` of every servo, shadows included (what ``open_bus`` wants)."""
        out: dict[int, str] = {}
        for j in self.joints:
            out[j.servo_id] = j.model
            if j.shadow is not None:
                out[int(j.shadow.id)] = str(j.shadow.model)
        return out

    def joint_names_by_id(self) -> dict[int, str]:
        out = {j.servo_id: j.name for j in self.joints}
        for j in self.joints:
            if j.shadow is not None:
                out[int(j.shadow.id)] = f"{j.name} (shadow)"
        return out

    def to_ticks(self, q: Iterable[float]) -> GoalTicks:
        """Goal ticks for joint vector ``q`` (chain order, SI), clamped and reported."""
        values = list(q)
        if len(values) != len(self.joints):
            raise ArgumentError(f"expected {len(self.joints)} joint values, got {len(values)}")
        clamps: list[Clamp] = []
        ticks = {j.servo_id: j.calibration.to_ticks(v, on_clamp=clamps.append)
                 for j, v in zip(self.joints, values)}
        return GoalTicks(ticks, tuple(clamps))

    def to_q(self, ticks: Mapping[int, float]) -> list[float]:
        """Joint vector (chain order, SI) from present ticks by servo id."""
        return [j.calibration.to_q(ticks[j.servo_id]) for j in self.joints]

    @classmethod
    def from_config(cls, cfg: ArmConfig,
                    calibration: CalibrationFile | str | os.PathLike[str] | None = None, *,
                    include_gripper: bool = True) -> Calibration:
        """From an ArmConfig (``cfg.joints``, ``cfg.gripper``) and an optional calibration file.

        ``calibration`` is a path (armctl's TOML or a LeRobot JSON) or a loaded
        :class:`armctl.servos.calibration_file.CalibrationFile`; its measured encoder zero
        replaces the config offset and its measured range
        narrows the joint limits (never widens them). The gripper is the exception: its
        measured range is its travel (:meth:`gripper_span`), so it becomes its limits.
        """
        from armctl.servos.calibration_file import CalibrationFile, load_calibration

        cal_file: CalibrationFile | None
        if calibration is None or isinstance(calibration, CalibrationFile):
            cal_file = calibration
        else:
            cal_file = load_calibration(calibration, cfg)
        specs = [(j.name, j.servo, _pair(j.soft_limits)) for j in cfg.joints if j.servo]
        gripper = getattr(cfg, "gripper", None)
        if include_gripper and gripper is not None and gripper.servo is not None:
            specs.append((gripper.name, gripper.servo, _pair(gripper.limits)))
        entries = []
        for name, servo, limits in specs:
            jc = JointCalibration(_model(servo.model), servo.offset, servo.direction,
                                  servo.gear_ratio, limits, name=name)
            if cal_file is not None and name in cal_file.joints:
                record = cal_file.joints[name]
                record.apply(jc, servo_id=servo.id)
                if gripper is not None and name == gripper.name:
                    jc.limits = _pair(sorted(record.gripper_span(jc, gripper.closed,
                                                                 gripper.open)))
            entries.append(JointEntry(name, int(servo.id), str(servo.model), jc,
                                      getattr(servo, "shadow", None)))
        return cls(entries, cal_file)

    def gripper_span(self, gripper: GripperConfig) -> tuple[float, float]:
        """The gripper's (closed, open) joint values (SI): what its opening 0 and 1 mean.

        From the calibration file when it has the gripper (its recorded range; a LeRobot
        file's 0 % and 100 %, so armctl's opening times 100 is LeRobot's number), else the
        config's ``closed`` and ``open``."""
        record = None if self.source is None else self.source.joints.get(gripper.name)
        if record is None:
            return float(gripper.closed), float(gripper.open)
        jc = self[gripper.name].calibration
        closed, opened = record.gripper_span(jc, float(gripper.closed), float(gripper.open))
        return float(closed), float(opened)

    def check_servos(self, bus: ServoBus) -> None:
        """Refuse (read only, nothing written) an arm whose servos no longer hold the
        calibration's EEPROM values; checked for LeRobot calibrations, which LeRobot wrote
        into the servos (see :mod:`armctl.servos.lerobot_calibration`)."""
        from armctl.servos.lerobot_calibration import eeprom_mismatches, lerobot_motors_of

        motors = lerobot_motors_of(self.source) if self.source is not None else None
        problems = eeprom_mismatches(bus, motors) if motors else []
        if problems:
            raise ConfigError("the servos do not hold this LeRobot calibration (recalibrated "
                              "since?): " + "; ".join(problems) + ". Use the arm's current "
                              "file, or let LeRobot write this one to the motors",
                              path=str(self.source.path) if self.source is not None
                              and self.source.path else None)


def gripper_span(config: ArmConfig,
                 calibration: str | os.PathLike[str] | CalibrationFile | None = None
                 ) -> tuple[float, float]:
    """The gripper's joint values at opening 0 (closed) and 1 (open), SI (rad; m for a
    sliding gripper): what ``Arm.gripper(fraction)``, the jog's z/x and ``stream_goal``'s
    ``gripper`` mean for arm config ``config`` under ``calibration``.

    ``calibration``: armctl's calibration file (TOML), LeRobot's (JSON, as LeRobot wrote it)
    or one already loaded; None: the config's ``closed`` and ``open``. A file's recorded
    gripper range spans it (LeRobot's 0 % and 100 %, so 100 times armctl's opening is
    LeRobot's gripper number). Nothing is opened but the file. Raises ArgumentError for a
    config without a gripper servo and ConfigError for a file that cannot be read.
    """
    gripper = config.gripper
    if gripper is None or gripper.servo is None:
        raise ArgumentError(f"arm config {config.name!r} has no gripper servo, so no gripper "
                            f"span: give a config with a [gripper] table and its servo")
    return Calibration.from_config(config, calibration).gripper_span(gripper)
