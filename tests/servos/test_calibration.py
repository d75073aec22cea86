"""Joint angle <-> ticks math, unit conversion, and the calibration file."""

from __future__ import annotations

import math
import os

import pytest
from hypothesis import given
from hypothesis import strategies as st

from armctl.errors import ConfigError
from armctl.protocol.tables import get_model
from armctl.servos.calibration import Calibration, JointCalibration, unit_to_si
from armctl.servos.calibration_file import (
    CalibrationFile,
    JointRecord,
    load_calibration,
    save_calibration,
)

MODELS = ["XL430-W250", "XL330-M288", "AX-12A", "MX-28", "STS3215", "SCS0009"]


@pytest.mark.parametrize("model", MODELS)
@given(ticks=st.integers(0, 1023), direction=st.sampled_from([1, -1]),
       gear=st.sampled_from([1.0, 2.5, -3.0]), offset=st.floats(-3, 3))
def test_ticks_to_q_to_ticks_is_exact(model, ticks, direction, gear, offset):
    jc = JointCalibration(model, offset, direction, gear, (-1e6, 1e6))
    assert jc.to_ticks(jc.to_q(ticks)) == ticks


@pytest.mark.parametrize("model", MODELS)
@given(ticks=st.integers(0, 1023), direction=st.sampled_from([1, -1]),
       gear=st.sampled_from([1.0, 2.5, -3.0]), offset=st.floats(-3, 3))
def test_every_form_of_the_scale_is_the_one_formula(model, ticks, direction, gear, offset):
    """ticks_exact, linear, offset_for and mirrored (the sites that once wrote the formula
    again: the driver's shadows, the physics attachment, the tick snap, the calibration
    file) agree with to_q / ticks_unclamped."""
    jc = JointCalibration(model, offset, direction, gear, (-1e6, 1e6))
    q = jc.to_q(ticks)
    assert jc.ticks_exact(q) == pytest.approx(ticks, abs=1e-6)
    tick0, k = jc.linear()
    assert tick0 + k * q == pytest.approx(ticks, abs=1e-6)
    moved = JointCalibration(model, jc.offset_for(ticks, 0.5), direction, gear, (-1e6, 1e6))
    assert moved.to_q(ticks) == pytest.approx(0.5, abs=1e-9)
    shadow = jc.mirrored(get_model("STS3215"), -direction)
    assert shadow.offset == jc.offset and shadow.gear_ratio == jc.gear_ratio
    assert shadow.direction == -direction and shadow.resolution == 4096
    assert shadow.to_q(shadow.ticks_unclamped(q)) == pytest.approx(q, abs=shadow.radians_per_tick)


def test_formula_matches_the_config_contract():
    jc = JointCalibration("XL430-W250", offset=0.25, direction=-1, gear_ratio=2.0,
                          limits=(-10, 10))
    assert jc.centre == 2048
    assert jc.to_q(2048 + 100) == pytest.approx(0.25 - 100 * (2 * math.pi / 4096) / 2.0)
    ax = JointCalibration("AX-12A")
    assert ax.radians_per_tick == pytest.approx(math.radians(300) / 1024)
    assert ax.to_q(512) == 0.0


def test_clamp_is_reported_never_silent(caplog):
    jc = JointCalibration("STS3215", limits=(-1.0, 1.0), name="elbow")
    clamps = []
    ticks = jc.to_ticks(2.0, on_clamp=clamps.append)
    assert ticks == jc.to_ticks(1.0)
    assert clamps[0].joint == "elbow" and clamps[0].requested == 2.0 and clamps[0].applied == 1.0
    with caplog.at_level("WARNING"):
        jc.to_ticks(-5.0)
    assert "elbow" in caplog.text and "clamped" in caplog.text


def test_non_finite_goal_is_refused():
    with pytest.raises(ConfigError, match="not a finite"):
        JointCalibration("STS3215", name="wrist").to_ticks(float("nan"))


def test_unwrap_window_reads_continuously_across_the_seam():
    jc = JointCalibration("STS3215", window_centre=4000.0, limits=(-10, 10))
    # 4090 and 10 are 16 ticks apart across the seam, not 4080
    assert jc.to_q(10) - jc.to_q(4090) == pytest.approx(16 * jc.radians_per_tick)


