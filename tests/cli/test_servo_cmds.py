"""armctl ports / scan / servo / doctor / calibrate, run against simulated buses."""

from __future__ import annotations

import sys

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from armctl.cli import servo_cmds
from armctl.cli.main import main
from armctl.config import load_config
from armctl.servos.calibration import Calibration


def test_port_is_never_guessed(capsys):
    with pytest.raises(SystemExit) as err:
        main(["scan"])
    assert err.value.code == 2 and "--port" in capsys.readouterr().err


def test_ports_lists_without_crashing(capsys):
    assert main(["ports"]) == 0
    assert capsys.readouterr().out.strip()


def test_scan_finds_exactly_the_simulated_servos_at_their_baud_rates(sim, capsys):
    sb, url = sim("dxl2", {1: "XL430-W250", 3: "XL330-M288", 6: "XL330-M077",
                           9: "XL330-M288"})
    sb.servo(3).set("baud_rate", 1)  # 57600
    sb.servo(9).set("baud_rate", 4)  # 2 Mbps
    assert main(["scan", "--port", url, "--protocol", "all", "--ids", "0-12"]) == 0
    captured = capsys.readouterr()
    rows = [line.split() for line in captured.out.splitlines()[1:]]
    assert sorted((int(r[0]), r[1], int(r[4]), r[5]) for r in rows) == [
        (1, "XL430-W250", 1_000_000, "dxl2"), (3, "XL330-M288", 57_600, "dxl2"),
        (6, "XL330-M077", 1_000_000, "dxl2"), (9, "XL330-M288", 2_000_000, "dxl2")]
    assert "dxl2 @ 57600 bit/s" in captured.err  # progress was shown


