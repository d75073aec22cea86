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


def _agree(fast, ref, below, least_near):
    """One verdict under the bar, the same distances there (1e-9 m), bounds over it."""
    near = ref < below
    assert near.sum() > least_near and (~near).any()
    assert np.array_equal(fast < below, near)
    assert np.max(np.abs(fast[near] - ref[near])) <= 1e-9
    assert np.all(fast[~near] >= below)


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
    _agree(g.distances(Q, below), _numpy(g.distances, Q, below), below, 100)
    # the guard's words and verdicts on single configurations (a tick) agree too
    for q, start in itertools.pairwise(Q[:81]):
        assert g.violation(q) == _numpy(g.violation, q)
        assert g.violation(q, start) == _numpy(g.violation, q, start)


def test_every_kind_of_pair_on_moving_links_agrees_with_numpy(compiled):
    """Boxes and spheres carried by links (against boxes, cylinders, spheres, capsules and a
    half space): the kernel's own kinds and the ones it hands to numpy."""
    from armctl.kinematics.geometry import Body, Capsule, CollisionModel, HalfSpace
    from armctl.kinematics.spatial import rpy_to_matrix

    rot = tuple(map(tuple, rpy_to_matrix(0.3, -0.4, 0.9)))
    model = CollisionModel([
        Body("upper", (Capsule((0, 0, 0), (0.2, 0, 0), 0.02), Box((0.1, 0, 0.03), (0.05, 0.03,
                                                                                  0.02), rot)),
             frame=0),
        Body("fore", (Sphere((0.05, 0.0, 0.0), 0.03), Capsule((0, 0, 0), (0, 0.15, 0), 0.015),
                      Box((0, 0.1, 0), (0.04, 0.04, 0.04))), frame=1),
        Body("table", (HalfSpace((0, 0, 1), -0.1),)),
        Body("post", (Cylinder((0.2, 0.1, 0.0), 0.03, 0.2, rot),)),
        Body("block", (Box((-0.1, 0.1, 0.05), (0.06, 0.06, 0.06), rot),)),
    ])
    rng = np.random.default_rng(4)
    frames = np.tile(np.eye(4), (400, 2, 1, 1))
    for k in range(400):
        for f in range(2):
            frames[k, f, :3, :3] = rpy_to_matrix(*rng.uniform(-3, 3, 3))
            frames[k, f, :3, 3] = rng.uniform(-0.15, 0.15, 3)
    for below in (0.0, 0.01, 0.05):
        fast = model.distances(frames, below)
        _agree(fast, _numpy(model.distances, frames, below), below, 50)
    exact = _numpy(model.distances, frames)
    assert np.all(fast <= exact + 1e-9)


def test_the_nearest_pairs_compiled_are_numpys(compiled):
    cfg = load_config("so101")
    g = CollisionGuard.from_config(cfg, [Obstacle("block", Box((0.2, 0.05, 0.05),
                                                                (0.08, 0.08, 0.08)))])
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    for q in lo + np.random.default_rng(2).random((40, len(lo))) * (hi - lo):
        fast, ref = g.nearest(q, 3), _numpy(g.nearest, q, 3)
        assert [(a, b) for a, b, _ in fast] == [(a, b) for a, b, _ in ref]
        assert np.allclose([d for *_, d in fast], [d for *_, d in ref], atol=1e-9)


@pytest.mark.parametrize("name", ["so101", "koch", "wx250s", "panda"])
def test_a_clear_configuration_is_told_without_distances(compiled, name):
    """``clear_at`` (the tick's early answer) says clear exactly where no distance is under the
    bar, compiled or numpy; other argument types are never called clear."""
    cfg = load_config(name)
    g = CollisionGuard.from_config(cfg, [Obstacle("block", Box((0.3, 0.2, 0.05),
                                                                (0.06, 0.06, 0.06))),
                                         Obstacle("post", Cylinder((0.25, -0.25, 0.1), 0.02,
                                                                   0.2))])
    chain = cfg.chain.model
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + np.random.default_rng(5).random((1500, len(lo))) * (hi - lo)
    for below in (0.0, 0.001, 0.002):
        near = g.distances(Q, below).min(axis=1) < below
        assert np.array_equal(near, _numpy(g.distances, Q, below).min(axis=1) < below)
        assert 0.05 < near.mean() < 0.98, near.mean()
        clear = np.array([g.model.clear_at(chain, q, below) for q in Q])
        assert np.array_equal(clear, ~near)
    q = Q[np.flatnonzero(~near)[0]]
    assert g.model.clear_at(chain, q, 0.002)
    for other in (q[:-1], list(q), q.astype(np.float32), q[None]):
        assert not g.model.clear_at(chain, other, 0.002)
    assert g.violation(list(q)) is None
