"""The numpy methods of ``ik/numeric.py`` take their tolerances inclusively, block only an
outward step within 1e-12 of a limit, the pseudo-inverse drops singular values below 1e-4 of
the largest, and CCD names what a hand-built pitch task lacks.

A start exactly on a position target (the model's own fk) has errors of exactly 0 m and
0 rad, so it meets zero tolerances: no iteration, and the attempt is a success. Milliseconds.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from ik_helpers import shipped, two_link

from armctl.kinematics.ik import numeric
from armctl.kinematics.ik.solve import solver_for
from armctl.kinematics.ik.tasks import IKInputError, Task


def _setup():
    model = solver_for(shipped("so101")).model
    q = (model.lower + model.upper) / 2 + 0.1
    return model, q, model.fk(q)


def _prm(model, **kw) -> numeric.Params:
    return numeric.Params(tol_p=0.0, tol_o=0.0, scale=0.2, w=np.ones(model.dof), max_iter=5,
                          **kw)


def _one_step(model) -> numeric.Params:
    return numeric.Params(tol_p=1e-9, tol_o=1e-9, scale=0.2, w=np.ones(model.dof), max_iter=1)


@pytest.mark.parametrize("method", ["pinv", "jt", "ccd", "lm"])
@pytest.mark.parametrize("beta", [None, 0.5])
def test_a_start_on_the_target_meets_zero_tolerances_without_an_iteration(method, beta):
    model, q, T = _setup()
    prm = _prm(model, beta=beta)
    out = numeric.METHODS[method](model, Task(kind="position", p=T[:3, 3].copy()), q, prm)
    assert (out.pe, out.oe, out.iterations) == (0.0, 0.0, 0)
    assert out.ok(prm)
    np.testing.assert_array_equal(out.q, q)


def test_ccd_names_the_missing_axis_of_a_hand_built_pitch_task():
    model, q, T = _setup()
    task = Task(kind="position+pitch", p=T[:3, 3] + 0.01, tool_axis=model.approach, pitch=0.3)
    with pytest.raises(IKInputError, match=re.escape("task 'position+pitch' needs its axis") + "$"):
        numeric.attempt_ccd(model, task, q, _prm(model))


@pytest.mark.parametrize("method", ["pinv", "jt"])
@pytest.mark.parametrize("side", ["upper", "lower"])
def test_a_joint_within_1e_12_of_its_limit_is_held_and_one_on_it_may_step_inwards(method, side):
    """The limit band is 1e-12 wide and only an outward step is blocked: joint 1 starts at the
    band's inner edge with the target beyond its limit (held), or on the limit with the target
    inside (it moves)."""
    model, q, _ = _setup()
    j, out = 1, (1.0 if side == "upper" else -1.0)
    limit = model.upper[j] if side == "upper" else model.lower[j]
    held = q.copy()
    held[j] = limit - out * 1e-12
    beyond = held.copy()
    beyond[j] += out * 0.1
    res = numeric.METHODS[method](model, Task(kind="position", p=model.fk(beyond)[:3, 3]), held,
                                  _one_step(model))
    assert res.q[j] == held[j]
    on = q.copy()
    on[j] = limit
    inside = on.copy()
    inside[j] -= out * 0.1
    res = numeric.METHODS[method](model, Task(kind="position", p=model.fk(inside)[:3, 3]), on,
                                  _one_step(model))
    assert out * (limit - res.q[j]) > 0.01  # moved inwards


@pytest.mark.parametrize("elbow", [1e-3, 3e-4])  # σ2/σ1 = 2.1e-4 (kept), 6.2e-5 (dropped)
def test_pinv_drops_the_singular_values_below_1e_4_of_the_largest(elbow):
    """A nearly straight planar 2R arm (σ1 = 0.54 m): its small singular value is kept above
    1e-4·σ1 (the step along it is long and capped at 0.5 rad) and dropped below it; the
    fixed step size (β = 1) takes the step with no line search."""
    chain = two_link()
    model = solver_for(chain).model
    seed = np.array([0.4, elbow])
    p = chain.fk(seed)[:3, 3] + np.array([0.01, 0.02, 0.0])
    e, J = p - chain.fk(seed)[:3, 3], chain.jacobian(seed)[:3]
    step = np.linalg.pinv(J, rcond=1e-4) @ e  # numpy drops S <= 1e-4·S.max()
    step *= min(1.0, 0.5 / np.abs(step).max())
    prm = numeric.Params(tol_p=1e-9, tol_o=1e-9, scale=0.2, w=np.ones(2), max_iter=1, beta=1.0)
    got = numeric.attempt_pinv(model, Task(kind="position", p=p), seed, prm).q
    np.testing.assert_allclose(got, seed + step, rtol=0, atol=1e-9)
