"""Every command and snippet in README.md and docs/*.md runs as shown on the shipped arms.

Shell lines (``armctl ...`` in code blocks, and indented in prose) run through the CLI's ``main``
in a scratch folder and must exit as the line's comment says (``exit 3``) or 0. Lines that need
hardware (a ``/dev/...`` port), a person (``jog``, ``view``, ``panel``, ``sim serve``, ``follow``,
``calibrate``, ``teach record`` without ``--duration``) or have placeholders (``CONFIG``, ``P``,
``...``) are parsed by the real argument parser instead. Inline mentions in prose (`` `armctl teach
plot` ``) must name a command that exists, with flags it has. Python blocks of one document run in
one namespace, in order; a block that opens a serial device is compiled only. The simulator runs on
a stepped clock here (``Arm.open``'s default real-time clock is swapped for one), so moves take no
wall time; nothing else changes.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import re
import shlex
from pathlib import Path

import pytest

from armctl.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELL_LANGS = {"", "bash", "sh", "shell", "console"}
PLACEHOLDERS = {"CONFIG", "P", "Q", "FILE", "LEADER", "FOLLOWER", "RECORDING", "NAME", "PORT",
                "...", "N"}
# ("sim", "control") talks to a running `sim serve --control`: tests/sim/test_sim_control.py
# servers and clients of other processes: `serve` (an Arm on the network), `arms` (finds them)
NEEDS_A_PERSON = (("jog",), ("view",), ("sim", "serve"), ("sim", "control"), ("follow",),
                  ("calibrate",), ("serve",), ("arms",), ("panel",))
REMOTE = ("--remote", "--leader-remote", "--follower-remote")
HARDWARE = re.compile(r"/dev/|COM\d")
# `workspace` lines run as written but draw fewer joint samples than the default 40000: the same
# code path end to end (sampling, pitch filter, figure), a coarser cloud, a fraction of the time.
WORKSPACE_SAMPLES = "4000"


# the physics snippets need the [physics] extra (MuJoCo, Python 3.11+): without it they are
# parsed / compiled only
NO_PHYSICS = importlib.util.find_spec("mujoco") is None


# ---------------------------------------------------------------------------- extraction
def _blocks(text: str):
    """(language, first line number, lines) of every fenced block, and the prose lines."""
    lang, start, body, prose = None, 0, [], []
    for n, line in enumerate(text.splitlines(), 1):
        fence = re.match(r"^\s*```(\S*)", line)
        if fence and lang is None:
            lang, start, body = fence.group(1).lower(), n + 1, []
        elif fence:
            yield lang, start, body
            lang = None
        elif lang is not None:
            body.append(line)
        else:
            prose.append((n, line))
    yield "prose", 0, prose


def _commands(line: str) -> list[str]:
    """The ``armctl`` commands of one shell line (``;`` separates); a line must start with
    ``armctl`` (or ``$ armctl``): an indented one is screen output, not a command."""
    line = re.sub(r"^\$\s+", "", line)
    if not line.startswith("armctl "):
        return []
    return [c.strip() for c in line.split(" ; ") if c.strip().startswith("armctl ")]


def shell_lines(path: Path) -> list[tuple[int, str, str, bool]]:
    """(line number, command, comment, inline) of every armctl command in ``path``."""
    out = []
    for lang, start, body in _blocks(path.read_text(encoding="utf-8")):
        if lang == "prose":
            for n, line in body:
                indented = re.match(r"^ {4}(armctl .*)$", line)
                if indented:
                    cmd, _, comment = indented.group(1).partition(" #")
                    out += [(n, c, comment, False) for c in _commands(cmd)]
                    continue
                for span in re.findall(r"`(armctl [^`]+)`", line):
                    out += [(n, c, "", True) for c in _commands(span)]
        elif lang in SHELL_LANGS:
            for k, line in enumerate(body):
                cmd, _, comment = line.partition(" #")
                out += [(start + k, c, comment, False) for c in _commands(cmd)]
    return out


def python_blocks(path: Path) -> list[tuple[int, str]]:
    return [(start, "\n".join(body)) for lang, start, body in
            _blocks(path.read_text(encoding="utf-8")) if lang == "python"]


def _argv(command: str) -> tuple[list[str], str | None]:
    """argv (without ``armctl``) of a shown command, optional ``[...]`` parts included, and the
    file its stdout is redirected to (``> FILE``)."""
    command = re.sub(r"\[([^\]]*)\]", r"\1", command)
    redirect = None
    if " > " in command:
        command, redirect = (s.strip() for s in command.split(" > ", 1))
    return shlex.split(command)[1:], redirect


def _expected_exit(comment: str) -> int:
    m = re.search(r"exit (\d)", comment)
    return int(m.group(1)) if m else 0


def _runnable(argv: list[str]) -> bool:
    if any(HARDWARE.search(a) for a in argv) or PLACEHOLDERS & set(argv):
        return False
    if NO_PHYSICS and "--physics" in argv:
        return False
    if any(a.split("=")[0] in REMOTE for a in argv):  # another process serves the arm
        return False
    if any(tuple(argv[:len(p)]) == p for p in NEEDS_A_PERSON):
        return False
    return not (argv[:2] == ["teach", "record"] and "--duration" not in argv)


def _names_a_command(argv: list[str]) -> str | None:
    """Why ``argv`` (a mention such as ``teach plot --out``) is no armctl command, or None."""
    parser = build_parser()
    words = [a for a in argv if a not in PLACEHOLDERS]
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs or not words or words[0] not in subs[0].choices:
            break
        parser = subs[0].choices[words.pop(0)]
    if parser.prog == "armctl":
        return f"no command {words[:1]}"
    known = {o for a in parser._actions for o in a.option_strings}
    unknown = [w for w in words if w.startswith("-") and not re.match(r"^-\d", w)
               and w.split("=")[0] not in known]
    return f"{parser.prog} has no option {unknown}" if unknown else None


CASES = [pytest.param(path, n, cmd, comment, inline, id=f"{path.name}:{n}")
         for path in DOCS for n, cmd, comment, inline in shell_lines(path)]
PY_CASES = [pytest.param(path, id=path.name) for path in DOCS if python_blocks(path)]


# ---------------------------------------------------------------------------- running
@pytest.fixture
def stepped_sim(monkeypatch):
    """The simulator's real-time clock replaced by a stepped one (moves cost no wall time)."""
    import armctl.clock as clock

    monkeypatch.setattr(clock, "RealTimeClock", lambda speed=1.0: clock.SimClock())


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A folder with the files the docs' commands read: a recording, a sequence, a trace."""
    from armctl.clock import SimClock

    folder = tmp_path_factory.mktemp("docs")
    arm_md = (ROOT / "docs" / "arm.md").read_text(encoding="utf-8")
    sequence = next(body for lang, _s, body in _blocks(arm_md)
                    if lang == "toml" and any("[[keyframe]]" in b for b in body))
    for name in ("seq.toml", "sequence.toml"):
        (folder / name).write_text("\n".join(sequence) + "\n")
    from armctl.arm import Arm

    with Arm.open("so101", port="sim", clock=SimClock(), torque=False) as arm:
        arm.record(str(folder / "demo.jsonl"), rate_hz=50, duration=1.0)
    with _chdir(folder):
        for trace in ("probe.jsonl", "so101-probe.jsonl"):
            assert main(["home", "so101", "--sim-speed", "max", "--trace", trace]) == 0
    return folder


