"""The compiled collision kernel gives the numpy path's verdicts and distances (1e-9 m)."""

from __future__ import annotations

import itertools
import os

import numpy as np
import pytest

from armctl.config import load_config
from armctl.config_types import Obstacle
from armctl.kinematics import kernels
from armctl.kinematics.geometry import Box, Cylinder, Sphere
from armctl.motion.safety import CollisionGuard

pytest.importorskip("numba")
pytest.importorskip("scipy")

pytestmark = [
    pytest.mark.fast_kernel,
    pytest.mark.skipif(os.environ.get("ARMCTL_IK_NUMBA") == "0",
                       reason="compiled kernels switched off by ARMCTL_IK_NUMBA=0"),
]


def _numpy(fn, *args):
    saved = dict(kernels.KERNELS)
    kernels.KERNELS.clear()
    try:
        return fn(*args)
    finally:
        kernels.KERNELS.update(saved)


@pytest.fixture(scope="module")
def compiled():
    assert kernels.load()
    yield
    kernels.unload()


@pytest.mark.parametrize("below", [0.001, 0.03])
def test_compiled_and_numpy_give_one_verdict_and_distance(compiled, below):
    cfg = load_config("so101")
    # every kind of pair: capsules, the table, a box, a cylinder and a sphere near the arm
    scene = [Obstacle("block", Box((0.2, 0.05, 0.05), (0.08, 0.08, 0.08))),
             Obstacle("post", Cylinder((0.15, -0.12, 0.1), 0.03, 0.2)),
             Obstacle("ball", Sphere((0.1, 0.15, 0.12), 0.04))]
    g = CollisionGuard.from_config(cfg, scene)
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + np.random.default_rng(9).random((600, len(lo))) * (hi - lo)
    fast = g.distances(Q, below)
    ref = _numpy(g.distances, Q, below)
    near = ref < below
    assert near.sum() > 100 and (~near).any()
    assert np.array_equal(fast < below, near)
    assert np.max(np.abs(fast[near] - ref[near])) <= 1e-9
    assert np.all(fast[~near] >= below)
    # the guard's words and verdicts on single configurations (a tick) agree too
    for q, start in itertools.pairwise(Q[:81]):
        assert g.violation(q) == _numpy(g.violation, q)
        assert g.violation(q, start) == _numpy(g.violation, q, start)
