"""A refused CLI command writes nothing, says why, exits non-zero, no traceback (11.1).

Every command runs with ``--trace`` (a ``record://`` wire tap of the whole session): for
each class of refusal the trace holds no WRITE / REG_WRITE / SYNC_WRITE / BULK_WRITE
packet. Where the command got as far as opening the arm, the trace shows the reads of
the handshake, so the tap was really listening.
"""

from __future__ import annotations

import pytest

from armctl.cli.main import main
from tests.arm.simtap import WireTap, guarded_config

FAST = ["--sim-speed", "max"]


@pytest.fixture(autouse=True)
def _locks(tmp_path, monkeypatch):
    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path / "locks"))
    monkeypatch.chdir(tmp_path)


def _packets(path):
    if not path.exists():
        return None
    return WireTap.from_trace(path)


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


CASES = {
    # bad numbers
    "nan joint": lambda t: ["move", "so101", "--joints", "nan", "0", "0", "0", "0"],
    "negative duration": lambda t: ["move", "so101", "--joints", "0.1", "0", "0", "0", "0",
                                    "--duration", "-1"],
    "speed out of range": lambda t: ["move", "so101", "--joints", "0.1", "0", "0", "0", "0",
                                     "--speed", "2"],
    "nan speed home": lambda t: ["home", "so101", "--speed", "nan"],
    "record rate": lambda t: ["teach", "record", "so101", "--out", "x.jsonl", "--rate", "0",
                              "--yes", "--duration", "0.1"],
    # unreachable (opens the arm, plans, refuses)
    "unreachable": lambda t: ["move", "so101", "--xyz", "0.5", "0", "0.1"],
    "unreachable line": lambda t: ["move", "so101", "--xyz", "0.5", "0", "0.1", "--line"],
    # below the table, out of the workspace
    "below the table": lambda t: ["move", guarded_config(t), "--xyz", "0.2", "0", "-0.03"],
    "out of the workspace": lambda t: ["move", guarded_config(t), "--xyz", "0.3", "0", "0.1",
                                       "--line"],
    # files
    "missing recording": lambda t: ["teach", "play", "so101", "nope.jsonl"],
    "missing sequence": lambda t: ["run", "so101", "nope.toml"],
    "broken sequence": lambda t: ["run", "so101", _write(t, "bad.toml", "[[keyframe]\n")],
    "unreachable keyframe": lambda t: ["run", "so101", _write(
        t, "far.toml", '[[keyframe]]\npose = "home"\n[[keyframe]]\nxyz = [500, 0, 100]\n')],
    # output that cannot be written
    "record into a missing folder": lambda t: ["teach", "record", "so101", "--out",
                                               "missing/take.jsonl", "--yes",
                                               "--duration", "0.1"],
    "record under a file": lambda t: ["teach", "record", "so101", "--out",
                                      _write(t, "afile", "x") + "/take.jsonl", "--yes",
                                      "--duration", "0.1"],
}
OPENS_THE_ARM = {"unreachable", "unreachable line", "below the table", "out of the workspace",
                 "unreachable keyframe"}


@pytest.mark.parametrize("name", list(CASES))
def test_a_refused_command_writes_nothing(tmp_path, capsys, name):
    trace = tmp_path / "wire.jsonl"
    try:
        code = main([*CASES[name](tmp_path), *FAST, "--trace", str(trace)])
    except SystemExit as exc:  # refused by the argument parser: usage + one error line
        code = exc.code
    err = capsys.readouterr().err
    assert code not in (0, None)
    assert "Traceback" not in err and "error: " in err.strip().splitlines()[-1]
    one_line = err.startswith("armctl: error: ") and len(err.strip().splitlines()) == 1
    assert one_line or err.startswith("usage:"), err
    tap = _packets(trace)
    if name in OPENS_THE_ARM:
        assert tap is not None and tap.packets, "the arm was opened and read"
    if tap is not None:
        assert tap.writes() == [], f"{name}: {len(tap.writes())} write packets"


def test_a_refused_keyframe_is_named(tmp_path, capsys):
    path = _write(tmp_path, "far.toml",
                  '[[keyframe]]\npose = "home"\n[[keyframe]]\nxyz = [500, 0, 100]\n')
    assert main(["run", "so101", path, *FAST]) == 3
    assert "keyframe[1]" in capsys.readouterr().err


def test_a_trace_into_a_missing_folder_is_refused_before_opening(tmp_path, capsys):
    code = main(["home", "so101", *FAST, "--trace", str(tmp_path / "no" / "t.jsonl")])
    assert code == 2 and "does not exist" in capsys.readouterr().err


def test_an_internal_error_is_one_line_and_exit_1(monkeypatch, capsys):
    import armctl.cli.arm_cmds as cmds

    def boom(args):
        raise RuntimeError("something inside broke")

    monkeypatch.setattr(cmds, "_move_target", boom)
    code = main(["move", "so101", "--joints", "0", "0", "0", "0", "0", *FAST])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and "bug in armctl" in err and "report" in err
