"""The numpy collision screen (:class:`~armctl.kinematics.collision_screen.ClearScreen`) never
changes an answer: a configuration it proves clear has every pair at least the bar apart, and
the guard's verdicts, refused pairs, distances and words are the same with it and without it,
on random and near-contact configurations of every shipped arm with shapes."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from armctl.config import bundled_config_names, load_config
from armctl.config_types import Obstacle
from armctl.kinematics import geometry as geo
from armctl.kinematics import kernels
from armctl.kinematics.collision_screen import ClearScreen
from armctl.kinematics.spatial import rpy_to_matrix
from armctl.motion.safety import CollisionGuard

SHAPED = [n for n in bundled_config_names() if load_config(n).collision.links]
SCENE = [Obstacle("block", geo.Box((0.3, 0.1, 0.03), (0.06, 0.06, 0.06))),
         Obstacle("post", geo.Cylinder((0.25, -0.15, 0.1), 0.02, 0.2)),
         Obstacle("ball", geo.Sphere((0.12, 0.18, 0.15), 0.04))]


@pytest.fixture
def numpy_path():
    """The numpy path, whatever an earlier test loaded."""
    saved = dict(kernels.KERNELS)
    kernels.KERNELS.clear()
    yield
    kernels.KERNELS.update(saved)


def _configurations(g: CollisionGuard, cfg, seed: int) -> np.ndarray:
    """200 random joint vectors, then up to 100 with their nearest pair within a few mm of the
    clearance (either side): where a loose bound would change a verdict."""
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + np.random.default_rng(seed).random((3000, len(lo))) * (hi - lo)
    least = g.distances(Q, 0.05).min(axis=1)
    band = np.flatnonzero(np.abs(least - g.clearance) < 0.004)[:100]
    assert band.size >= 5
    return np.vstack([Q[:200], Q[band]])


@pytest.mark.parametrize("name", SHAPED)
def test_a_configuration_proved_clear_is_clear(numpy_path, name):
    cfg = load_config(name)
    g = CollisionGuard.from_config(cfg, SCENE)
    chain = cfg.chain.model
    Q = _configurations(g, cfg, 22)
    exact = g.model.distances(chain.frames_batch(Q)).min(axis=1)
    for bar in (0.0, g.clearance, 0.01):
        proved = np.array([g.model.proved_clear(chain, q, bar) for q in Q])
        assert np.all(exact[proved] >= bar), (name, bar)
        if bar == g.clearance:  # and it proves most random ones clear (else it only costs)
            assert proved[:200].sum() >= 0.6 * (exact[:200] >= bar).sum(), name


@pytest.mark.parametrize("name", SHAPED)
def test_the_guard_answers_the_same_without_the_screen(numpy_path, monkeypatch, name):
    cfg = load_config(name)
    g = CollisionGuard.from_config(cfg, SCENE)
    Q = _configurations(g, cfg, 23)
    with_screen = [(g.refused_pair(q), g.violation(q, start)) for q, start
                   in itertools.pairwise(Q)]
    monkeypatch.setattr(ClearScreen, "clear", lambda self, frames, bar: False)
    without = [(g.refused_pair(q), g.violation(q, start)) for q, start in itertools.pairwise(Q)]
    refused = 0
    for (hit, words), (ref_hit, ref_words) in zip(with_screen, without):
        assert words == ref_words
        assert (hit is None) == (ref_hit is None)
        if hit is not None and ref_hit is not None:
            refused += 1
            assert hit[0] == ref_hit[0]
            assert abs(hit[1] - ref_hit[1]) <= 1e-12
    assert refused >= 20


def test_every_kind_of_pair_on_moving_links_is_screened_soundly(numpy_path):
    """Boxes and spheres carried by links and by the base, against boxes, cylinders, spheres,
    capsules and two half spaces (one tilted), on a real chain's frames."""
    cfg = load_config("so101")
    chain = cfg.chain.model
    rot = tuple(map(tuple, rpy_to_matrix(0.3, -0.4, 0.9)))
    n = np.array([0.2, -0.1, 1.0])
    model = geo.CollisionModel([
        geo.Body("foot", (geo.Box((0.0, 0.0, 0.02), (0.08, 0.08, 0.04), rot),), frame=0),
        geo.Body("upper", (geo.Capsule((0, 0, 0), (0.1, 0, 0), 0.02),
                           geo.Box((0.05, 0, 0.03), (0.05, 0.03, 0.02), rot)), frame=2),
        geo.Body("fore", (geo.Sphere((0.05, 0.0, 0.0), 0.03),
                          geo.Capsule((0, 0, 0), (0, 0.1, 0), 0.015),
                          geo.Box((0, 0.05, 0), (0.04, 0.04, 0.04))), frame=3),
        geo.Body("hand", (geo.Capsule((0, 0, -0.02), (0, 0, 0.06), 0.02),), frame=cfg.dof + 1),
        geo.Body("table", (geo.HalfSpace((0, 0, 1), -0.02),)),
        geo.Body("slope", (geo.HalfSpace(tuple(n / np.linalg.norm(n)), -0.15),)),
        geo.Body("post", (geo.Cylinder((0.2, 0.1, 0.0), 0.03, 0.2, rot),)),
        geo.Body("block", (geo.Box((-0.1, 0.15, 0.05), (0.06, 0.06, 0.06), rot),)),
    ], allowed=[("foot", "table"), ("foot", "slope"), ("foot", "post"), ("foot", "block")])
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + np.random.default_rng(4).random((700, len(lo))) * (hi - lo)
    exact = model.distances(chain.frames_batch(Q)).min(axis=1)
    for bar in (0.0, 0.01, 0.05):
        proved = np.array([model.proved_clear(chain, q, bar) for q in Q])
        assert np.all(exact[proved] >= bar), bar
        assert 0.3 * (exact >= bar).sum() <= proved.sum(), (bar, proved.mean())


def test_a_nan_joint_is_never_proved_clear(numpy_path):
    cfg = load_config("so101")
    g = CollisionGuard.from_config(cfg, SCENE)
    q = np.array(cfg.pose("home"), float)
    assert g.model.proved_clear(cfg.chain.model, q, g.clearance)
    q[1] = np.nan
    assert not g.model.proved_clear(cfg.chain.model, q, g.clearance)


@pytest.mark.parametrize("name", SHAPED)
def test_the_internal_frames_are_the_frames_before_align(name):
    chain = load_config(name).chain.model
    q = np.linspace(-0.5, 0.7, chain.dof)
    F, W = chain.frames(q), chain.internal_frames(q).copy()
    assert np.allclose(W[0], np.eye(4))
    assert np.allclose(F[0], chain.base)
    assert np.allclose(F[1:-1], W[1:-1] @ chain.align, atol=1e-12)
    assert np.allclose(F[-1], W[-1], atol=1e-12)
