"""Step size β, Jacobian column scales, the CCD step cap and joint weights change what the
numeric methods do, as docs/ik.md says (each test fails when its option is ignored)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from ik_helpers import shipped

from armctl.kinematics.chain import Chain, DHRow
from armctl.kinematics.ik import IKInputError, solve_ik
from armctl.kinematics.ik.numeric import unit_scales
from armctl.kinematics.ik.solve import solver_for


def _so101_case():
    chain = shipped("so101")
    seed = chain.mid()
    return chain, seed, chain.fk(seed + 0.3)[:3, 3]


@pytest.mark.parametrize("method", ["lm", "pinv", "jt", "ccd", "auto"])
def test_a_heavily_weighted_joint_moves_measurably_less(method):
    # position on the 5-joint SO-101 leaves two joints free: the weighted one hands its share
    # of the motion to the others
    chain, seed, p = _so101_case()
    heavy = 3  # wrist_flex
    w = np.ones(chain.dof)
    w[heavy] = 100.0
    free = solve_ik(chain, p, seed=seed, method=method, restarts=0)
    held = solve_ik(chain, p, seed=seed, method=method, restarts=0, weights=w)
    assert free.success and held.success, (free.message, held.message)
    moved_free = abs(free.q[heavy] - seed[heavy])
    moved_held = abs(held.q[heavy] - seed[heavy])
    assert moved_free > 0.1
    assert moved_held < 0.25 * moved_free, (moved_free, moved_held)


def _errors_by_iteration(chain, p, seed, method, beta, n):
    return [solve_ik(chain, p, seed=seed, method=method, restarts=0, step_size=beta,
                     max_iterations=k).position_error for k in range(n)]


@pytest.mark.parametrize("method", ["lm", "pinv", "jt"])
def test_a_small_step_size_converges_more_slowly_but_monotonically(method):
    chain, seed, p = _so101_case()
    full = solve_ik(chain, p, seed=seed, method=method, restarts=0)
    small = solve_ik(chain, p, seed=seed, method=method, restarts=0, step_size=0.1,
                     max_iterations=400)
    assert full.success and small.success
    assert small.iterations > 2 * full.iterations
    errs = _errors_by_iteration(chain, p, seed, method, 0.1, 12)
    assert all(b < a for a, b in itertools.pairwise(errs)), errs  # every step gains
    # a tenth of the full step closes about a tenth of the error per iteration
    assert 0.8 < errs[1] / errs[0] < 0.97


def test_step_size_scales_the_step():
    chain = shipped("so101")
    seed = chain.mid()
    p = chain.fk(seed + 0.05)[:3, 3]  # near: the full step stays under the 0.5 rad cap
    one = solve_ik(chain, p, seed=seed, method="pinv", restarts=0, step_size=1.0,
                   max_iterations=1)
    half = solve_ik(chain, p, seed=seed, method="pinv", restarts=0, step_size=0.5,
                    max_iterations=1)
    # β scales the step: half a step goes (nearly) half as far in joint space
    d1, dh = np.linalg.norm(one.q - seed), np.linalg.norm(half.q - seed)
    assert dh == pytest.approx(0.5 * d1, rel=1e-6)


def test_ccd_joint_step_limit_caps_every_update_and_still_converges():
    chain, seed, p = _so101_case()
    one = solve_ik(chain, p, seed=seed, method="ccd", restarts=0, max_joint_step=0.02,
                   max_iterations=1)
    assert np.abs(one.q - seed).max() <= 0.02 + 1e-12
    free = solve_ik(chain, p, seed=seed, method="ccd", restarts=0, max_iterations=1)
    assert np.abs(free.q - seed).max() > 0.05  # without the cap the first sweep goes further
    done = solve_ik(chain, p, seed=seed, method="ccd", restarts=0, max_joint_step=0.02,
                    max_iterations=2000)
    assert done.success


def _lift_and_two_pitches() -> Chain:
    """A vertical lift (prismatic, m) carrying two pitch joints: the tool can rise either by
    the lift or by the pitch joints, so the Jacobian step has to choose (redundant in x-z)."""
    return Chain.from_dh([DHRow(0.0, math.pi / 2, 0.0, 0.0, "prismatic"),
                          DHRow(0.3, 0.0, 0.0, 0.0), DHRow(0.2, 0.0, 0.0, 0.0)],
                         limits=[(0.0, 0.3), (-2.5, 2.5), (-2.5, 2.5)], name="lift")


@pytest.mark.parametrize("method", ["lm", "pinv", "jt"])
def test_column_scaling_changes_which_joint_takes_the_motion(method):
    chain = _lift_and_two_pitches()
    seed = np.array([0.15, 0.3, -0.6])
    up = chain.fk(seed)[:3, 3] + [0.0, 0.0, 0.03]  # 3 cm straight up

    def lift_share(scale):
        res = solve_ik(chain, up, seed=seed, method=method, restarts=0, column_scale=scale)
        assert res.success, res.message
        return abs(res.q[0] - seed[0]) / 0.03

    assert lift_share([5.0, 1.0, 1.0]) > 0.95  # the lift counts for more: it rises
    assert lift_share([0.05, 1.0, 1.0]) < 0.05  # the lift counts for less: the pitches lift
    # the default weighs a metre of lift like the arm's reach of tool travel per radian,
    # not like one radian
    assert lift_share(None) < lift_share([1.0, 1.0, 1.0]) - 0.05


def test_default_column_scales_follow_the_chain_units():
    chain = _lift_and_two_pitches()
    solver = solver_for(chain)
    s = unit_scales(solver.model, solver.reach.outer)
    assert s[0] == pytest.approx(solver.reach.outer) and s[0] > 0.5
    assert list(s[1:]) == [1.0, 1.0]
    assert list(unit_scales(solver_for(shipped("so101")).model, 0.4)) == [1.0] * 5


@pytest.mark.parametrize(("kw", "match"), [
    ({"step_size": 0.0}, "step_size"),
    ({"step_size": 1.5}, "step_size"),
    ({"step_size": "fast"}, "step_size"),
    ({"column_scale": [1.0, 1.0]}, "column_scale must be 5"),
    ({"column_scale": [1, 1, 1, 1, -1]}, "column_scale"),
    ({"max_joint_step": 0.0}, "max_joint_step"),
    ({"max_joint_step": math.nan}, "max_joint_step"),
])
def test_bad_step_options_are_refused(kw, match):
    with pytest.raises(IKInputError, match=match):
        solve_ik(shipped("so101"), [0.2, 0.0, 0.1], **kw)