@contextlib.contextmanager
def _chdir(folder: Path):
    import os

    old = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(old)


def test_the_docs_show_commands_and_snippets():
    assert len(CASES) > 40 and len(PY_CASES) >= 8  # the extraction found them


@pytest.mark.parametrize("path, line, command, comment, inline", CASES)
def test_every_shown_command_runs(path, line, command, comment, inline, scratch, stepped_sim,
                                  monkeypatch, capsys):
    argv, redirect = _argv(command)
    where = f"{path.name}:{line}: {command}"
    if inline:
        why = _names_a_command(argv)
        assert why is None, f"{where}: {why}"
        return
    if not _runnable(argv):
        try:
            build_parser().parse_args(argv)
        except SystemExit as exc:  # argparse says the command or a flag does not exist
            pytest.fail(f"{where}: not a valid command line (exit {exc.code}): "
                        f"{capsys.readouterr().err}")
        return
    if argv[:1] == ["workspace"] and "--samples" not in argv:
        argv = [*argv, "--samples", WORKSPACE_SAMPLES]
    monkeypatch.chdir(scratch)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = io.StringIO()
    with contextlib.redirect_stdout(out) if redirect else contextlib.nullcontext():
        code = main(argv)
    if redirect:
        (scratch / redirect).write_text(out.getvalue())
    err = capsys.readouterr().err
    assert code == _expected_exit(comment), f"{where}: exit {code}\n{err}"
    assert "Traceback" not in err


@pytest.mark.parametrize("path", PY_CASES)
def test_every_python_snippet_runs(path, scratch, stepped_sim, monkeypatch, capsys):
    monkeypatch.chdir(scratch)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": "__docs__"}
    for line, code in python_blocks(path):
        compiled = compile(code, f"{path.name}:{line}", "exec")
        if HARDWARE.search(code):
            continue  # a serial device: it compiles, it cannot run here
        if NO_PHYSICS and "physics=True" in code:
            continue  # the physics extra is not installed: it compiles
        exec(compiled, namespace)  # the documentation's own snippets
