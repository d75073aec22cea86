"""armctl ships its types (py.typed) and the type checker's config stays true (issue 23,
item 4): ``python3 -m mypy`` runs in .ci/run; here only what can be checked fast."""

from __future__ import annotations

import importlib.util
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10: armctl reads TOML with tomli there too
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_the_package_ships_py_typed():
    assert (ROOT / "armctl" / "py.typed").is_file()
    assert "py.typed" in PYPROJECT["tool"]["setuptools"]["package-data"]["armctl"]


def test_no_module_is_left_out_and_the_face_is_strict():
    """The checker sees all of armctl: no override turns its errors off (the baseline the
    checker came in with is gone), and the strict modules exist."""
    overrides = PYPROJECT["tool"]["mypy"]["overrides"]
    silenced = [o["module"] for o in overrides if o.get("ignore_errors")]
    assert not silenced, f"mypy's errors are turned off for {silenced}"
    strict = next(o for o in overrides if o.get("disallow_untyped_defs"))
    assert {"armctl", "armctl.clock", "armctl.errors"} <= set(strict["module"])
    gone = [m for m in strict["module"] if not m.endswith(".*")
            and importlib.util.find_spec(m) is None]
    assert not gone, f"strict modules that are not in the code: {gone}"


def test_every_module_of_the_public_names_is_strict():
    """What ``armctl`` exports (its lazy table) is defined in strict modules (issue 23, item 4)."""
    import armctl

    overrides = PYPROJECT["tool"]["mypy"]["overrides"]
    strict = set(next(o for o in overrides if o.get("disallow_untyped_defs"))["module"])
    loose = sorted(set(armctl._LAZY.values()) - strict)
    assert not loose, f"public names come from modules mypy does not check strictly: {loose}"


def test_what_reads_the_network_is_strict():
    """A served arm's replies and states are untrusted JSON: the modules that decode and
    narrow them (issue 23, item 4) are checked strictly, so no Any slips out of them."""
    overrides = PYPROJECT["tool"]["mypy"]["overrides"]
    strict = set(next(o for o in overrides if o.get("disallow_untyped_defs"))["module"])
    assert {"armctl.remote.codec", "armctl.remote.door", "armctl.remote.replies",
            "armctl.remote.client"} <= strict


def test_the_keywords_passed_on_to_arm_open_are_its_own():
    """``OpenOptions`` (what a jog session and the panel pass on to ``Arm.open``) names
    Arm.open's keywords after ``calibration`` with their annotations: one added or changed
    there fails here."""
    import inspect

    from armctl.arm import Arm, OpenOptions

    params = inspect.signature(Arm.open).parameters
    kept = {name: p.annotation for name, p in params.items()
            if p.kind is p.KEYWORD_ONLY and name != "calibration"}
    given = {name: getattr(a, "__forward_arg__", a)  # a string there, a ForwardRef here
             for name, a in OpenOptions.__annotations__.items()}
    assert given == kept
