"""Kinematics: pure numpy, no I/O, no knowledge of servos.

From the rest of armctl it imports only :mod:`armctl.errors`: its errors are
:class:`~armctl.errors.KinematicsError` (a bad joint vector or request),
:class:`~armctl.errors.ChainError` (a chain that cannot be built),
:class:`~armctl.errors.URDFError` and :class:`~armctl.errors.TrajectoryError`, all ArmctlErrors
and ValueErrors.

* :mod:`armctl.kinematics.spatial` — rotations, rpy, quaternions, pose error, interpolation.
* :mod:`armctl.kinematics.chain` — :class:`Chain` (fk, fk_frames, jacobian, fk_jacobian).
* :mod:`armctl.kinematics.urdf` — URDF import/export of a chain (stdlib XML).
* :mod:`armctl.kinematics.ik` — inverse kinematics.
"""

from armctl.kinematics.chain import Chain, DHRow, Joint, dh_transform
from armctl.kinematics.spatial import (
    inv_pose,
    make_pose,
    matrix_to_rpy,
    pose_error,
    pose_to_xyz_rpy,
    rpy_to_matrix,
)

__all__ = [
    "Chain",
    "DHRow",
    "Joint",
    "dh_transform",
    "inv_pose",
    "make_pose",
    "matrix_to_rpy",
    "pose_error",
    "pose_to_xyz_rpy",
    "rpy_to_matrix",
]
