"""SE(3) / SO(3): rotations, roll-pitch-yaw, quaternions, exp / log / adjoint, pose error,
interpolation. The one place of armctl's spatial maths (the compiled kernels compile the scalar
cores ``exp3_into`` and ``log3_into`` of this module rather than writing them again).

Conventions (the same everywhere in armctl):

* Angles in radians, lengths in metres.
* A pose is a 4x4 homogeneous matrix ``T`` (numpy float array); ``T[:3, :3]`` is the
  rotation, ``T[:3, 3]`` the position. ``T_a_b`` maps coordinates in frame b to frame a.
* ``rpy = (roll, pitch, yaw)`` about the *fixed* x, y, z axes:
  ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (URDF's convention).
* Quaternions are ``(x, y, z, w)`` (the order of ROS and scipy), unit norm.
* Twists are ``(ω, v)``, angular part first, and the exponentials, logarithms and the adjoint
  are those of Lynch & Park, *Modern Robotics* (MatrixExp3 = :func:`exp3`, MatrixLog3 =
  :func:`log3`, MatrixExp6 = :func:`exp6`, MatrixLog6 = :func:`log6`, Adjoint = :func:`adjoint`).

Pure numpy, no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

ArrayLike = Sequence[float] | np.ndarray

__all__ = [
    "adjoint",
    "axis_angle_to_matrix",
    "exp3",
    "exp3_into",
    "exp6",
    "frame_from_z",
    "interpolate_pose",
    "inv_pose",
    "log3",
    "log3_into",
    "log6",
    "make_pose",
    "matrix_to_axis_angle",
    "matrix_to_quat",
    "matrix_to_rpy",
    "pose_error",
    "pose_to_xyz_rpy",
    "quat_multiply",
    "quat_to_matrix",
    "rotation_vector",
    "rotx",
    "roty",
    "rotz",
    "rpy_to_matrix",
    "skew",
    "slerp",
    "transl",
]


def rotx(angle: float) -> np.ndarray:
    """3x3 rotation about x by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def roty(angle: float) -> np.ndarray:
    """3x3 rotation about y by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotz(angle: float) -> np.ndarray:
    """3x3 rotation about z by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def skew(v: ArrayLike) -> np.ndarray:
    """The 3x3 cross-product matrix ``[v]x`` with ``skew(v) @ w == cross(v, w)``."""
    x, y, z = (float(e) for e in v)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """3x3 rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (fixed-axis roll-pitch-yaw, URDF)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad) of a rotation matrix (3x3, or the rotation of a 4x4).

    Inverse of :func:`rpy_to_matrix` with pitch in [-pi/2, pi/2]. At the singularity
    (pitch = +-pi/2) roll is set to 0 and yaw carries the whole rotation about z.
    """
    R = np.asarray(R, dtype=float)
    r20 = max(-1.0, min(1.0, float(R[2, 0])))
    pitch = -math.asin(r20)
    if abs(r20) < 1.0 - 1e-12:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: only roll -+ yaw is defined
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    return np.array([roll, pitch, yaw])


