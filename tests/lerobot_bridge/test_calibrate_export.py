"""`armctl calibrate --export-lerobot`: the calibration also written as a LeRobot file."""

from __future__ import annotations

import json
import math

import pytest

from armctl.cli import servo_cmds
from armctl.cli.main import main
from armctl.config import load_config
from armctl.servos.calibration import Calibration
from armctl.servos.lerobot_calibration import lerobot_degrees, load_lerobot_calibration
from armctl.sim import SimBus, register_bus, unregister_bus


@pytest.fixture
def so101_bus():
    cfg = load_config("so101")
    sb = SimBus("sts")
    for sid, model in Calibration.from_config(cfg).servo_models().items():
        sb.add_servo(sid, model, position=2048)
    url = register_bus("lerobot-export-test", sb)
    yield cfg, sb, url
    unregister_bus("lerobot-export-test")


def test_calibrate_exports_a_lerobot_file_matching_the_servos(so101_bus, monkeypatch, tmp_path,
                                                               capsys):
    cfg, sb, url = so101_bus
    monkeypatch.setattr(servo_cmds, "prompt", lambda text: "")
    # every joint off-centre at the zero pose, then swung -400 .. +500 ticks around it
    zero = {1: 2400, 2: 1800, 3: 2048, 4: 2300, 5: 2048, 6: 2600}
    for sid, t in zero.items():
        sb.move_by_hand(sid, t)
    steps = iter([{s: t + d for s, t in zero.items()} for d in (-400, 500, 0)])

    def hand(timeout):
        step = next(steps, None)
        for sid, t in (step or {}).items():
            sb.move_by_hand(sid, t)
        return step is None

    monkeypatch.setattr(servo_cmds, "poll_enter", hand)
    out_toml = tmp_path / "cal" / "left.toml"
    assert main(["calibrate", "so101", "--port", url, "--output", str(out_toml), "--yes",
                 "--export-lerobot"]) == 0
    out_json = out_toml.with_suffix(".json")
    assert f"wrote {out_json} (LeRobot calibration)" in capsys.readouterr().out
    motors = load_lerobot_calibration(out_json)
    assert list(motors) == [*cfg.lerobot_motors]
    for m in motors.values():
        servo = sb.servo(m.id)
        assert m.homing_offset == servo.get("homing_offset")  # what LeRobot will compare
        assert (m.range_max - m.range_min) == 900 and m.drive_mode == 0
    # LeRobot's 0 deg is the middle of the range: 50 ticks past armctl's zero pose here
    elbow = motors["elbow_flex"]
    present = sb.servo(3).get("present_position")
    assert lerobot_degrees(present, elbow, 4096) == pytest.approx(-50 * 360 / 4095)
    armctl_q = Calibration.from_config(cfg, out_json)["elbow_flex"].calibration.to_q(present)
    assert math.degrees(armctl_q) == pytest.approx(-50 * 360 / 4096)
    assert json.loads(out_json.read_text())["gripper"]["id"] == 6
