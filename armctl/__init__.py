"""armctl: drive serial-bus-servo robot arms (Dynamixel, Feetech) safely from Python.

The public face. Names are imported lazily so that ``import armctl`` stays fast and a
script that only needs kinematics never imports the serial stack.

    from armctl import Arm, load_config, solve_ik

Also here: what a script meets on the way (``IKTarget``, ``MoveHandle``, ``MotionStats``,
``ArmState``, ``Plan``), the clocks (``SimClock`` stepped, ``RealTimeClock``,
``WallClock``), ``Rate`` (the pacing of a fixed-rate loop) and every error class (all
:class:`ArmctlError`, from :mod:`armctl.errors`).
"""

from __future__ import annotations

import importlib
from typing import Any

from armctl._version import __version__  # noqa: F401  (re-exported)
from armctl.errors import (  # noqa: F401  (re-exported)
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
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'armctl' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_LAZY))