def transl(xyz: ArrayLike) -> np.ndarray:
    """4x4 pure translation by ``xyz`` (m)."""
    T = np.eye(4)
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def make_pose(xyz: ArrayLike = (0.0, 0.0, 0.0), rpy: ArrayLike = (0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 pose from a position ``xyz`` (m) and roll-pitch-yaw ``rpy`` (rad)."""
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(*(float(a) for a in rpy))
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def pose_to_xyz_rpy(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split a 4x4 pose into position (m) and roll-pitch-yaw (rad)."""
    T = np.asarray(T, dtype=float)
    return T[:3, 3].copy(), matrix_to_rpy(T[:3, :3])


def inv_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform, using ``R.T`` (exact, cheaper than ``np.linalg.inv``)."""
    T = np.asarray(T, dtype=float)
    out = np.eye(4)
    Rt = T[:3, :3].T
    out[:3, :3] = Rt
    out[:3, 3] = -Rt @ T[:3, 3]
    return out


def axis_angle_to_matrix(axis: ArrayLike, angle: float | None = None) -> np.ndarray:
    """3x3 rotation by ``angle`` about ``axis`` (normalised first): :func:`exp3`.

    With ``angle=None`` the axis is a rotation vector (direction = axis, norm = angle).
    """
    v = np.asarray(axis, dtype=float).reshape(3)
    if angle is None:
        return exp3(v)
    R = np.eye(3)
    exp3_into(v / np.linalg.norm(v), float(angle), R)
    return R


def matrix_to_axis_angle(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, angle in [0, pi]) of a 3x3 rotation: :func:`log3`."""
    return log3(R)


def pose_error(T_current: np.ndarray, T_target: np.ndarray) -> np.ndarray:
    """6-vector ``[dp; dw]`` that moves ``T_current`` onto ``T_target``, both in the world frame.

    ``dp = p_target - p_current`` (m); ``dw`` is the rotation vector (rad) of
    ``R_target @ R_current.T``, i.e. the world-frame angular displacement. This matches the
    rows (vx, vy, vz, wx, wy, wz) of :meth:`Chain.jacobian`, so ``J dq = pose_error`` is the
    usual Newton step.
    """
    Tc = np.asarray(T_current, dtype=float)
    Tt = np.asarray(T_target, dtype=float)
    err = np.empty(6)
    err[:3] = Tt[:3, 3] - Tc[:3, 3]
    log3_into(Tt[:3, :3] @ Tc[:3, :3].T, err[3:])
    return err


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(x, y, z, w)`` with ``w >= 0`` of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)[:3, :3]
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 1e-300))
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
    out = np.array(q)
    out /= np.linalg.norm(out)
    return -out if out[3] < 0.0 else out


def quat_to_matrix(quat: ArrayLike) -> np.ndarray:
    """3x3 rotation of a quaternion ``(x, y, z, w)`` (normalised first)."""
    x, y, z, w = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_multiply(q1: ArrayLike, q2: ArrayLike) -> np.ndarray:
    """Hamilton product ``q1 * q2`` of ``(x, y, z, w)`` quaternions (rotation q2 first, then q1)."""
    x1, y1, z1, w1 = (float(v) for v in q1)
    x2, y2, z2, w2 = (float(v) for v in q2)
    return np.array(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
    )


def slerp(R0: np.ndarray, R1: np.ndarray, s: float) -> np.ndarray:
    """Rotation a fraction ``s`` (0..1) of the way from ``R0`` to ``R1`` along the shortest arc."""
    R0 = np.asarray(R0, dtype=float)[:3, :3]
    R1 = np.asarray(R1, dtype=float)[:3, :3]
    R: np.ndarray = exp3(log3(R1 @ R0.T) * float(s)) @ R0
    return R


def interpolate_pose(T0: np.ndarray, T1: np.ndarray, s: float) -> np.ndarray:
    """Pose a fraction ``s`` of the way from ``T0`` to ``T1``.

    Straight line in position, slerp (shortest arc) in rotation.
    """
    T0 = np.asarray(T0, dtype=float)
    T1 = np.asarray(T1, dtype=float)
    out = np.eye(4)
    out[:3, :3] = slerp(T0, T1, s)
    out[:3, 3] = T0[:3, 3] + (T1[:3, 3] - T0[:3, 3]) * float(s)
    return out


# ------------------------------------------------------------------ exp, log, adjoint
# The matrix exponential and logarithm of SO(3) and SE(3) and the adjoint, named and ordered as
# in Lynch & Park, *Modern Robotics* (MatrixExp3, MatrixLog3, MatrixExp6, MatrixLog6, Adjoint):
# rotation vectors ω̂θ (rad), twists S θ = (ω, v) with the angular part first. The scalar cores
# (``*_into``) are written in plain arithmetic so that the compiled kernels run the very same
# function (numba compiles it there); the wrappers below give arrays.


