"""A user mistake never ends in a traceback: every command answers with one line that says
what is wrong, and a non-zero exit code (files, folders, numbers, traces, recordings,
sequences, ports)."""

from __future__ import annotations

import shlex

import pytest

from armctl.cli.main import main


@pytest.fixture
def files(workdir):
    """Broken and missing inputs in a temporary folder (the working directory)."""
    tmp_path = workdir
    (tmp_path / "bad.jsonl").write_text("not json\n")
    (tmp_path / "bad.toml").write_text("keyframe = 3\n[[[")
    (tmp_path / "bad_trace.jsonl").write_text('{"format": "armctl-trace"}\nxx\n')
    (tmp_path / "badcfg.toml").write_text('[arm]\nname = "x"\n')
    (tmp_path / "adir").mkdir()
    return tmp_path


MISTAKES = [
    # configs
    "info nosucharm",
    "info badcfg.toml",
    "info adir",
    "urdf badcfg.toml",
    # numbers
    "fk so101 --joints 0 0 0",
    "fk so101 --joints nan 0 0 0 0",
    "fk so101 --joints 1e400 0 0 0 0",
    "fk so101 --pose nosuch",
    "ik so101 --position 0.2 0 nan",
    "ik so101 --position 0.2 0 0.1 --pitch abc",
    "move so101 --joints 0 0 0 0 nan",
    "move so101 --joints 0 0 0 0 0 --duration -1",
    "move so101 --joints 0 0 0 0 0 --duration nan",
    "move so101 --joints 0 0 0 0 0 --speed 7",
    # targets out of reach
    "ik so101 --position 5 0 0",
    "move so101 --xyz 2m 0m 0m",
    # files and folders
    "teach record so101 --out nodir/x.jsonl --duration 0.1",
    "teach play so101 bad.jsonl",
    "teach play so101 missing.jsonl",
    "teach play so101 adir",
    "teach plot bad.jsonl -o x.png",
    "run so101 missing.toml",
    "run so101 bad.toml",
    "run so101 adir",
    "plot so101 --pose home -o nodir/x.png",
    "workspace so101 --pitch 90 --deg -o nodir/ws.png",
    "move so101 --trace nodir/t.jsonl --joints 0 0 0 0 0",
    # traces and ports
    "trace show bad_trace.jsonl",
    "trace show missing.jsonl",
    "servo read --port nodev --id 1 present_position",
    "servo read --port sim://nosuch --id 1 present_position",
    "scan --port nodev",
    "scan --port sim://so101 --timeout 0",
    "scan --port sim://so101 --timeout nan",
    "calibrate so101 --port nodev",
    "home so101 --port replay://missing.jsonl",
]


@pytest.mark.parametrize("command", MISTAKES)
def test_a_user_mistake_is_one_line_and_a_non_zero_exit(files, capsys, command):
    try:
        code = main(shlex.split(command))
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code not in (0, None), f"{command!r} exited 0"
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines, f"{command!r} said nothing on stderr"
    assert "error" in lines[-1] or "unreachable" in lines[-1], err
