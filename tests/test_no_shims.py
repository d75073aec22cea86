"""Nothing is released yet: no module lives on under an old name and no name has an alias.

The only modules that are nothing but a re-export are the ones pyserial's URL lookup imports
(``armctl.sim.protocol_<scheme>``, each naming its ``Serial`` class) and the packages' own
``__init__`` faces. ``armctl/remote`` is its owner's (notes/house.md names what is left there).
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "armctl"
PYSERIAL_HANDLERS = {"protocol_sim.py", "protocol_replay.py", "protocol_record.py"}


def _library():
    for path in sorted(ROOT.rglob("*.py")):
        if path.relative_to(ROOT).parts[0] != "remote":
            yield path


def _only_reexports(tree: ast.Module) -> bool:
    """A module whose body is a docstring, imports and ``__all__``: a shim."""
    body = [n for n in tree.body if not (isinstance(n, ast.Expr)
                                         and isinstance(n.value, ast.Constant))]
    return bool(body) and all(
        isinstance(n, (ast.Import, ast.ImportFrom)) or (
            isinstance(n, ast.Assign) and ast.unparse(n.targets[0]) == "__all__")
        for n in body)


def _aliases(tree: ast.Module) -> list[str]:
    """Module- and class-level ``new = old`` of a name defined or imported above: an alias.
    (A constant, a call, an attribute of another object are values, not aliases.)"""
    found = []
    for scope in [tree, *(n for n in tree.body if isinstance(n, ast.ClassDef))]:
        defined: set[str] = set()
        for n in scope.body:
            if isinstance(n, (ast.FunctionDef, ast.ClassDef)):
                defined.add(n.name)
            elif isinstance(n, (ast.Import, ast.ImportFrom)):
                defined.update((a.asname or a.name).split(".")[0] for a in n.names)
            elif isinstance(n, ast.Assign) and len(n.targets) == 1 \
                    and isinstance(n.targets[0], ast.Name) and isinstance(n.value, ast.Name) \
                    and n.value.id in defined and not n.targets[0].id.startswith("_"):
                found.append(f"{n.targets[0].id} = {n.value.id} (line {n.lineno})")
    return found


def test_no_module_is_a_shim_but_pyserials_url_handlers():
    shims = [str(p.relative_to(ROOT)) for p in _library()
             if p.name != "__init__.py" and p.name not in PYSERIAL_HANDLERS
             and _only_reexports(ast.parse(p.read_text(encoding="utf-8")))]
    assert not shims, f"modules that only re-export (old names?): {shims}"


def test_no_name_has_an_alias():
    found = {str(p.relative_to(ROOT)): a for p in _library()
             if (a := _aliases(ast.parse(p.read_text(encoding="utf-8"))))}
    assert not found, found


@pytest.mark.parametrize("old", ["armctl.teach", "armctl.sim.clock", "armctl.jog.target",
                                 "armctl.jog.arm_target"])
def test_the_old_module_names_are_gone(old):
    assert importlib.util.find_spec(old) is None


def test_pyserial_still_finds_the_simulator_by_url():
    import serial

    import armctl.sim  # noqa: F401  (registers armctl.sim with pyserial)

    port = serial.serial_for_url("sim://house-shims?model=XL430-W250&ids=1", timeout=0)
    try:
        assert port.is_open
    finally:
        port.close()


def test_the_checks_see_a_shim_and_an_alias():
    shim = ast.parse('"""Old name."""\nfrom a import b as c\n__all__ = ["c"]\n')
    alias = ast.parse("def f():\n    pass\n\n\nold_f = f\n"
                      "class K:\n    def m(self): ...\n    n = m\n")
    assert _only_reexports(shim) and len(_aliases(alias)) == 2