def test_scan_on_feetech_drops_same_wire_doubles(sim, capsys):
    sb, url = sim("sts", {2: "STS3215", 5: "STS3215"})
    sb.servo(5).set("baud_rate", 4)  # 115200
    assert main(["scan", "--port", url, "--ids", "0-8"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()[1:]]
    assert sorted((int(r[0]), r[1], int(r[4]), r[5]) for r in rows) == [
        (2, "STS3215", 1_000_000, "sts"), (5, "STS3215", 115_200, "sts")]


def test_scan_nothing_found_exit_code(sim, capsys):
    _sb, url = sim("scs", {})
    assert main(["scan", "--port", url, "--protocol", "scs", "--baud", "1000000"]) == 3
    assert "no servos found" in capsys.readouterr().out


def test_servo_read_write(sim, capsys):
    sb, url = sim("sts", {4: "STS3215"})
    assert main(["servo", "read", "--port", url, "--id", "4", "present_position"]) == 0
    assert "present_position = 2048" in capsys.readouterr().out
    assert main(["servo", "write", "--port", url, "--id", "4", "goal_speed", "-250"]) == 0
    assert bytes(sb.servo(4).mem[46:48]) == (0x8000 | 250).to_bytes(2, "little")  # s-m


def test_servo_read_write_on_an_xl330_m077(sim, capsys):
    sb, url = sim("dxl2", {6: "XL330-M077"})
    assert main(["servo", "read", "--port", url, "--id", "6", "model_number"]) == 0
    assert "model_number = 1190" in capsys.readouterr().out
    assert main(["servo", "write", "--port", url, "--id", "6", "profile_velocity", "300"]) == 0
    assert sb.servo(6).get("profile_velocity") == 300


def test_eeprom_write_asks_and_refuses_without_yes(sim, monkeypatch, capsys):
    sb, url = sim("dxl2", {1: "XL430-W250"})
    monkeypatch.setattr(servo_cmds, "prompt", lambda text: "n")
    args = ["servo", "write", "--port", url, "--protocol", "dxl2", "--id", "1",
            "return_delay_time", "0"]
    assert main(args) == 1
    assert sb.servo(1).get("return_delay_time") == 250
    assert main([*args, "--yes"]) == 0
    assert sb.servo(1).get("return_delay_time") == 0


def test_unknown_register_is_a_clear_error(sim, capsys):
    _sb, url = sim("dxl2", {1: "XL430-W250"})
    assert main(["servo", "read", "--port", url, "--id", "1", "warp_drive"]) == 1
    assert "no register 'warp_drive'" in capsys.readouterr().err


def test_missing_servo_exit_code(sim, capsys):
    _sb, url = sim("dxl2", {1: "XL430-W250"})
    assert main(["servo", "read", "--port", url, "--protocol", "dxl2", "--id", "2",
                 "present_position"]) == 4
    assert "servo 2 does not answer" in capsys.readouterr().err


def test_set_id_and_set_baud(sim, capsys):
    sb, url = sim("sts", {1: "STS3215", 2: "STS3215"})
    assert main(["servo", "set-id", "--port", url, "--id", "1", "2", "--yes"]) == 4
    assert "already taken" in capsys.readouterr().err
    assert main(["servo", "set-id", "--port", url, "--id", "1", "8", "--yes"]) == 0
    assert sorted(sb.servos) == [2, 8]
    assert main(["servo", "set-baud", "--port", url, "--id", "8", "500000", "--yes"]) == 0
    assert sb.servo(8).baudrate == 500_000
    assert main(["servo", "read", "--port", url, "--baud", "500000", "--id", "8", "id"]) == 0
    assert "id = 8" in capsys.readouterr().out


def _koch_sim(sim):
    cfg = load_config("koch")
    return sim(cfg.bus.protocol, Calibration.from_config(cfg).servo_models())


def test_doctor_healthy_koch_warns_about_return_delay(sim, capsys):
    _sb, url = _koch_sim(sim)
    assert main(["doctor", "koch", "--port", url]) == 0
    out = capsys.readouterr().out
    assert "ok    servo 3 (elbow_flex): XL330-M288" in out
    assert "return delay 500 us" in out and "0 problem(s)" in out


def test_doctor_names_wrong_baud_and_latched_error(sim, capsys):
    sb, url = _koch_sim(sim)
    sb.servo(3).set("baud_rate", 1)  # 57600 while the config says 1 Mbps
    sb.servo(5).faults.hardware_error("overload")
    assert main(["doctor", "koch", "--port", url]) == 4
    out = capsys.readouterr().out
    assert "servo 3 (XL330-M288) answers at 57600 bit/s, the config says 1000000" in out
    assert "set-baud" in out
    assert "servo 5: latched error(s) overload" in out


def test_doctor_on_the_config_simulator(capsys):
    assert main(["doctor", "so101", "--port", "sim"]) == 0
    assert "0 problem(s)" in capsys.readouterr().out


def test_calibrate_hand_moved_joints_with_a_wrap(sim, monkeypatch, tmp_path, capsys):
    cfg = load_config("so101")
    sb, url = sim("sts", Calibration.from_config(cfg).servo_models())
    zero = {1: 4000, 2: 2048, 3: 1900, 4: 2200, 5: 2048, 6: 2048}

    def at_zero(text):
        for sid, t in zero.items():
            sb.move_by_hand(sid, t)
        return ""

    # shoulder_pan sweeps across the 4095 -> 0 seam; the others swing +-500 ticks
    script = [{1: 4090}, {1: 40}, {1: 400}, {1: 60}, {1: 3700}, {1: 3500}, {1: 4000}]
    script += [{sid: zero[sid] + d for sid in range(2, 7)} for d in (-250, -500, 0, 250, 500)]
    script += [{sid: zero[sid] for sid in range(2, 7)}]
    steps = iter(script)

    def hand(timeout):
        step = next(steps, None)
        if step is None:
            return True
        for sid, t in step.items():
            sb.move_by_hand(sid, t)
        return False

    monkeypatch.setattr(servo_cmds, "prompt", at_zero)
    monkeypatch.setattr(servo_cmds, "poll_enter", hand)
    out_file = tmp_path / "cal" / "left.toml"
    assert main(["calibrate", "so101", "--port", url, "--arm-id", "left",
                 "--output", str(out_file), "--yes"]) == 0
    printed = capsys.readouterr().out
    assert "homing offsets written" in printed
    data = tomllib.loads(out_file.read_text())
    pan = data["joints"]["shoulder_pan"]
    assert data["schema_version"] == 1 and data["config"] == "so101" and data["arm_id"] == "left"
    assert pan["wrapped"] and pan["homing_offset_written"]
    # swept 3500 .. 4496 (= 400 past the seam): centred on 2048 by a shift of -1950 ticks
    assert pan["homing_offset"] == 1950 and pan["range_ticks"] == [1550, 2546]
    assert pan["zero_ticks"] == 2050
    assert not data["joints"]["elbow_flex"]["wrapped"]
    # the servo now reads the zero pose in the middle of its range, seam outside the travel
    assert sb.servo(1).get("present_position") == pan["zero_ticks"]
    cal = Calibration.from_config(cfg, out_file)
    pan_cal = cal["shoulder_pan"].calibration
    assert pan_cal.to_q(sb.servo(1).get("present_position")) == pytest.approx(0.0)
    sb.move_by_hand(1, 2546)  # raw 400, past the old seam, reads 2546 now
    q = pan_cal.to_q(sb.servo(1).get("present_position"))
    assert q == pytest.approx(496 * pan_cal.radians_per_tick)
    elbow = sb.servo(3).get("present_position")  # back at its zero pose, new frame
    assert cal["elbow_flex"].calibration.to_q(elbow) == pytest.approx(0.0)


def test_calibrate_refuses_a_joint_that_did_not_move(sim, monkeypatch, tmp_path, capsys):
    cfg = load_config("so101")
    _sb, url = sim("sts", Calibration.from_config(cfg).servo_models())
    monkeypatch.setattr(servo_cmds, "prompt", lambda text: "")
    monkeypatch.setattr(servo_cmds, "poll_enter", lambda timeout: True)
    out_file = tmp_path / "c.toml"
    assert main(["calibrate", "so101", "--port", url, "--output", str(out_file)]) == 2
    assert "did not move" in capsys.readouterr().err and not out_file.exists()


def test_calibrate_without_confirmation_leaves_eeprom_alone(sim, monkeypatch, tmp_path, capsys):
    cfg = load_config("so101")
    sb, url = sim("sts", Calibration.from_config(cfg).servo_models())
    answers = iter(["", "n"])  # Enter at the zero pose, then "no" to the EEPROM question
    monkeypatch.setattr(servo_cmds, "prompt", lambda text: next(answers))
    swings = iter([{sid: 2048 + d for sid in range(1, 7)} for d in (-300, 300, 0)])

    def hand(timeout):
        step = next(swings, None)
        for sid, t in (step or {}).items():
            sb.move_by_hand(sid, t)
        return step is None

    monkeypatch.setattr(servo_cmds, "poll_enter", hand)
    out_file = tmp_path / "c.toml"
    assert main(["calibrate", "so101", "--port", url, "--output", str(out_file)]) == 0
    assert "EEPROM left unchanged" in capsys.readouterr().out
    data = tomllib.loads(out_file.read_text())
    assert not any(j["homing_offset_written"] for j in data["joints"].values())
    assert all(sb.servo(i).get("homing_offset") == 0 for i in range(1, 7))
    cal = Calibration.from_config(cfg, out_file)  # usable: no joint crosses the seam
    assert cal["elbow_flex"].calibration.to_q(2048) == pytest.approx(0.0)


def _hand_script(sb, steps):
    it = iter(steps)

    def hand(timeout):
        step = next(it, None)
        for sid, t in (step or {}).items():
            sb.move_by_hand(sid, t)
        return step is None

    return hand


def test_calibrate_dynamixel_needs_no_eeprom(sim, monkeypatch, tmp_path, capsys):
    sb, url = _koch_sim(sim)
    monkeypatch.setattr(servo_cmds, "prompt", lambda text: "")
    monkeypatch.setattr(servo_cmds, "poll_enter", _hand_script(
        sb, [{i: 2048 + d for i in range(1, 7)} for d in (-400, 400, 0)]))
    out_file = tmp_path / "koch.toml"
    assert main(["calibrate", "koch", "--port", url, "--output", str(out_file)]) == 0
    assert "homing offsets" not in capsys.readouterr().out  # nothing to ask
    data = tomllib.loads(out_file.read_text())
    assert data["joints"]["elbow_flex"]["range_ticks"] == [1648, 2448]


def test_calibrate_refuses_a_seam_crossing_position_mode_dynamixel(sim, monkeypatch, tmp_path,
                                                                    capsys):
    sb, url = _koch_sim(sim)
    monkeypatch.setattr(servo_cmds, "prompt", lambda text: "")
    steps = [{i: 2048 + d for i in range(2, 7)} for d in (-400, 400, 0)]
    steps[0][1] = 4000
    steps[1][1] = 100  # shoulder_pan crosses 4095 -> 0
    monkeypatch.setattr(servo_cmds, "poll_enter", _hand_script(sb, steps))
    assert main(["calibrate", "koch", "--port", url, "--output", str(tmp_path / "k.toml")]) == 2
    assert "extended position mode" in capsys.readouterr().err


def test_doctor_names_an_id_clash(sim, capsys):
    sb, url = _koch_sim(sim)
    sb.servo(3).faults.wrong_id(4, "sync_read")  # the elbow answers as the wrist
    assert main(["doctor", "koch", "--port", url]) == 4
    out = capsys.readouterr().out
    assert "FAIL  id clash:" in out and "two servos may share id 4" in out
    assert "carried an id other than the servo asked: id 4 (" in out
    assert "armctl servo set-id" in out
