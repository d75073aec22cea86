#!/usr/bin/env python3
"""Benchmark armctl's IK on every shipped arm, and the same targets through ikpy and RTB.

For each arm and task: N reachable targets (forward kinematics of joint vectors drawn uniformly
inside the limits, fixed seed), each solved from one fixed start (the middle of the limits)
with the solver's restarts allowed. Every answer is checked here, with the chain's own fk:
position error <= 1e-4 m, orientation error <= 1e-3 rad (pose), every joint inside its limits.
A solver's own success flag is recorded only to count *false successes* (flag True, check fails).

Peers (the optional ``[bench]`` extra: ``pip install 'armctl-servos[bench]'``), in the same run:
  * ``rtb.ik_LM``: Robotics Toolbox's compiled Levenberg–Marquardt on an ETS built from the
    same chain, ``slimit=100`` searches, joint limits on, ``tol=1e-10`` (RTB's tol is on
    ½eᵀe), mask [1,1,1,0,0,0] for position targets;
  * ``ikpy``: scipy least squares with bounds (slow: run on the first ``--n-slow`` targets).

    python tools/bench_ik.py                 # 10,000 targets per arm (a few minutes)
    python tools/bench_ik.py --n 1000 --arms so101 panda --methods auto lm

Prints one table: arm, task, solver, success %, median / p95 µs per solve, median iterations,
limit violations, false successes, and the median-time ratio to rtb.ik_LM on the same targets.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import dataclass, field

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from armctl.config import load_config
from armctl.kinematics.ik import IKTarget, pitch_of, solve_ik
from armctl.kinematics.ik.solve import solver_for

ARMS = ("so101", "koch", "px100", "omx", "wx250s", "puma560", "ur5", "panda")
DESKTOP = ("so101", "koch", "px100", "omx")
TOL_P, TOL_O = 1e-4, 1e-3
SLOW = ("pinv", "jt", "ccd", "lm-numpy")  # numpy-iterated methods: run on --n-slow targets


@dataclass
class Row:
    arm: str
    task: str
    solver: str
    n: int = 0
    ok: int = 0
    viol: int = 0
    false_ok: int = 0
    times: list[float] = field(default_factory=list)
    iters: list[int] = field(default_factory=list)

    def add(self, ok: bool, inside: bool, claimed: bool, dt: float, it: int) -> None:
        self.n += 1
        self.ok += ok
        self.viol += not inside
        self.false_ok += claimed and not ok
        self.times.append(dt)
        self.iters.append(it)


def tasks_for(arm: str, dof: int) -> tuple[str, ...]:
    if arm in DESKTOP:
        return ("position", "position+pitch", "pose")
    return ("pose",) if dof >= 6 else ("position",)


def make_targets(chain, task: str, qs: np.ndarray) -> list:
    model = solver_for(chain).model
    out = []
    for q in qs:
        T = chain.fk(q)
        if task == "pose":
            out.append(T)
        elif task == "position":
            out.append(T[:3, 3].copy())
        else:
            out.append(IKTarget(T[:3, 3].copy(),
                                pitch=pitch_of(T, model.approach, model.up, model.points0[0])))
    return out


def check(chain, task: str, target, q: np.ndarray) -> tuple[bool, bool]:
    """(meets the tolerances, inside the limits) by the chain's own fk."""
    q = np.asarray(q, float)
    inside = bool(np.all(q >= chain.limits[:, 0] - 1e-6) and np.all(q <= chain.limits[:, 1] + 1e-6))
    T = chain.fk(q)
    if task == "pose":
        pe = np.linalg.norm(T[:3, 3] - target[:3, 3])
        Rd = target[:3, :3] @ T[:3, :3].T
        oe = math.acos(max(-1.0, min(1.0, (np.trace(Rd) - 1.0) / 2.0)))
    elif task == "position":
        pe, oe = np.linalg.norm(T[:3, 3] - target), 0.0
    else:
        model = solver_for(chain).model
        pe = np.linalg.norm(T[:3, 3] - target.position)
        oe = abs(math.remainder(pitch_of(T, model.approach, model.up, model.points0[0])
                                - target.pitch, 2 * math.pi))
    return bool(pe <= TOL_P and oe <= TOL_O and inside), inside


