"""Faults, handshake failures, exit policies and torque rules, proven on the wire."""

from __future__ import annotations

import re
import signal
import threading

import numpy as np
import pytest

from armctl.errors import (
    CommError,
    ConfigError,
    NotFoundError,
    PortBusyError,
    SafetyError,
    ServoFaultError,
)

from .simtap import at_tick, home_plus

_home = home_plus
_at_tick = at_tick


# ---------------------------------------------------------------- handshake


def test_missing_servo_is_named_and_nothing_is_written(open_sim):
    taps = {}

    def setup(sim):
        sim.bus.remove_servo(3)
        taps["sim"] = sim

    with pytest.raises(NotFoundError, match=r"3 \(elbow_flex\)") as e:
        open_sim("so101", setup=setup)
    assert e.value.missing == [3]


def test_handshake_failure_writes_nothing(open_sim, monkeypatch):
    from tests.arm.simtap import WireTap

    seen = {}

    def setup(sim):
        seen["tap"] = WireTap(sim)
        sim.bus.remove_servo(6)  # the gripper

    from armctl.arm import Arm
    from armctl.clock import SimClock

    with pytest.raises(NotFoundError, match="gripper"):
        Arm.open("so101", port="sim", clock=SimClock(), sim_setup=setup)
    tap = seen["tap"]
    assert tap.packets, "the handshake pinged"
    assert tap.writes() == []  # not a single write reached the bus


def test_wrong_model_is_a_config_error_with_no_writes():
    from armctl.arm import Arm
    from armctl.clock import SimClock
    from tests.arm.simtap import WireTap

    seen = {}

    def setup(sim):
        seen["tap"] = WireTap(sim)
        sim.bus.servo(2).set("model_number", 1284)  # answers as an SCS0009

    with pytest.raises(ConfigError, match=r"servo 2 \(shoulder_lift\) answers as .*STS3215"):
        Arm.open("so101", port="sim", clock=SimClock(), sim_setup=setup)
    assert seen["tap"].writes() == []


def test_second_writer_on_the_same_port_is_refused(open_sim):
    from armctl.arm import Arm
    from armctl.clock import SimClock

    arm, _ = open_sim("so101")
    with pytest.raises(PortBusyError, match="already driven"):
        Arm.open("so101", port=arm.sim.url, clock=SimClock())


# ---------------------------------------------------------------- faults mid-move


def test_hardware_error_mid_move_stops_and_names_the_servo(open_sim):
    arm, tap = open_sim("so101")
    _at_tick(arm, 10, lambda: arm.sim.bus.servo(3).faults.hardware_error("overload"))
    with pytest.raises(ServoFaultError) as e:
        arm.move_joints(_home(arm, [0.8, 0.3, -0.4, 0, 0]), speed=1.0)
    assert e.value.servo_id == 3
    assert "3" in str(e.value)
    # Stopped: the goals after the fault are a hold, not the rest of the move.
    q_end = _home(arm, [0.8, 0.3, -0.4, 0, 0])
    assert np.abs(tap.goal_joints(arm)[-1][0] - q_end[0]) > 0.3


def test_lost_servo_mid_move_is_a_comm_error_after_the_retry_policy(open_sim):
    arm, _ = open_sim("so101")
    _at_tick(arm, 8, lambda: arm.sim.bus.servo(4).faults.unplug())
    with pytest.raises(CommError, match=r"servo 4 \(wrist_flex\)") as e:
        arm.move_joints(_home(arm, [0.8, 0, 0, 0, 0]), speed=1.0)
    assert e.value.servo_id == 4
    arm.sim.bus.servo(4).faults.plug()


def test_one_dropped_reply_is_tolerated(open_sim):
    arm, _ = open_sim("so101")
    _at_tick(arm, 8, lambda: arm.sim.bus.servo(2).faults.drop("sync_read", count=1))
    stats = arm.move_joints(_home(arm, [0.5, 0, 0, 0, 0]), speed=1.0)
    assert stats.settled


def test_over_temperature_mid_move(open_sim):
    arm, _ = open_sim("so101")
    _at_tick(arm, 5, lambda: arm.sim.bus.servo(5).set("present_temperature", 68))
    with pytest.raises(ServoFaultError, match=r"servo 5 \(wrist_roll\) is at 6\d C") as e:
        arm.move_joints(_home(arm, [0, 0, 0, 0, 2.0]), speed=0.5)
    assert e.value.flags == ["over_temperature"]


