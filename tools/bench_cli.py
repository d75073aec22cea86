#!/usr/bin/env python3
"""Wall time of one-shot armctl commands and of the jog's first frame, cold and warm, with and
without the compiled (numba) kernels.

Each command runs as a user runs it: a fresh ``python -m armctl ...`` process on the
simulator. *cold* is a first use: empty bytecode and numba caches (fresh
``PYTHONPYCACHEPREFIX`` and ``NUMBA_CACHE_DIR``); *warm* is the next run with both filled.
*numba* is the default install with ``[fast]`` (``ARMCTL_IK_NUMBA`` unset); *numpy* is
``ARMCTL_IK_NUMBA=0``. The last column is the warm time over warm ``armctl fk`` (goal: 1.5x).
The jog row is the time until its first frame with a pose shows in a terminal (tmux), the
compile row ``python -m armctl.kinematics.kernels`` (compiling ahead, one progress line per
kernel). A cold run over 2 s must print a progress line: the ``lines`` column counts the
stderr lines a command printed; the last column says whether the command imported numba at
all (``-X importtime``): a one-shot command must not.

    python3 tools/bench_cli.py              # median of 3 runs per cell
    python3 tools/bench_cli.py --runs 5 --no-jog
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMMANDS: list[tuple[str, list[str]]] = [
    ("--help", ["--help"]),
    ("info", ["info", "so101"]),
    ("fk", ["fk", "so101", "--joints", "0", "-45", "45", "30", "0", "--deg"]),
    ("ik", ["ik", "so101", "--position", "0.2", "0", "0.1", "--pitch", "60", "--deg"]),
    ("ik ur5", ["ik", "ur5", "--position", "0.3", "0.1", "0.3"]),
    ("ik panda (lm)", ["ik", "panda", "--position", "0.4", "0.1", "0.5"]),
    ("move --sim-speed max", ["move", "so101", "--xyz", "200mm", "0mm", "100mm", "--pitch",
                              "80deg", "--sim-speed", "max"]),
]


def _env(mode: str, caches: Path) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONPYCACHEPREFIX=str(caches / "pyc"),
               NUMBA_CACHE_DIR=str(caches / "numba"))
    env.pop("ARMCTL_IK_NUMBA", None)
    if mode == "numpy":
        env["ARMCTL_IK_NUMBA"] = "0"
    return env


def _run(argv: list[str], env: dict[str, str]) -> tuple[float, int, int]:
    """(seconds, exit code, stderr lines) of one process."""
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, *argv], env=env, capture_output=True, text=True,
                       stdin=subprocess.DEVNULL, timeout=600)
    return time.perf_counter() - t0, r.returncode, len(r.stderr.splitlines())


def _imports_numba(argv: list[str], env: dict[str, str]) -> bool:
    """Did the command import numba at all (``-X importtime`` lists every import)?"""
    r = subprocess.run([sys.executable, "-X", "importtime", *argv], env=env, capture_output=True,
                       text=True, stdin=subprocess.DEVNULL, timeout=600)
    return any(line.rstrip().endswith(" numba") for line in r.stderr.splitlines())


def _jog_first_frame(env: dict[str, str]) -> tuple[float, int, int]:
    """Seconds from starting ``armctl jog so101`` in tmux until a pose line is on screen."""
    name = f"armctl-bench-{uuid.uuid4().hex[:8]}"
    cmd = " ".join([f"{k}={v}" for k, v in env.items() if k in (
        "PYTHONPATH", "PYTHONPYCACHEPREFIX", "NUMBA_CACHE_DIR", "ARMCTL_IK_NUMBA")]
        + [sys.executable, "-m", "armctl", "jog", "so101"])
    tmux = ["tmux", "-L", name]  # a server of its own: no race with any other tmux session
    t0 = time.perf_counter()
    if subprocess.run([*tmux, "new-session", "-d", "-s", name, "-x", "120", "-y", "40", cmd],
                      capture_output=True).returncode != 0:
        return time.perf_counter() - t0, 1, 0
    try:
        while time.perf_counter() - t0 < 120:
            screen = subprocess.run([*tmux, "capture-pane", "-p", "-t", name],
                                    capture_output=True, text=True).stdout
            if "SIMULATED" in screen and re.search(r"X -?\d+\.\d Y -?\d+\.\d Z", screen):
                return time.perf_counter() - t0, 0, 0
            time.sleep(0.02)
        return time.perf_counter() - t0, 1, 0
    finally:
        subprocess.run([*tmux, "kill-server"], capture_output=True)


def _cell(label: str, argv: list[str] | None, mode: str, runs: int) -> dict:
    """Cold (each run with fresh caches) and warm (caches kept) medians."""
    cold, warm, lines, rc = [], [], 0, 0
    for _ in range(runs):
        with tempfile.TemporaryDirectory(prefix="armctl-bench-") as tmp:
            env = _env(mode, Path(tmp))
            measure = _jog_first_frame if argv is None else (lambda e: _run(argv, e))
            s, code, n = measure(env)
            cold.append(s)
            lines = max(lines, n)
            rc |= code
            s, code, _ = measure(env)
            warm.append(s)
            rc |= code
            numba = None if argv is None else _imports_numba(argv, env)
    return {"label": label, "mode": mode, "cold": statistics.median(cold),
            "warm": statistics.median(warm), "lines": lines, "rc": rc, "numba": numba}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs per cell (median)")
    ap.add_argument("--no-jog", action="store_true", help="skip the jog row (needs tmux)")
    args = ap.parse_args(argv)
    rows = []
    jobs = [(label, ["-m", "armctl", *cmd]) for label, cmd in COMMANDS]
    if not args.no_jog and shutil.which("tmux"):
        jobs.append(("jog first frame", None))
    jobs.append(("compile ahead", ["-m", "armctl.kinematics.kernels"]))
    for label, cmd in jobs:
        for mode in ("numba", "numpy"):
            if label == "compile ahead" and mode == "numpy":
                continue
            rows.append(_cell(label, cmd, mode, args.runs))
            print(f"# {label} ({mode}) done", file=sys.stderr, flush=True)
    fk = {r["mode"]: r["warm"] for r in rows if r["label"] == "fk"}
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.1f}; median of {args.runs} runs, seconds")
    print(f"{'command':<22} {'kernels':<7} {'cold s':>7} {'warm s':>7} {'warm/fk':>8} "
          f"{'lines':>5}  exit  numba imported")
    for r in rows:
        ratio = r["warm"] / fk[r["mode"]] if r["mode"] in fk else float("nan")
        numba = {None: "-", True: "yes", False: "no"}[r["numba"]]
        print(f"{r['label']:<22} {r['mode']:<7} {r['cold']:7.2f} {r['warm']:7.2f} "
              f"{ratio:8.2f} {r['lines']:5d}  {r['rc']:>4}  {numba}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