def run_armctl(chain, arm, task, targets, method, seed) -> Row:
    import armctl.kinematics.ik.solve as ik_solve

    row = Row(arm, task, f"armctl.{method}")
    # "<method>-numpy": the same method with the numba kernels switched off
    ik_solve.USE_FAST = not method.endswith("-numpy")
    method = method.removesuffix("-numpy")
    solve_ik(chain, targets[0], seed=seed, method=method)  # warm-up (builds the solver)
    for tgt in targets:
        t0 = time.perf_counter()
        res = solve_ik(chain, tgt, seed=seed, method=method)
        dt = time.perf_counter() - t0
        ok, inside = check(chain, task, tgt, res.q)
        row.add(ok, inside, res.success, dt, res.iterations)
    return row


# ------------------------------------------------------------------------------ peers
def rtb_robot(chain):
    """An RTB ETS with exactly the chain's geometry (constant transforms + Rz joints)."""
    import roboticstoolbox as rtb

    model = solver_for(chain).model
    ets = []
    for i in range(model.dof):
        ets.append(rtb.ET.SE3(model.F[i]))
        lo, hi = model.limits[i]
        ets.append(rtb.ET.tz(qlim=[lo, hi]) if model.prismatic[i] else rtb.ET.Rz(qlim=[lo, hi]))
    ets.append(rtb.ET.SE3(model.F[-1]))
    return rtb.ETS(ets)


def run_rtb(chain, arm, task, targets, seed) -> Row | None:
    if task == "position+pitch":
        return None  # no such task in RTB
    ets = rtb_robot(chain)
    assert np.allclose(ets.eval(seed), chain.fk(seed), atol=1e-9)
    mask = None if task == "pose" else np.array([1, 1, 1, 0, 0, 0], float)
    row = Row(arm, task, "rtb.ik_LM")
    poses = [t if task == "pose" else _translation(t) for t in targets]
    ets.ik_LM(poses[0], q0=seed, slimit=100, tol=1e-10, mask=mask, joint_limits=True)
    for tgt, T in zip(targets, poses):
        t0 = time.perf_counter()
        sol = ets.ik_LM(T, q0=seed, slimit=100, tol=1e-10, mask=mask, joint_limits=True)
        dt = time.perf_counter() - t0
        ok, inside = check(chain, task, tgt, sol.q)
        row.add(ok, inside, bool(sol.success), dt, int(sol.iterations))
    return row


def _translation(p):
    T = np.eye(4)
    T[:3, 3] = p
    return T


def ikpy_chain(chain):
    import ikpy.chain
    import ikpy.link

    from armctl.kinematics.spatial import matrix_to_rpy

    model = solver_for(chain).model
    links = [ikpy.link.OriginLink()]
    for i in range(model.dof):
        F = model.F[i]
        links.append(ikpy.link.URDFLink(
            name=f"j{i}", origin_translation=F[:3, 3], origin_orientation=matrix_to_rpy(F[:3, :3]),
            rotation=np.array([0.0, 0.0, 1.0]), bounds=tuple(model.limits[i])))
    F = model.F[-1]
    links.append(ikpy.link.URDFLink(name="tcp", origin_translation=F[:3, 3],
                                    origin_orientation=matrix_to_rpy(F[:3, :3]),
                                    joint_type="fixed"))
    mask = [False] + [True] * model.dof + [False]
    return ikpy.chain.Chain(links, active_links_mask=mask)


def run_ikpy(chain, arm, task, targets, seed) -> Row | None:
    if task == "position+pitch":
        return None
    import warnings

    c = ikpy_chain(chain)
    n = chain.dof
    full_seed = np.concatenate([[0.0], seed, [0.0]])
    assert np.allclose(c.forward_kinematics(full_seed), chain.fk(seed), atol=1e-9)
    row = Row(arm, task, "ikpy")
    for tgt in targets:
        kw = ({"target_orientation": tgt[:3, :3], "orientation_mode": "all"} if task == "pose"
              else {})
        p = tgt[:3, 3] if task == "pose" else tgt
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            q = c.inverse_kinematics(p, initial_position=full_seed, **kw)
        dt = time.perf_counter() - t0
        ok, inside = check(chain, task, tgt, q[1:n + 1])
        row.add(ok, inside, False, dt, 0)
    return row