def exp3_into(axis: ArrayLike, angle: float, out: np.ndarray | list[list[float]]) -> None:
    """Rodrigues' formula: ``out[:3, :3] = exp([axis] angle)`` for a unit ``axis``.

    Scalar code on rows (``out[i][j]``): it runs on arrays, on nested lists and compiled (the
    closed forms' core, :mod:`armctl.kinematics.ik._cf_core`)."""
    x, y, z = axis[0], axis[1], axis[2]
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    o0, o1, o2 = out[0], out[1], out[2]
    o0[0], o0[1], o0[2] = c + x * x * C, x * y * C - z * s, x * z * C + y * s
    o1[0], o1[1], o1[2] = y * x * C + z * s, c + y * y * C, y * z * C - x * s
    o2[0], o2[1], o2[2] = z * x * C - y * s, z * y * C + x * s, c + z * z * C


def log3_into(R: np.ndarray, out: np.ndarray) -> float:
    """The rotation vector of ``R`` (3x3) into ``out[0:3]`` (angle in [0, π]); returns the angle.

    Numerically careful near 0 (first order) and near π (the axis from the symmetric part,
    its sign from the small skew part, so angles just below π stay continuous). Scalar code
    on rows (``R[i][j]``): it runs on arrays, on nested lists and compiled (the IK kernel).
    """
    r0, r1, r2 = R[0], R[1], R[2]
    vx, vy, vz = r2[1] - r1[2], r0[2] - r2[0], r1[0] - r0[1]
    c = min(1.0, max(-1.0, 0.5 * (r0[0] + r1[1] + r2[2] - 1.0)))
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    angle = math.atan2(s, c)  # better conditioned than acos near 0 and π
    if angle < 1e-7:  # sin(a) ~ a: the vee of the skew part is the rotation vector
        out[0], out[1], out[2] = 0.5 * vx, 0.5 * vy, 0.5 * vz
    elif math.pi - angle > 1e-5:
        k = angle / (2.0 * s)
        out[0], out[1], out[2] = k * vx, k * vy, k * vz
    else:  # symmetric part = cos(a) I + (1 - cos(a)) a aᵀ: a from its largest diagonal column
        i = 0
        for j in (1, 2):
            if R[j][j] > R[i][i]:
                i = j
        ri = R[i]
        d = 1.0 / (1.0 - c)
        bx = (0.5 * (r0[i] + ri[0]) - (c if i == 0 else 0.0)) * d
        by = (0.5 * (r1[i] + ri[1]) - (c if i == 1 else 0.0)) * d
        bz = (0.5 * (r2[i] + ri[2]) - (c if i == 2 else 0.0)) * d
        n = math.sqrt(bx * bx + by * by + bz * bz) + 1e-300
        if bx * vx + by * vy + bz * vz < 0.0:
            n = -n
        out[0], out[1], out[2] = angle * bx / n, angle * by / n, angle * bz / n
    return angle


def rotation_about(axis: ArrayLike, angle: float) -> np.ndarray:
    """3x3 rotation by ``angle`` (rad) about the unit ``axis`` (not normalised: the hot
    paths pass unit axes): :func:`exp3_into`, the one Rodrigues formula."""
    R = np.empty((3, 3))
    exp3_into(axis, float(angle), R)
    return R


def rotation_angle_of(R: np.ndarray) -> float:
    """The angle (rad, in [0, π]) of the rotation ``R`` (3x3): :func:`log3_into`'s
    ``atan2`` of the skew and trace parts, never ``acos`` of the trace (ill-conditioned
    near 0 and π)."""
    return log3_into(R, np.empty(3))


def exp3(omega_theta: ArrayLike) -> np.ndarray:
    """3x3 rotation ``exp([ω̂θ])`` of a rotation vector (MR's MatrixExp3)."""
    w = np.asarray(omega_theta, dtype=float).reshape(3)
    angle = math.sqrt(float(w @ w))
    R = np.eye(3)
    if angle >= 1e-15:
        exp3_into(w / angle, angle, R)
    return R


