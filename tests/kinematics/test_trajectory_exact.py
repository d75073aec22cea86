"""Trajectory timing against closed forms worked out by hand.

Every expected number here comes from the textbook shape of the profile (trapezoid,
triangle, minimum jerk, the rest-to-rest cubic) or from a forward/backward speed pass done
by hand on a path of two to four segments; none is read back from the code under test.
All tests are pure numpy and take milliseconds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from armctl.errors import TrajectoryError
from armctl.kinematics.spatial import axis_angle_to_matrix
from armctl.kinematics.trajectory import (
    MINJERK_PEAK_ACCELERATION,
    Profile,
    limit_ratios,
    line_poses,
    plan_joint_move,
    plan_keyframes,
    spline_poses,
    time_parameterize_path,
)


def _fd_velocity(move, t, h=1e-6):
    """Central difference of the positions: an independent velocity."""
    return (move.sample(t + h) - move.sample(t - h)) / (2.0 * h)


def _segment_speeds(traj):
    """Joint speed on each segment of a path trajectory (linear between points)."""
    return np.abs(np.diff(traj.points, axis=0)) / np.diff(traj.times)[:, None]


# --------------------------------------------------------------------------- joint moves


# (distance m or rad, v_max, a_max): a trapezoid of D/v + v/a seconds, cruise v from v/a s.
TRAPEZOIDS = [(2.0, 1.0, 2.0), (0.1, 0.5, 10.0)]  # 2.5 s, and 0.25 s (shorter than 1 s)


@pytest.mark.parametrize(("dist", "v", "a"), TRAPEZOIDS)
def test_trapezoid_position_speed_and_acceleration_are_the_closed_form(dist, v, a):
    m = plan_joint_move([0.0], [dist], [v], [a], profile="trapezoid")
    T, ta = dist / v + v / a, v / a
    assert m.duration == pytest.approx(T, rel=1e-12)
    assert m.profile.kind == "trapezoid" and not m.limited
    t = np.array([ta / 2, T / 2, T - ta / 2])  # accelerating, cruising, braking
    expect_q = [0.5 * a * (ta / 2) ** 2, dist / 2, dist - 0.5 * a * (ta / 2) ** 2]
    expect_v = [a * ta / 2, v, a * ta / 2]
    np.testing.assert_allclose(m.sample(t)[:, 0], expect_q, rtol=1e-12)
    np.testing.assert_allclose(m.velocity(t)[:, 0], expect_v, rtol=1e-12)
    acc = (m.velocity(t + 1e-7) - m.velocity(t - 1e-7))[:, 0] / 2e-7
    np.testing.assert_allclose(acc, [a, 0.0, -a], atol=1e-6 * a)


def test_a_short_fast_move_is_a_triangle_when_the_speed_limit_is_never_reached():
    # 1 rad at a = 1: a triangle of 2*sqrt(D/a) = 2 s peaking at sqrt(a D) = 1 < v_max 1.2.
    m = plan_joint_move([0.0], [1.0], [1.2], [1.0], profile="trapezoid")
    assert m.duration == pytest.approx(2.0, rel=1e-12)
    t = np.array([0.5, 1.0, 1.5])
    np.testing.assert_allclose(m.sample(t)[:, 0], [0.125, 0.5, 0.875], rtol=1e-12)
    np.testing.assert_allclose(m.velocity(t)[:, 0], [0.5, 1.0, 0.5], rtol=1e-12)


def test_a_stretched_trapezoid_keeps_full_acceleration_and_lowers_its_cruise_speed():
    m = plan_joint_move([0.0], [1.0], [1.0], [1.0], duration=3.0, profile="trapezoid")
    p = m.profile
    assert p.duration == pytest.approx(3.0) and not m.limited
    # The area under the speed curve is the distance: v (T - v/a) = 1 with a = a_max,
    # i.e. v^2 - 3 v + 1 = 0, v = (3 - sqrt 5) / 2.
    assert p.accel == pytest.approx(1.0, rel=1e-12)
    assert p.v_peak == pytest.approx((3.0 - math.sqrt(5.0)) / 2.0, rel=1e-12)
    assert m.velocity(1.5)[0] == pytest.approx(p.v_peak, rel=1e-12)
    assert m.sample(3.0)[0] == pytest.approx(1.0, rel=1e-12)


# (distance, v_max, a_max) -> minimum-jerk duration max(1.875 D/v, sqrt(5.7735 D/a)).
MINJERKS = [(1.0, 1.0, 1.0), (0.1, 1.0, 100.0)]  # 2.40 s (accel-bound), 0.1875 s (speed-bound)


@pytest.mark.parametrize(("dist", "v", "a"), MINJERKS)
def test_minimum_jerk_position_and_speed_are_the_quintic(dist, v, a):
    m = plan_joint_move([0.0], [dist], [v], [a])
    T = max(1.875 * dist / v, math.sqrt(10.0 / math.sqrt(3.0) * dist / a))
    assert m.duration == pytest.approx(T, rel=1e-12)
    assert m.profile.kind == "minjerk"
    # s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, s'(tau) = 30 tau^2 (1 - tau)^2.
    tau = np.array([0.25, 0.5, 0.75])
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = 30 * tau**2 * (1 - tau) ** 2 / T
    np.testing.assert_allclose(m.sample(tau * T)[:, 0], dist * s, rtol=1e-12)
    np.testing.assert_allclose(m.velocity(tau * T)[:, 0], dist * ds, rtol=1e-12)
    # The binding limit is reached, the other respected.
    peak_v = 1.875 * dist / T
    peak_a = MINJERK_PEAK_ACCELERATION * dist / T**2
    assert max(peak_v / v, peak_a / a) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("kind", ["minjerk", "trapezoid"])
def test_velocity_is_the_derivative_of_position_on_every_joint(kind):
    q0, q1 = np.array([0.3, -0.2, 1.0]), np.array([-0.5, 0.4, 1.05])
    m = plan_joint_move(q0, q1, [1.0, 2.0, 0.5], [2.0, 1.0, 3.0], profile=kind)
    t = np.linspace(0.01, m.duration - 0.01, 9)
    np.testing.assert_allclose(m.velocity(t), _fd_velocity(m, t), atol=1e-6)
    assert m.velocity(t).shape == (9, 3)


@pytest.mark.parametrize("kind", ["minjerk", "trapezoid"])
def test_a_profile_rests_before_its_start_and_after_its_end(kind):
    m = plan_joint_move([0.0], [0.1], [0.5], [10.0], profile=kind)  # under 1 s
    T = m.duration
    for t in (-1.0, -T / 2):
        assert m.profile.s(t) == 0.0 and m.profile.ds(t) == 0.0
    for t in (T + T / 2, T + 1.0):
        assert m.profile.s(t) == 1.0 and m.profile.ds(t) == 0.0
    np.testing.assert_allclose(m.profile.ds(np.array([0.0, T])), [0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("kind", ["minjerk", "trapezoid"])
def test_a_zero_length_profile_is_already_there(kind):
    p = Profile(kind, 0.0)
    np.testing.assert_array_equal(p.s(np.array([0.0, 1.0])), [1.0, 1.0])
    ds = p.ds(np.array([0.0, 1.0]))
    assert ds.shape == (2,) and ds.dtype == float
    np.testing.assert_array_equal(ds, [0.0, 0.0])


@pytest.mark.parametrize("kind", ["minjerk", "trapezoid"])
def test_a_move_to_where_the_arm_is_holds_still_for_the_requested_time(kind):
    m = plan_joint_move([1.0, 2.0], [1.0, 2.0], [1, 1], [1, 1], duration=2.0, profile=kind)
    assert m.duration == pytest.approx(2.0)
    t = np.array([0.0, 0.7, 2.0])
    np.testing.assert_array_equal(m.sample(t), [[1.0, 2.0]] * 3)
    np.testing.assert_array_equal(m.velocity(t), np.zeros((3, 2)))
    # The hold is a real profile of its kind lasting 2 s (the trapezoid one a triangle).
    tau = np.linspace(0.0, 1.0, 9)
    if kind == "minjerk":
        expect = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    else:
        expect = np.where(tau <= 0.5, 2 * tau**2, 1 - 2 * (1 - tau) ** 2)
    np.testing.assert_allclose(m.profile.s(2.0 * tau), expect, atol=1e-12)


def test_a_hold_with_an_unknown_profile_is_refused():
    with pytest.raises(TrajectoryError, match="profile must be one of"):
        plan_joint_move([1.0], [1.0], [1], [1], profile="cubic")


def test_scalar_limits_apply_to_every_joint():
    # Joint 2 moves 2 rad at 1 rad/s: the minimum-jerk move takes 1.875 * 2 = 3.75 s.
    m = plan_joint_move([0.0, 0.0], [1.0, 2.0], 1.0, 2.0)
    assert m.duration == pytest.approx(3.75, rel=1e-12)


def test_joint_vectors_of_any_shape_with_dof_values_are_accepted():
    q0 = np.zeros((3, 1))  # a column, as numpy code often has it
    m = plan_joint_move(q0, [[1.0, 0.5, 0.2]], np.full((3, 1), 1.0), [[2.0], [2.0], [2.0]])
    assert m.start.shape == (3,) and m.sample(0.3).shape == (3,)
    np.testing.assert_allclose(m.sample(m.duration), [1.0, 0.5, 0.2])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(q1=[1.0, 2.0, 3.0]), "target joints: expected 2 values, got 3"),
        (dict(v_max=[1.0, 1.0, 1.0]), "v_max: expected 2 values, got 3"),
        (dict(a_max=[1.0]), None),  # a single value is broadcast: fine
        (dict(a_max=[1.0, 1.0, 1.0, 1.0]), "a_max: expected 2 values, got 4"),
        (dict(v_max=[1.0, math.nan]), "v_max: values must be finite"),
        (dict(a_max=[1.0, 0.0]), "must be > 0"),
        (dict(a_max=[1.0, -2.0]), "must be > 0"),
        (dict(duration=-1.0), "finite number of seconds >= 0"),
        (dict(duration=math.inf), "finite number of seconds >= 0"),
        (dict(duration=math.nan), "finite number of seconds >= 0"),
    ],
)
def test_bad_joint_move_input_is_refused_with_what_is_wrong(kwargs, message):
    args = dict(q1=[1.0, 1.0], v_max=[1.0, 1.0], a_max=[1.0, 1.0]) | kwargs
    duration = args.pop("duration", None)
    if message is None:
        plan_joint_move([0.0, 0.0], **args, duration=duration)
        return
    with pytest.raises(TrajectoryError, match=message):
        plan_joint_move([0.0, 0.0], **args, duration=duration)


def test_a_zero_duration_asks_for_the_fastest_move():
    m = plan_joint_move([0.0], [1.0], [1.0], [1.0], duration=0.0)
    assert m.duration == pytest.approx(math.sqrt(10.0 / math.sqrt(3.0)), rel=1e-12)
    assert m.limited  # 0 s was asked, 2.40 s is what the limits allow


def test_a_duration_just_short_of_the_minimum_is_lengthened_and_says_so():
    t_min = math.sqrt(10.0 / math.sqrt(3.0))  # 2.403 s for 1 rad at a = 1
    short = plan_joint_move([0.0], [1.0], [1.0], [1.0], duration=t_min - 0.1)
    assert short.limited and short.duration == pytest.approx(t_min, rel=1e-12)
    ok = plan_joint_move([0.0], [1.0], [1.0], [1.0], duration=t_min + 0.1)
    assert not ok.limited and ok.duration == pytest.approx(t_min + 0.1, rel=1e-12)


# --------------------------------------------------------------------------- sampled paths
# The path planner keeps half of each joint's acceleration for the curvature term, so on a
# straight path a joint accelerates at a_max / 2: a path of slope c = dq/ds (rad per unit of
# path) runs at most at v_max / c and accelerates at a_max / (2 c) (units of path per s).


def test_a_straight_path_is_the_trapezoid_of_its_tightest_limit():
    # Joint 0 moves 1 rad over 2 m (c = 0.5): path speed <= 2 m/s, acceleration 4 m/s^2,
    # cruise reached after 0.5 m (a node). Trapezoid: L/V + V/A = 2/2 + 2/4 = 1.5 s.
    # Joint 1 moves 0.2 rad with generous limits and never binds.
    s = np.linspace(0.0, 2.0, 21)
    pts = np.stack([s / 2.0, s / 10.0], axis=1)
    traj = time_parameterize_path(pts, [1.0, 10.0], [4.0, 10.0], path_lengths=s)
    assert traj.duration == pytest.approx(1.5, rel=1e-9)
    column = time_parameterize_path(pts, [1.0, 10.0], [4.0, 10.0], path_lengths=s[:, None])
    assert column.duration == pytest.approx(1.5, rel=1e-9)  # lengths as a column: the same
    speeds = _segment_speeds(traj)
    assert speeds[:, 0].max() == pytest.approx(1.0, rel=1e-9)  # joint 0 at its limit
    assert np.all(speeds[:, 1] < 10.0)


def test_without_path_lengths_the_point_index_is_the_path_parameter():
    # 2 rad in 20 steps of 0.1 rad: speed <= 10 steps/s, acceleration 2 / 0.1 / 2 = 10
    # steps/s^2, cruise after 5 steps. Trapezoid: 20/10 + 10/10 = 3 s.
    traj = time_parameterize_path(np.linspace(0.0, 2.0, 21)[:, None], [1.0], [2.0])
    assert traj.duration == pytest.approx(3.0, rel=1e-9)


def test_the_path_brakes_in_time_for_a_short_last_segment():
    # 0.9 rad then 0.1 rad (a = 2, so 1 rad/s^2 along the path): braking to rest within
    # 0.1 rad caps the middle speed at sqrt(2 * 1 * 0.1); speed is linear in time on each
    # segment, so the whole path takes 2 * 1.0 / sqrt(0.2) s. Reversed, the same.
    for q in ([0.0, 0.9, 1.0], [0.0, 0.1, 1.0]):
        traj = time_parameterize_path(np.array(q)[:, None], [100.0], [2.0], path_lengths=q)
        assert traj.duration == pytest.approx(2.0 / math.sqrt(0.2), rel=1e-9)


def test_a_corner_is_taken_at_the_speed_its_curvature_allows():
    # Joint 0 moves 1 rad over 0.5 m, then joint 1 moves 1 rad over 0.5 m: at the corner
    # q'' = |delta slope| / mean segment = 2 / 0.5 = 4 rad/m^2 on both joints, and the
    # speed there is sqrt(a / 2 / q'') = min(sqrt(2/8), sqrt(8/8)) = 0.5 m/s. Each
    # 0.5 m segment goes from rest to 0.5 m/s (or back) linearly: 2 s each.
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    traj = time_parameterize_path(pts, [100.0, 100.0], [2.0, 8.0], path_lengths=[0, 0.5, 1.0])
    assert traj.duration == pytest.approx(4.0, rel=1e-9)


def test_gentle_curvature_bounds_its_point_and_the_neighbours_only():
    # Slope 0.5 rad/m everywhere: joint 1 moves 3, 3, 2 rad over 6, 6, 4 m, then joint 0
    # moves 2 rad over 4 m. Only point 3 bends: q'' = 0.5 / 4 = 0.125 rad/m^2, so it and its
    # neighbours (points 2 and 4, between which the samples make the turn) go at most
    # sqrt(1 / 2 / 0.125) = 2 m/s; path acceleration a / (2 c) = 1 m/s^2, so point 1 reaches
    # sqrt(2 * 1 * 6) = sqrt 12 m/s. Times 2 ds / (v_k + v_k+1):
    # 12 / sqrt 12 + 12 / (sqrt 12 + 2) + 8 / 4 + 8 / 2 = 2 sqrt 3 + 3 (sqrt 3 - 1) + 6 s.
    pts = np.array([[0.0, 0.0], [0.0, 3.0], [0.0, 6.0], [0.0, 8.0], [2.0, 8.0]])
    lengths = np.array([0.0, 6.0, 12.0, 16.0, 20.0])
    traj = time_parameterize_path(pts, [100.0, 100.0], [1.0, 1.0], path_lengths=lengths)
    assert traj.duration == pytest.approx(5.0 * math.sqrt(3.0) + 3.0, rel=1e-9)
    back = time_parameterize_path(pts[::-1], [100.0, 100.0], [1.0, 1.0],
                                  path_lengths=20.0 - lengths[::-1])
    assert back.duration == pytest.approx(traj.duration, rel=1e-9)  # the same path, backwards


def test_a_joint_that_turns_back_slows_down_as_at_a_corner():
    # 1 rad out and 1 rad back (a = 4): the signed slope goes +1 -> -1, q'' = 2 per step^2,
    # so the turning point is passed at sqrt(4 / 2 / 2) = 1 step/s, and each step takes
    # 2 / 1 = 2 s. Taking |slope| would see no bend and pass it at full speed.
    traj = time_parameterize_path([[0.0], [1.0], [0.0]], [100.0], [4.0])
    assert traj.duration == pytest.approx(4.0, rel=1e-9)


def test_the_samples_of_a_zigzag_path_stay_within_the_joint_limits():
    # Sharp turns and reversals at every point; judged on the samples themselves (finite
    # differences, as the servo sees them). |slope| alone saw 2.4x the acceleration limit.
    rng = np.random.default_rng(7)
    vmax, amax = np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 3.0])
    q = np.concatenate([np.linspace(0.0, 1.0, 11), np.linspace(1.0, 0.0, 11)[1:]])
    paths = [np.stack([q, 0.5 * q, q], axis=1)]
    paths += [np.cumsum(rng.normal(size=(12, 3)), axis=0) for _ in range(10)]
    for pts in paths:
        traj = time_parameterize_path(pts, vmax, amax)
        rv, ra, _, _ = limit_ratios(traj.times, traj.points, vmax, amax)
        assert rv <= 1.0 + 1e-9 and ra <= 1.0 + 1e-9


def test_every_part_of_a_path_runs_at_its_own_speed_limit():
    # A steep first part (2 rad/m, at most 0.5 m/s) and a flat second part (0.5 rad/m, at
    # most 2 m/s), v_max = 1 rad/s, plenty of acceleration: both parts reach the joint's
    # limit and never exceed it.
    dq = np.concatenate([np.full(5, 0.2), np.full(15, 0.05)])
    q = np.concatenate([[0.0], np.cumsum(dq)])[:, None]
    s = np.linspace(0.0, 2.0, 21)
    traj = time_parameterize_path(q, [1.0], [1000.0], path_lengths=s)
    speeds = _segment_speeds(traj)[:, 0]
    assert speeds.max() <= 1.0 + 1e-12
    assert speeds[:5].max() > 0.99 and speeds[5:].max() > 0.99


def test_the_tool_acceleration_limit_is_honoured_in_full():
    # 0.2 m of tool path, joints far from their limits, tool acceleration 0.5 m/s^2: a
    # triangle of 2 sqrt(L / A) s; with a tool speed of 0.1 m/s, a trapezoid of
    # L/V + V/A = 2 + 0.2 s (cruise reached after 0.01 m, a node).
    s = np.linspace(0.0, 0.2, 21)
    pts = (s / 20.0)[:, None]
    tri = time_parameterize_path(pts, [10.0], [100.0], path_lengths=s, max_path_acceleration=0.5)
    assert tri.duration == pytest.approx(2.0 * math.sqrt(0.4), rel=1e-9)
    trap = time_parameterize_path(pts, [10.0], [100.0], path_lengths=s, max_path_speed=0.1,
                                  max_path_acceleration=0.5)
    assert trap.duration == pytest.approx(2.2, rel=1e-9)


def test_a_two_point_path_takes_time():
    # Nothing in between to speed up and brake at: the one segment is a triangle of its own,
    # as long as the same straight path sampled densely (2 sqrt(2 D / a) = 2 s here).
    two = time_parameterize_path([[0.0], [1.0]], [100.0], [2.0])
    dense = time_parameterize_path(np.linspace(0.0, 1.0, 11)[:, None], [100.0], [2.0])
    assert two.duration == pytest.approx(2.0, rel=1e-9)
    assert dense.duration == pytest.approx(2.0, rel=1e-9)
    slow = time_parameterize_path([[0.0, 0.0], [1.0, 0.5]], [0.5, 10.0], [100.0, 100.0])
    assert slow.duration >= 1.0 / 0.5  # never faster than the speed limit


def test_a_path_that_does_not_move_takes_no_time():
    traj = time_parameterize_path([[0.3, 0.1], [0.3, 0.1]], [1.0, 1.0], [1.0, 1.0])
    assert traj.duration == 0.0


def test_a_repeated_point_costs_no_time_and_slows_nothing():
    # 1 rad straight at a = 2 (1 rad/s^2 along the path): 2 sqrt(1 / 1) = 2 s with or
    # without a repeated point; 0.5 rad: 2 sqrt(0.5) s, however often its last point repeats.
    q = np.array([0.0, 0.5, 0.5, 1.0])
    for lengths in (q, None):
        traj = time_parameterize_path(q[:, None], [1.0], [2.0], path_lengths=lengths)
        assert traj.times[2] == traj.times[1]
        assert traj.duration == pytest.approx(2.0, rel=1e-9)
        np.testing.assert_array_equal(traj.points[:, 0], q)
    # The tool's limits hold with a repeated point as without it.
    kw = dict(max_path_speed=0.1, max_path_acceleration=0.5)
    with_it = time_parameterize_path(q[:, None], [1.0], [2.0], path_lengths=q, **kw)
    without = time_parameterize_path(q[[0, 1, 3], None], [1.0], [2.0], path_lengths=q[[0, 1, 3]],
                                     **kw)
    np.testing.assert_allclose(with_it.times[[0, 1, 3]], without.times, rtol=1e-12)
    q = np.array([0.0, 0.25, 0.5, 0.5, 0.5])
    end = time_parameterize_path(q[:, None], [1.0], [2.0], path_lengths=q)
    assert end.duration == pytest.approx(2.0 * math.sqrt(0.5), rel=1e-9)
    assert end.times[-1] == end.times[-2] == end.times[-3]


def test_joint_motion_without_tool_progress_is_timed_by_the_joints():
    # The tool stays put (all path lengths 0) while a joint turns 1 rad: timed like an
    # index-parameterised path, a = 2 used at half: 2 sqrt(2 * 1 / 2) = 2 s.
    traj = time_parameterize_path([[0.0], [0.5], [1.0]], [100.0], [2.0], path_lengths=[0, 0, 0])
    assert traj.duration == pytest.approx(2.0, rel=1e-6)


def test_a_path_trajectory_is_linear_between_its_points():
    pts = np.array([[0.0, 1.0], [0.5, 1.5], [1.0, 1.0]])
    traj = time_parameterize_path(pts, [1.0, 1.0], [1.0, 1.0])
    mid = (traj.times[:-1] + traj.times[1:]) / 2.0
    out = traj.sample(mid)
    assert out.shape == (2, 2)
    np.testing.assert_allclose(out, (pts[:-1] + pts[1:]) / 2.0, atol=1e-12)
    np.testing.assert_allclose(traj.sample([-1.0, traj.duration + 1.0]), pts[[0, -1]])


@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        (([0.0, 1.0, 2.0], [1.0], [1.0]), {}, "at least 2 points of shape"),
        (([[0.0, 1.0]], [1.0, 1.0], [1.0, 1.0]), {}, "at least 2 points of shape"),
        (([[0.0], [1.0]], [1.0, 1.0], [1.0]), {}, "v_max: expected 1 values, got 2"),
        (([[0.0], [1.0]], [1.0], [1.0, 1.0]), {}, "a_max: expected 1 values, got 2"),
        (([[0.0], [1.0]], [1.0], [1.0]), dict(path_lengths=[0.0, 1.0, 2.0]),
         "^path_lengths must be non-decreasing, one per point$"),
        (([[0.0], [1.0]], [1.0], [1.0]), dict(path_lengths=[1.0, 0.0]),
         "^path_lengths must be non-decreasing, one per point$"),
    ],
)
def test_bad_path_input_is_refused_with_what_is_wrong(args, kwargs, message):
    with pytest.raises(TrajectoryError, match=message):
        time_parameterize_path(*args, **kwargs)


# --------------------------------------------------------------------------- limit ratios


def test_limit_ratios_of_a_hand_computed_case():
    # dt = 1, 0.5, 2, 0.5 s. Joint 0: 1, 1, 0, 0 rad/s (limit 2); joint 1: 0, 0, 0.5, -4 rad/s
    # (limit 4): worst velocity 4/4 = 1.0 on segment 3. Accelerations over the mean of the
    # two steps (0.75, 1.25, 1.25 s): joint 0: 0, -0.8, 0 (limit 1); joint 1: 0, 0.4, -3.6
    # (limit 6): worst 0.8, at sample 2 (where joint 0 stops).
    t = [0.0, 1.0, 1.5, 3.5, 4.0]
    q = [[0.0, 0.0], [1.0, 0.0], [1.5, 0.0], [1.5, 1.0], [1.5, -1.0]]
    rv, ra, iv, ia = limit_ratios(t, q, np.array([2.0, 4.0]), np.array([1.0, 6.0]))
    assert rv == pytest.approx(1.0, rel=1e-12) and iv == 3
    assert ra == pytest.approx(0.8, rel=1e-12) and ia == 2


def test_limit_ratios_of_two_and_three_samples():
    assert limit_ratios([0.0, 0.5], [[0.0], [1.0]], [1.0], [1.0]) == (2.0, 0.0, 0, 0)
    # Out and back at 1 rad/s: the turn (at sample 1) is -2 rad/s in 1 s.
    rv, ra, iv, ia = limit_ratios([0.0, 1.0, 2.0], [[0.0], [1.0], [0.0]], [1.0], [1.0])
    assert (rv, ra, iv, ia) == (pytest.approx(1.0), pytest.approx(2.0), 0, 1)
    assert limit_ratios([0.0], [[0.3]], [1.0], [1.0]) == (0.0, 0.0, 0, 0)


def test_limit_ratios_of_samples_at_the_same_time():
    # A repeated sample (same time, same place) is no motion, not a division by zero...
    rv, _, _, _ = limit_ratios([0.0, 1.0, 1.0, 2.0], [[0.0], [1.0], [1.0], [2.0]], [1.0], [1.0])
    assert rv == pytest.approx(1.0)
    # ...but a change of place in no time is a jump, reported as far beyond the limit.
    rv, _, iv, _ = limit_ratios([0.0, 1.0, 1.0, 2.0], [[0.0], [1.0], [2.0], [3.0]], [1.0], [1.0])
    assert rv > 1e6 and iv == 1


# --------------------------------------------------------------------------- keyframe splines


def test_two_keyframes_give_the_rest_to_rest_cubic():
    # Zero end slopes: q = q0 + (q1 - q0) (3 tau^2 - 2 tau^3), tau = t / 2 s.
    sp = plan_keyframes([[0.0, 1.0], [2.0, -1.0]], [[0.0], [2.0]], [10.0, 10.0], [10.0, 10.0])
    assert sp.scale == 1.0 and sp.times.shape == (2,)  # times may come as a column
    f = 3 * 0.25**2 - 2 * 0.25**3  # tau = 0.25
    np.testing.assert_allclose(sp.sample(0.5), [2.0 * f, 1.0 - 2.0 * f], rtol=1e-12)
    tau = np.array([0.0, 0.5, 0.75, 1.0])
    f = 3 * tau**2 - 2 * tau**3
    np.testing.assert_allclose(sp.sample(2.0 * tau), np.stack([2 * f, 1 - 2 * f], axis=1),
                               atol=1e-12)


def test_a_keyframe_spline_is_smooth_and_at_rest_at_both_ends():
    # Unequal intervals (1, 2, 0.5 s) so that every interval length matters.
    knots = np.array([[0.0, 0.0], [1.0, -0.5], [0.5, 0.2], [2.0, 0.4]])
    times = np.array([0.0, 1.0, 3.0, 3.5])
    sp = plan_keyframes(knots, times, [50.0, 50.0], [200.0, 200.0])
    assert sp.scale == 1.0
    for t, k in zip(times, knots):
        np.testing.assert_allclose(sp.sample(t), k, atol=1e-12)
    h = 1e-6
    for end in (0.0, 3.5):  # at rest: the one-sided slope is O(h * acceleration)
        inside = end + h if end == 0.0 else end - h
        assert np.all(np.abs(sp.sample(inside) - sp.sample(end)) / h < 1e-3)
    for t in times[1:-1]:  # velocity continuous through every inner keyframe
        left = (sp.sample(t) - sp.sample(t - h)) / h
        right = (sp.sample(t + h) - sp.sample(t)) / h
        np.testing.assert_allclose(left, right, atol=1e-3)
    np.testing.assert_allclose(sp.sample([-1.0, 9.0]), knots[[0, -1]], atol=1e-12)


def _fd_peaks(sp, h=1e-3):
    """Largest |velocity| and |acceleration| by central differences (exact on a cubic)."""
    ts = np.linspace(h, sp.duration - h, 2001)
    acc = (sp.sample(ts + h) - 2.0 * sp.sample(ts) + sp.sample(ts - h)) / h**2
    return np.abs(_fd_velocity(sp, ts)).max(), np.abs(acc).max()


def test_a_too_fast_short_spline_is_slowed_to_its_speed_limit():
    # 1 rad in 0.5 s peaks at 1.5 / 0.5 = 3 rad/s; v_max = 2 stretches time by 1.5.
    sp = plan_keyframes([[0.0], [1.0]], [0.0, 0.5], [2.0], [100.0])
    assert sp.scale == pytest.approx(1.5, rel=2e-3)
    v, _ = _fd_peaks(sp)
    assert 0.995 * 2.0 < v <= 2.0


def test_a_spline_too_hard_on_acceleration_is_slowed_to_its_acceleration_limit():
    # 1 rad in 1 s starts at 6 rad/s^2; a_max = 6 / 1.5^2 stretches time by 1.5.
    # The peak is at the very start: sampling alone would miss part of it.
    a_max = 6.0 / 1.5**2
    sp = plan_keyframes([[0.0], [1.0]], [0.0, 1.0], [10.0], [a_max])
    assert sp.scale == pytest.approx(1.5, rel=2e-3)
    h = 1e-4
    a_start = (sp.sample(2 * h) - 2 * sp.sample(h) + sp.sample(0.0))[0] / h**2
    assert 0.995 * a_max < a_start <= a_max
    _, a = _fd_peaks(sp)
    assert a <= a_max


@pytest.mark.parametrize(
    ("knots", "times", "message"),
    [
        ([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], r"^keyframes: need >= 2 knots of shape \(M, dof\)"),
        ([[0.0], [1.0], [2.0]], [0.0, 1.0], r"need >= 2 knots of shape \(M, dof\) and M knot"),
        ([[0.0]], [0.0], r"need >= 2 knots"),
        ([[0.0], [1.0]], [0.5, 1.0], "keyframe times must start at 0 and increase"),
        ([[0.0], [1.0], [2.0]], [0.0, 1.0, 1.0], "keyframe times must start at 0 and increase"),
    ],
)
def test_bad_keyframes_are_refused_with_what_is_wrong(knots, times, message):
    with pytest.raises(TrajectoryError, match=message):
        plan_keyframes(knots, times, [1.0], [1.0])


def test_keyframe_limits_of_the_wrong_length_are_refused():
    with pytest.raises(TrajectoryError, match="v_max: expected 2 values, got 3"):
        plan_keyframes([[0, 0], [1, 1]], [0, 1], [1, 1, 1], [1, 1])
    with pytest.raises(TrajectoryError, match="a_max: expected 2 values, got 3"):
        plan_keyframes([[0, 0], [1, 1]], [0, 1], [1, 1], [1, 1, 1])


# --------------------------------------------------------------------------- tool-space paths


def _rz(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _pose(xyz, R=None):
    T = np.eye(4)
    T[:3, 3] = xyz
    if R is not None:
        T[:3, :3] = R
    return T


def _turn(Ra, Rb):
    """Angle (rad) between two rotations, from the trace."""
    return math.acos(max(-1.0, min(1.0, (np.trace(Ra.T @ Rb) - 1.0) / 2.0)))


def _yaw(R):
    return math.atan2(R[1, 0], R[0, 0])


def test_a_line_is_evenly_sampled_with_as_few_points_as_the_step_allows():
    for dist in (0.1, 0.0013, 0.0371):  # the default step is 2 mm
        T1 = _pose([0.2, 0.0, 0.1])
        T2 = _pose([0.2 + dist * 0.6, dist * 0.8, 0.1])
        poses, length = line_poses(T1, T2)
        steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
        n = len(steps)
        np.testing.assert_allclose(steps, dist / n, rtol=1e-9)  # evenly spaced
        assert dist / n <= 0.002 + 1e-15 < dist / (n - 1) if n > 1 else dist <= 0.002
        np.testing.assert_allclose(poses[:, :3, :3], np.tile(np.eye(3), (n + 1, 1, 1)))
        np.testing.assert_allclose(length, np.linspace(0.0, dist, n + 1), atol=1e-15)


def test_a_turn_in_place_is_slerped_in_degree_steps_and_has_a_length():
    # 90 degrees about z: at most 1 degree apart, so 90 steps; the path length counts
    # 0.1 m per radian by default.
    T1, T2 = _pose([0.2, 0.0, 0.1]), _pose([0.2, 0.0, 0.1], _rz(math.pi / 2))
    poses, length = line_poses(T1, T2)
    assert len(poses) == 91
    for k, P in enumerate(poses):
        np.testing.assert_allclose(P[:3, :3], _rz(math.pi / 2 * k / 90), atol=1e-12)
        np.testing.assert_allclose(P[:3, 3], [0.2, 0.0, 0.1])
    np.testing.assert_allclose(length, np.linspace(0.0, 0.1 * math.pi / 2, 91), atol=1e-15)


def test_a_line_to_where_the_tool_is_has_its_start_and_its_end():
    T = _pose([0.2, 0.05, 0.1], _rz(0.3))
    poses, length = line_poses(T, T)
    np.testing.assert_allclose(poses, [T, T])
    np.testing.assert_allclose(length, [0.0, 0.0])


def _coaxial_keys():
    """Keyframes 20, 50, 30 mm apart along x, turning about z by 2 rad per metre of chord
    (chord = travel + 0.1 m/rad * turn, so a turn of 2 d / (1 - 0.2) = 2.5 d)."""
    d = np.array([0.02, 0.05, 0.03])
    x = np.concatenate([[0.2], 0.2 + np.cumsum(d)])
    yaw = np.concatenate([[0.1], 0.1 + np.cumsum(2.5 * d)])
    return x, yaw, [_pose([xi, 0.0, 0.1], _rz(yi)) for xi, yi in zip(x, yaw)]


def test_keyframes_turning_at_an_even_rate_give_an_even_turn_and_a_straight_path():
    # Collinear, evenly parameterised points make the position spline a line; rotations
    # about one axis at a rate proportional to the chord make SQUAD a plain slerp.
    x, yaw, keys = _coaxial_keys()
    sp = spline_poses(keys)
    assert list(sp.knots[[0, -1]]) == [0, len(sp.poses) - 1]
    for idx, P in enumerate(sp.poses):
        k, frac = sp.segment_of(idx)
        assert sp.knots[k] <= idx <= sp.knots[k + 1]
        np.testing.assert_allclose(P[:3, 3], [x[k] + frac * (x[k + 1] - x[k]), 0.0, 0.1],
                                   atol=1e-12)
        assert _yaw(P[:3, :3]) == pytest.approx(yaw[k] + frac * (yaw[k + 1] - yaw[k]), abs=1e-9)


def test_two_keyframes_give_the_straight_line():
    T1 = _pose([0.2, 0.0, 0.1], _rz(0.0))
    T2 = _pose([0.23, 0.04, 0.1], _rz(0.4))
    sp = spline_poses([T1, T2])
    assert list(sp.knots) == [0, len(sp.poses) - 1]
    for idx, P in enumerate(sp.poses):
        _, frac = sp.segment_of(idx)
        np.testing.assert_allclose(P[:3, 3], [0.2 + 0.03 * frac, 0.04 * frac, 0.1], atol=1e-12)
        assert _yaw(P[:3, :3]) == pytest.approx(0.4 * frac, abs=1e-12)


def test_the_spline_path_does_not_kink_at_a_middle_keyframe():
    # Three keyframes at a right angle: the path bends smoothly through the middle one.
    sp = spline_poses([_pose([0.2, 0.0, 0.1]), _pose([0.25, 0.0, 0.1]), _pose([0.25, 0.05, 0.1])])
    k = int(sp.knots[1])
    step = np.diff(sp.poses[:, :3, 3], axis=0)
    step /= np.linalg.norm(step, axis=1)[:, None]
    bend = np.arccos(np.clip(np.sum(step[:-1] * step[1:], axis=1), -1.0, 1.0))  # at samples 1..
    # The direction turns at the keyframe about as much as at the samples beside it.
    assert bend[k - 1] < 1.2 * max(bend[k - 2], bend[k]) and bend[k - 1] < math.radians(10.0)


def _many_turns():
    return [_pose([0.2, 0.0, 0.1]),
            _pose([0.201, 0.0, 0.1], _rz(0.5) @ axis_angle_to_matrix([1.0, 0.0, 0.0], 0.4)),
            _pose([0.2, 0.001, 0.1], axis_angle_to_matrix([0.0, 1.0, 0.0], 0.6)),
            _pose([0.25, 0.03, 0.12], _rz(-0.3))]


def test_spline_samples_are_close_enough_and_not_more_than_needed():
    sp = spline_poses(_many_turns())
    p, R = sp.poses[:, :3, 3], sp.poses[:, :3, :3]
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    turns = np.array([_turn(R[i], R[i + 1]) for i in range(len(R) - 1)])
    assert steps.max() <= 0.002 + 1e-12 and turns.max() <= math.radians(1.0) + 1e-9
    # No more than 1.5 times as many samples as the travel and the turning need.
    needed = max(steps.sum() / 0.002, turns.sum() / math.radians(1.0))
    assert len(steps) <= 1.5 * needed + len(sp.knots)
    # The path length is the travel plus 0.1 m per radian of turn, sample by sample.
    np.testing.assert_allclose(sp.lengths, np.concatenate([[0.0], np.cumsum(steps + 0.1 * turns)]),
                               atol=1e-12)


def test_segment_of_names_the_keyframes_around_a_sample():
    # The last two keyframes 1 mm apart: that segment is a single sample.
    keys = [_pose([0.2, 0.0, 0.1]), _pose([0.21, 0.0, 0.1]), _pose([0.22, 0.01, 0.1]),
            _pose([0.221, 0.01, 0.1])]
    sp = spline_poses(keys)
    k1, k2, last = (int(i) for i in sp.knots[1:])
    assert last == k2 + 1 == len(sp.poses) - 1
    assert sp.segment_of(0) == (0, 0.0)
    assert sp.segment_of(k1 - 1) == (0, pytest.approx((k1 - 1) / k1))
    assert sp.segment_of(k1) == (1, 0.0)
    assert sp.segment_of(k1 + 1) == (1, pytest.approx(1 / (k2 - k1)))
    assert sp.segment_of(k2) == (2, 0.0)
    assert sp.segment_of(last) == (2, 1.0)


def test_a_keyframe_that_only_turns_the_tool_is_a_segment_of_its_own():
    keys = [_pose([0.2, 0.0, 0.1]), _pose([0.2, 0.0, 0.1], _rz(0.5)), _pose([0.22, 0.0, 0.1])]
    sp = spline_poses(keys)
    k = int(sp.knots[1])
    assert k > 1  # turned in steps
    assert sp.lengths[k] == pytest.approx(0.1 * 0.5, rel=0.05)


@pytest.mark.parametrize(
    ("keys", "message"),
    [
        ([np.eye(3), np.eye(3)], r"at least 2 keyframe poses \(K, 4, 4\)"),
        ([np.eye(4)], r"at least 2 keyframe poses \(K, 4, 4\)"),
        ([np.eye(4), np.full((4, 4), math.nan)], "^tool spline keyframes must be finite$"),
        ([_pose([0.2, 0, 0]), _pose([0.25, 0, 0]), _pose([0.25, 0, 0]), _pose([0.3, 0, 0])],
         "keyframes 1 and 2 are the same pose"),
    ],
)
def test_bad_tool_keyframes_are_refused_with_what_is_wrong(keys, message):
    with pytest.raises(TrajectoryError, match=message):
        spline_poses(keys)
