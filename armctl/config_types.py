"""Frozen, SI-unit config objects: what :func:`armctl.config.load_config` returns.

Every length is in metres, every angle in radians, speeds per second, times in seconds.
``Units`` remembers the file's own units so tools can print values the way the user wrote them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, NoReturn, TypeVar

import numpy as np

from armctl.units import FILE_ANGLES, FILE_LENGTHS, METRES, RADIANS, pick

if TYPE_CHECKING:  # pragma: no cover
    from armctl.kinematics.chain import Chain
    from armctl.kinematics.geometry import Cylinder, Shape

# the units a config file may declare, metres and radians per unit (armctl.units)
LENGTH_UNITS: Mapping[str, float] = MappingProxyType(pick(METRES, FILE_LENGTHS))
ANGLE_UNITS: Mapping[str, float] = MappingProxyType(pick(RADIANS, FILE_ANGLES))

_K = TypeVar("_K")
_V = TypeVar("_V")


class FrozenDict(dict[_K, _V]):
    """A dict that refuses changes (config poses); unlike MappingProxyType it pickles."""

    def __init__(self, data: Mapping[_K, _V] | None = None, /) -> None:
        super().__init__(data or {})
        for v in self.values():  # numpy values (joint vectors) are frozen too
            if isinstance(v, np.ndarray):
                v.setflags(write=False)

    def _refuse(self, *args: object, **kwargs: object) -> NoReturn:
        raise TypeError("config values are read-only")

    __setitem__ = __delitem__ = _refuse
    clear = pop = popitem = setdefault = update = _refuse
    __ior__ = _refuse

    def __reduce__(self) -> tuple[type[FrozenDict[_K, _V]], tuple[dict[_K, _V]]]:
        return (FrozenDict, (dict(self),))

    def __copy__(self) -> FrozenDict[_K, _V]:
        return self

    def __deepcopy__(self, memo: dict[int, object]) -> FrozenDict[_K, _V]:
        return FrozenDict({k: v.copy() if isinstance(v, np.ndarray) else v
                           for k, v in self.items()})


#: What the arm does when the program leaves it (``[safety].on_exit``), named once.
ON_EXIT = ("hold", "release", "park_then_release")

@dataclass(frozen=True)
class Units:
    """The file's units: ``length`` ("mm" | "m") and ``angle`` ("deg" | "rad")."""

    length: str = "m"
    angle: str = "rad"

    @property
    def length_scale(self) -> float:
        """Metres per file length unit."""
        return LENGTH_UNITS[self.length]

    @property
    def angle_scale(self) -> float:
        """Radians per file angle unit."""
        return ANGLE_UNITS[self.angle]

    def joint_scale(self, joint_type: str) -> float:
        """SI per file unit for a joint value: length for prismatic joints, angle otherwise."""
        return self.length_scale if joint_type == "prismatic" else self.angle_scale

    def joint_unit(self, joint_type: str) -> str:
        """Name of the file unit of a joint value."""
        return self.length if joint_type == "prismatic" else self.angle

    def to_file(self, value: float, kind: str) -> float:
        """An SI value in the file's unit.

        ``kind``: "length", "angle", or a joint type ("revolute" | "prismatic").
        """
        if kind in ("length", "prismatic"):
            return value / self.length_scale
        return value / self.angle_scale


@dataclass(frozen=True)
class ShadowConfig:
    """A second servo on the same joint (Interbotix dual shoulders).

    ``mode``: "secondary-id" (Dynamixel Secondary ID: the shadow follows the primary's
    packets; its own Drive Mode sets its direction) or "mirrored" (the host writes both).
    """

    id: int
    model: str
    direction: int
    mode: str


@dataclass(frozen=True)
class ServoConfig:
    """The servo driving a joint.

    ``q = offset + direction * (ticks - centre) * radians_per_tick / gear_ratio`` with
    ``centre = resolution // 2``; ``offset`` is SI (rad, or m for a prismatic joint).
    """

    id: int
    model: str
    direction: int = 1
    offset: float = 0.0
    gear_ratio: float = 1.0
    shadow: ShadowConfig | None = None


