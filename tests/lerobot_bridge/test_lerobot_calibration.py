"""LeRobot calibration files: read as they are, written back, and an arm LeRobot calibrated
(homing offsets and limits in the servos' EEPROM) read through armctl at LeRobot's angles."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from lerobot_sim import hand_to, lerobot_calibrate, lerobot_calibrated_so101

from armctl import Arm
from armctl.config import load_config, parse_config
from armctl.errors import ConfigError
from armctl.motion.sim_factory import build_sim_arm
from armctl.servos.calibration import Calibration, JointCalibration
from armctl.servos.calibration_file import (
    CalibrationFile,
    JointRecord,
    load_calibration,
    save_calibration,
)
from armctl.servos.lerobot_calibration import (
    LeRobotJointRecord,
    LeRobotMotor,
    calibration_from_lerobot,
    dumps_lerobot_calibration,
    eeprom_mismatches,
    lerobot_degrees,
    lerobot_from_calibration,
    lerobot_percent,
    load_lerobot_calibration,
    save_lerobot_calibration,
)
from armctl.sim import SimClock, wire

# a file as LeRobot 0.6 writes it for an SO-101 follower
SO101_FILE = {
    "shoulder_pan": {"id": 1, "drive_mode": 0, "homing_offset": -1195, "range_min": 758,
                     "range_max": 3278},
    "shoulder_lift": {"id": 2, "drive_mode": 0, "homing_offset": 1417, "range_min": 816,
                      "range_max": 3214},
    "elbow_flex": {"id": 3, "drive_mode": 0, "homing_offset": -1012, "range_min": 1000,
                   "range_max": 3001},
    "wrist_flex": {"id": 4, "drive_mode": 0, "homing_offset": 1126, "range_min": 848,
                   "range_max": 3211},
    "wrist_roll": {"id": 5, "drive_mode": 0, "homing_offset": -1371, "range_min": 0,
                   "range_max": 4095},
    "gripper": {"id": 6, "drive_mode": 0, "homing_offset": 1462, "range_min": 2028,
                "range_max": 3469},
}


@pytest.fixture
def so101_json(tmp_path):
    path = tmp_path / "my_follower.json"
    path.write_text(json.dumps(SO101_FILE, indent=4))
    return path


def test_lerobot_file_round_trips_unchanged(so101_json, tmp_path):
    cfg = load_config("so101")
    cal = load_calibration(so101_json, cfg)  # told apart from TOML by its content
    back = lerobot_from_calibration(cal, cfg)
    out = save_lerobot_calibration(back, tmp_path / "again.json")
    assert json.loads(out.read_text()) == SO101_FILE
    assert list(json.loads(out.read_text())["gripper"]) == [
        "id", "drive_mode", "homing_offset", "range_min", "range_max"]


def test_lerobot_file_gives_lerobot_degrees_and_narrows_limits(so101_json):
    cfg = load_config("so101")
    cal = Calibration.from_config(cfg, so101_json)
    motors = load_lerobot_calibration(so101_json)
    for name in ("shoulder_pan", "elbow_flex", "wrist_roll"):
        jc, m = cal[name].calibration, motors[name]
        for present in (m.range_min + 7, m.mid, m.range_max - 3):
            deg = math.degrees(jc.to_q(present))
            # the same angle up to LeRobot's 360/4095 scale (armctl: 360/4096 per tick)
            assert deg == pytest.approx(lerobot_degrees(present, m, 4096) * 4095 / 4096,
                                        abs=1e-9)
            assert abs(deg - lerobot_degrees(present, m, 4096)) < 0.05
    elbow = cal["elbow_flex"].calibration  # the recorded range lies inside the config's
    assert elbow.limits == pytest.approx((elbow.to_q(1000), elbow.to_q(3001)))
    pan = cal["shoulder_pan"].calibration  # ... and it never widens them
    assert pan.limits == pytest.approx(cfg.joints[0].soft_limits)
    grip, gm = cal["gripper"].calibration, motors["gripper"]
    assert grip.to_q(gm.range_min) == pytest.approx(cfg.gripper.closed)
    assert lerobot_percent(gm.range_min, gm, apply_drive_mode=True) == 0.0


def test_armctl_file_exports_to_lerobot_and_reads_back(tmp_path):
    cfg = load_config("so101")
    rec = {j.name: JointRecord(servo_id=j.servo.id, model="STS3215", zero_ticks=2048,
                               range_ticks=(1048 + 10 * k, 3048 - 10 * k), homing_offset=-40 * k,
                               homing_offset_written=True)
           for k, j in enumerate(cfg.joints)}
    rec["gripper"] = JointRecord(servo_id=6, model="STS3215", zero_ticks=2100,
                                 range_ticks=(2100, 3000))
    toml_path = save_calibration(CalibrationFile("so101", "left", rec), tmp_path / "left.toml")
    exported = lerobot_from_calibration(load_calibration(toml_path), cfg,
                                        eeprom={6: {"homing_offset": 77}})
    json_path = save_lerobot_calibration(exported, tmp_path / "left.json")
    data = json.loads(json_path.read_text())
    assert data["elbow_flex"] == {"id": 3, "drive_mode": 0, "homing_offset": -80,
                                  "range_min": 1068, "range_max": 3028}
    assert data["gripper"]["homing_offset"] == 77  # what the servo holds, read from it
    a = Calibration.from_config(cfg, toml_path)
    b = Calibration.from_config(cfg, json_path)
    for name in ("shoulder_lift", "elbow_flex"):  # zero mid-range in both: the same angles
        for t in (1100, 2048, 2900):
            assert b[name].calibration.to_q(t) == pytest.approx(a[name].calibration.to_q(t))
    assert b["gripper"].calibration.to_q(2100) == pytest.approx(cfg.gripper.closed)


def test_export_refuses_a_range_lerobot_cannot_hold():
    cfg = load_config("so101")
    cal = CalibrationFile("so101", "x", {"shoulder_pan": JointRecord(
        1, "STS3215", zero_ticks=0, range_ticks=(-300, 700), wrapped=True)})
    with pytest.raises(ConfigError, match=r"outside 0\.\.4095"):
        lerobot_from_calibration(cal, cfg)


@pytest.mark.parametrize("change, key", [
    (lambda d: d["elbow_flex"].pop("range_max"), "elbow_flex.range_max"),
    (lambda d: d["elbow_flex"].update(range_min="870"), "elbow_flex.range_min"),
    (lambda d: d["elbow_flex"].update(offset=3), "elbow_flex.offset"),
    (lambda d: d["elbow_flex"].update(range_min=4000), "elbow_flex.range_min"),
    (lambda d: d.update(tail={"id": 9, "drive_mode": 0, "homing_offset": 0, "range_min": 0,
                              "range_max": 9}), "tail"),
])
def test_bad_lerobot_files_name_file_and_key(tmp_path, change, key):
    data = json.loads(json.dumps(SO101_FILE))
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError) as err:
        Calibration.from_config(load_config("so101"), path)
    assert str(path) in str(err.value) and key in str(err.value)


def test_motors_map_by_config_then_name_then_servo_id(tmp_path):
    text = load_config("so101").path.read_text().replace('shoulder_pan = "shoulder_pan"',
                                                         'pan = "shoulder_pan"')
    cfg = parse_config(text, path=tmp_path / "so101.toml")
    data = dict(SO101_FILE)
    data["pan"] = data.pop("shoulder_pan")
    cal = calibration_from_lerobot({k: LeRobotMotor(**v) for k, v in data.items()}, cfg)
    assert "shoulder_pan" in cal.joints
    assert lerobot_from_calibration(cal, cfg).keys() == data.keys()  # written back as "pan"
    bare = parse_config(text.split("[lerobot]")[0], path=tmp_path / "bare.toml")
    by_id = {"motor_1": LeRobotMotor(**SO101_FILE["shoulder_pan"])}
    assert list(calibration_from_lerobot(by_id, bare).joints) == ["shoulder_pan"]
    with pytest.raises(ConfigError, match="not a servo-driven joint"):
        parse_config(text.replace('pan = "shoulder_pan"', 'pan = "shoulder"'),
                     path=tmp_path / "x.toml")


def test_dynamixel_reverse_drive_mode_turns_the_direction_round():
    m = LeRobotMotor(id=3, drive_mode=1, homing_offset=0, range_min=1000, range_max=3000)
    jc = JointCalibration("XL330-M288", name="elbow_flex", limits=(-2.0, 2.0))
    LeRobotJointRecord(servo_id=3, model="XL330-M288", zero_ticks=0, range_ticks=(1000, 3000),
                       lerobot=m, protocol="dxl2").apply(jc, servo_id=3)
    assert jc.direction == -1 and jc.to_q(2000) == pytest.approx(0.0)
    assert jc.to_q(2100) == pytest.approx(-100 * jc.radians_per_tick)


def test_a_lerobot_calibrated_arm_reads_lerobot_angles_and_keeps_its_eeprom(tmp_path):
    """The SO-101 simulated, calibrated by LeRobot's procedure (offsets and limits written to
    the servos), then held in poses: armctl reads what LeRobot's formulas give, and leaves
    every homing offset and limit as LeRobot wrote it."""
    with lerobot_calibrated_so101(tmp_path) as (cfg, clock, sim, path, _data):
        motors = load_lerobot_calibration(path)
        eeprom = {sid: {r: sim.bus.servo(sid).get(r) for r in
                        ("homing_offset", "min_position_limit", "max_position_limit")}
                  for sid in range(1, 7)}
        pose = {1: 2500, 2: 1900, 3: 2200, 4: 1200, 5: 1000, 6: 3900}  # actual ticks
        for sid, actual in pose.items():
            hand_to(sim.bus, sid, actual)
        with Arm.open(cfg, port=sim.url, calibration=path, clock=clock, torque=False) as arm:
            assert eeprom_mismatches(arm.bus, motors) == []
            q = arm.joints()
            for i, name in enumerate(arm.names):
                present = sim.bus.servo(motors[name].id).get("present_position")
                assert abs(math.degrees(q[i]) - lerobot_degrees(present, motors[name], 4096)) \
                    < 0.05, name
            arm.torque(True)
            arm.move_joints(np.clip(q + 0.05, arm.soft_lower, arm.soft_upper), speed=1.0)
        for sid, regs in eeprom.items():
            for reg, value in regs.items():
                assert sim.bus.servo(sid).get(reg) == value, (sid, reg)
        sim.bus.servo(2).set("homing_offset", 5)  # someone recalibrated the arm since
        sent = []
        original = sim.bus.exchange
        sim.bus.exchange = lambda data, **kw: (sent.append(bytes(data)), original(data, **kw))[1]
        reader = wire.PacketReader(sim.bus.version)
        with pytest.raises(ConfigError) as err:  # refused before anything is written
            Arm.open(cfg, port=sim.url, calibration=path, clock=clock)
        sim.bus.exchange = original
        kinds = {p.code for data in sent for p in reader.feed(data)}
        assert sent and not kinds & {wire.WRITE, wire.SYNC_WRITE, wire.REG_WRITE,
                                     wire.BULK_WRITE}
        assert (f"shoulder_lift (servo 2): homing_offset is 5 in the servo, "
                f"{motors['shoulder_lift'].homing_offset} in the calibration file"
                in str(err.value)) and str(path) in str(err.value)
        assert sim.bus.servo(2).get("homing_offset") == 5


def test_dumps_matches_lerobot_layout():
    text = dumps_lerobot_calibration({"gripper": LeRobotMotor(6, 0, 12, 2000, 3000)})
    assert text == ('{\n    "gripper": {\n        "id": 6,\n        "drive_mode": 0,\n'
                    '        "homing_offset": 12,\n        "range_min": 2000,\n'
                    '        "range_max": 3000\n    }\n}')


def test_a_koch_lerobot_calibrated_reads_lerobot_angles(tmp_path):
    """Dynamixel: LeRobot's homing offset adds to the actual position (present = actual +
    offset), shoulder_pan and wrist_roll keep the full turn as their range."""
    cfg = load_config("koch")
    clock = SimClock()
    sim = build_sim_arm(cfg, Calibration.from_config(cfg), clock)
    try:
        middle = {1: 1900, 2: 2300, 3: 1500, 4: 2600, 5: 2048, 6: 2500}
        sweeps = {2: (1500, 3100), 3: (700, 2300), 4: (1700, 3400), 6: (2300, 3300)}
        data = lerobot_calibrate(sim, cfg, middle, sweeps, full_turn=(1, 5))
        path = tmp_path / "koch.json"
        path.write_text(json.dumps(data, indent=4))
        motors = load_lerobot_calibration(path)
        assert motors["elbow_flex"].homing_offset == 2047 - 1500
        for sid, actual in {1: 2300, 2: 2000, 3: 1100, 4: 3000, 5: 1500}.items():
            hand_to(sim.bus, sid, actual)
        with Arm.open(cfg, port=sim.url, calibration=path, clock=clock, torque=False) as arm:
            assert eeprom_mismatches(arm.bus, motors) == []
            for name, q in zip(arm.names, arm.joints()):
                present = sim.bus.servo(motors[name].id).get("present_position")
                assert abs(math.degrees(q) - lerobot_degrees(present, motors[name], 4096)) \
                    < 0.05, name
    finally:
        sim.close()
