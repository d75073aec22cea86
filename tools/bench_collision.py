"""Collision checking speed for a shipped arm with its scene (the table, a box, a cylinder):
one configuration (at home, clear; and one within the clearance, refused), one control tick, a
200-sample path, per configuration in a batch, and the jog's tick period with the per-tick guard
on. Prints numbers; it is never a test.

    python3 tools/bench_collision.py [--arm so101] [--repeat 2000] [--jog-seconds 3]

Figures are CPU time per call (the least of 5 batches; the jog's are wall time). Side by side:
the numpy path (the default), the compiled path (numba, the ``[fast]`` extra) and, as the
reference, coal (the independent checker, when installed) on the same pairs, one pair call at a
time from Python. Also printed: one small numpy operation (``a + a`` on 3 floats), so figures
from a loaded machine can be read against an idle one.

The rows: ``violation`` at home (clear) and at the first random configuration within the
clearance (refused, every pair near it measured); "of which the check alone" is
``CollisionModel.distances`` under the clearance on frames made beforehand (the distance array
a refusal needs; a clear tick on the numpy path never makes it: the screen of
``armctl.kinematics.collision_screen`` proves it clear first, and "of which FK" is the share of
the numpy FK it runs on); a tick (goal and start); ``check_path`` on 200 samples; and
``clear_mask`` per configuration of a batch.

Budgets (issue 22): one configuration of a 6-link arm with its scene <= 20 us numpy, <= 5 us
compiled; a 200-sample path <= 3 ms; the jog's tick period p99 within 1.5x at 100 Hz. Not met
on the numpy path: numpy costs ~1 us per call (more on arrays of thousands of numbers), its FK
alone is ~10 calls (~12 us) and the screen 15-25 more (~40 us on so101's 409 pairs; docs/arm.md
has the figures and the load they were taken at).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from armctl.config import load_config
from armctl.config_types import Obstacle
from armctl.kinematics import kernels
from armctl.kinematics.geometry import Box, Cylinder
from armctl.motion.safety import CollisionGuard

ROOT = Path(__file__).resolve().parents[1]


def _per_call(fn, repeat: int) -> float:
    """Least over 5 batches of the mean CPU seconds of ``fn()`` (``repeat`` calls in all): CPU
    time, not wall time, so the time this process waits for a core on a shared machine does not
    count; the least batch is the figure of the code."""
    n = max(1, repeat // 5)
    times = []
    for _ in range(5):
        t0 = time.process_time()
        for _ in range(n):
            fn()
        times.append((time.process_time() - t0) / n)
    return float(min(times))


def _scene() -> list[Obstacle]:
    return [Obstacle("block", Box((0.3, 0.1, 0.03), (0.06, 0.06, 0.06))),
            Obstacle("post", Cylinder((0.25, -0.15, 0.1), 0.02, 0.2))]


def _figures(g: CollisionGuard, cfg, repeat: int) -> dict[str, float | None]:
    """Seconds per call of each figure, on whichever path is on now."""
    q = cfg.pose("home")
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    batch = lo + np.random.default_rng(0).random((5000, len(lo))) * (hi - lo)
    frames = cfg.chain.fk_frames(q)
    way = np.linspace(q, cfg.pose("park") if "park" in cfg.poses else q, 200)
    # the first of the batch with a pair within the clearance (refused): no early answer
    near = np.flatnonzero(~g.clear_mask(batch[:500]))
    q_near = batch[near[0]] if near.size else None
    return {
        "one configuration (FK + check)": _per_call(lambda: g.violation(q), repeat),
        "one configuration near contact": (None if q_near is None else
                                           _per_call(lambda: g.violation(q_near), repeat)),
        "  of which the check alone": _per_call(
            lambda: g.model.distances(frames, g.clearance), repeat),
        "  of which FK": (None if kernels.get("chain_frames") is not None else
                          _per_call(lambda: g.chain.model.internal_frames(q), repeat)),
        "one control tick (goal and start)": _per_call(lambda: g.violation(q, start=q), repeat),
        "a 200-sample path (FK + check)": _per_call(
            lambda: g.check_path(way, "bench"), max(5, repeat // 50)),
        "per configuration, batch of 5000": _per_call(
            lambda: g.clear_mask(batch), 5) / len(batch),
    }


def _coal_per_configuration(g: CollisionGuard, cfg, repeat: int) -> float | None:
    """Seconds for coal to measure every checked pair at home, pair by pair (no FK)."""
    try:
        import coal
    except ImportError:
        return None
    sys.path.insert(0, str(ROOT / "tests" / "kinematics"))
    from coal_shapes import coal_shape

    F = cfg.chain.fk_frames(cfg.pose("home"))
    objs = []
    for p in g.model.pairs:
        pair = []
        for k in (p.i, p.j):
            body = g.model.body_of(k)
            pair.append(coal_shape(g.model.shapes[k], np.eye(4) if body.frame is None
                                   else F[body.frame]))
        objs.append(pair)
    req = coal.DistanceRequest()

    def coal_all() -> None:
        for (ga, Ta), (gb, Tb) in objs:
            coal.distance(ga, Ta, gb, Tb, req, coal.DistanceResult())

    return _per_call(coal_all, max(5, repeat // 20))


def _jog_p99(arm: str, seconds: float, collisions: bool) -> dict:
    """The jog loop at 100 Hz on the real-time simulator, a motion key held (tools/bench_jog),
    with the per-tick collision guard on, or off (the config's shapes left out) to compare."""
    sys.path.insert(0, str(ROOT / "tools"))
    from bench_jog import bench

    if collisions:
        return bench(arm, 100.0, seconds, 0, False)
    import armctl.motion.safety as safety

    real = safety.CollisionGuard.from_config
    safety.CollisionGuard.from_config = classmethod(lambda cls, cfg, obstacles=None: None)
    try:
        return bench(arm, 100.0, seconds, 0, False)
    finally:
        safety.CollisionGuard.from_config = real


def _fmt(seconds: float | None) -> str:
    if seconds is None:
        return f"{'-':>11}"
    return f"{seconds * 1e6:8.1f} us" if seconds < 1e-3 else f"{seconds * 1e3:8.2f} ms"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--arm", default="so101")
    ap.add_argument("--repeat", type=int, default=2000)
    ap.add_argument("--jog-seconds", type=float, default=3.0,
                    help="seconds of the held-key jog (0: skip the jog figure)")
    args = ap.parse_args(argv)
    cfg = load_config(args.arm)
    g = CollisionGuard.from_config(cfg, _scene())
    if g is None:
        raise SystemExit(f"{args.arm} has no collision shapes")
    kinds: dict[str, int] = {}
    for p in g.model.pairs:
        key = "-".join(sorted((g.model.shapes[p.i].kind, g.model.shapes[p.j].kind)))
        kinds[key] = kinds.get(key, 0) + 1
    print(f"{cfg.name}: {cfg.dof} joints, {len(g.model.shapes)} shapes, {len(g.model.pairs)} "
          f"checked pairs ({', '.join(f'{n} {k}' for k, n in sorted(kinds.items()))}); "
          f"scene: table, box, cylinder")
    small = np.zeros(3)
    tiny = _per_call(lambda: small + small, 20000)
    print(f"one small numpy operation (a + a, 3 floats): {_fmt(tiny)}")
    kernels.unload()
    numpy_path = _figures(g, cfg, args.repeat)
    compiled = _figures(g, cfg, args.repeat) if kernels.load() else {}
    kernels.unload()
    coal_t = _coal_per_configuration(g, cfg, args.repeat)
    print(f"{'':36} {'numpy':>11} {'compiled':>11} {'coal (ref)':>11}")
    for key, t in numpy_path.items():
        ref = coal_t if key == "  of which the check alone" else None
        print(f"{key:36} {_fmt(t)} {_fmt(compiled.get(key))} {_fmt(ref)}")
    if coal_t is None:
        print("(coal not installed: no reference; pip install coal)")
    if args.jog_seconds > 0:
        for on in (True, False):
            r = _jog_p99(args.arm, args.jog_seconds, on)
            print(f"jog at 100 Hz, a key held {args.jog_seconds:.0f} s, collision guard "
                  f"{'on ' if on else 'off'}: period p50 {r['p50']:.2f} ms, p99 {r['p99']:.2f} ms"
                  f" = {r['p99'] / 10.0:.2f}x the 10 ms period (budget 1.5x); tick compute p50 "
                  f"{r['busy50']:.2f} ms, p99 {r['busy99']:.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
