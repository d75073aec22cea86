"""One unit rule for the whole CLI: bare numbers are SI, --mm / --deg change the default of one
command, every value may carry its unit; numbers that look like the wrong unit are refused
before anything opens, with a hint."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from armctl.cli import units
from armctl.cli.main import main

FAST = ["--sim-speed", "max"]


@pytest.fixture(autouse=True)
def _headless(headless):
    """Pictures go to files in a fresh folder (see conftest.headless)."""


def _fk_position(capsys, *joint_args: str) -> list[float]:
    assert main(["fk", "so101", "--json", "--joints", *joint_args]) == 0
    return json.loads(capsys.readouterr().out)["position"]


def _ik_joints(capsys, *args: str) -> list[float]:
    assert main(["ik", "so101", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)["joints"]


@pytest.fixture
def nothing_opens(monkeypatch):
    """Fail the test if a command opens an arm (a refusal must come before any port opens)."""
    from armctl.arm import Arm

    def refuse(*_a, **_k):
        raise AssertionError("the arm was opened before the input was checked")

    monkeypatch.setattr(Arm, "open", refuse)


@pytest.mark.parametrize("text, kind, si", [
    ("200mm", "length", 0.2), ("0.2m", "length", 0.2), ("20cm", "length", 0.2),
    ("-50mm", "length", -0.05), ("90deg", "angle", math.pi / 2), ("90°", "angle", math.pi / 2),
    ("1.57rad", "angle", 1.57), ("0.2", "length", 0.2), ("1e-1", "angle", 0.1)])
def test_a_value_may_carry_its_unit(text, kind, si):
    convert = units.length if kind == "length" else units.angle
    assert convert(units.token(text), units.Defaults()) == pytest.approx(si)


def test_a_wrong_kind_of_unit_or_garbage_is_a_clear_error(capsys):
    assert main(["ik", "so101", "--position", "0.2", "0", "90deg"]) == 2
    assert "has unit 'deg', but this value is a length" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["ik", "so101", "--position", "0.2", "0", "ten"])
    assert "not a number with an optional unit" in capsys.readouterr().err


def test_fk_bare_radians_deg_switch_and_units_agree(capsys):
    bare = _fk_position(capsys, "0", "-0.5", "0.5", "0.3", "0")
    degrees = [f"{math.degrees(v):.10f}" for v in (0, -0.5, 0.5, 0.3, 0)]
    switched = _fk_position(capsys, *degrees, "--deg")
    tagged = _fk_position(capsys, *(f"{v}deg" for v in degrees))
    mixed = _fk_position(capsys, "0", f"{degrees[1]}deg", "0.5rad", "0.3", "0")
    for other in (switched, tagged, mixed):
        assert np.allclose(bare, other, atol=1e-9)


def test_ik_position_in_metres_millimetres_or_with_units(capsys):
    a = _ik_joints(capsys, "--position", "0.25", "0", "0.1", "--pitch", "60", "--deg")
    b = _ik_joints(capsys, "--position", "250", "0", "100", "--mm", "--pitch", "60", "--deg")
    c = _ik_joints(capsys, "--position", "250mm", "0", "10cm", "--pitch", f"{math.radians(60)}")
    assert np.allclose(a, b, atol=1e-9) and np.allclose(a, c, atol=1e-9)


def test_move_bare_millimetres_are_refused_before_the_arm_opens(capsys, nothing_opens):
    assert main(["move", "so101", "--xyz", "200", "0", "100", "--pitch", "80", "--line"]) == 2
    err = capsys.readouterr().err
    assert "implausible for so101" in err and "did you mean millimetres?" in err
    assert "200mm 0mm 100mm" in err and "--mm" in err and "Traceback" not in err


def test_move_bare_degrees_for_joints_are_refused_with_a_hint(capsys, nothing_opens):
    assert main(["move", "so101", "--joints", "10", "-40", "50", "30", "0"]) == 2
    err = capsys.readouterr().err
    assert "did you mean degrees?" in err and "--deg" in err


def test_mm_switch_with_numbers_that_fit_metres_is_refused(capsys, nothing_opens):
    assert main(["move", "so101", "--xyz", "0.2", "0", "0.1", "--mm"]) == 2
    assert "did you mean metres? write 0.2m 0m 0.1m or drop --mm" in capsys.readouterr().err


def test_move_in_the_new_forms_reaches_the_same_pose(capsys):
    poses = []
    for xyz in (["0.2", "0", "0.1"], ["200", "0", "100", "--mm"], ["200mm", "0", "0.1m"]):
        assert main(["move", "so101", "--xyz", *xyz, "--pitch", "80deg", "--line", *FAST]) == 0
        out = capsys.readouterr().out
        m = re.search(r"tool:\s+X (\S+) Y (\S+) Z (\S+) mm", out)
        poses.append([float(v) for v in m.groups()])
        assert "rpy roll" in out  # the printed pitch says it is the rpy one
    assert np.allclose(poses[0], poses[1], atol=0.5) and np.allclose(poses[0], poses[2], atol=0.5)
    assert np.allclose(poses[0], [200.0, 0.0, 100.0], atol=1.0)


def test_workspace_target_follows_the_rule(capsys):
    assert main(["workspace", "so101", "--samples", "500", "--target", "250", "0", "50",
                 "-o", "ws.png"]) == 2
    assert "did you mean millimetres?" in capsys.readouterr().err
    assert main(["workspace", "so101", "--samples", "500", "--target", "250mm", "0", "50mm",
                 "--pitch", "90deg", "--pitch-tol", "10deg", "-o", "ws.png"]) == 0


def test_fk_strict_reports_the_value_in_the_unit_typed(capsys):
    assert main(["fk", "so101", "--joints", "0", "3rad", "0", "0", "0", "--strict"]) == 3
    assert "shoulder_lift = 3 rad is outside its limits [-1.745, 1.745] rad" \
        in capsys.readouterr().err
    assert main(["fk", "so101", "--joints", "0", "150deg", "0", "0", "0", "--strict"]) == 3
    assert "shoulder_lift = 150 deg is outside its limits [-100, 100] deg" \
        in capsys.readouterr().err


def test_one_reach_figure_in_info_workspace_and_the_plausibility_hint(capsys):
    from armctl.config import load_config
    from armctl.kinematics.reach import arm_reach

    reach = arm_reach(load_config("so101").chain)
    assert main(["info", "so101"]) == 0
    assert f"reach       {reach:.3f} m from the shoulder" in capsys.readouterr().out
    assert main(["workspace", "so101", "--samples", "500", "-o", "ws.png"]) == 0
    assert f"reach {reach * 1000:.0f} mm from the shoulder" in capsys.readouterr().out
    assert main(["ik", "so101", "--position", "200", "0", "100"]) == 2
    assert f"(reach {reach:.3f} m)" in capsys.readouterr().err


def test_reach_is_never_above_the_link_length_bound_and_is_reached():
    from armctl.config import load_config
    from armctl.kinematics.ik.model import KinModel
    from armctl.kinematics.ik.reach import Reach
    from armctl.kinematics.reach import arm_reach

    # desk arms stretch (almost) straight within their limits; a UR's offsets keep it shorter
    for name, share in (("so101", 0.99), ("koch", 0.99), ("px100", 0.99), ("ur5", 0.8)):
        chain = load_config(name).chain
        bound = Reach(KinModel.from_chain(chain)).outer
        reach = arm_reach(chain)
        assert share * bound <= reach <= bound + 1e-9, name
        assert arm_reach(chain) == reach  # one figure, every time


def test_a_sequence_keeps_its_declared_units_and_a_slip_is_refused_before_opening(
        tmp_path, capsys, monkeypatch):
    body = "\n[[keyframe]]\nxyz = [200, 0, 100]\npitch = 80\n"
    good = tmp_path / "mm.toml"  # no units: the file format's default, mm and deg
    good.write_text(body)
    assert main(["run", "so101", str(good), *FAST]) == 0
    capsys.readouterr()
    slip = tmp_path / "slip.toml"  # says metres, numbers are millimetres
    slip.write_text('units = { length = "m", angle = "deg" }\n' + body)
    from armctl.arm import Arm

    monkeypatch.setattr(Arm, "open", lambda *a, **k: pytest.fail("opened before checking"))
    assert main(["run", "so101", str(slip), *FAST]) == 2
    err = capsys.readouterr().err
    assert "keyframe[0]: xyz is 223.607 m from the base, implausible for so101" in err
    assert "look like millimetres" in err


def test_ik_answers_below_the_table_but_warns_that_a_move_would_refuse_it(capsys):
    assert main(["ik", "so101", "--position", "0.2", "0", "-0.02"]) == 0
    err = capsys.readouterr().err
    assert "warning: tool at z = -20.0 mm is below the table plane" in err
    assert main(["ik", "so101", "--position", "0.2", "0", "0.05"]) == 0
    assert "warning" not in capsys.readouterr().err
