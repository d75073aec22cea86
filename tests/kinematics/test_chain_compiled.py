"""The compiled chain kernels give what the numpy path gives, and never refuse odd input."""

from __future__ import annotations

import os

import numpy as np
import pytest
from kin_helpers import random_q

from armctl.config import bundled_config_names, load_config
from armctl.kinematics import kernels

pytest.importorskip("numba")
pytest.importorskip("scipy")

pytestmark = [
    pytest.mark.fast_kernel,
    pytest.mark.skipif(os.environ.get("ARMCTL_IK_NUMBA") == "0",
                       reason="compiled kernels switched off by ARMCTL_IK_NUMBA=0"),
]


@pytest.fixture(scope="module")
def compiled(kernels_compiled_once):
    assert kernels.load()
    yield
    kernels.unload()


def _numpy(fn, *args):
    saved = dict(kernels.KERNELS)
    kernels.KERNELS.clear()
    try:
        return fn(*args)
    finally:
        kernels.KERNELS.update(saved)


@pytest.mark.parametrize("name", bundled_config_names())
def test_compiled_fk_jacobian_and_frames_match_numpy(name, compiled):
    chain = load_config(name).chain
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = random_q(chain, rng)
        T, J = chain.fk_jacobian(q)
        T0, J0 = _numpy(chain.fk_jacobian, q)
        assert np.allclose(T, T0, atol=1e-12) and np.allclose(J, J0, atol=1e-12)
        assert np.allclose(chain.fk(q), _numpy(chain.fk, q), atol=1e-12)
        assert np.allclose(chain.jacobian(q), J0, atol=1e-12)
        assert np.allclose(chain.fk_frames(q), _numpy(chain.fk_frames, q), atol=1e-12)


def test_compiled_path_takes_lists_ints_and_reports_bad_sizes(compiled):
    chain = load_config("so101").chain
    assert kernels.ready()
    assert np.allclose(chain.fk([0, 0, 0, 0, 0]), chain.fk(np.zeros(5)))  # list: numpy path
    assert np.allclose(chain.fk(np.zeros(5, dtype=int)), chain.fk(np.zeros(5)))
    T = chain.fk(np.zeros(5))
    T[:] = 0.0
    assert chain.fk(np.zeros(5))[3, 3] == 1.0  # a fresh array every call
    from armctl.errors import KinematicsError

    with pytest.raises(KinematicsError, match="expected 5 joint values, got 3"):
        chain.fk(np.zeros(3))
    with pytest.raises(KinematicsError, match="expected 5 joint values, got 6"):
        chain.fk_jacobian(np.zeros(6))
