"""Trajectory outcomes that the mutation run showed no other test pins down.

Each test states a closed form or a refusal a user relies on: which limit sets a move's
time, the exact time of a rest-to-rest path segment, the tool limits kept through a
repeated point, the fewest samples of a turn, that a missing value is refused with a
message rather than a traceback. Pure numpy, milliseconds each.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from armctl.errors import TrajectoryError
from armctl.kinematics.spatial import axis_angle_to_matrix
from armctl.kinematics.trajectory import (
    MINJERK_PEAK_ACCELERATION,
    MINJERK_PEAK_VELOCITY,
    plan_joint_move,
    plan_keyframes,
    spline_poses,
    time_parameterize_path,
)

# --------------------------------------------------------------------------- refusals


def _pose_with_a_missing_value() -> list[list[float | None]]:
    rows: list[list[float | None]] = [list(r) for r in np.eye(4)]
    rows[0][3] = None  # e.g. a null in a hand-edited file
    return rows


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: plan_joint_move([None], [1.0], [1.0], [1.0]),
         "^start joints: values must be finite, got "),
        (lambda: plan_joint_move([math.inf, 0.0], [1.0, 0.0], 1.0, 1.0),
         "^start joints: values must be finite, got "),
        (lambda: plan_joint_move([0.0], [None], [1.0], [1.0]),
         "^target joints: values must be finite, got "),
        (lambda: time_parameterize_path([[0.0], [None]], 1.0, 1.0),
         r"^path points must be finite \(a NaN or inf joint value\)$"),
        (lambda: time_parameterize_path([[0.0], [math.nan], [1.0]], 1.0, 1.0),
         r"^path points must be finite \(a NaN or inf joint value\)$"),
        (lambda: time_parameterize_path([[0.0], [1.0]], 1.0, 1.0, path_lengths=[0.0, None]),
         r"^path_lengths must be finite \(m\)$"),
        (lambda: plan_keyframes([[0.0], [None]], [0.0, 1.0], 1.0, 1.0),
         "^keyframes and their times must be finite$"),
        (lambda: plan_keyframes([[0.0], [1.0]], [0.0, math.nan], 1.0, 1.0),
         "^keyframes and their times must be finite$"),
        (lambda: plan_keyframes([[0.0], [1.0]], [0.0, None], 1.0, 1.0),
         "^keyframes and their times must be finite$"),
        (lambda: spline_poses([np.eye(4), _pose_with_a_missing_value()]),
         "^tool spline keyframes must be finite$"),
    ],
)
def test_a_missing_or_infinite_value_is_refused_with_what_is_wrong(call, message):
    with pytest.raises(TrajectoryError, match=message):
        call()


# --------------------------------------------------------------------------- joint moves

# Joint 0 alone sets the speed limit of the progress s (sv), joint 1 alone its acceleration
# limit (sa); both move 1 rad. Minimum jerk lasts max(1.875 / sv, sqrt(5.77 / sa)) and is
# bound by velocity when the first is the longer; a trapezoid reaches its peak speed (and is
# bound by velocity) when sv^2 / sa < 1, lasting 1 / sv + sv / sa, else 2 / sqrt(sa).
# sv^2 / sa = 0.8 sits between the two thresholds (0.609 and 1): the kinds disagree there.
BOUNDS = [
    ("minjerk", 1.0, 4.0, "velocity", MINJERK_PEAK_VELOCITY / 1.0),
    ("minjerk", 4.0, 1.0, "acceleration", math.sqrt(MINJERK_PEAK_ACCELERATION / 1.0)),
    ("minjerk", 0.8, 0.8, "acceleration", math.sqrt(MINJERK_PEAK_ACCELERATION / 0.8)),
    ("trapezoid", 0.8, 0.8, "velocity", 1.0 / 0.8 + 0.8 / 0.8),
    ("trapezoid", 1.0, 4.0, "velocity", 1.0 / 1.0 + 1.0 / 4.0),
    ("trapezoid", 4.0, 10.0, "acceleration", 2.0 / math.sqrt(10.0)),
]


@pytest.mark.parametrize(("kind", "sv", "sa", "limit", "T"), BOUNDS)
def test_a_joint_move_names_the_limit_and_joint_that_set_its_time(kind, sv, sa, limit, T):
    m = plan_joint_move([0.0, 0.0], [1.0, 1.0], [sv, 1e3], [1e3, sa], profile=kind)
    assert m.duration == pytest.approx(T, rel=1e-12)
    assert m.bound == (limit, 0 if limit == "velocity" else 1)
    assert not m.limited


def test_a_short_trapezoid_hold_is_the_triangle_of_its_duration():
    # Under 1 s too: s = 2 (t / T)^2 over the first half, speed 2 / T = 4 /s at the middle.
    m = plan_joint_move([0.5], [0.5], [1.0], [1.0], duration=0.5, profile="trapezoid")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 0/0 of a profile without its speed
        s = m.profile.s(np.array([0.125, 0.25, 0.375]))
        ds = m.profile.ds(0.25)
        q = m.sample(np.array([0.0, 0.25, 0.5]))
    np.testing.assert_allclose(s, [0.125, 0.5, 0.875], rtol=1e-12)
    assert float(ds) == pytest.approx(4.0, rel=1e-12)
    np.testing.assert_array_equal(q, [[0.5]] * 3)


def test_a_move_to_where_the_arm_is_keeps_its_profile_kind():
    m = plan_joint_move([0.5], [0.5], [1.0], [1.0], profile="trapezoid")
    assert (m.duration, m.profile.kind, m.bound) == (0.0, "trapezoid", None)


# --------------------------------------------------------------------------- keyframes


@pytest.mark.parametrize(
    ("v_max", "a_max", "bound", "scale"),
    [  # the rest-to-rest cubic over 1 s: peak speed 1.5 D, peak acceleration 6 D (at the ends)
        ([10.0, 10.0, 0.5], 100.0, ("velocity", 2), 1.5 / 0.5),
        (100.0, [100.0, 100.0, 1.5], ("acceleration", 2), math.sqrt(6.0 / 1.5)),
    ],
)
def test_a_slowed_keyframe_spline_names_the_limit_and_joint_that_slowed_it(
        v_max, a_max, bound, scale):
    spline = plan_keyframes([[0.0, 0.0, 0.0], [0.1, 0.1, 1.0]], [0.0, 1.0], v_max, a_max)
    assert spline.bound == bound
    # the peaks are exact: stretched by just the ratio (a 1e-9 margin for rounding)
    assert spline.scale == pytest.approx(scale, rel=2e-9)
    np.testing.assert_allclose(spline.times, [0.0, spline.scale], rtol=1e-15)


@pytest.mark.parametrize(("q1", "v_max", "joint"), [([0.1, 1.0], [0.1, 10.0], 0),
                                                   ([1.0, 0.1], [10.0, 0.1], 1)])
def test_each_joint_s_speed_is_held_to_its_own_limit(q1, v_max, joint):
    # The small move on the slow joint peaks at 1.5 x its limit, the big move on the fast
    # joint at 0.15 x its own: the slow joint binds, whichever its index.
    spline = plan_keyframes([[0.0, 0.0], q1], [0.0, 1.0], v_max, 1e3)
    assert spline.bound == ("velocity", joint)
    assert spline.scale == pytest.approx(1.5, rel=2e-9)


# --------------------------------------------------------------------------- paths


def test_a_two_point_path_is_a_triangle_under_half_the_joint_acceleration():
    # Half of a_max is kept for curvature: 2 sqrt(D / (a / 2)) = 2 sqrt(1 / 4) = 1 s.
    traj = time_parameterize_path([[0.0], [1.0]], [10.0], [8.0])
    np.testing.assert_allclose(traj.times, [0.0, 1.0], rtol=1e-12)


def test_a_repeated_point_keeps_the_tool_acceleration_limit():
    # 1 m at 1 m/s^2 from rest to rest: 2 s; the repeated last point costs nothing.
    traj = time_parameterize_path([[0.0], [1.0], [1.0]], [100.0], [100.0],
                                  path_lengths=[0.0, 1.0, 1.0], max_path_acceleration=1.0)
    np.testing.assert_allclose(traj.times, [0.0, 2.0, 2.0], rtol=1e-12)


def test_joint_motion_without_tool_progress_is_not_held_to_the_tool_speed():
    # 1 rad at 1 rad/s (a / 2 = 4 rad/s^2 would allow 2 x 0.5 s): 2 s, not 1 rad at 0.1 m/s.
    traj = time_parameterize_path([[0.0], [1.0]], [1.0], [8.0], path_lengths=[0.0, 0.0],
                                  max_path_speed=0.1)
    assert traj.duration == pytest.approx(2.0, rel=1e-9)


def test_tool_progress_without_joint_motion_is_held_to_the_tool_limits():
    # 1 m at 0.5 m/s and 1 m/s^2 from rest to rest: 2 x max(sqrt(1 / 1), 1 / 0.5) = 4 s.
    traj = time_parameterize_path([[0.0], [0.0]], [1.0], [1.0], path_lengths=[0.0, 1.0],
                                  max_path_speed=0.5, max_path_acceleration=1.0)
    assert traj.duration == pytest.approx(4.0, rel=1e-12)


def test_a_path_that_does_not_move_is_there_at_every_point():
    traj = time_parameterize_path([[0.5], [0.5], [0.5]], [1.0], [1.0])
    np.testing.assert_array_equal(traj.times, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(traj.end, [0.5])
    np.testing.assert_array_equal(traj.sample(np.array([0.0, 1.0])), [[0.5], [0.5]])


def test_a_joint_at_rest_on_a_path_warns_of_nothing():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a division by a zero slope or curvature is expected
        traj = time_parameterize_path([[0.0, 0.2], [1.0, 0.2], [2.0, 0.2]], [1.0, 1.0],
                                      [1.0, 1.0])
    assert traj.duration > 0.0


# --------------------------------------------------------------------------- tool spline


def test_a_turn_in_place_takes_the_fewest_samples_its_step_allows():
    # 0.3 rad in 0.01 rad steps: exactly 30 steps, 31 poses, each turn 0.01 rad.
    T1 = np.eye(4)
    T1[:3, :3] = axis_angle_to_matrix([0.0, 0.0, 0.3])
    sp = spline_poses([np.eye(4), T1], max_angle_step=0.01)
    assert len(sp.poses) == 31
    angles = np.unwrap([math.atan2(P[1, 0], P[0, 0]) for P in sp.poses])
    np.testing.assert_allclose(np.diff(angles), 0.01, rtol=1e-9)
