"""The shipped arms' collision verdicts and distances agree with an independent checker (coal)
on 10,000 random joint vectors each: the same verdict outside a 1 mm band, distances within
0.1 mm. Every pair closer than 10 mm is compared at every configuration; every pair at all at
the first 100 (the far ones cannot change verdict where the near ones agree)."""

from __future__ import annotations

import numpy as np
import pytest
from coal_shapes import coal_local, coal_posed

from armctl.config import bundled_config_names, load_config
from armctl.motion.safety import CollisionGuard

coal = pytest.importorskip("coal", reason="the independent checker (pip install coal)")

SHAPED = [n for n in bundled_config_names() if load_config(n).collision.links]
N = 10_000
NEAR = 0.01  # m
FULL = 100


@pytest.mark.slow
@pytest.mark.parametrize("name", SHAPED)
def test_verdicts_and_distances_agree_with_coal(name):
    cfg = load_config(name)
    g = CollisionGuard.from_config(cfg)
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + np.random.default_rng(22).random((N, len(lo))) * (hi - lo)
    # every configuration at once, exact under NEAR (the prefilter bounds the rest above it)
    D = g.distances(Q, NEAR)
    D[:FULL] = g.distances(Q[:FULL])
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-10
    model = g.model
    local = [coal_local(s) for s in model.shapes]
    frame_of = [model.body_of(s).frame for s in range(len(model.shapes))]
    frames = cfg.chain.model.frames_batch(Q)
    compared = worst = 0.0
    for k in range(N):
        cols = np.arange(len(model.pairs)) if k < FULL else np.flatnonzero(D[k] < NEAR)
        for p in cols:
            pr = model.pairs[p]
            (ga, Ta), (gb, Tb) = (
                (local[s][0], coal_posed(local[s][1], local[s][2],
                                         None if frame_of[s] is None else frames[k, frame_of[s]]))
                for s in (pr.i, pr.j))
            theirs = coal.distance(ga, Ta, gb, Tb, req, coal.DistanceResult())
            mine = D[k, p]
            if abs(mine) > 1e-3:
                assert (mine < 0) == (theirs < 0), (name, k, model.pair_names(p), mine, theirs)
            if mine > 1e-3:
                worst = max(worst, abs(mine - theirs))
                compared += 1
    assert compared > 1000
    assert worst <= 1e-4, worst
    print(f"{name}: {N} configurations, {compared:.0f} pair distances compared, worst "
          f"{worst * 1e3:.2e} mm")
