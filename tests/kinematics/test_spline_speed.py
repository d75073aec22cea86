"""A keyframe spline never moves a joint faster than its speed limit, however short its
pieces: the peak speed is found exactly (on each cubic the velocity is quadratic), not by
sampling, which missed the peak of pieces shorter than a few samples (before: up to 49 %
over v_max on the random cases below)."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.kinematics.trajectory import plan_keyframes, spline_velocity_extremes


def _dense_speed_ratio(spline, v_max: np.ndarray) -> float:
    """Worst |velocity| / v_max of the spline, by finite differences on 20,000 steps."""
    ts = np.linspace(0.0, spline.duration, 20001)
    v = np.diff(spline.sample(ts), axis=0) / np.diff(ts)[:, None]
    return float(np.max(np.abs(v) / v_max))


@pytest.mark.parametrize("seed", range(40))
def test_short_keyframe_pieces_stay_under_the_speed_limit(seed):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(2, 6))
    knots = rng.uniform(-1.0, 1.0, (m, 3))
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.005, 0.04, m - 1))])  # 5-40 ms
    v_max = rng.uniform(0.5, 3.0, 3)
    a_max = rng.uniform(5e3, 5e4, 3)  # high: the speed limit is what binds
    spline = plan_keyframes(knots, times, v_max, a_max)
    ratio = _dense_speed_ratio(spline, v_max)
    assert ratio <= 1.0 + 1e-6
    # stretched just enough: the limit is reached, not undershot by a margin
    if spline.scale > 1.0:
        assert spline.bound is not None and spline.bound[0] == "velocity"
        assert ratio >= 1.0 - 1e-4


def test_velocity_extremes_of_one_cubic_by_hand():
    # one joint 0 -> 1 -> 0, a second apart: the largest of the extremes is the peak of
    # the sampled spline's derivative
    spline = plan_keyframes([[0.0], [1.0], [0.0]], [0.0, 1.0, 2.0], [100.0], [100.0])
    ext = spline_velocity_extremes(spline)[:, 0]
    ts = np.linspace(0.0, 2.0, 400001)
    v = np.gradient(spline.sample(ts)[:, 0], ts)
    assert np.max(np.abs(ext)) == pytest.approx(np.max(np.abs(v)), rel=1e-6)
    # at rest at both ends: the first piece starts and the last ends at zero speed
    n = len(spline.times) - 1
    assert ext[0] == pytest.approx(0.0, abs=1e-12)
    assert ext[2 * n - 1] == pytest.approx(0.0, abs=1e-12)
