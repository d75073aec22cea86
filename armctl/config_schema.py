"""The raw TOML schema of an arm config (schema_version = 1), as pydantic v2 models.

These models only check *shape*: which keys exist, their types, list lengths. Every
number is still in the file's units. The rules that need context (units, conventions,
limits, servo models, poses) are checked in :mod:`armctl.config`, which turns both kinds
of failure into one :class:`armctl.errors.ConfigError` naming file, key path and rule.

Strict mode: a number must be a TOML number (``"90"`` is refused), unknown keys are refused
(``extra="forbid"``) so a typo never silently falls back to a default.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class UnitsRaw(_Model):
    length: str
    angle: str


class ArmRaw(_Model):
    name: str
    description: str = ""
    units: UnitsRaw


class PoseRaw(_Model):
    """A fixed transform: position (length unit) and roll-pitch-yaw (angle unit)."""

    xyz: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])


class KinematicsRaw(_Model):
    convention: str
    base: PoseRaw = Field(default_factory=PoseRaw)
    tool: PoseRaw = Field(default_factory=PoseRaw)


class LimitsRaw(_Model):
    min: float
    max: float


class DHRaw(_Model):
    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0


class ShadowRaw(_Model):
    id: int
    model: str | None = None
    direction: int = -1
    mode: str = "secondary-id"


class ServoRaw(_Model):
    id: int
    model: str
    direction: int = 1
    offset: float = 0.0
    gear_ratio: float = 1.0
    shadow: ShadowRaw | None = None


class JointRaw(_Model):
    name: str
    type: str = "revolute"
    limits: LimitsRaw | None = None
    max_velocity: float | None = None
    max_acceleration: float | None = None
    soft_margin: float | None = None
    dh: DHRaw | None = None
    origin: PoseRaw | None = None
    axis: Vec3 | None = None
    parent: str | None = None
    servo: ServoRaw | None = None


class BusRaw(_Model):
    protocol: str
    baudrate: int = 1_000_000


class GripperRaw(_Model):
    name: str = "gripper"
    type: str = "revolute"
    limits: LimitsRaw
    open: float
    closed: float
    max_velocity: float
    max_acceleration: float | None = None
    width: float | None = None
    max_effort: float = 0.5
    servo: ServoRaw
    origin: PoseRaw | None = None
    axis: Vec3 | None = None
    parent: str | None = None


class WorkspaceRaw(_Model):
    min: Vec3
    max: Vec3


class KeepOutRaw(_Model):
    """A vertical cylinder around the arm's own base (length unit, base frame)."""

    radius: float
    top: float  # height of its top; it reaches down to the table
    center: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.0, 0.0]


# A field left as None takes its default from the SI config type (config_types), the one
# place defaults are stated; values given in the file's units are converted in config.py.
class SafetyRaw(_Model):
    on_exit: str | None = None
    park_timeout: float | None = None  # s
    settle_timeout: float | None = None  # s
    soft_margin: float | None = None  # angle unit; default radians(2)
    max_tool_speed: float | None = None  # length unit / s; default 0.25 m/s
    max_step_per_tick: float | None = None  # angle unit; default radians(5)
    workspace: WorkspaceRaw | None = None
    table_z: float | None = None  # length unit, base frame
    base_keepout: KeepOutRaw | None = None
    following_error: float | None = None  # angle unit; default radians(20)
    command_timeout: float | None = None  # s
    control_rate_hz: float | None = None  # Hz
    warn_temperature_c: float | None = None  # °C
    max_temperature_c: float | None = None  # °C
    min_voltage_v: float | None = None
    max_voltage_v: float | None = None
    read_retries: int | None = None
    max_consecutive_failures: int | None = None


class JogRaw(_Model):
    initial_speed: float | None = None  # fraction
    speed_cap: float | None = None  # fraction
    linear_speed: float | None = None  # length unit / s; default 0.08 m/s
    angular_speed: float | None = None  # angle unit / s; default radians(60)
    joint_speed: float | None = None  # angle unit / s; default radians(80)
    linear_steps: list[float] | None = None  # length unit
    angular_steps: list[float] | None = None  # angle unit
    default_frame: str | None = None


class ShapeRaw(_Model):
    """One collision shape (metres and radians, whatever the file's units: the schema fixes
    them). Exactly one of ``capsule`` (its two end points), ``sphere`` (its centre), ``box``
    (its full size; placed by ``center`` and ``rpy``) or ``cylinder`` ([radius, length] along
    the z axis of ``rpy``, at ``center``; scene obstacles only)."""

    capsule: Annotated[list[Vec3], Field(min_length=2, max_length=2)] | None = None
    sphere: Vec3 | None = None
    box: Vec3 | None = None
    cylinder: Annotated[list[float], Field(min_length=2, max_length=2)] | None = None
    radius: float | None = None
    center: Vec3 | None = None
    rpy: Vec3 | None = None


class LinkRaw(_Model):
    """A link's collision shapes, in the frame of ``joint`` (a joint name, or "base")."""

    name: str
    joint: str
    collision: list[ShapeRaw] = Field(default_factory=list)


class AllowRaw(_Model):
    """A pair of bodies never checked against each other, and why (SRDF-like)."""

    links: Annotated[list[str], Field(min_length=2, max_length=2)]
    reason: str
    apart_at_most: float = 0.0  # m: the pair is never farther apart than this (checked)


class CollisionRaw(_Model):
    clearance: float | None = None  # m; default 5 mm
    allow: list[AllowRaw] = Field(default_factory=list)


class ObstacleRaw(ShapeRaw):
    """A fixed object of the scene (base frame, metres and radians)."""

    name: str


class LeRobotRaw(_Model):
    """LeRobot's motor names for this arm: ``motors.<lerobot name> = "<joint or gripper>"``."""

    motors: dict[str, str] = Field(default_factory=dict)


class ConfigRaw(_Model):
    schema_version: int
    arm: ArmRaw
    kinematics: KinematicsRaw
    joints: Annotated[list[JointRaw], Field(min_length=1)]
    bus: BusRaw
    gripper: GripperRaw | None = None
    poses: dict[str, list[float]] = Field(default_factory=dict)
    safety: SafetyRaw = Field(default_factory=SafetyRaw)
    jog: JogRaw = Field(default_factory=JogRaw)
    lerobot: LeRobotRaw | None = None
    link: list[LinkRaw] = Field(default_factory=list)
    collision: CollisionRaw = Field(default_factory=CollisionRaw)
    obstacle: list[ObstacleRaw] = Field(default_factory=list)


def all_key_names() -> set[str]:
    """Every key the schema knows (for "did you mean" hints on unknown keys)."""
    names: set[str] = set()
    for model in (UnitsRaw, ArmRaw, PoseRaw, KinematicsRaw, LimitsRaw, DHRaw, ShadowRaw, ServoRaw,
                  JointRaw, BusRaw, GripperRaw, WorkspaceRaw, KeepOutRaw, SafetyRaw, JogRaw,
                  LeRobotRaw, ShapeRaw, LinkRaw, AllowRaw, CollisionRaw, ObstacleRaw, ConfigRaw):
        names.update(model.model_fields)
    return names
