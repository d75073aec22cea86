"""Collision shapes and distances (armctl.kinematics.geometry): exact against brute force and
against an independent checker (coal, the `collision-check` test extra), and the pair list of a
collision model."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.errors import KinematicsError
from armctl.kinematics.geometry import (
    Body,
    Box,
    Capsule,
    CollisionModel,
    Cylinder,
    HalfSpace,
    Sphere,
    segment_segment,
    shape_distance,
)
from armctl.kinematics.spatial import rpy_to_matrix

KINDS = ("sphere", "capsule", "box", "cylinder")


def _random_shape(kind, rng):
    c = tuple(rng.uniform(-0.1, 0.1, 3))
    rot = tuple(map(tuple, rpy_to_matrix(*rng.uniform(-3, 3, 3))))
    if kind == "sphere":
        return Sphere(c, rng.uniform(0.005, 0.04))
    if kind == "capsule":
        return Capsule(c, tuple(np.array(c) + rng.uniform(-0.1, 0.1, 3)), rng.uniform(0.005, 0.04))
    if kind == "box":
        return Box(c, tuple(rng.uniform(0.01, 0.1, 3)), rot)
    return Cylinder(c, rng.uniform(0.01, 0.05), rng.uniform(0.01, 0.1), rot)


def test_segment_distance_is_the_least_over_dense_samples():
    rng = np.random.default_rng(0)
    s = np.linspace(0, 1, 201)
    for k in range(60):
        p0, p1, q0, q1 = rng.uniform(-0.1, 0.1, (4, 3))
        if k % 5 == 0:  # parallel, and a point
            p1 = p0 + (q1 - q0) * rng.uniform(-2, 2)
        if k % 7 == 0:
            q1 = q0
        P = p0 + s[:, None] * (p1 - p0)
        Q = q0 + s[:, None] * (q1 - q0)
        brute = np.min(np.linalg.norm(P[:, None] - Q[None], axis=2))
        d = float(segment_segment(p0, p1, q0, q1))
        assert brute - 5e-3 * np.linalg.norm(p1 - p0 + q1 - q0) - 1e-12 <= d <= brute + 1e-12


def test_capsule_box_and_halfspace_by_hand():
    cap = Capsule((0.0, 0.0, 0.2), (0.0, 0.0, 0.4), 0.01)
    box = Box((0.0, 0.0, 0.0), (0.2, 0.2, 0.2))  # top face at z = 0.1
    assert shape_distance(cap, np.eye(4), box, np.eye(4)) == pytest.approx(0.09)
    table = HalfSpace((0, 0, 1), 0.15)
    assert shape_distance(cap, np.eye(4), table, np.eye(4)) == pytest.approx(0.04)
    assert shape_distance(box, np.eye(4), table, np.eye(4)) == pytest.approx(-0.25)
    deep = Capsule((0.0, 0.0, 0.0), (0.0, 0.0, 0.05), 0.01)  # core 0.1 m inside the box
    assert shape_distance(deep, np.eye(4), box, np.eye(4)) == pytest.approx(-0.11)


@pytest.mark.parametrize("ka, kb", [(a, b) for i, a in enumerate(KINDS) for b in KINDS[i:]
                                    if (a, b) != ("cylinder", "cylinder")])
def test_every_pair_kind_agrees_with_coal(ka, kb):
    coal = pytest.importorskip("coal", reason="the independent checker (pip install coal)")
    from coal_shapes import coal_shape

    rng = np.random.default_rng(hash((ka, kb)) % 2**32)
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-10  # its default (1e-6) leaves cylinders 0.4 um long
    n_apart = 0
    for _ in range(60):
        a, b = _random_shape(ka, rng), _random_shape(kb, rng)
        mine = float(shape_distance(a, np.eye(4), b, np.eye(4)))
        ga, Ta = coal_shape(a)
        gb, Tb = coal_shape(b)
        theirs = coal.distance(ga, Ta, gb, Tb, req, coal.DistanceResult())
        if abs(mine) > 1e-3:  # outside the 1 mm band: the same verdict
            assert (mine < 0) == (theirs < 0), (a, b, mine, theirs)
        if mine > 1e-3:
            n_apart += 1
            assert mine == pytest.approx(theirs, abs=1e-7), (a, b)
    assert n_apart > 15


def _two_link_model(allowed=()):
    return CollisionModel([
        Body("base", (Sphere((0, 0, 0), 0.05),), frame=0),
        Body("upper", (Capsule((0, 0, 0), (0.2, 0, 0), 0.02), Sphere((0.2, 0, 0), 0.03)),
             frame=1),
        Body("table", (HalfSpace((0, 0, 1), -0.05),)),
        Body("post", (Box((0.5, 0, 0), (0.1, 0.1, 0.5)),)),
    ], allowed)


def test_model_checks_pairs_of_different_bodies_not_both_fixed_not_allowed():
    m = _two_link_model()
    names = {m.pair_bodies(p) for p in range(len(m.pairs))}
    assert names == {("base", "upper"), ("upper", "table"), ("upper", "post"),
                     ("base", "table"), ("base", "post")}
    # base on frame 0 is a link too; fixed-fixed would be table-post only
    allowed = _two_link_model([("base", "upper")])
    assert ("base", "upper") not in {allowed.pair_bodies(p) for p in range(len(allowed.pairs))}
    assert m.labels[1] == "upper capsule 1" and m.labels[0] == "base sphere"


def test_model_refuses_unknown_allowed_bodies_and_bad_sizes():
    with pytest.raises(KinematicsError, match=r"unknown bodies.*'elbow'"):
        _two_link_model([("base", "elbow")])
    with pytest.raises(KinematicsError, match=r"radius must be > 0"):
        CollisionModel([Body("a", (Sphere((0, 0, 0), -0.01),), frame=0)])
    with pytest.raises(KinematicsError, match="finite"):
        CollisionModel([Body("a", (Capsule((0, 0, float("nan")), (0, 0, 0), 0.01),), frame=0)])
    with pytest.raises(KinematicsError, match="not a cylinder"):
        CollisionModel([Body("a", (Cylinder((0, 0, 0), 0.01, 0.1),), frame=0)])


def test_model_distances_for_a_batch_equal_one_at_a_time():
    m = _two_link_model()
    rng = np.random.default_rng(3)
    frames = np.tile(np.eye(4), (20, 2, 1, 1))
    for k in range(20):
        frames[k, 1, :3, :3] = rpy_to_matrix(*rng.uniform(-3, 3, 3))
        frames[k, 1, :3, 3] = rng.uniform(-0.3, 0.3, 3)
    batch = m.distances(frames)
    assert batch.shape == (20, len(m.pairs))
    for k in range(20):
        assert np.allclose(m.distances(frames[k]), batch[k])
        for p, pr in enumerate(m.pairs):
            fi = m.body_of(pr.i).frame
            fj = m.body_of(pr.j).frame
            Ti = frames[k, fi] if fi is not None else np.eye(4)
            Tj = frames[k, fj] if fj is not None else np.eye(4)
            want = shape_distance(m.shapes[pr.i], Ti, m.shapes[pr.j], Tj)
            assert batch[k, p] == pytest.approx(float(want), abs=1e-12)


def _so101_scene_guard():
    from armctl.config import load_config
    from armctl.config_types import Obstacle
    from armctl.motion.safety import CollisionGuard

    cfg = load_config("so101")
    scene = [Obstacle("block", Box((0.2, 0.05, 0.05), (0.08, 0.08, 0.08))),
             Obstacle("post", Cylinder((0.15, -0.12, 0.1), 0.03, 0.2))]
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + np.random.default_rng(5).random((200, len(lo))) * (hi - lo)
    return CollisionGuard.from_config(cfg, scene), Q


@pytest.mark.parametrize("below", [0.0, 0.001, 0.02])
def test_the_prefilter_measures_exactly_under_the_bar_and_bounds_the_rest(below):
    g, Q = _so101_scene_guard()
    exact = g.distances(Q)
    fast = g.distances(Q, below)
    near = exact < below
    assert near.any() and (~near).any()
    # under the bar: the exact numbers; above it: a bound no larger than the distance, and no
    # smaller than the bar (so every verdict against a clearance up to the bar is the same)
    assert np.max(np.abs(fast[near] - exact[near])) <= 1e-15  # the same, to rounding
    assert np.all(fast[~near] >= below) and np.all(fast[~near] <= exact[~near] + 1e-12)
    assert np.array_equal(fast < below, near)


@pytest.mark.parametrize("samples", [203, 40, 12])
def test_a_path_is_measured_exactly_under_the_bar_and_bounded_over_it(samples):
    # smooth paths through near contact (most windows bounded from their first sample; 203 is
    # no whole number of windows) and faster ones (12 samples a segment: every sample)
    g, Q = _so101_scene_guard()
    way = np.concatenate([np.linspace(Q[a], Q[a + 1], samples) for a in range(0, 8, 2)])
    exact = g.distances(way)
    for below in (0.0, 0.001, 0.02):
        fast = g.distances(way, below)
        near = exact < below
        assert near.any() and (~near).any()
        assert np.max(np.abs(fast[near] - exact[near])) <= 1e-12
        assert np.all(fast[~near] >= below) and np.all(fast[~near] <= exact[~near] + 1e-12)
        assert np.array_equal(fast < below, near)


def test_the_refused_pair_is_the_first_nearest_under_the_clearance():
    g, Q = _so101_scene_guard()
    D = g.distances(Q, g.clearance)
    refused = 0
    for q, d in zip(Q, D):
        bad = np.flatnonzero(d < g.clearance)
        want = None if not bad.size else (int(bad[np.argmin(d[bad])]), float(d[bad].min()))
        assert g.refused_pair(q) == want
        refused += want is not None
    assert 0 < refused < len(Q)


def test_the_nearest_pairs_are_the_least_exact_distances():
    g, Q = _so101_scene_guard()
    exact = g.distances(Q[:30])
    for q, d in zip(Q[:30], exact):
        got = g.nearest(q, 3)
        want = np.sort(d)[:3]
        assert [v for _, _, v in got] == pytest.approx(list(want), abs=1e-15)


def test_a_box_on_a_link_against_the_table_for_a_batch():
    # every pair measured (no bar) for several configurations: the box's corners per config
    m = CollisionModel([Body("link", (Box((0, 0, 0), (0.1, 0.2, 0.3)),), frame=0),
                        Body("table", (HalfSpace((0, 0, 1), -0.2),))])
    frames = np.tile(np.eye(4), (3, 1, 1, 1))
    frames[:, 0, 2, 3] = [0.0, 0.1, -0.1]
    want = [0.05, 0.15, -0.05]  # the box's bottom 0.15 m under its centre
    assert m.distances(frames)[:, 0] == pytest.approx(want, abs=1e-12)
    assert m.distances(frames, 0.2)[:, 0] == pytest.approx(want, abs=1e-12)
