"""armctl: drive serial-bus-servo robot arms (Dynamixel, Feetech) safely from Python.

The public face. Names are imported lazily so that ``import armctl`` stays fast and a
script that only needs kinematics never imports the serial stack.

    from armctl import Arm, load_config, solve_ik

Also here: what a script meets on the way (``IKTarget``, ``MoveHandle``, ``MotionStats``,
``ArmState``, ``Plan``), the clocks (``SimClock`` stepped, ``RealTimeClock``,
``WallClock``), ``Rate`` (the pacing of a fixed-rate loop) and every error class (all
:class:`ArmctlError`, from :mod:`armctl.errors`).

For a program that drives an arm its own way (the LeRobot plugins are such programs):
``KeyJog`` (armctl's jog keys on any ``JoggedArm``, whose ``read_health`` gives
``JointHealth`` records), ``rotation_vector`` (a pose's orientation as axis times angle)
and ``gripper_span`` (the gripper's closed and open joint values under a calibration file,
armctl's or LeRobot's).

Every name here is a contract: ``__all__`` lists them, and the type checker sees each
through the ``TYPE_CHECKING`` imports below (the same modules as the lazy table).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from armctl._version import __version__
from armctl.errors import (
    ArgumentError,
    ArmctlError,
    BusError,
    ChainError,
    CommError,
    ConfigError,
    ControlError,
    DroppedMessage,
    HeldShortError,
    IdClashError,
    IKInputError,
    JointLimitError,
    KinematicsError,
    LinkLostError,
    MotionRefusedError,
    MotionTimeoutError,
    NotFoundError,
    PageInputError,
    PhysicsError,
    PortBusyError,
    RegisterError,
    RemoteError,
    SafetyError,
    ServoFaultError,
    TraceMismatchError,
    TrajectoryError,
    UnknownModelError,
    UnreachableError,
    URDFError,
)

# public name -> module that defines it
_LAZY = {
    "load_config": "armctl.config",
    "ArmConfig": "armctl.config",
    "Chain": "armctl.kinematics.chain",
    "solve_ik": "armctl.kinematics.ik",
    "IKResult": "armctl.kinematics.ik",
    "Arm": "armctl.arm",
    "ArmState": "armctl.arm",
    "IKTarget": "armctl.kinematics.ik",
    "MoveHandle": "armctl.motion.handle",
    "MotionStats": "armctl.motion.executor",
    "TickResult": "armctl.motion.executor",
    "Plan": "armctl.motion.plan",
    "Clock": "armctl.clock",
    "SimClock": "armctl.clock",
    "RealTimeClock": "armctl.clock",
    "WallClock": "armctl.clock",
    "Rate": "armctl.clock",
    "KeyJog": "armctl.jog.keyjog",
    "JoggedArm": "armctl.jog.jogged_arm",
    "JointHealth": "armctl.jog.jogged_arm",
    "rotation_vector": "armctl.kinematics.spatial",
    "gripper_span": "armctl.servos.calibration",
}

if TYPE_CHECKING:  # what the lazy table gives, for the type checker (one name, one module)
    from armctl.arm import Arm, ArmState
    from armctl.clock import Clock, Rate, RealTimeClock, SimClock, WallClock
    from armctl.config import ArmConfig, load_config
    from armctl.jog.jogged_arm import JoggedArm, JointHealth
    from armctl.jog.keyjog import KeyJog
    from armctl.kinematics.chain import Chain
    from armctl.kinematics.ik import IKResult, IKTarget, solve_ik
    from armctl.kinematics.spatial import rotation_vector
    from armctl.motion.executor import MotionStats, TickResult
    from armctl.motion.handle import MoveHandle
    from armctl.motion.plan import Plan
    from armctl.servos.calibration import gripper_span

# every public name (a test holds it to the errors, the lazy table and the version)
__all__ = [
    "ArgumentError",
    "Arm",
    "ArmConfig",
    "ArmState",
    "ArmctlError",
    "BusError",
    "Chain",
    "ChainError",
    "Clock",
    "CommError",
    "ConfigError",
    "ControlError",
    "DroppedMessage",
    "HeldShortError",
    "IKInputError",
    "IKResult",
    "IKTarget",
    "IdClashError",
    "JoggedArm",
    "JointHealth",
    "JointLimitError",
    "KeyJog",
    "KinematicsError",
    "LinkLostError",
    "MotionRefusedError",
    "MotionStats",
    "MotionTimeoutError",
    "MoveHandle",
    "NotFoundError",
    "PageInputError",
    "PhysicsError",
    "Plan",
    "PortBusyError",
    "Rate",
    "RealTimeClock",
    "RegisterError",
    "RemoteError",
    "SafetyError",
    "ServoFaultError",
    "SimClock",
    "TickResult",
    "TraceMismatchError",
    "TrajectoryError",
    "URDFError",
    "UnknownModelError",
    "UnreachableError",
    "WallClock",
    "__version__",
    "gripper_span",
    "load_config",
    "rotation_vector",
    "solve_ik",
]


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'armctl' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_LAZY))
