"""Implausible times are refused before the arm opens, as implausible lengths are: a move,
recording or session longer than an hour needs --long, longer than a week is a typo, a
watchdog must fit the control rate. Each refusal is one line with the fix, a non-zero exit,
and nothing written (no trace file: the port was never opened)."""

from __future__ import annotations

import shlex

import pytest

from armctl.cli.main import main


@pytest.fixture
def here(workdir):
    tmp_path = workdir
    (tmp_path / "slow.toml").write_text("[[keyframe]]\njoints = [0, 0, 0, 0, 0]\ntime = 7200\n")
    (tmp_path / "waits.toml").write_text("repeat = 40\n[[keyframe]]\nwait = 100\n")
    return tmp_path


def _run(command: str) -> int:
    try:
        return main(shlex.split(command))
    except SystemExit as exc:  # argparse's own usage errors
        return exc.code


# (command, words the one-line refusal must hold: what was typed, the fix)
REFUSED = [
    ("move so101 --joints 0.1 0 0 0 0 --duration 1e9", ["1e+09 s", "31.7 years", "seconds"]),
    ("move so101 --joints 0.1 0 0 0 0 --duration 5000", ["1.39 h", "--long", "5 s"]),
    ("move so101 --joints 0.1 0 0 0 0 --duration 1e6 --long", ["11.6 days", "check the number"]),
    ("teach record so101 --out r.jsonl --duration 90000 --yes", ["a recording", "--long"]),
    ("follow so101 so101 --duration 86400", ["a follow session", "--long"]),
    ("run so101 slow.toml", ["keyframe[0]: time 7200 s", "--long"]),
    ("run so101 waits.toml", ["40 x 100 s", "--long"]),
    ("serve so101 --watchdog 0.01", ["0.01 s", "2 control periods at 50 Hz", "at least 0.04 s"]),
    ("serve so101 --watchdog 600", ["10 min", "at most 10 s"]),
]


@pytest.mark.parametrize("command, words", REFUSED, ids=[c for c, _ in REFUSED])
def test_an_implausible_time_is_refused_with_the_fix_and_nothing_written(here, capsys,
                                                                          command, words):
    if command.startswith("serve"):
        pytest.importorskip("zenoh", reason="serve needs eclipse-zenoh (the [remote] extra)")
    code = _run(f"{command} --trace wire.jsonl")
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("armctl: error:"), err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not (here / "wire.jsonl").exists()  # the arm never opened: not one byte sent
    assert not (here / "r.jsonl").exists()


def test_a_long_move_asked_for_with_long_is_planned(here, capsys):
    """--long lets an hour-and-a-half move through the time rule (the duration is checked
    first; the move is then stopped by the refusal of its speed, so the test does not wait)."""
    code = _run("move so101 --joints 0.1 0 0 0 0 --duration 5400 --long --speed 7")
    err = capsys.readouterr().err
    assert code == 2 and "--speed" in err and "--long" not in err
