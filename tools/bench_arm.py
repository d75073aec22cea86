"""Arm timing on the simulated bus: control tick, state read, move planning.

    python tools/bench_arm.py [--configs so101 wx250s] [--ticks 500]

Prints, per config: one control tick of ``Arm.stream_goal`` (safety filter + sync write of
goals + sync read of positions through the official SDK), ``Arm.state()`` (positions plus
temperature, voltage, load reads), and the planning time of a joint-space ``move_to`` and
of a 10 cm straight line (IK on every 2 mm sample), on a stepped clock (no waiting);
then the control-loop period of a 2 s real-time move (how steady the 50 Hz loop is).
Times are wall-clock on this machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np

from armctl.arm import Arm
from armctl.clock import SimClock


def _ms(xs: list[float]) -> str:
    xs = sorted(xs)
    p50 = statistics.median(xs) * 1000
    p99 = xs[min(len(xs) - 1, int(0.99 * len(xs)))] * 1000
    return f"p50 {p50:6.2f} ms  p99 {p99:6.2f} ms"


def loop_period(name: str) -> str:
    """Period of the real-time control loop during a 2 s move (sim in real time)."""
    arm = Arm.open(name, port="sim")
    stamps: list[float] = []
    try:
        arm.executor.on_tick = lambda res: stamps.append(time.perf_counter())
        q = np.clip(arm.joints() + 0.4, arm.soft_lower, arm.soft_upper)
        arm.move_joints(q, duration=2.0)
    finally:
        arm.close()
    return "loop period " + _ms(list(np.diff(stamps)))


def bench(name: str, ticks: int) -> None:
    arm = Arm.open(name, port="sim", clock=SimClock())
    try:
        q0 = arm.joints()
        tick_t = []
        for k in range(ticks):
            target = q0 + 0.2 * np.sin(k / 50.0)
            t = time.perf_counter()
            arm.stream_goal(np.clip(target, arm.soft_lower, arm.soft_upper))
            tick_t.append(time.perf_counter() - t)
            arm.clock.sleep(arm.executor.dt)
        state_t = []
        for _ in range(max(20, ticks // 10)):
            t = time.perf_counter()
            arm.state()
            state_t.append(time.perf_counter() - t)
        arm.stop()
        T = np.linalg.solve(arm.chain.base, arm.pose())
        p = T[:3, 3]
        t = time.perf_counter()
        arm.plan_line(arm.chain.base @ _shifted(T, [0.0, 0.0, -0.10]), rotation=arm.dof >= 6)
        line_t = time.perf_counter() - t
        t = time.perf_counter()
        arm.solve(p + np.array([0.0, 0.0, -0.03]) if arm.dof < 6
                  else arm.chain.base @ _shifted(T, [0.0, 0.0, -0.03]))
        ik_t = time.perf_counter() - t
        rate = arm.cfg.safety.control_rate_hz
        print(f"{name:8s} dof {arm.dof}  tick {_ms(tick_t)} (budget {1000 / rate:.0f} ms at "
              f"{rate:.0f} Hz)  state() {_ms(state_t)}  IK end {ik_t * 1000:6.1f} ms  "
              f"10 cm line plan {line_t * 1000:6.1f} ms")
    finally:
        arm.close()
    print(f"{name:8s} real time, 50 Hz: {loop_period(name)} (nominal 20 ms)")


def _shifted(T: np.ndarray, d) -> np.ndarray:
    out = T.copy()
    out[:3, 3] += np.asarray(d, dtype=float)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", nargs="+", default=["so101", "wx250s"])
    ap.add_argument("--ticks", type=int, default=500)
    args = ap.parse_args()
    os.environ.setdefault("ARMCTL_LOCK_DIR", tempfile.mkdtemp(prefix="armctl-bench-"))
    for name in args.configs:
        bench(name, args.ticks)


if __name__ == "__main__":
    main()