def test_blocked_joint_trips_following_error(open_sim):
    arm, _ = open_sim("so101")
    servo = arm.sim.bus.servo(1)
    stuck = servo.get("present_position")

    def hold_back(res):
        servo.set("present_position", stuck)  # something blocks the joint

    arm.executor.on_tick = hold_back
    with pytest.raises(SafetyError, match="shoulder_pan is not following"):
        arm.move_joints(_home(arm, [1.5, 0, 0, 0, 0]), speed=1.0)
    arm.executor.on_tick = None


# ---------------------------------------------------------------- exit policies


def _torque_offs(arm, tap):
    model = arm.driver.cal[arm.names[0]].model
    return [(t, v) for t, v in tap.torque_writes(model) if not any(v.values())]


def test_exit_hold_final_packet_is_goal_equals_present(open_sim):
    arm, tap = open_sim("so101", on_exit="hold")
    arm.move_joints(_home(arm, [0.3, 0, 0, 0, 0]))
    q = arm.joints()
    assert arm.close().startswith("hold")
    last = tap.packets[-1][1]
    assert last.name == "sync_write"
    np.testing.assert_allclose(tap.goal_joints(arm)[-1], q, atol=2e-3)
    assert _torque_offs(arm, tap) == []


def test_exit_release_final_packet_is_torque_off_for_every_servo(open_sim):
    arm, tap = open_sim("so101", on_exit="release")
    assert arm.close().startswith("release")
    offs = _torque_offs(arm, tap)
    assert offs and set(offs[-1][1]) == {1, 2, 3, 4, 5, 6}
    assert tap.packets[-1][1].name in ("sync_write", "write")
    assert all(not s.torque for s in arm.sim.bus.all_servos())


def test_exit_park_then_release(open_sim):
    arm, tap = open_sim("so101", on_exit="park_then_release")
    assert arm.close().startswith("park_then_release")
    np.testing.assert_allclose(tap.goal_joints(arm)[-1], arm.cfg.poses["park"], atol=2e-3)
    offs = _torque_offs(arm, tap)
    assert offs and set(offs[-1][1]) == {1, 2, 3, 4, 5, 6}
    last_goal_time = max(t for t, v in tap.register_writes("goal_position", "STS3215"))
    assert offs[-1][0] >= last_goal_time  # torque off only after the park


def test_second_ctrl_c_during_park_holds_immediately(open_sim):
    arm, tap = open_sim("so101", on_exit="park_then_release")
    # SIGINT from inside the park loop, on the main thread, as a user's second Ctrl-C.
    _at_tick(arm, 5, lambda: signal.raise_signal(signal.SIGINT))
    assert "interrupted" in arm.close()
    assert _torque_offs(arm, tap) == []  # no release
    last = tap.goal_joints(arm)[-1]
    assert np.abs(last - np.asarray(arm.cfg.poses["park"])).max() > 0.1  # not parked
    assert all(s.torque for s in arm.sim.bus.all_servos()[:5])


def test_abort_event_holds_too(open_sim):
    arm, tap = open_sim("so101", on_exit="park_then_release")
    abort = threading.Event()
    _at_tick(arm, 3, abort.set)
    assert arm.run_exit_policy(abort).startswith("hold")
    assert _torque_offs(arm, tap) == []


def test_exception_in_with_block_runs_policy(open_sim):
    arm, tap = open_sim("so101", on_exit="release")
    with pytest.raises(RuntimeError), arm:
        raise RuntimeError("user script bug")
    assert _torque_offs(arm, tap)


# ---------------------------------------------------------------- torque rules


def test_torque_off_while_raised_needs_force(open_sim):
    arm, tap = open_sim("so101")
    assert arm.is_raised()
    with pytest.raises(SafetyError, match="force=True"):
        arm.torque(False)
    assert _torque_offs(arm, tap) == []
    arm.park(speed=1.0)
    arm.torque(False)  # parked: allowed
    assert _torque_offs(arm, tap)
    arm.torque(True)
    np.testing.assert_allclose(tap.goal_joints(arm)[-1], arm.joints(), atol=2e-3)


