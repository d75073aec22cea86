"""Hand-made recordings (jittery clocks, tick-grid positions, lost samples) are fitted, not
differentiated: the fit keeps the motion, drops the noise, and starts and ends at rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armctl.errors import TrajectoryError
from armctl.kinematics.recording_fit import (
    find_discontinuity,
    fit_recording,
    worst_ratios,
)
from armctl.kinematics.trajectory import limit_ratios

from .hand_recordings import A_MAX, V_MAX, hand_recording, wave


def test_raw_samples_look_too_fast_but_the_fit_is_within_limits():
    t, q = hand_recording()
    _rv, ra, _, _ = limit_ratios(t, q, V_MAX, A_MAX)
    assert ra > 3.0  # finite differences see noise as acceleration
    rv_fit, ra_fit, *_ = worst_ratios(fit_recording(t, q), V_MAX, A_MAX)
    assert rv_fit < 0.5 and ra_fit < 0.8  # the real motion is slow


@pytest.mark.parametrize("seed", range(5))
def test_fit_follows_the_motion_within_a_fraction_of_a_degree(seed):
    t, q = hand_recording(seed)
    fit = fit_recording(t, q)
    ts = np.linspace(0.0, 3.0, 301)
    assert np.max(np.abs(fit.sample(ts) - wave(ts))) < math.radians(0.3)


def test_fit_starts_and_ends_at_rest():
    t, q = hand_recording()
    fit = fit_recording(t, q)
    for at in (0.0, fit.duration):
        np.testing.assert_allclose(fit.velocity(at), 0.0, atol=1e-9)
        np.testing.assert_allclose(fit.acceleration(at), 0.0, atol=1e-6)


def test_a_long_gap_of_lost_samples_is_bridged_smoothly():
    t, q = hand_recording(lost=tuple(range(60, 85)))  # half a second lost mid-motion
    fit = fit_recording(t, q)
    ts = np.linspace(1.2, 1.7, 51)
    # Bridged by a smooth curve (the truth turns inside the gap: within 2 deg of it).
    assert np.max(np.abs(fit.sample(ts) - wave(ts))) < math.radians(2.0)
    _, ra, *_ = worst_ratios(fit, V_MAX, A_MAX)
    assert ra < 1.0


def test_retiming_scales_velocity_and_acceleration():
    t, q = hand_recording()
    fit = fit_recording(t, q)
    slow = fit.retimed(slowdown=2.0)
    assert slow.duration == pytest.approx(2.0 * fit.duration)
    np.testing.assert_allclose(slow.sample(2.0), fit.sample(1.0))
    np.testing.assert_allclose(slow.velocity(2.0), fit.velocity(1.0) / 2.0)
    np.testing.assert_allclose(slow.acceleration(2.0), fit.acceleration(1.0) / 4.0)


def test_discontinuity_is_found_with_its_time_and_joint():
    t, q = hand_recording()
    assert find_discontinuity(t, q, V_MAX) is None
    q = q.copy()
    q[70:, 1] += 0.6  # the elbow reading jumps and stays
    jump = find_discontinuity(t, q, V_MAX)
    assert jump is not None and jump.joint == 1
    assert jump.time == pytest.approx(t[70]) and jump.step == pytest.approx(0.6, abs=0.05)


def test_a_fast_hand_over_a_gap_is_no_discontinuity():
    # 0.3 rad in 0.2 s (lost samples between) is a quick hand, not a glitch.
    t = np.array([0.0, 0.02, 0.22, 0.24])
    q = np.array([[0.0], [0.0], [0.3], [0.3]])
    assert find_discontinuity(t, q, np.array([2.0])) is None


def test_fit_refuses_non_increasing_times():
    with pytest.raises(TrajectoryError, match="increase"):
        fit_recording([0.0, 0.1, 0.1], [[0.0], [0.1], [0.2]])


def test_a_ten_minute_recording_fits():
    t = np.arange(0.0, 600.0, 0.02)
    q = np.sin(0.5 * t)[:, None] * np.array([1.0, 0.5])
    fit = fit_recording(t, q)
    inner = (t > 1.0) & (t < 599.0)
    assert np.max(np.abs(fit.sample(t[inner]) - q[inner])) < 1e-3