def log3(R: np.ndarray) -> np.ndarray:
    """Rotation vector ω̂θ (angle θ in [0, π]) of a rotation: MR's MatrixLog3, as a vector."""
    out = np.empty(3)
    log3_into(np.asarray(R, dtype=float)[:3, :3], out)
    return out


def rotation_vector(pose: np.ndarray) -> np.ndarray:
    """The orientation of ``pose`` as a rotation vector (rad): axis times angle, the angle
    in [0, π], in the axes of the frame the pose is given in (an Arm's ``pose()``: world ←
    tool, so world axes). ``pose`` is a 4x4 pose or a 3x3 rotation. Taking it back:
    :func:`exp3`."""
    return log3(pose)


def _left_jacobian3(w: np.ndarray, theta: float) -> np.ndarray:
    """G(θ) = I θ + (1 − cos θ)[ω] + (θ − sin θ)[ω]² for a unit ω (MR eq. 3.87)."""
    K = skew(w)
    G: np.ndarray = (np.eye(3) * theta + (1.0 - math.cos(theta)) * K
                     + (theta - math.sin(theta)) * (K @ K))
    return G


def exp6(twist_theta: ArrayLike) -> np.ndarray:
    """4x4 ``exp([S]θ)`` of a twist ``Sθ = (ωθ, vθ)`` (MR's MatrixExp6)."""
    S = np.asarray(twist_theta, dtype=float).reshape(6)
    T = np.eye(4)
    theta = math.sqrt(float(S[:3] @ S[:3]))
    if theta < 1e-15:  # pure translation
        T[:3, 3] = S[3:]
        return T
    w = S[:3] / theta
    T[:3, :3] = exp3(S[:3])
    T[:3, 3] = _left_jacobian3(w, theta) @ (S[3:] / theta)
    return T


def log6(T: np.ndarray) -> np.ndarray:
    """Twist ``Sθ = (ωθ, vθ)`` with ``exp6(Sθ) = T`` (MR's MatrixLog6, as a 6-vector)."""
    T = np.asarray(T, dtype=float)
    out = np.empty(6)
    theta = log3_into(T[:3, :3], out)
    if theta < 1e-12:
        out[:3] = 0.0
        out[3:] = T[:3, 3]
        return out
    w = out[:3] / theta
    out[3:] = np.linalg.solve(_left_jacobian3(w, theta), T[:3, 3]) * theta
    return out


def adjoint(T: np.ndarray) -> np.ndarray:
    """6x6 adjoint ``[Ad_T] = [[R, 0], [[p]R, R]]`` for twists ordered (ω, v) (MR's Adjoint):
    ``V_a = adjoint(T_ab) @ V_b``."""
    T = np.asarray(T, dtype=float)
    R, p = T[:3, :3], T[:3, 3]
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[3:, 3:] = R
    out[3:, :3] = skew(p) @ R
    return out


def frame_from_z(z: ArrayLike, origin: ArrayLike | None = None) -> np.ndarray:
    """4x4 frame at ``origin`` whose z axis is the unit vector along ``z``: the shortest
    rotation taking the z axis onto it (the identity when ``z`` is +z, a half turn about x
    when it is −z)."""
    a = np.asarray(z, dtype=float).reshape(3)
    a = a / np.linalg.norm(a)
    T = np.eye(4)
    if origin is not None:
        T[:3, 3] = np.asarray(origin, dtype=float)
    if a[2] > 1.0 - 1e-15:
        return T
    if a[2] < -1.0 + 1e-15:
        T[:3, :3] = rotx(math.pi)
        return T
    v = np.array([-a[1], a[0], 0.0])  # z × a
    exp3_into(v / np.linalg.norm(v), math.acos(max(-1.0, min(1.0, float(a[2])))), T)
    return T
