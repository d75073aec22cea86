"""Write constraints/test.txt: the exact versions of everything the test extra installs, so a
test run can be repeated.

pip resolves ``.[test]`` (without installing) on each Python that CI runs the suite on: the
lowest that ``requires-python`` admits and the one running this script. A package that resolves
to the same version on every one is pinned plainly; one that differs gets one pin per Python,
behind an environment marker. ``.ci/run`` installs with ``-c constraints/test.txt``.

    python3 tools/pin_constraints.py            # rewrite constraints/test.txt
    python3 tools/pin_constraints.py --check    # exit 1 if it is out of date
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "constraints" / "test.txt"
EXTRAS = "test"
HEADER = """\
# The versions the test suite runs with (the [test] extra and everything it pulls in), one pin per
# Python where they differ. Made by `python3 tools/pin_constraints.py`; .ci/run installs with
# `-c constraints/test.txt`. A user's install is not bound by this file: pyproject's ranges are.
"""


def lowest_python() -> str:
    """The lowest version ``requires-python = ">=X.Y"`` admits, as "X.Y"."""
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    found = re.search(r'^requires-python\s*=\s*">=(\d+\.\d+)"', text, re.M)
    if found is None:
        raise SystemExit("pyproject.toml: requires-python is not of the form \">=X.Y\"")
    return found.group(1)


def interpreter(version: str) -> str:
    """A command that runs Python ``version``: pyenv's newest X.Y.z, else pythonX.Y on PATH."""
    if f"{sys.version_info.major}.{sys.version_info.minor}" == version:
        return sys.executable
    try:
        root = subprocess.run(["pyenv", "root"], capture_output=True, text=True,
                              check=True).stdout.strip()
        bare = subprocess.run(["pyenv", "versions", "--bare"], capture_output=True, text=True,
                              check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        return f"python{version}"
    matching = sorted((v for v in bare if re.fullmatch(rf"{re.escape(version)}\.\d+", v)),
                      key=lambda v: int(v.rsplit(".", 1)[1]))
    return f"{root}/versions/{matching[-1]}/bin/python" if matching else f"python{version}"


def resolve(python: str) -> dict[str, str]:
    """{normalised name: version} that pip would install for ``.[test]`` on ``python``."""
    report = subprocess.run(
        [python, "-m", "pip", "install", "--dry-run", "--ignore-installed", "--quiet",
         "--report", "-", f"{ROOT}[{EXTRAS}]"],
        capture_output=True, text=True, check=True).stdout
    pins = {}
    for item in json.loads(report)["install"]:
        meta = item["metadata"]
        name = re.sub(r"[-_.]+", "-", meta["name"]).lower()
        if name != "armctl-servos":
            pins[name] = meta["version"]
    return pins


def render(per_python: dict[str, dict[str, str]]) -> str:
    """The constraints text: plain pins where every Python agrees, marked pins where not."""
    lines = [HEADER]
    names = sorted(set().union(*per_python.values()))
    for name in names:
        versions = {py: pins.get(name) for py, pins in per_python.items()}
        if len(set(versions.values())) == 1:
            lines.append(f"{name}=={next(iter(versions.values()))}\n")
            continue
        for py, version in sorted(versions.items()):
            if version is not None:
                lines.append(f'{name}=={version}; python_version == "{py}"\n')
    return "".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="compare with constraints/test.txt instead of writing it")
    args = parser.parse_args(argv)
    here = f"{sys.version_info.major}.{sys.version_info.minor}"
    pythons = sorted({lowest_python(), here}, key=lambda v: tuple(map(int, v.split("."))))
    text = render({py: resolve(interpreter(py)) for py in pythons})
    if args.check:
        current = OUT.read_text(encoding="utf-8") if OUT.exists() else ""
        if current != text:
            print(f"{OUT.relative_to(ROOT)} is out of date: run python3 tools/pin_constraints.py")
            return 1
        print(f"{OUT.relative_to(ROOT)} is up to date ({len(text.splitlines())} lines)")
        return 0
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUT.relative_to(ROOT)}: Pythons {', '.join(pythons)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
