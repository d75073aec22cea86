"""The house plan (docs/architecture.md) tells the truth: every import between armctl's
packages is one the plan allows, so arrows point down only, with the few named exceptions."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "armctl"

BELOW_CONFIG = {"errors", "endings", "clock", "protocol", "teach_files", "kinematics", "servos",
                "sim"}
CONFIG = {"config", "config_schema", "config_types"}
# package -> what it may import (module-level or inside functions).
ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "units": set(),  # the unit tables: as errors, every package may import them
    "_version": set(),  # the version, read by pyproject without importing armctl
    "endings": {"errors"},
    "clock": {"errors"},
    "protocol": {"errors"},
    "teach_files": {"errors"},
    "kinematics": {"errors"},
    "servos": {"errors", "endings", "protocol"},
    "sim": {"errors", "protocol", "clock"},
    "config": {"errors", "kinematics", "protocol", "servos", "config_schema", "config_types"},
    "config_schema": {"errors", "kinematics", "protocol", "config_types"},
    "config_types": {"errors", "kinematics", "protocol"},
    "motion": {"errors", "endings", "clock", "protocol", "teach_files", "kinematics", "servos",
               *CONFIG},
    "arm": {"errors", "endings", "clock", "servos", "motion", *CONFIG},
    "armlike": {"errors", "motion", "arm", *CONFIG},  # the interface: type hints only
    "jog": {"arm", "motion", *BELOW_CONFIG - {"sim"}, *CONFIG},
    "viz": {"arm", "motion", *BELOW_CONFIG - {"sim"}, *CONFIG},
    "remote": {"arm", "motion", "jog", *BELOW_CONFIG - {"sim"}, *CONFIG},
    "dora": {"arm", "motion", "remote", *BELOW_CONFIG - {"sim"}, *CONFIG},
    "panel": {"arm", "motion", "jog", "viz", "remote", *BELOW_CONFIG - {"sim"}, *CONFIG},
}
# the command line is the top: it may import every package (and nothing imports it)
ALLOWED["cli"] = {*ALLOWED, "armctl"}
EVERYWHERE = ("errors", "units")  # the bottom facts: any layer may read them
# The named exceptions of docs/architecture.md: (importing module, imported package).
EXCEPTIONS = {
    ("armctl.motion.sim_factory", "sim"),  # port "sim" builds a simulated bus
    ("armctl.jog.wiretap", "sim"),  # the jog benchmark's packet tap decodes sim packets
    ("armctl.arm", "remote"),  # Arm.remote() returns the Zenoh client
}


def _imports(path: Path) -> list[tuple[str, bool]]:
    """armctl packages imported by a module: (package, only for type checking)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            typing_only.update(id(n) for n in ast.walk(node))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
            if node.module == "armctl":  # `from armctl import x`: x is a package or the face
                names = [f"armctl.{a.name}" if (ROOT / a.name).exists()
                         or (ROOT / f"{a.name}.py").exists() else "armctl" for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "armctl":
                found.append((parts[1] if len(parts) > 1 else "armctl", id(node) in typing_only))
    return found


INTEGRATIONS = ROOT.parent / "integrations"
# What a plugin outside the package may import: the public face and the errors, no exception
PUBLIC = {"armctl", "errors"}


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        name = ".".join(rel.parts).removesuffix(".__init__")
        parts = name.split(".")
        if len(parts) > 1 and parts[1] in ALLOWED:
            yield name, parts[1], path


@pytest.mark.parametrize("module, package, path",
                         [pytest.param(*m, id=m[0]) for m in _modules()])
def test_imports_follow_the_house_plan(module, package, path):
    wrong = []
    for imported, typing_only in _imports(path):
        if imported in (package, *EVERYWHERE) or typing_only:
            continue
        if imported == "armctl":
            wrong.append("the package face `armctl` (import from the module that defines it)")
        elif imported not in ALLOWED[package] and (module, imported) not in EXCEPTIONS:
            wrong.append(imported)
    assert not wrong, f"{module} imports {sorted(set(wrong))}: not allowed by docs/architecture.md"


def test_every_package_is_in_the_plan():
    packages = {p.stem if p.is_file() else p.name for p in ROOT.iterdir()
                if (p.suffix == ".py" or (p / "__init__.py").exists())
                and p.name not in ("__init__.py", "__main__.py")}
    assert packages == set(ALLOWED)


def test_nothing_imports_the_command_line():
    wrong = [module for module, package, path in _modules() if package != "cli"
             and any(imported == "cli" for imported, _t in _imports(path))]
    assert not wrong, f"{wrong} import armctl.cli: only __main__ may"


def _plugin_modules():
    for path in sorted(INTEGRATIONS.rglob("*.py")):
        parts = path.relative_to(INTEGRATIONS).with_suffix("").parts
        if "tests" in parts or path.name == "setup.py":
            continue
        yield ".".join(parts[2:]).removesuffix(".__init__"), path  # lerobot/<dist>/<pkg>/...


@pytest.mark.parametrize("module, path", [pytest.param(*m, id=m[0]) for m in _plugin_modules()])
def test_the_plugins_use_only_the_public_api(module, path):
    """integrations/ (the LeRobot plugins) reach armctl through ``armctl`` and
    ``armctl.errors`` only, as any program outside the package should."""
    wrong = sorted({imported for imported, _t in _imports(path) if imported not in PUBLIC})
    assert not wrong, f"{module} imports armctl.{wrong}: not the public API"


def test_the_plan_names_every_package():
    text = (ROOT.parent / "docs" / "architecture.md").read_text(encoding="utf-8")
    for package in ALLOWED:
        assert f"`{package}`" in text or f"{package}/" in text or f"{package}.py" in text, package


def test_mujoco_is_imported_lazily():
    """The physics world's MuJoCo loads only when a world is built: no armctl module imports
    it at module level, so `import armctl` (and the kinematic simulator) never needs it."""
    eager = []
    for path in sorted(ROOT.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body:
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n.split(".")[0] == "mujoco" for n in names):
                eager.append(str(path.relative_to(ROOT.parent)))
    assert not eager, f"mujoco imported at module level in {eager}"