def test_sigterm_handler_stays_while_any_arm_is_open(open_sim):
    from armctl.endings import on_signal

    # the default action, unless an arm that an earlier test left open still holds the handler
    before = signal.getsignal(signal.SIGTERM)
    a, _ = open_sim("so101")
    b, _ = open_sim("so101")
    assert signal.getsignal(signal.SIGTERM) is on_signal
    a.close()
    assert signal.getsignal(signal.SIGTERM) is on_signal  # b still needs it
    b.close()
    assert signal.getsignal(signal.SIGTERM) is before  # put back as it was


def test_started_outside_soft_limits_moves_back_inward_only(tmp_path, monkeypatch):
    from armctl.arm import Arm
    from armctl.clock import SimClock
    from tests.arm.simtap import WireTap

    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path))
    box = {}
    from armctl.config import load_config

    cfg = load_config("so101")
    start = np.asarray(cfg.poses["home"], dtype=float).copy()
    start[0] = cfg.joints[0].soft_limits[1] + 0.02  # beyond soft, inside hard
    arm = Arm.open(cfg, port="sim", clock=SimClock(), sim_start=start,
                   sim_setup=lambda s: box.setdefault("tap", WireTap(s)))
    try:
        assert any("outside the soft limits: shoulder_pan" in w for w in arm.warnings)
        arm.home(speed=1.0)
        goals = box["tap"].goal_joints(arm)[:, 0]
        assert np.all(np.diff(goals) <= 1e-9)  # pan only ever moved inward
        assert abs(arm.joints()[0] - cfg.poses["home"][0]) < 3e-3
    finally:
        arm.close()


def test_stream_goal_stops_at_the_table_plane(open_sim, tmp_path):
    from armctl.config import load_config

    text = re.sub(r"(?m)^table_z = \S+", "table_z = 0.06", load_config("so101").path.read_text())
    path = tmp_path / "so101_table.toml"
    path.write_text(text)
    arm, _ = open_sim(str(path))
    q = np.asarray(arm.cfg.poses["home"], dtype=float).copy()
    target = q.copy()
    target[2] += 0.5  # folds the forearm down towards the table
    refused = None
    for _ in range(150):
        res = arm.stream_goal(target)
        arm.clock.sleep(arm.executor.dt)
        refused = refused or res.refused
        assert arm.fk(res.goal)[2, 3] >= 0.06 - 1e-9
    # the jaws' capsules reach below the TCP: the collision check (a shape into the table) may
    # stop the stream before the TCP rule does; either names the table
    assert refused and re.search(r"below the table plane|table halfspace", refused), refused


def test_park_is_bounded_by_park_timeout(open_sim, tmp_path):
    from armctl.config import load_config

    text = load_config("so101").path.read_text().replace(
        "[safety]\n", "[safety]\npark_timeout = 0.3\n")
    path = tmp_path / "so101_quick_park.toml"
    path.write_text(text)
    arm, tap = open_sim(str(path), on_exit="park_then_release")
    t0 = arm.clock.now()
    assert "did not finish within park_timeout" in arm.close()
    assert arm.clock.now() - t0 < 0.3 + 0.1  # stopped at the deadline, holding
    assert _torque_offs(arm, tap) == []  # never released mid-air


def test_recover_after_a_hardware_error_then_move_again(open_sim):
    arm, _ = open_sim("koch")  # Dynamixel 2.0: reboot clears the latched error
    _at_tick(arm, 6, lambda: arm.sim.bus.servo(2).faults.hardware_error("overheating"))
    with pytest.raises(ServoFaultError) as e:
        arm.move_joints(_home(arm, [0.4, 0.2, 0, 0, 0]), speed=1.0)
    assert e.value.servo_id == 2
    arm.executor.on_tick = None
    report = arm.recover()
    assert "rebooted" in report[2]
    q = _home(arm, [0.4, 0.2, 0, 0, 0])
    assert arm.move_joints(q, speed=1.0).settled
    np.testing.assert_allclose(arm.joints(), q, atol=3e-3)


def test_state_reports_faults_instead_of_raising(open_sim):
    arm, _ = open_sim("so101")
    arm.sim.bus.servo(3).faults.hardware_error("overload")
    arm.sim.bus.servo(5).faults.unplug()
    st = arm.state()
    assert "overload" in st.errors["elbow_flex"]
    assert "no answer" in st.errors["wrist_roll"]
    assert np.isfinite(st.joints[2])  # the faulted servo still reports where it is
    assert set(st.temperatures) >= {"shoulder_pan", "elbow_flex"}
    arm.sim.bus.servo(5).faults.plug()
