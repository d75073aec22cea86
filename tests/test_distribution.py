"""The distribution a user installs: its name, one version, extras that make sense, dependencies
bounded to what was tested, and docs that name the right package (``armctl`` on PyPI is another
project, so ``pip install 'armctl[...]'`` would install that one)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import armctl

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
PROJECT = PYPROJECT["project"]
DIST = PROJECT["name"]
PLUGINS = sorted((ROOT / "integrations").glob("*/*/pyproject.toml"))


def _name(requirement: str) -> str:
    """The normalised distribution name a requirement string names."""
    head = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement)
    assert head, requirement
    return re.sub(r"[-_.]+", "-", head.group(1)).lower()


def test_the_distribution_is_not_the_other_armctl_and_installs_the_armctl_command() -> None:
    assert DIST == "armctl-servos"
    assert PYPROJECT["project"]["scripts"] == {"armctl": "armctl.cli.main:main"}
    assert PYPROJECT["tool"]["setuptools"]["packages"]["find"]["include"] == ["armctl*"]


def test_the_version_is_written_once_and_printed_by_the_command() -> None:
    assert "version" not in PROJECT and PROJECT["dynamic"] == ["version"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {
        "attr": "armctl._version.__version__"}
    literals = [p for p in (ROOT / "armctl").rglob("*.py")
                if re.search(r"^__version__\s*=", p.read_text(encoding="utf-8"), re.M)]
    assert literals == [ROOT / "armctl" / "_version.py"]
    out = subprocess.run([sys.executable, "-m", "armctl", "--version"], capture_output=True,
                         text=True, check=True, timeout=60).stdout
    assert out.strip() == f"armctl {armctl.__version__}"


def test_the_changelog_has_a_section_for_this_version_in_the_common_format() -> None:
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert text.startswith("# Changelog\n")
    assert "## [Unreleased]" in text
    assert re.search(rf"^## \[{re.escape(armctl.__version__)}\]", text, re.M)
    assert "keepachangelog.com" in text


def test_all_holds_every_user_extra_and_test_stays_apart() -> None:
    extras = PROJECT["optional-dependencies"]
    (everything,) = extras["all"]
    named = set(re.fullmatch(rf"{DIST}\[([a-z,]+)\]", everything).group(1).split(","))
    assert named == set(extras) - {"all", "test", "bench"}
    assert "test" not in named


def test_the_vendor_sdks_are_bounded_on_both_sides() -> None:
    deps = {_name(d): d for d in PROJECT["dependencies"]}
    for sdk in ("dynamixel-sdk", "feetech-servo-sdk"):
        assert re.search(r">=[\d.]+,<[\d.]+", deps[sdk]), deps[sdk]


def test_the_test_constraints_pin_every_test_requirement() -> None:
    lines = (ROOT / "constraints" / "test.txt").read_text(encoding="utf-8").splitlines()
    pinned = {_name(line) for line in lines if line and not line.startswith("#")}
    assert all("==" in line for line in lines if line and not line.startswith("#"))
    wanted = {_name(r) for r in PROJECT["optional-dependencies"]["test"] + PROJECT["dependencies"]}
    assert wanted <= pinned, f"not pinned: {sorted(wanted - pinned)}"


@pytest.mark.parametrize("plugin", PLUGINS, ids=lambda p: p.parent.name)
def test_the_lerobot_plugins_depend_on_this_distribution(plugin: Path) -> None:
    deps = tomllib.loads(plugin.read_text(encoding="utf-8"))["project"]["dependencies"]
    names = {_name(d) for d in deps}
    assert DIST in names and "armctl" not in names


def test_no_doc_or_hint_installs_the_other_projects_armctl() -> None:
    docs = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted(
        (ROOT / "integrations").rglob("*.md")), *sorted((ROOT / "tools").glob("*.py")),
        *sorted((ROOT / "armctl").rglob("*.py")), *sorted((ROOT / "tests").rglob("test_*.py"))]
    docs.remove(Path(__file__).resolve())
    wrong = [f"{p.relative_to(ROOT)}:{n}" for p in docs
             for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
             if re.search(r"pip install\s+['\"]?armctl(\[|['\"\s]|$|[<>=])", line)]
    assert not wrong, wrong
