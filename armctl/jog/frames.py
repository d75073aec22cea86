"""Jog frames and how one jog increment moves a pose in each of them.

All poses here are 4x4 in the arm's *base* frame (m, rad). An increment ``d`` is a 6-vector
(dx, dy, dz, droll, dpitch, dyaw) expressed in the jog frame:

* ``base``: the base frame's axes;
* ``arm``: the base frame turned about base z to the tool's azimuth (yaw-aligned), so +X is
  "reach out" and +Z is up — the natural frame of 4/5-DOF arms (Interbotix ``T_sy``);
* ``tool``: the TCP's own axes.

Translations move the TCP along the frame's axes; rotations turn the tool about the frame's axes
through the TCP (so a pure rotation never moves the TCP).
"""

from __future__ import annotations

import math

import numpy as np

from armctl.errors import ArgumentError
from armctl.kinematics.spatial import axis_angle_to_matrix, rotz

FRAMES = ("base", "arm", "tool")

# below this radial distance (m) the azimuth is ill-defined: keep the last known one
_MIN_RADIUS = 1e-3


def next_frame(frame: str) -> str:
    """The frame after ``frame`` in the cycle base → arm → tool → base."""
    return FRAMES[(FRAMES.index(frame) + 1) % len(FRAMES)]


def azimuth(T: np.ndarray, fallback: float = 0.0) -> float:
    """Angle (rad) of the TCP position about base z, or ``fallback`` on the z axis itself."""
    x, y = float(T[0, 3]), float(T[1, 3])
    if math.hypot(x, y) < _MIN_RADIUS:
        return fallback
    return math.atan2(y, x)


def frame_rotation(frame: str, T: np.ndarray, arm_yaw: float) -> np.ndarray:
    """3x3 rotation base ← jog frame for a TCP at pose ``T``; ``arm_yaw`` is the arm frame's yaw."""
    if frame == "base":
        return np.eye(3)
    if frame == "arm":
        return rotz(arm_yaw)
    if frame == "tool":
        return np.asarray(T[:3, :3], dtype=float)
    raise ArgumentError(f"unknown jog frame {frame!r}; expected one of {FRAMES}")


def apply_increment(T: np.ndarray, d: np.ndarray, R_frame: np.ndarray) -> np.ndarray:
    """Pose ``T`` moved by increment ``d`` expressed in the frame with rotation ``R_frame``."""
    out = np.array(T, dtype=float)
    out[:3, 3] = T[:3, 3] + R_frame @ d[:3]
    w = R_frame @ d[3:]
    if np.any(w):
        out[:3, :3] = axis_angle_to_matrix(w) @ T[:3, :3]
    return out


def swing(T: np.ndarray, angle: float) -> np.ndarray:
    """Pose ``T`` turned by ``angle`` (rad) about the base z axis (position and orientation)."""
    R = np.eye(4)
    R[:3, :3] = rotz(angle)
    return R @ T
