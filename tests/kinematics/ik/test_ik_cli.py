"""``armctl ik``: JSON keys, exit codes, messages on stderr, --plot."""

from __future__ import annotations

import json
import math

import pytest

from armctl.cli.main import main


def test_json_output_has_exactly_the_documented_keys(capsys):
    code = main(["ik", "so101", "--position", "0.25", "0", "0.1", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert set(out) == {"success", "joints", "position_error", "orientation_error",
                        "iterations", "method", "message", "diagnosis"}
    assert out["success"] is True and len(out["joints"]) == 5
    assert out["position_error"] < 1e-4


def test_pitch_in_degrees_and_seed(capsys):
    code = main(["ik", "omx", "--position", "0.2", "0", "0.1", "--pitch", "45", "--deg",
                 "--seed", "0", "0", "0", "0", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["method"].startswith("analytic")
    assert out["orientation_error"] < 1e-3


def test_rpy_pose_on_a_six_dof_arm(capsys):
    code = main(["ik", "puma560", "--position", "0.5", "0.1", "0.3", "--rpy", str(math.pi),
                 "0", "0"])
    assert code == 0
    assert "solved" in capsys.readouterr().out


def test_unreachable_exits_3_with_the_reason_on_stderr(capsys):
    code = main(["ik", "koch", "--position", "3", "0", "0", "--json"])
    cap = capsys.readouterr()
    assert code == 3
    assert json.loads(cap.out)["success"] is False
    assert "reach" in cap.err


def test_wrong_seed_length_is_a_usage_error(capsys):
    assert main(["ik", "omx", "--position", "0.2", "0", "0.1", "--seed", "1", "2"]) == 2
    assert "--seed needs 4 values" in capsys.readouterr().err


def test_plot_writes_an_image(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "ik.png"
    code = main(["ik", "so101", "--position", "0.25", "0", "0.1", "--plot", str(out)])
    assert code == 0 and out.stat().st_size > 1000
