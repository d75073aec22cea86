#!/usr/bin/env python3
"""Microseconds per forward kinematics and FK + Jacobian call from Python, armctl beside
Pinocchio, on the same URDF arms.

Every bundled config is written to URDF (``chain.to_urdf()``); armctl reads that URDF back
(``Chain.from_urdf``) and Pinocchio (PyPI ``pin``, the ``[bench]`` extra) builds its model from
the same text, so both compute the same arm (checked: they agree to 1e-12). Each number is the
median over batches of calls on random joint vectors inside the limits, in one process, one
call at a time. armctl runs its compiled kernels (loaded first; a numpy column shows the path
without numba). The ratio columns divide armctl's time by Pinocchio's:

* fk: ``chain.fk(q)`` (a new 4x4 array) against ``pin.framesForwardKinematics`` (the pose
  left in Pinocchio's data) and against that plus reading the 4x4 out (``.homogeneous``),
  the same output armctl returns; ``chain.fk_into(q, out)`` writes a buffer of the caller's.
* fk + Jacobian: ``chain.fk_jacobian(q)`` (pose and the world-aligned TCP Jacobian,
  new arrays) against ``pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)``.

Goals (issue 12): fk ≤ 2x and fk + Jacobian ≤ 3x Pinocchio.

    python3 tools/bench_kinematics.py            # 20000 calls per number
    python3 tools/bench_kinematics.py -n 2000    # quicker
    python3 tools/bench_kinematics.py --json     # machine-readable
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

from armctl.config import bundled_config_names, load_config
from armctl.kinematics import kernels
from armctl.kinematics.chain import Chain
from armctl.kinematics.urdf import chain_from_urdf_string


def _time_calls(fn, qs: np.ndarray, batch: int) -> float:
    """Median µs per call, measured over ``batch`` calls at a time (timer overhead amortised)."""
    out = []
    perf = time.perf_counter
    for start in range(0, len(qs), batch):
        chunk = qs[start:start + batch]
        t0 = perf()
        for q in chunk:
            fn(q)
        out.append((perf() - t0) / len(chunk) * 1e6)
    return float(np.median(out))


def _pinocchio(urdf: str, joints: tuple[str, ...]):
    """(fk, fk → 4x4, fk + Jacobian) callables of Pinocchio on this URDF, or None. Moving joints
    off the chain (a gripper branch) are locked at 0, as armctl's q leaves them out."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    model = pin.buildModelFromXML(urdf)
    lock = [i for i, nm in enumerate(model.names) if i > 0 and nm not in joints]
    if lock:
        model = pin.buildReducedModel(model, lock, pin.neutral(model))
    data = model.createData()
    fid = model.getFrameId("tool")
    world = pin.LOCAL_WORLD_ALIGNED

    def fk(q):
        pin.framesForwardKinematics(model, data, q)

    def fk_matrix(q):
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid].homogeneous

    def fk_jacobian(q):
        return pin.computeFrameJacobian(model, data, q, fid, world)

    return fk, fk_matrix, fk_jacobian


def bench(name: str, calls: int, batch: int) -> dict:
    urdf = load_config(name).chain.to_urdf()
    chain: Chain = chain_from_urdf_string(urdf, tip_link="tool")
    rng = np.random.default_rng(0)
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    qs = lo + (hi - lo) * rng.random((calls, chain.dof))
    out = np.empty((4, 4))
    row: dict = {"config": name, "dof": chain.dof}
    cases = {"fk": chain.fk, "fk_into": lambda q: chain.fk_into(q, out),
             "fk_jacobian": chain.fk_jacobian}
    for q in qs[:200]:  # warm-up
        chain.fk_jacobian(q)
    for label, fn in cases.items():
        row[label] = _time_calls(fn, qs, batch)
    saved = dict(kernels.KERNELS)
    kernels.KERNELS.clear()  # the numpy path, for reference
    try:
        row["fk_numpy"] = _time_calls(chain.fk, qs, batch)
        row["fk_jacobian_numpy"] = _time_calls(chain.fk_jacobian, qs, batch)
    finally:
        kernels.KERNELS.update(saved)
    pin = _pinocchio(urdf, chain.joint_names)
    if pin is not None:
        pfk, pfk_matrix, pjac = pin
        q = qs[0]
        T, J = chain.fk_jacobian(q)
        row["agree"] = float(max(np.abs(pfk_matrix(q) - T).max(), np.abs(pjac(q) - J).max()))
        row["pin_fk"] = _time_calls(pfk, qs, batch)
        row["pin_fk_matrix"] = _time_calls(pfk_matrix, qs, batch)
        row["pin_fk_jacobian"] = _time_calls(pjac, qs, batch)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", "--calls", type=int, default=20000, help="timed calls per number")
    ap.add_argument("--batch", type=int, default=100, help="calls per timing sample")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("configs", nargs="*", help="config names (default: every bundled config)")
    args = ap.parse_args(argv)
    compiled = kernels.load(progress=lambda line: print(f"# {line}", file=sys.stderr))
    names = args.configs or bundled_config_names()
    rows = [bench(n, args.calls, args.batch) for n in names]
    if args.json:
        print(json.dumps({"python": sys.version.split()[0], "numpy": np.__version__,
                          "compiled": compiled, "machine": platform.machine(),
                          "results": rows}, indent=1))
        return 0
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, {platform.machine()}, "
          f"load average {os.getloadavg()[0]:.1f}; compiled kernels "
          f"{'on' if compiled else 'OFF (numba not installed)'}; median µs per call over "
          f"{args.calls} calls")
    if "pin_fk" not in rows[0]:
        print("(Pinocchio not installed: pip install 'armctl-servos[bench]' for its columns)")
    head = (f"{'config':<8} {'dof':>3} | {'fk':>5} {'fk_into':>7} {'numpy':>6} | "
            f"{'pin fk':>6} {'pin 4x4':>7} | {'fk÷pin':>6} {'into÷pin':>8} {'fk÷pin4x4':>9} | "
            f"{'fk+J':>5} {'numpy':>6} {'pin':>5} {'÷pin':>5}")
    print(head)
    for r in rows:
        p = r.get("pin_fk")
        line = (f"{r['config']:<8} {r['dof']:>3} | {r['fk']:5.2f} {r['fk_into']:7.2f} "
                f"{r['fk_numpy']:6.2f} | ")
        if p is None:
            line += f"{'-':>6} {'-':>7} | {'-':>6} {'-':>8} {'-':>9} | "
            line += f"{r['fk_jacobian']:5.2f} {r['fk_jacobian_numpy']:6.2f} {'-':>5} {'-':>5}"
        else:
            line += (f"{p:6.2f} {r['pin_fk_matrix']:7.2f} | {r['fk'] / p:6.2f} "
                     f"{r['fk_into'] / p:8.2f} {r['fk'] / r['pin_fk_matrix']:9.2f} | "
                     f"{r['fk_jacobian']:5.2f} {r['fk_jacobian_numpy']:6.2f} "
                     f"{r['pin_fk_jacobian']:5.2f} {r['fk_jacobian'] / r['pin_fk_jacobian']:5.2f}")
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
