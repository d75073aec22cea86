"""Trajectory outcomes that the mutation run showed no other test pins down.

Each test states a closed form or a refusal a user relies on: which limit sets a move's
time, the exact time of a rest-to-rest path segment, the tool limits kept through a
repeated point, the fewest samples of a turn, that a missing value is refused with a
message rather than a traceback. Pure numpy, milliseconds each.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from armctl.errors import TrajectoryError
from armctl.kinematics.trajectory import (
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
         "start joints: values must be finite"),
        (lambda: plan_joint_move([math.inf, 0.0], [1.0, 0.0], 1.0, 1.0),
         "start joints: values must be finite"),
        (lambda: plan_joint_move([0.0], [None], [1.0], [1.0]),
         "target joints: values must be finite"),
        (lambda: time_parameterize_path([[0.0], [None]], 1.0, 1.0), "path points must be finite"),
        (lambda: time_parameterize_path([[0.0], [math.nan], [1.0]], 1.0, 1.0),
         "path points must be finite"),
        (lambda: time_parameterize_path([[0.0], [1.0]], 1.0, 1.0, path_lengths=[0.0, None]),
         "path_lengths must be finite"),
        (lambda: plan_keyframes([[0.0], [None]], [0.0, 1.0], 1.0, 1.0),
         "keyframes and their times must be finite"),
        (lambda: plan_keyframes([[0.0], [1.0]], [0.0, math.nan], 1.0, 1.0),
         "keyframes and their times must be finite"),
        (lambda: spline_poses([np.eye(4), _pose_with_a_missing_value()]),
         "tool spline keyframes must be finite"),
    ],
)
def test_a_missing_or_infinite_value_is_refused_with_what_is_wrong(call, message):
    with pytest.raises(TrajectoryError, match=message):
        call()