def test_units_to_si():
    assert unit_to_si(100, "0.229 rev/min") == pytest.approx(100 * 0.229 * 2 * math.pi / 60)
    assert unit_to_si(121, "0.1 V") == pytest.approx(12.1)
    assert unit_to_si(-500, "0.1 %") == pytest.approx(-0.5)
    assert unit_to_si(2, "6.5 mA") == pytest.approx(0.013)
    assert unit_to_si(4096, "1 step/s", 2 * math.pi / 4096) == pytest.approx(2 * math.pi)
    with pytest.raises(ValueError):
        unit_to_si(1, "furlongs")


def test_velocity_conversion_follows_direction_and_gear():
    jc = JointCalibration("XL430-W250", direction=-1, gear_ratio=2.0)
    v = jc.velocity_to_si(100, "0.229 rev/min")
    assert v == pytest.approx(-100 * 0.229 * 2 * math.pi / 60 / 2.0)
    assert jc.velocity_to_raw(abs(v), "0.229 rev/min") == 100


def record(**kw):
    base = dict(servo_id=1, model="STS3215", zero_ticks=2100, range_ticks=(1000, 3000))
    base.update(kw)
    return JointRecord(**base)


def test_file_round_trip_and_atomic_write(tmp_path):
    cal = CalibrationFile("so101", "left-arm", {"shoulder_pan": record(pose_q=0.1),
                                                "elbow": record(servo_id=3, wrapped=True,
                                                                homing_offset=-612,
                                                                homing_offset_written=True)})
    path = save_calibration(cal, tmp_path / "cal" / "left-arm.toml")
    assert [p.name for p in path.parent.iterdir()] == ["left-arm.toml"]  # no temp file left
    back = load_calibration(path)
    assert back.config == "so101" and back.arm_id == "left-arm"
    assert back.joints["elbow"] == cal.joints["elbow"]
    assert back.joints["shoulder_pan"].pose_q == 0.1


def test_failed_write_leaves_the_old_file(tmp_path, monkeypatch):
    path = save_calibration(CalibrationFile("so101", "a", {"j": record()}), tmp_path / "a.toml")
    before = path.read_text()
    monkeypatch.setattr(os, "replace", lambda *a: (_ for _ in ()).throw(OSError("disk full")))
    with pytest.raises(OSError):
        save_calibration(CalibrationFile("so101", "a", {"j": record(zero_ticks=1)}), path)
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["a.toml"]


@pytest.mark.parametrize("text,key", [
    ("schema_version = 2\nconfig='x'\n[joints]\n", "schema_version"),
    ("schema_version = 1\n[joints]\n", "config"),
    ("schema_version = 1\nconfig='x'\n[joints.a]\nservo_id=1\nmodel='STS3215'\n"
     "zero_ticks=1\nrange_ticks=[5, 2]\n", "joints.a.range_ticks"),
    ("schema_version = 1\nconfig='x'\n[joints.a]\nservo_id='one'\nmodel='STS3215'\n"
     "zero_ticks=1\nrange_ticks=[1, 2]\n", "joints.a.servo_id"),
])
def test_bad_files_name_file_and_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_calibration(path)
    assert str(path) in str(err.value) and key in str(err.value)


def test_record_sets_zero_and_narrows_limits():
    jc = JointCalibration("STS3215", limits=(-3.0, 3.0), name="j")
    record(zero_ticks=2148, range_ticks=(1648, 2648)).apply(jc, servo_id=1)
    assert jc.to_q(2148) == pytest.approx(0.0)
    half = 500 * get_model("STS3215").radians_per_tick
    assert jc.limits == pytest.approx((-half, half))


def test_record_for_another_servo_is_refused():
    jc = JointCalibration("STS3215", name="j")
    with pytest.raises(ConfigError, match="servo id 1 in the calibration file, 4 in"):
        record().apply(jc, servo_id=4)


def test_wrapped_joint_without_written_offset_is_refused():
    jc = JointCalibration("STS3215", name="j")
    with pytest.raises(ConfigError, match="encoder seam"):
        record(wrapped=True, range_ticks=(3500, 4600)).apply(jc, servo_id=1)


def test_calibration_from_config_with_file(tmp_path):
    from armctl.config import load_config

    cfg = load_config("so101")
    first = cfg.joints[0]
    path = save_calibration(CalibrationFile("so101", "x", {first.name: record(
        servo_id=first.servo.id, zero_ticks=2000, range_ticks=(0, 4095))}), tmp_path / "x.toml")
    cal = Calibration.from_config(cfg, path)
    assert cal.servo_models()[first.servo.id] == "STS3215"
    assert cal[first.name].calibration.to_q(2000) == pytest.approx(0.0)
    goal = cal.to_ticks([10.0] + [0.0] * (len(cal.joints) - 1))
    assert goal.clamps and goal.clamps[0].joint == first.name
