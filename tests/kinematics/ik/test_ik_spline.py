"""Tool-space splines through keyframes: C2 in position, smooth in orientation, timed under
the tool speed and the joint limits, solved point by point, all or nothing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ik_helpers import shipped, two_link

from armctl.errors import MotionRefusedError, TrajectoryError, UnreachableError
from armctl.kinematics.ik import solve_ik
from armctl.kinematics.ik.path import plan_tool_spline
from armctl.kinematics.ik.solve import solver_for
from armctl.kinematics.ik.tasks import make_task
from armctl.kinematics.spatial import make_pose, matrix_to_axis_angle
from armctl.kinematics.trajectory import (
    _cubic,
    _natural_spline_moments,
    limit_ratios,
    rotation_angle,
    spline_poses,
)

KEYS = [make_pose([0.20, 0.00, 0.10], [0.0, 1.5, 0.0]),
        make_pose([0.25, 0.05, 0.15], [0.3, 1.4, 0.2]),
        make_pose([0.20, 0.10, 0.10], [0.0, 1.2, 0.5]),
        make_pose([0.15, 0.05, 0.20], [0.1, 1.0, 0.0])]


def test_the_spline_passes_every_keyframe_in_small_steps():
    sp = spline_poses(KEYS, max_step=0.002, max_angle_step=math.radians(1.0))
    assert sp.knots[0] == 0 and sp.knots[-1] == len(sp.poses) - 1
    for k, i in zip(range(len(KEYS)), sp.knots):
        assert np.abs(sp.poses[i] - KEYS[k]).max() < 1e-12
    steps = np.linalg.norm(np.diff(sp.poses[:, :3, 3], axis=0), axis=1)
    turns = [rotation_angle(a[:3, :3], b[:3, :3]) for a, b in zip(sp.poses, sp.poses[1:])]
    assert steps.max() <= 0.002 + 1e-12 and max(turns) <= math.radians(1.0) + 1e-12
    assert np.all(np.diff(sp.lengths) > 0)
    assert sp.segment_of(int(sp.knots[1]) + 1)[0] == 1


def test_position_is_c2_through_the_inner_keyframes():
    u = np.array([0.0, 0.1, 0.25, 0.3])
    y = np.array([[0, 0, 0], [0.1, 0.05, 0.0], [0.2, 0.0, 0.1], [0.22, 0.03, 0.12]])
    M = _natural_spline_moments(u, y)
    h = 1e-4

    def deriv(i, x, order):
        f = lambda t: _cubic(u, y, M, i, np.array([t]))[0]  # noqa: E731
        if order == 1:
            return (f(x + h) - f(x - h)) / (2 * h)
        return (f(x + h) - 2 * f(x) + f(x - h)) / (h * h)

    for k in (1, 2):  # value, slope and curvature agree from both sides
        assert np.allclose(_cubic(u, y, M, k - 1, u[k:k + 1])[0], y[k])
        assert np.allclose(_cubic(u, y, M, k, u[k:k + 1])[0], y[k])
        assert np.allclose(deriv(k - 1, u[k], 1), deriv(k, u[k], 1), atol=1e-6)
        assert np.allclose(deriv(k - 1, u[k], 2), deriv(k, u[k], 2), atol=1e-3)
    assert np.allclose(M[0], 0) and np.allclose(M[-1], 0)  # natural ends


def _angular_rate(sp, i, j):
    """Rotation vector per unit path length between samples i and j."""
    w = matrix_to_axis_angle(sp.poses[i][:3, :3].T @ sp.poses[j][:3, :3])
    return w / (sp.lengths[j] - sp.lengths[i])


def test_orientation_turns_without_a_kink_at_the_keyframes():
    sp = spline_poses(KEYS, max_step=0.0005, max_angle_step=math.radians(0.2))
    for i in sp.knots[1:-1]:
        before, after = _angular_rate(sp, i - 1, i), _angular_rate(sp, i, i + 1)
        # SQUAD: the rate of turn is continuous through the keyframe; a chain of slerps
        # would change it abruptly (by ~1 rad/m here)
        assert np.linalg.norm(after - before) < 0.1 * max(np.linalg.norm(before), 1.0)


def test_bad_keyframes_are_refused():
    with pytest.raises(TrajectoryError, match="at least 2"):
        spline_poses(KEYS[:1])
    with pytest.raises(TrajectoryError, match="same pose"):
        spline_poses([KEYS[0], KEYS[0], KEYS[1]])


@pytest.mark.parametrize("name", ["ur5", "so101"])
def test_a_spline_is_solved_point_by_point_and_timed_under_the_limits(name):
    chain = shipped(name)
    q0 = chain.mid() + 0.2
    T0 = chain.fk(q0)
    keys = [T0]
    for d in ([0.03, 0.04, -0.02], [0.06, 0.0, 0.02], [0.02, -0.04, 0.03]):
        T = T0.copy()
        T[:3, 3] += d
        keys.append(T)
    kw: dict = {}
    if chain.dof < 6:  # a 5-DOF desk arm: position and the start's approach pitch
        p0 = make_task(solver_for(chain).model, T0, "position+pitch").pitch
        kw = {"task": "position+pitch", "pitches": [p0] * len(keys)}
    v, a = np.full(chain.dof, 1.0), np.full(chain.dof, 3.0)
    seen = []
    plan = plan_tool_spline(chain, keys, q0, v_max=v, a_max=a, tool_speed=0.05,
                            check=seen.append, **kw)
    assert len(seen) == 1 and np.array_equal(seen[0], plan.spline.poses)
    assert np.allclose(plan.q[0], q0)
    for k, i in enumerate(plan.spline.knots):  # through every keyframe
        assert np.linalg.norm(chain.fk(plan.q[i])[:3, 3] - keys[k][:3, 3]) < 1e-4
    for q, P in zip(plan.q, plan.spline.poses):  # and on the curve in between
        assert np.linalg.norm(chain.fk(q)[:3, 3] - P[:3, 3]) < 1e-4
    traj = plan.trajectory
    speed = np.diff(plan.spline.lengths) / np.diff(traj.times)
    assert speed.max() <= 0.05 * (1 + 1e-6)
    rv, _, _, _ = limit_ratios(traj.times, traj.points, v, a)
    assert rv <= 1.0 + 1e-6


def _planar(x, y):
    T = np.eye(4)
    T[:3, 3] = [x, y, 0.0]
    return T


def test_the_first_point_that_fails_refuses_the_whole_spline_and_is_named():
    chain = two_link()  # 0.3 + 0.2 m: nothing within 0.1 m of the shoulder
    keys = [_planar(0.25, 0.03), _planar(-0.25, 0.03), _planar(-0.25, 0.2)]  # each reachable
    q0 = solve_ik(chain, keys[0][:3, 3]).q
    with pytest.raises((UnreachableError, MotionRefusedError)) as e:
        plan_tool_spline(chain, keys, q0, v_max=np.ones(2), a_max=np.ones(2),
                         task="position")
    msg = str(e.value)
    assert "refused before moving" in msg and "between keyframes 0 and 1" in msg
    k = int(msg.split("point ")[1].split(" of")[0])
    sp = spline_poses(keys)
    # every point before it is reachable: it really is the first
    q = q0
    for P in sp.poses[1:k]:
        r = solve_ik(chain, P[:3, 3], seed=q)
        assert r.success
        q = r.q


def test_an_unreachable_keyframe_is_refused_before_sampling_and_named():
    chain = two_link()
    keys = [_planar(0.25, 0.1), _planar(0.2, 0.2), _planar(0.9, 0.0)]
    q0 = solve_ik(chain, keys[0][:3, 3]).q
    with pytest.raises(UnreachableError, match="keyframe 2 at") as e:
        plan_tool_spline(chain, keys, q0, v_max=np.ones(2), a_max=np.ones(2),
                         task="position")
    assert e.value.reason == "out_of_reach"


@pytest.mark.parametrize("kw", [{"task": "axis"}, {"task": "position+pitch", "pitches": [0.1]}],
                         ids=["task", "pitches"])
def test_a_bad_spline_request_is_an_ik_input_error(kw):
    from armctl.errors import IKInputError

    chain = two_link()
    keys = [_planar(0.25, 0.1), _planar(0.2, 0.2)]
    q0 = solve_ik(chain, keys[0][:3, 3]).q
    with pytest.raises(IKInputError):  # a ValueError and an ArmctlError, as before
        plan_tool_spline(chain, keys, q0, v_max=np.ones(2), a_max=np.ones(2), **kw)