# ------------------------------------------------------------------------------ output
def print_table(rows: list[Row]) -> None:
    ref = {(r.arm, r.task): np.median(r.times) for r in rows if r.solver == "rtb.ik_LM"}
    head = (f"{'arm':<8} {'task':<15} {'solver':<16} {'n':>6} {'success %':>9} {'median µs':>10} "
            f"{'p95 µs':>9} {'med it':>6} {'viol':>4} {'false':>5} {'× rtb':>6}")
    print(head)
    print("-" * len(head))
    for r in rows:
        med = np.median(r.times) * 1e6
        p95 = np.percentile(r.times, 95) * 1e6
        ratio = ref.get((r.arm, r.task))
        rs = f"{med / (ratio * 1e6):6.2f}" if ratio else "     -"
        print(f"{r.arm:<8} {r.task:<15} {r.solver:<16} {r.n:>6} {100 * r.ok / r.n:>9.2f} "
              f"{med:>10.1f} {p95:>9.1f} {np.median(r.iters):>6.0f} {r.viol:>4} {r.false_ok:>5} "
              f"{rs}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=10_000, help="targets per arm and task")
    ap.add_argument("--n-slow", type=int, default=500,
                    help="targets for the slow solvers (pinv, jt, ccd, lm-numpy, ikpy)")
    ap.add_argument("--arms", nargs="+", default=list(ARMS), choices=ARMS)
    ap.add_argument("--tasks", nargs="+", default=None,
                    help="override the per-arm task list (pose, position, position+pitch)")
    ap.add_argument("--methods", nargs="+", default=["auto"],
                    choices=["auto", "auto-numpy", "analytic", "lm", "lm-numpy", "pinv", "jt",
                             "ccd"],
                    help="armctl methods; *-numpy: without the numba kernels")
    ap.add_argument("--no-peers", action="store_true", help="skip ikpy and RTB")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if any(not m.endswith("-numpy") for m in args.methods):
        from armctl.kinematics import kernels  # compiled rows: load the kernels first

        kernels.load(progress=lambda line: print(f"# {line}", file=sys.stderr, flush=True))

    have_rtb = have_ikpy = False
    if not args.no_peers:
        try:
            import roboticstoolbox  # noqa: F401

            have_rtb = True
        except ImportError:
            print("# roboticstoolbox-python not installed: no rtb.ik_LM column", file=sys.stderr)
        try:
            import ikpy  # noqa: F401

            have_ikpy = True
        except ImportError:
            print("# ikpy not installed: no ikpy column", file=sys.stderr)

    rows: list[Row] = []
    for arm in args.arms:
        chain = load_config(arm).chain
        rng = np.random.default_rng(args.seed)
        qs = rng.uniform(chain.limits[:, 0], chain.limits[:, 1], size=(args.n, chain.dof))
        seed = solver_for(chain).model.mid()
        for task in args.tasks or tasks_for(arm, chain.dof):
            targets = make_targets(chain, task, qs)
            for method in args.methods:
                if method.startswith("analytic") and \
                        task not in solver_for(chain).analytic_tasks():
                    continue
                n = args.n_slow if method in SLOW else args.n
                rows.append(run_armctl(chain, arm, task, targets[:n], method, seed))
                print(f"# {arm} {task} {method} done", file=sys.stderr, flush=True)
            if have_rtb:
                r = run_rtb(chain, arm, task, targets, seed)
                if r:
                    rows.append(r)
            if have_ikpy:
                r = run_ikpy(chain, arm, task, targets[: args.n_slow], seed)
                if r:
                    rows.append(r)
    from armctl.kinematics.ik import fast

    print(f"# {args.n} reachable targets per arm/task ({args.n_slow} for {', '.join(SLOW)}, "
          f"ikpy; seed {args.seed}), start = mid-limits, restarts allowed; success = fk within "
          f"{TOL_P} m / {TOL_O} rad and inside the limits")
    print(f"# numba LM kernel: {'on' if fast.AVAILABLE else 'off (not installed)'}; "
          f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print_table(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
