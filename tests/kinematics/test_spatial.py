"""SE(3)/SO(3) helpers: conventions and round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armctl.kinematics import spatial as sp


def test_rpy_is_fixed_axis_zyx_as_urdf():
    r, p, y = 0.3, -0.7, 2.1
    expected = sp.rotz(y) @ sp.roty(p) @ sp.rotx(r)
    assert np.allclose(sp.rpy_to_matrix(r, p, y), expected, atol=1e-15)


def test_elementary_rotations_turn_the_right_way():
    # +90 deg about z takes x onto y; about x takes y onto z; about y takes z onto x
    assert np.allclose(sp.rotz(math.pi / 2) @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(sp.rotx(math.pi / 2) @ [0, 1, 0], [0, 0, 1])
    assert np.allclose(sp.roty(math.pi / 2) @ [0, 0, 1], [1, 0, 0])


def test_rpy_round_trip_random():
    rng = np.random.default_rng(0)
    for _ in range(200):
        lo = [-math.pi, -math.pi / 2 + 1e-3, -math.pi]
        rpy = rng.uniform(lo, [math.pi, math.pi / 2 - 1e-3, math.pi])
        back = sp.matrix_to_rpy(sp.rpy_to_matrix(*rpy))
        assert np.allclose(back, rpy, atol=1e-9)


def test_rpy_at_gimbal_lock_still_reproduces_the_rotation():
    R = sp.rpy_to_matrix(0.4, math.pi / 2, -0.3)
    rpy = sp.matrix_to_rpy(R)
    assert rpy[0] == 0.0
    assert np.allclose(sp.rpy_to_matrix(*rpy), R, atol=1e-12)


def test_make_pose_and_split():
    T = sp.make_pose([0.1, -0.2, 0.3], [0.1, 0.2, 0.3])
    xyz, rpy = sp.pose_to_xyz_rpy(T)
    assert np.allclose(xyz, [0.1, -0.2, 0.3])
    assert np.allclose(rpy, [0.1, 0.2, 0.3])
    assert np.allclose(T[3], [0, 0, 0, 1])


def test_inv_pose_is_the_inverse():
    T = sp.make_pose([0.4, 0.5, -0.6], [1.0, -0.5, 2.0])
    assert np.allclose(sp.inv_pose(T) @ T, np.eye(4), atol=1e-14)
    assert np.allclose(sp.inv_pose(T), np.linalg.inv(T), atol=1e-14)


@pytest.mark.parametrize(
    "angle", [0.0, 1e-9, 1e-4, 0.5, 2.0, math.pi - 1e-4, math.pi - 1e-8, math.pi]
)
def test_axis_angle_round_trip_across_the_range(angle):
    axis = np.array([0.2, -0.5, 0.8])
    axis /= np.linalg.norm(axis)
    R = sp.axis_angle_to_matrix(axis, angle)
    w = sp.matrix_to_axis_angle(R)
    assert np.allclose(sp.axis_angle_to_matrix(w), R, atol=1e-9)
    assert math.isclose(np.linalg.norm(w), angle, abs_tol=1e-8)


def test_pose_error_is_zero_on_target_and_world_frame_otherwise():
    T = sp.make_pose([0.1, 0.2, 0.3], [0.3, 0.2, 0.1])
    assert np.allclose(sp.pose_error(T, T), 0.0, atol=1e-15)
    # turning the pose by 0.1 rad about world z (about the world origin): dw = (0, 0, 0.1)
    Rz = np.eye(4)
    Rz[:3, :3] = sp.rotz(0.1)
    target = Rz @ T
    err = sp.pose_error(T, target)
    assert np.allclose(err[3:], [0, 0, 0.1], atol=1e-12)
    assert np.allclose(err[:3], target[:3, 3] - T[:3, 3])


def test_quaternion_round_trip_and_convention():
    # 90 deg about z is (0, 0, sin 45, cos 45) in (x, y, z, w)
    q = sp.matrix_to_quat(sp.rotz(math.pi / 2))
    assert np.allclose(q, [0, 0, math.sqrt(0.5), math.sqrt(0.5)])
    rng = np.random.default_rng(1)
    for _ in range(100):
        R = sp.rpy_to_matrix(*rng.uniform(-3, 3, 3))
        assert np.allclose(sp.quat_to_matrix(sp.matrix_to_quat(R)), R, atol=1e-12)


def test_quat_multiply_composes_rotations():
    R1, R2 = sp.rpy_to_matrix(0.1, 0.2, 0.3), sp.rpy_to_matrix(-0.4, 0.5, 1.6)
    q = sp.quat_multiply(sp.matrix_to_quat(R1), sp.matrix_to_quat(R2))
    assert np.allclose(sp.quat_to_matrix(q), R1 @ R2, atol=1e-12)


def test_interpolate_pose_endpoints_and_half_way():
    T0 = sp.make_pose([0, 0, 0], [0, 0, 0])
    T1 = sp.make_pose([1.0, 2.0, 3.0], [0, 0, 1.0])
    assert np.allclose(sp.interpolate_pose(T0, T1, 0.0), T0)
    assert np.allclose(sp.interpolate_pose(T0, T1, 1.0), T1, atol=1e-12)
    mid = sp.interpolate_pose(T0, T1, 0.5)
    assert np.allclose(mid[:3, 3], [0.5, 1.0, 1.5])
    assert np.allclose(mid[:3, :3], sp.rotz(0.5), atol=1e-12)


def test_exp_log_and_adjoint_as_modern_robotics_defines_them():
    from armctl.kinematics.spatial import adjoint, exp3, exp6, log3, log6

    rng = np.random.default_rng(11)
    for _ in range(20):
        w = rng.normal(size=3)
        w *= rng.uniform(0.01, 3.1) / np.linalg.norm(w)
        R = exp3(w)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1)
        assert np.allclose(log3(R), w, atol=1e-9)
        S = np.concatenate([w, rng.normal(size=3)])  # twist (ω, v), angular part first
        T = exp6(S)
        assert np.allclose(log6(T), S, atol=1e-9)
        # Ad_T maps a twist in frame b to frame a: exp([Ad_T V]) = T exp([V]) T⁻¹
        V = 0.1 * rng.normal(size=6)
        assert np.allclose(exp6(adjoint(T) @ V), T @ exp6(V) @ np.linalg.inv(T), atol=1e-9)
    assert np.allclose(exp6([0, 0, 0, 0.1, 0.2, 0.3])[:3, 3], [0.1, 0.2, 0.3])
    assert np.allclose(log3(exp3([np.pi - 1e-9, 0, 0])), [np.pi - 1e-9, 0, 0], atol=1e-6)


def test_the_angle_of_a_rotation_holds_its_digits_near_zero_and_pi():
    """acos((trace - 1) / 2) loses half the digits near 0 (1e-8 rad reads as 0) and near π;
    the one angle of spatial (atan2 of the skew and trace parts) keeps them."""
    from armctl.kinematics.spatial import axis_angle_to_matrix, rotation_angle_of

    axis = np.array([0.3, -0.5, 0.81])
    for angle in (1e-8, 1e-4, 0.7, np.pi - 1e-7):
        R = axis_angle_to_matrix(axis, angle)
        assert abs(rotation_angle_of(R) - angle) <= 1e-12 * max(1.0, angle) + 1e-15


def test_rodrigues_and_the_trace_angle_are_written_once():
    """One formula in one place: Rodrigues' terms and the acos of a trace appear in spatial.py
    only (the kernels compile spatial's own function)."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "armctl"
    rodrigues = re.compile(r"x \* y \* C - z \* s")
    acos_trace = re.compile(r"acos\([^\n]*trace")
    found = [str(p.relative_to(root)) for p in root.rglob("*.py")
             if p.name != "spatial.py"
             and (rodrigues.search(t := p.read_text(encoding="utf-8")) or acos_trace.search(t))]
    assert not found, found
