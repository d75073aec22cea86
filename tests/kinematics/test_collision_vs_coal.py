"""The shipped arms' collision verdicts and distances agree with an independent checker (coal)
on 10,000 random joint vectors each: the same verdict outside a 1 mm band, distances within
0.1 mm. At every configuration the pair that decides its verdict (the closest) is compared, and
every pair at the first 20; the distances are computed for all 10,000 at once (batched), coal's
geometries are built once per shape, so an arm costs about a second."""

from __future__ import annotations

import numpy as np
import pytest
from coal_shapes import coal_shape

from armctl.config import bundled_config_names, load_config
from armctl.motion.safety import CollisionGuard

coal = pytest.importorskip("coal", reason="the independent checker (pip install coal)")

SHAPED = [n for n in bundled_config_names() if load_config(n).collision.links]
N = 10_000
FULL = 20
BAND = 1e-3  # m: verdicts inside it may differ (rounding at the clearance)


@pytest.mark.slow
@pytest.mark.parametrize("name", SHAPED)
def test_verdicts_and_distances_agree_with_coal(name):
    cfg = load_config(name)
    g = CollisionGuard.from_config(cfg)
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    Q = lo + np.random.default_rng(22).random((N, len(lo))) * (hi - lo)
    D = g.distances(Q)
    frames = cfg.chain.model.frames_batch(Q)
    model = g.model
    local = [coal_shape(s) for s in model.shapes]  # (geometry, shape's own transform)
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-10

    def theirs(k: int, p: int) -> float:
        pr = model.pairs[p]
        posed = []
        for s in (pr.i, pr.j):
            geom, T0 = local[s]
            frame = model.body_of(s).frame
            if frame is None:
                posed.append((geom, T0))
            else:
                F = frames[k, frame]
                posed.append((geom, coal.Transform3s(F[:3, :3], F[:3, 3]) * T0))
        (ga, Ta), (gb, Tb) = posed
        return coal.distance(ga, Ta, gb, Tb, req, coal.DistanceResult())

    worst, compared = 0.0, 0
    deciding = np.argmin(D, axis=1)
    for k in range(N):
        cols = range(len(model.pairs)) if k < FULL else (int(deciding[k]),)
        for p in cols:
            mine, ref = float(D[k, p]), theirs(k, int(p))
            if abs(mine - g.clearance) > BAND:
                assert (mine < g.clearance) == (ref < g.clearance), (
                    name, k, model.pair_names(int(p)), mine, ref)
            if mine > BAND:  # apart: the distance itself (inside, coal gives no depth)
                worst = max(worst, abs(mine - ref))
                compared += 1
    assert compared > 1000
    assert worst <= 1e-4, worst
    print(f"{name}: {N} configurations, {compared} pair distances compared, worst "
          f"{worst * 1e3:.2e} mm")
