"""armctl info / fk / urdf through the real entry point."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armctl.cli.main import main
from armctl.config import load_config
from armctl.kinematics.chain import Chain


def test_fk_json_is_exactly_the_documented_shape(capsys):
    assert main(["fk", "puma560", "--joints", "0", "90", "-90", "0", "0", "0", "--deg",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"position", "rpy", "matrix", "frames"}
    assert out["position"] == pytest.approx([0.0203, -0.15005, 1.53543], abs=1e-9)
    assert out["rpy"] == pytest.approx([0, 0, 0], abs=1e-12)
    assert np.array(out["matrix"]).shape == (4, 4)
    assert np.array(out["frames"]).shape == (8, 4, 4)  # base, 6 joints, tool
    assert np.allclose(out["frames"][-1], out["matrix"])


def test_fk_radians_by_default_and_matches_the_library(capsys):
    q = [0.1, -0.5, 0.4, 0.3, -0.2]
    assert main(["fk", "so101", "--joints", *map(str, q), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert np.allclose(out["matrix"], load_config("so101").chain.fk(q), atol=1e-12)


def test_fk_text_output_and_named_pose(capsys):
    assert main(["fk", "ur5", "--pose", "home"]) == 0
    text = capsys.readouterr().out
    assert "ur5: tool pose" in text
    assert "z +1.001059" in text  # upright UR5: d1 + |a2| + |a3| + d5


def test_fk_wrong_number_of_joints_exits_2(capsys):
    assert main(["fk", "so101", "--joints", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert "so101 has 5 joints (shoulder_pan, shoulder_lift" in err and "got 2" in err
    assert "Traceback" not in err


def test_fk_outside_limits_warns_then_strict_exits_3(capsys):
    args = ["fk", "so101", "--joints", "0", "150", "0", "0", "0", "--deg"]
    assert main(args) == 0
    captured = capsys.readouterr()
    # in the unit the user typed
    assert "warning: joint shoulder_lift = 150 deg is outside its limits [-100, 100] deg" \
        in captured.err
    assert "tool pose" in captured.out
    assert main([*args, "--strict"]) == 3
    captured = capsys.readouterr()
    assert "error: joint shoulder_lift = 150 deg" in captured.err and captured.out == ""


def test_fk_limits_are_reported_in_the_config_units(capsys):
    assert main(["fk", "ur5", "--joints", "0", "0", "200", "0", "0", "0", "--deg"]) == 0
    assert "elbow = 200 deg is outside its limits [-180, 180] deg" in capsys.readouterr().err


def test_missing_and_broken_configs_exit_2(capsys, tmp_path):
    assert main(["fk", "nosuch", "--joints", "0"]) == 2
    assert "no such config file or bundled config" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text("schema_version = 1\n[arm\n")
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: not valid TOML" in err and "Traceback" not in err


def test_info_shows_joints_limits_in_file_units_and_reach(capsys):
    assert main(["info", "wx250s"]) == 0
    out = capsys.readouterr().out
    assert "DOF         6" in out
    assert "shoulder" in out and "[-108, 114] deg" in out
    assert "xyz=(0, 0, 38.65)" in out and "axis=(0, 1, 0)" in out
    assert "+shadow 3 (secondary-id)" in out
    assert "reach       0.663 m from the shoulder" in out  # the one reach figure


def test_info_dh_config(capsys):
    assert main(["info", "puma560"]) == 0
    out = capsys.readouterr().out
    assert "a=0.4318 m alpha=0 deg d=0 m theta=0 deg" in out
    assert "[-45, 225] deg" in out


def test_urdf_export_to_stdout_and_file(capsys, tmp_path):
    assert main(["urdf", "omx"]) == 0
    text = capsys.readouterr().out
    assert text.startswith('<?xml version="1.0"?>') and '<robot name="omx">' in text
    out = tmp_path / "omx.urdf"
    assert main(["urdf", "omx", "-o", str(out)]) == 0
    chain = Chain.from_urdf(out, tip_link="tool")
    cfg = load_config("omx")
    q = cfg.poses["home"]
    assert np.allclose(chain.fk(q), cfg.chain.fk(q), atol=1e-12)
    assert 'velocity="1.5"' in out.read_text()  # max_velocity from the config


def test_fk_accepts_negative_values(capsys):
    assert main(["fk", "so101", "--joints", "-0.5", "-0.2", "0.3", "-0.1", "-1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    expected = load_config("so101").chain.fk([-0.5, -0.2, 0.3, -0.1, -1.0])
    assert np.allclose(out["matrix"], expected)


def test_help_lists_the_kinematics_commands(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    for command in ("info", "fk", "urdf"):
        assert command in text
