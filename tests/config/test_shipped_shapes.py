"""The shipped arms' collision shapes refuse what the issue names (the SO-101's wrist folding into
its upper arm, its gripper hitting the shoulder, the Koch's elbow striking its base plate) and pass
their rest and ordinary working poses; every allowed pair is needed (it does come within the
clearance, where its reason says)."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.config import bundled_config_names, load_config
from armctl.kinematics.geometry import CollisionModel
from armctl.motion.safety import CollisionGuard

SHAPED = [n for n in bundled_config_names() if load_config(n).collision.links]

# (arm, joints (rad), the two links that must be reported within the clearance): found from the
# shapes by a seeded search (the pair named is the closest pair of its configuration; the Koch's
# forearm never is when it reaches the plate, its hand being lower: there it is within 1 mm of
# the closest)
SELF_COLLISIONS = [
    ("so101", [1.11, -0.93, 1.65, 1.62, 0.69], ("upper_arm", "wrist")),  # wrist folded in
    ("so101", [-1.36, -1.49, 1.65, 1.6, -0.04], ("upper_arm", "wrist")),
    ("so101", [0.21, -0.26, 1.38, 1.16, -1.49], ("shoulder", "gripper")),  # gripper at shoulder
    ("so101", [0.71, -0.55, 1.41, 1.17, -1.02], ("shoulder", "gripper")),
    ("panda", [0, 0, 0, -0.0698, 0, 0, 0.7854], ("panda_link5", "panda_hand")),  # its "zero"
    ("koch", [-1.65, 1.65, -1.06, 0.68, 0.62], ("base", "forearm")),  # elbow down on the plate
    ("koch", [1.99, 1.69, -1.08, 0.86, -0.12], ("base", "forearm")),
    ("koch", [-1.98, 1.52, -1.43, 1.48, 0.01], ("base", "wrist")),  # the wrist into the base
    ("koch", [-1.85, 1.67, -1.32, 1.51, -1.19], ("base", "wrist")),
]


def _guard(name):
    return CollisionGuard.from_config(load_config(name))


def _pair_gap(g, q, links) -> float:
    """The least distance (m) between any shape of ``links[0]`` and any of ``links[1]``."""
    d = g.distances(np.asarray(q, float))[0]
    cols = [p for p in range(len(d)) if set(g.model.pair_bodies(p)) == set(links)]
    assert cols, f"{links} is not a checked pair"
    return float(d[cols].min())


@pytest.mark.parametrize("arm, q, links", SELF_COLLISIONS)
def test_the_issues_self_collisions_are_refused(arm, q, links):
    g = _guard(arm)
    assert _pair_gap(g, q, links) < g.clearance
    assert g.violation(np.asarray(q, float)) is not None


def _working_poses(cfg) -> np.ndarray:
    """Ordinary working poses: each named pose with every joint moved 0.2 rad either way
    (clipped into the soft limits)."""
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    out = []
    for name in ("home",):
        q0 = cfg.pose(name)
        for j in range(len(q0)):
            for step in (-0.2, 0.2):
                q = q0.copy()
                q[j] = np.clip(q[j] + step, lo[j], hi[j])
                out.append(q)
    return np.array(out)


@pytest.mark.parametrize("name", SHAPED)
def test_rest_and_working_poses_are_clear(name):
    cfg = load_config(name)
    g = CollisionGuard.from_config(cfg)
    for pose in ("home", "park"):
        assert g.violation(cfg.pose(pose)) is None, (pose, g.nearest(cfg.pose(pose)))
    Q = _working_poses(cfg)
    bad = [(q.round(2).tolist(), g.nearest(q)[0]) for q in Q if g.violation(q) is not None]
    assert not bad, bad


@pytest.mark.parametrize("name", SHAPED)
def test_every_allowed_pair_does_come_within_the_clearance(name):
    """An allowed pair that never comes close is a hole in the check for nothing: each must
    touch somewhere over the joint ranges; one whose reason names a pose, in that pose."""
    cfg = load_config(name)
    g = CollisionGuard.from_config(cfg)
    bodies = {b.name: b for b in g.model.bodies}
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + np.random.default_rng(4).random((1000, len(lo))) * (hi - lo)
    F = cfg.chain.model.frames_batch(np.vstack([Q, *cfg.poses.values()]))
    for pair in cfg.collision.allowed:
        model = CollisionModel([bodies[n] for n in pair.links])
        closest = np.min(model.distances(F), axis=1)
        assert float(closest.min()) < g.clearance, (pair, float(closest.min()))
        for pose in ("park", "home"):
            if f"{pose} pose" in pair.reason or f"({pose})" in pair.reason:
                Fp = cfg.chain.model.frames_batch(cfg.pose(pose)[None])
                assert float(np.min(model.distances(Fp))) < g.clearance, (pair, pose)
