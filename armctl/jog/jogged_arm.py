"""What the jog controller drives: a small interface, so the controller is testable without an Arm.

:class:`JoggedArm` is the contract. The real implementation,
:class:`armctl.jog.live_arm.LiveArm`, wraps an :class:`armctl.arm.Arm`; tests may use any
object with these methods. All calls come from the jog loop thread only (one thread owns the bus).
Units: rad (m for prismatic joints).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

SIMULATED_LABEL = "SIMULATED"  # the header's word for the simulator on this machine
REMOTE_LABEL = "REMOTE"  # ... and the first word for an arm served elsewhere (`--remote`)


@dataclass(frozen=True)
class JointHealth:
    """Per-servo readings for the joint table (None = not read / not available)."""

    temperature_c: float | None = None
    load: float | None = None  # fraction of the servo's rated load, signed
    error: str | None = None  # decoded hardware error flags, or None when healthy


@runtime_checkable
class JoggedArm(Protocol):
    """The arm as the jog loop sees it."""

    label: str  # "SIMULATED", "REMOTE name@endpoint ..." or the port, for the header line

    def read_joints(self) -> np.ndarray:
        """Present joint positions (rad / m), chain order."""

    def send_goal(self, q: np.ndarray) -> None:
        """Stream one goal (already limited by the controller); must not block for long."""

    def idle(self) -> None:
        """Called on every tick that sent no new goal (a target may finish streaming)."""

    def stop(self) -> None:
        """Hold where the arm is now (goal = present), discarding any motion in flight."""

    def set_torque(self, on: bool) -> None:
        """Torque on (goal = present first, so nothing jumps) or off (the user confirmed)."""

    def set_gripper(self, fraction: float) -> None:
        """Gripper goal as a fraction 0 (closed) .. 1 (open)."""

    def read_health(self) -> list[JointHealth]:
        """One :class:`JointHealth` per joint, chain order."""

    def run_exit_policy(self, abort: threading.Event) -> str:
        """Run the configured exit policy (hold / release / park then release); bounded in time.

        When ``abort`` is set meanwhile (a second Ctrl+C), hold where the arm is and return.
        Returns a short description of what was done.
        """
