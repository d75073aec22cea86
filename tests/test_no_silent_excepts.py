"""No broad except swallows an error silently, and no ``assert`` validates input in library
code (``python -O`` strips asserts: a check that vanishes is no check).

A handler of ``Exception`` / ``BaseException`` (or a bare ``except:``) must re-raise, log a
line, or hand the error on (use the name it bound); ``contextlib.suppress`` of a broad error
is replaced by :func:`armctl.errors.best_effort`, which logs what failed and why it is not
raised. Every module of ``armctl/`` (the remote and the CLI too) and the plugins.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = sorted((ROOT / "armctl").rglob("*.py"))
LIBRARY += sorted((ROOT / "integrations").rglob("*.py"))
BROAD = {"Exception", "BaseException"}
LOG_METHODS = {"debug", "info", "warning", "error", "exception", "critical", "log"}


def _names(node: ast.expr | None) -> set[str]:
    if node is None:
        return {"BaseException"}  # a bare except
    if isinstance(node, ast.Tuple):
        return set().union(*(_names(e) for e in node.elts))
    return {ast.unparse(node).split(".")[-1]}


def _tells(handler: ast.ExceptHandler) -> bool:
    """The handler re-raises, logs, or uses the error it caught."""
    for node in ast.walk(ast.Module(body=handler.body, type_ignores=[])):
        if isinstance(node, ast.Raise):
            return True
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr in LOG_METHODS:
            return True
        if handler.name and isinstance(node, ast.Name) and node.id == handler.name:
            return True
    return False


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else path.name


def _narrows(test: ast.expr) -> bool:
    """``x is not None`` / ``isinstance(x, T)`` (and of those): a type narrowed for the
    checker, an invariant of the code, not a check of anyone's input."""
    if isinstance(test, ast.BoolOp) and isinstance(test.op, ast.And):
        return all(_narrows(v) for v in test.values)
    if isinstance(test, ast.Compare):
        return len(test.ops) == 1 and isinstance(test.ops[0], ast.IsNot) \
            and ast.unparse(test.comparators[0]) == "None"
    return isinstance(test, ast.Call) and ast.unparse(test.func) == "isinstance"


def _silent(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ExceptHandler) and _names(node.type) & BROAD \
                and not _tells(node):
            found.append(f"{_rel(path)}:{node.lineno}: except "
                         f"{ast.unparse(node.type) if node.type else ''} swallows silently")
        if isinstance(node, ast.Call) and ast.unparse(node.func).endswith("suppress") \
                and any(_names(a) & BROAD for a in node.args):
            found.append(f"{_rel(path)}:{node.lineno}: suppress(a broad error): "
                         "use armctl.errors.best_effort (it logs what failed and why)")
    return found


def _validating_asserts(path: Path) -> list[str]:
    """Every assert but a bare one that narrows a type (see :func:`_narrows`)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [f"{_rel(path)}:{n.lineno}: assert used to validate: {ast.unparse(n)}"
            for n in ast.walk(tree)
            if isinstance(n, ast.Assert) and (n.msg is not None or not _narrows(n.test))]


@pytest.mark.parametrize("check", [_silent, _validating_asserts])
def test_library_code_says_what_it_swallows_and_never_asserts_input(check):
    problems = [p for path in LIBRARY for p in check(path)]
    assert not problems, "\n".join(problems)


def test_the_check_sees_a_silent_handler(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import contextlib\ntry:\n    x = 1\nexcept Exception:\n    pass\n"
                   "with contextlib.suppress(Exception):\n    x = 2\nassert x, 'connect first'\n")
    assert len(_silent(bad)) == 2 and len(_validating_asserts(bad)) == 1


def test_best_effort_logs_what_failed_and_why(caplog):
    import logging

    from armctl.errors import best_effort

    with caplog.at_level(logging.WARNING), best_effort("closing the bus",
                                                       logging.getLogger("t"), "the arm is gone"):
        raise OSError("port vanished")
    assert "closing the bus failed (OSError: port vanished); not raised: the arm is gone" \
        in caplog.text


def test_a_missing_command_module_is_said_not_swallowed(monkeypatch, caplog):
    """cli/main.py leaves out a command whose module is missing, with a line naming it."""
    import logging

    from armctl.cli import main

    monkeypatch.setattr(main, "COMMAND_MODULES", ["armctl.cli.no_such_cmds",
                                                  *main.COMMAND_MODULES])
    with caplog.at_level(logging.WARNING, logger="armctl.cli"):
        parser = main.build_parser()
    assert "armctl.cli.no_such_cmds is missing, its commands are left out" in caplog.text
    assert parser.parse_args(["info", "so101"]).command == "info"  # the others still work