@dataclass(frozen=True)
class JointConfig:
    """One moving joint of the serial chain (SI units)."""

    name: str
    type: str
    limits: tuple[float, float]
    soft_limits: tuple[float, float]
    max_velocity: float
    max_acceleration: float
    servo: ServoConfig | None = None


@dataclass(frozen=True)
class BusConfig:
    """``protocol``: "dxl1" | "dxl2" | "sts" | "scs"; ``baudrate`` in bit/s."""

    protocol: str
    baudrate: int = 1_000_000


@dataclass(frozen=True)
class GripperConfig:
    """The gripper joint (not part of the arm's q). Values SI (rad, or m if prismatic).

    ``open`` / ``closed``: joint values of the open and closed gripper; ``width``: full-open
    width between the fingers (m) if known; ``max_effort``: fraction of the servo's torque.
    """

    name: str
    type: str
    servo: ServoConfig
    limits: tuple[float, float]
    open: float
    closed: float
    max_velocity: float
    max_acceleration: float | None = None
    width: float | None = None
    max_effort: float = 0.5


@dataclass(frozen=True)
class KeepOut:
    """A vertical cylinder around the arm's own base that the TCP may not enter (SI, base
    frame): axis through ``center`` (x, y), ``radius``, from the table up to height ``top``."""

    center: tuple[float, float]
    radius: float
    top: float


    def cylinder(self, table_z: float | None) -> Cylinder:
        """The keep-out as a solid (base frame): from the table (z = 0 without one) to ``top``."""
        from armctl.kinematics.geometry import Cylinder

        bottom = 0.0 if table_z is None else table_z
        return Cylinder((self.center[0], self.center[1], 0.5 * (self.top + bottom)), self.radius,
                        self.top - bottom)


@dataclass(frozen=True)
class SafetyConfig:
    """Safety rules (SI). See docs/config.md for what each one guards against."""

    on_exit: str = "hold"
    park_timeout: float = 5.0
    # s: how long past its planned end a motion may take to settle, and the longest a
    # safety rule may hold a goal short of its plan (docs/arm.md, "How a motion ends")
    settle_timeout: float = 1.0
    soft_margin: float = math.radians(2.0)
    max_tool_speed: float = 0.25
    max_step_per_tick: float = math.radians(5.0)
    workspace: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    table_z: float | None = None  # the table plane (base frame): the TCP stays above it
    base_keepout: KeepOut | None = None
    following_error: float = math.radians(20.0)
    command_timeout: float = 0.15
    control_rate_hz: float = 50.0
    warn_temperature_c: float = 55.0
    max_temperature_c: float = 65.0
    min_voltage_v: float | None = None
    max_voltage_v: float | None = None
    read_retries: int = 2
    max_consecutive_failures: int = 3


@dataclass(frozen=True)
class JogConfig:
    """Cartesian/joint jog settings (SI; speeds at 100 %, fractions 0..1)."""

    initial_speed: float = 0.25
    speed_cap: float = 0.5
    linear_speed: float = 0.08
    angular_speed: float = math.radians(60.0)
    joint_speed: float = math.radians(80.0)
    linear_steps: tuple[float, ...] = (0.0005, 0.001, 0.005, 0.01)
    angular_steps: tuple[float, ...] = tuple(math.radians(a) for a in (0.5, 1.0, 5.0, 10.0))
    default_frame: str = "base"


@dataclass(frozen=True)
class JointGeometry:
    """How a joint was written in the file (SI), for ``armctl info`` and URDF export.

    ``dh``: (a, alpha, d, theta) or None; ``origin``: (xyz, rpy) or None; ``axis`` or None.
    """

    name: str
    type: str
    dh: tuple[float, float, float, float] | None = None
    origin: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    axis: tuple[float, float, float] | None = None
    parent: str | None = None


@dataclass(frozen=True)
class LinkShapes:
    """A link's collision shapes (:mod:`armctl.kinematics.geometry`, metres), in the frame of
    ``joint`` (a joint name of the chain, or "base")."""

    name: str
    joint: str
    shapes: tuple[Shape, ...]


