"""The IK-private fast model agrees with the Chain; the reach test never rejects a real pose."""

from __future__ import annotations

import numpy as np
import pytest
from ik_helpers import SHIPPED, random_q, shipped

from armctl.kinematics.ik.solve import solver_for


@pytest.mark.parametrize("name", SHIPPED)
def test_model_fk_jacobian_and_batch_match_the_chain(name):
    chain = shipped(name)
    model = solver_for(chain).model
    rng = np.random.default_rng(0)
    Q = np.array([random_q(chain, rng) for _ in range(5)])
    for q in Q:
        T, J = model.fk_jacobian_world_vw(q)
        T2, J2 = chain.fk_jacobian(q)
        assert np.allclose(T, T2, atol=1e-12) and np.allclose(J, J2, atol=1e-12)
    assert np.allclose(model.fk_batch(Q), [chain.fk(q) for q in Q], atol=1e-12)


@pytest.mark.parametrize("name", SHIPPED)
def test_reach_test_is_conservative(name):
    chain = shipped(name)
    reach = solver_for(chain).reach
    rng = np.random.default_rng(1)
    for _ in range(200):
        assert reach.check(chain.fk(random_q(chain, rng))[:3, 3]) is None
    assert "out of reach" in reach.check(np.array([10.0, 0.0, 0.0]))
