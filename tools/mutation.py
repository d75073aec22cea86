"""Mutation score of the kinematics code: which changes to the code do the tests notice?

mutmut (https://pypi.org/project/mutmut/, 3.x) makes small changes ("mutants") to the chosen
modules (a ``<`` becomes ``<=``, a number changes, a call's argument is dropped...) and runs the
tests that cover the changed function against each one. A mutant the tests fail on is *killed*;
one they pass on *survived*: a change to the code no test would notice. The score is
killed / (killed + survived + no tests), a timeout counted as killed (a mutant that makes
the tests hang is noticed); mutants not run yet ("not checked") are left out.

The run happens in a scratch copy of the repository (``--workdir``, kept so a second run only
re-tests what changed), never in the working tree, with the numpy IK path (``ARMCTL_IK_NUMBA=0``).

    python3 -m venv mutvenv && mutvenv/bin/pip install mutmut==3.8.1 numpy pytest \
        pytest-xdist hypothesis pydantic pyserial dynamixel-sdk feetech-servo-sdk
    mutvenv/bin/python tools/mutation.py    # numeric, _lm_core, _cf_core, solve, trajectory
    mutvenv/bin/python tools/mutation.py --files ik/numeric.py --jobs 1 --survivors out.txt
    mutvenv/bin/python tools/mutation.py --rerun-survivors   # after adding tests
    mutvenv/bin/python tools/mutation.py --rerun-survivors '*trajectory*'   # only those

Prints one line per module: mutants tested, killed (timeouts included), of which timeouts,
survived, no tests, score %, and the total. ``--report`` prints the last run's table again.
On the 2-core development VM the default set takes about an hour with ``--jobs 2``.
"""

from __future__ import annotations

import argparse
import fnmatch
import os
import shutil
import subprocess
import sys
import tempfile
from collections import Counter, defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_FILES = ("ik/numeric.py", "ik/_lm_core.py", "ik/_cf_core.py", "ik/solve.py",
                 "trajectory.py")
# the tests that exercise armctl/kinematics quickly (the CLI / Arm layers are out of scope)
DEFAULT_TESTS = ("tests/kinematics", "tests/arm/test_trajectory.py")
KILLED = ("killed", "timeout")


def _write_setup_cfg(work: Path, files: list[str], tests: list[str]) -> None:
    only = "\n    ".join(f"armctl/kinematics/{f}" for f in files)
    sel = "\n    ".join(tests)
    (work / "setup.cfg").write_text(
        "[mutmut]\n"
        "source_paths = armctl\n"
        f"only_mutate =\n    {only}\n"
        f"pytest_add_cli_args_test_selection =\n    {sel}\n"
        # pyproject's addopts spread the suite over every core (-n auto); mutmut runs each
        # mutant's tests in one process, so xdist is turned off again here
        "pytest_add_cli_args =\n    -n\n    0\n    -p\n    no:cacheprovider\n    -q\n"
        "use_git_change_detection = false\n")


def _copy_tree(work: Path) -> None:
    """The package, the tests and pyproject (fresh each run; mutmut keeps its own cache)."""
    for name in ("armctl", "tests"):
        dst = work / name
        if dst.exists():
            shutil.rmtree(dst)
        shutil.copytree(ROOT / name, dst, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(ROOT / "pyproject.toml", work / "pyproject.toml")


def score(lines: list[str]) -> dict[str, Counter]:
    """Counts per module from ``mutmut results --all true`` lines (``name: status``)."""
    per: dict[str, Counter] = defaultdict(Counter)
    for line in lines:
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            # mutant names are <module>.x_<function>__mutmut_<n> (or .xǁClassǁmethod...)
            per[name.rsplit(".x", 1)[0]][status.strip()] += 1
    return per


def survivors_to_rerun(lines: list[str], globs: list[str]) -> list[str]:
    """Names of the survived mutants in ``mutmut results`` lines, those matching one of
    ``globs`` (all of them when ``globs`` is empty)."""
    names = [ln.strip().rpartition(": ")[0] for ln in lines
             if ln.strip().endswith(": survived")]
    return [n for n in names if not globs or any(fnmatch.fnmatch(n, g) for g in globs)]


def _row(name: str, c: Counter) -> str:
    tested = sum(v for k, v in c.items() if k not in ("skipped", "not checked"))
    killed = sum(c[k] for k in KILLED)
    pct = 100.0 * killed / tested if tested else 0.0
    return (f"{name:<40} {tested:6d} {killed:7d} {c['timeout']:8d} {c['survived']:9d} "
            f"{c['no tests']:9d} {pct:7.1f}")


def _results(mut: list[str], work: Path, env: dict[str, str]) -> list[str]:
    """``name: status`` of every mutant mutmut knows in ``work``."""
    return subprocess.run([*mut, "results", "--all", "true"], cwd=work, env=env,
                          capture_output=True, text=True, check=True).stdout.splitlines()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--files", nargs="+", default=list(DEFAULT_FILES),
                    help="modules under armctl/kinematics/ to mutate")
    ap.add_argument("--tests", nargs="+", default=list(DEFAULT_TESTS), help="test paths")
    ap.add_argument("--workdir", type=Path,
                    default=Path(tempfile.gettempdir()) / "armctl-mutation",
                    help="scratch copy of the repository (kept between runs)")
    ap.add_argument("--jobs", type=int, default=2, help="mutants tested in parallel")
    ap.add_argument("--fresh", action="store_true", help="forget earlier results")
    ap.add_argument("--report", action="store_true",
                    help="only print the scores of the last run in --workdir (no testing)")
    ap.add_argument("--survivors", type=Path, help="write the surviving mutants' names here")
    ap.add_argument("--rerun-survivors", nargs="*", metavar="GLOB",
                    help="after the run, test the survivors again (mutmut keeps a verdict once "
                         "given, so tests added since would not reach them otherwise); with "
                         "globs, only the survivors whose names match one, e.g. '*trajectory*'")
    args = ap.parse_args(argv)
    for f in args.files:
        if not (ROOT / "armctl" / "kinematics" / f).is_file():
            ap.error(f"no such module: armctl/kinematics/{f}")
    work = args.workdir
    if args.fresh and work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    if not args.report:
        _copy_tree(work)
        _write_setup_cfg(work, args.files, args.tests)
    env = {**os.environ, "ARMCTL_IK_NUMBA": "0", "OMP_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(work)}
    mut = [sys.executable, "-m", "mutmut"]
    if not args.report:
        run = subprocess.run([*mut, "run", "--max-children", str(args.jobs)], cwd=work, env=env)
        if run.returncode not in (0, 1):
            print(f"mutmut run failed (exit {run.returncode})", file=sys.stderr)
            return run.returncode
    out = _results(mut, work, env)
    if args.rerun_survivors is not None and not args.report:
        again = survivors_to_rerun(out, args.rerun_survivors)
        if again:
            subprocess.run([*mut, "run", "--max-children", str(args.jobs), *again], cwd=work,
                           env=env)
            out = _results(mut, work, env)
    per = score(out)
    print(f"\n{'module':<40} {'tested':>6} {'killed':>7} {'timeout':>8} {'survived':>9} "
          f"{'no tests':>9} {'score %':>7}")
    total: Counter = Counter()
    for name in sorted(per):
        print(_row(name, per[name]))
        total.update(per[name])
    print(_row("total", total))
    if args.survivors:
        args.survivors.write_text("\n".join(
            ln.strip() for ln in out if not ln.rstrip().endswith(KILLED)) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