@dataclass(frozen=True)
class AllowedPair:
    """Two bodies (links or obstacles) never checked against each other; ``reason`` says why
    and ``apart_at_most`` (m) how far apart they may ever be (0: they always touch)."""

    links: tuple[str, str]
    reason: str
    apart_at_most: float = 0.0


@dataclass(frozen=True)
class Obstacle:
    """A fixed object of the scene: a shape in the base frame (m)."""

    name: str
    shape: Shape


@dataclass(frozen=True)
class CollisionConfig:
    """``[[link]]``, ``[collision]`` and ``[[obstacle]]`` (SI): link shapes, the allowed pairs,
    the clearance every checked pair keeps (m), and the scene's fixed obstacles."""

    links: tuple[LinkShapes, ...] = ()
    allowed: tuple[AllowedPair, ...] = ()
    clearance: float = 0.005
    obstacles: tuple[Obstacle, ...] = ()


@dataclass(frozen=True)
class ArmConfig:
    """A validated arm config, all SI. Built by :func:`armctl.config.load_config`."""

    name: str
    description: str
    path: Path
    units: Units
    convention: str
    chain: Chain
    joints: tuple[JointConfig, ...]
    bus: BusConfig
    gripper: GripperConfig | None
    poses: Mapping[str, np.ndarray]
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    jog: JogConfig = field(default_factory=JogConfig)
    geometry: tuple[JointGeometry, ...] = ()
    # LeRobot motor name -> joint (or gripper) name, from [lerobot].motors (empty: not given)
    lerobot_motors: Mapping[str, str] = field(default_factory=dict)
    collision: CollisionConfig = field(default_factory=CollisionConfig)

    @property
    def dof(self) -> int:
        """Number of moving joints of the arm (the length of q)."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def servo_ids(self) -> tuple[int, ...]:
        """Every servo id on the bus: joints, shadows, gripper (config order)."""
        ids: list[int] = []
        servos = [j.servo for j in self.joints] + [self.gripper.servo if self.gripper else None]
        for s in servos:
            if s is None:
                continue
            ids.append(s.id)
            if s.shadow is not None:
                ids.append(s.shadow.id)
        return tuple(ids)

    def pose(self, name: str) -> np.ndarray:
        """A named joint vector (SI copy); a ``name`` the config does not have raises
        ArgumentError (a ConfigError: the caller's name, not the file, is wrong) naming the
        known poses."""
        from armctl.errors import ArgumentError

        if name not in self.poses:
            known = ", ".join(sorted(self.poses)) or "none"
            raise ArgumentError(f"no pose named {name!r} (known: {known})",
                                path=str(self.path), key="poses")
        return np.array(self.poses[name], dtype=float)


def base_overlap(shape: Shape, links: Sequence[LinkShapes], safety: SafetyConfig) -> str | None:
    """Why an obstacle ``shape`` (base frame) is inside the arm's base: it meets a shape of a
    link carried by the base frame, or the base keep-out; None when it does not."""
    from armctl.kinematics.geometry import shape_distance

    eye = np.eye(4)
    for link in links:
        if link.joint != "base":
            continue
        for s in link.shapes:
            d = float(shape_distance(shape, eye, s, eye))
            if d < 0.0:
                return f"it overlaps link {link.name}'s {s.kind} by {-d * 1000:.1f} mm"
    k = safety.base_keepout
    if k is not None:
        from armctl.kinematics.geometry import Box, Cylinder

        # a cylinder is judged by its bounding box (no cylinder-cylinder distance)
        if isinstance(shape, Cylinder):
            shape = Box(shape.center, (2 * shape.radius, 2 * shape.radius, shape.length),
                        shape.rotation)
        d = float(shape_distance(shape, eye, k.cylinder(safety.table_z), eye))
        if d < 0.0:
            return (f"it reaches {-d * 1000:.1f} mm into the keep-out around the base "
                    f"(radius {k.radius * 1000:.1f} mm, up to z = {k.top * 1000:.1f} mm)")
    return None
