"""What the jog controller publishes: the screen's snapshot and the refusal it names.

Both are immutable, so the UI thread can read the latest one while the loop thread builds the
next (publishing is one reference assignment).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armctl.jog.jogged_arm import JointHealth


@dataclass(frozen=True)
class Refusal:
    """Why the last increment was not sent: a status ``code``, words, and when (monotonic s)."""

    code: str
    message: str
    t: float


@dataclass(frozen=True)
class JogSnapshot:
    """Everything the screen shows, published once per tick (immutable: safe across threads)."""

    t: float
    label: str
    joint_names: tuple[str, ...]
    soft_limits: np.ndarray
    q: np.ndarray  # present joints (rad / m)
    q_goal: np.ndarray  # last goal sent
    pose: np.ndarray  # present TCP pose, base frame (4x4, m)
    mode: str  # "cartesian" | "joint"
    frame: str
    speed: float  # fraction of the configured jog speeds
    continuous: bool
    linear_step: float  # m
    angular_step: float  # rad
    selected_joint: int
    served: tuple[bool, ...]
    stopped: bool
    torque_on: bool
    status: str
    status_message: str
    last_refusal: Refusal | None
    confirm: str | None
    busy: str | None
    gripper: float | None
    health: tuple[JointHealth, ...]
    warn_temperature_c: float
    approach_pitch: float | None  # rad, 4/5-DOF arms: the pitch i/k jog (IK's definition)
    goals_sent: int
    table_clearance: float | None = None  # m: the TCP's height above the table plane, if set
    nearest: tuple[str, str, float] | None = None  # the closest pair of shapes and its gap (m)
    exiting: bool = False
    exit_done: bool = False
    exit_message: str = ""
