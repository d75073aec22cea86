"""Collision checking speed: one configuration, a 200-sample path, and per configuration in a
batch, for a shipped arm with its scene (the table, a box, a cylinder). Prints numbers; it is
never a test.

    python tools/bench_collision.py [--arm so101] [--repeat 200]

Reference side by side: coal (the independent checker, when installed) on the same pairs, one
pair call at a time from Python, as a planner without a vectorised model would call it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from armctl.config import load_config
from armctl.config_types import Obstacle
from armctl.kinematics.geometry import Box, Cylinder
from armctl.motion.safety import CollisionGuard


def _per_call(fn, repeat: int) -> float:
    """Median seconds of ``fn()`` over ``repeat`` calls, in 5 batches."""
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(max(1, repeat // 5)):
            fn()
        times.append((time.perf_counter() - t0) / max(1, repeat // 5))
    return float(np.median(times))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--arm", default="so101")
    ap.add_argument("--repeat", type=int, default=200)
    args = ap.parse_args(argv)
    cfg = load_config(args.arm)
    scene = [Obstacle("block", Box((0.3, 0.1, 0.03), (0.06, 0.06, 0.06))),
             Obstacle("post", Cylinder((0.25, -0.15, 0.1), 0.02, 0.2))]
    g = CollisionGuard.from_config(cfg, scene)
    if g is None:
        raise SystemExit(f"{args.arm} has no collision shapes")
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    rng = np.random.default_rng(0)
    q = cfg.pose("home")
    batch = lo + rng.random((5000, len(lo))) * (hi - lo)
    kinds = {}
    for p in g.model.pairs:
        key = "-".join(sorted((g.model.shapes[p.i].kind, g.model.shapes[p.j].kind)))
        kinds[key] = kinds.get(key, 0) + 1
    print(f"{cfg.name}: {cfg.dof} joints, {len(g.model.shapes)} shapes, {len(g.model.pairs)} "
          f"checked pairs ({', '.join(f'{n} {k}' for k, n in sorted(kinds.items()))})")
    one = _per_call(lambda: g.distances(q), args.repeat)
    frames = cfg.chain.model.frames_batch(q[None])
    geo = _per_call(lambda: g.model.distances(frames), args.repeat)
    print(f"  one configuration (FK + distances):  {one * 1e6:8.1f} us  (distances alone "
          f"{geo * 1e6:.1f} us)")
    tick = _per_call(lambda: g.violation(q, start=q), args.repeat)
    print(f"  one control tick (goal and start):   {tick * 1e6:8.1f} us")
    way = np.linspace(q, cfg.pose("park") if "park" in cfg.poses else q, 200)
    pth = _per_call(lambda: g.check_path(way, "bench"), max(5, args.repeat // 20))
    print(f"  a 200-sample path:                   {pth * 1e3:8.2f} ms")
    big = _per_call(lambda: g.distances(batch), 5)
    print(f"  per configuration in a batch of {len(batch)}: {big / len(batch) * 1e6:8.2f} us")
    try:
        import coal
    except ImportError:
        print("  (coal not installed: no reference)")
        return 0
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "kinematics"))
    from coal_shapes import coal_shape

    F = cfg.chain.fk_frames(q)
    objs = []
    for p in g.model.pairs:
        pair = []
        for k in (p.i, p.j):
            body = g.model.body_of(k)
            T = np.eye(4) if body.frame is None else F[body.frame]
            pair.append(coal_shape(g.model.shapes[k], T))
        objs.append(pair)
    req = coal.DistanceRequest()

    def coal_all():
        for (ga, Ta), (gb, Tb) in objs:
            coal.distance(ga, Ta, gb, Tb, req, coal.DistanceResult())

    ref = _per_call(coal_all, max(5, args.repeat // 10))
    print(f"  reference, coal pair by pair from Python (no FK): {ref * 1e6:8.1f} us per "
          "configuration")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
