"""The `armctl` LeRobot robot's logic, without LeRobot: features, units, clamping, the
control loop that send_action only feeds, and an arm that LeRobot calibrated."""

from __future__ import annotations

import math

import pytest
from lerobot_robot_armctl.follower import ArmctlFollower, live_follower
from lerobot_robot_armctl.space import POSE_KEYS
from lerobot_sim import hand_to, lerobot_calibrated_so101

from armctl.errors import CommError, ConfigError
from armctl.servos.lerobot_calibration import LeRobotMotor, lerobot_degrees, lerobot_percent
from armctl.sim import SimClock

SO101_KEYS = ["shoulder_pan.pos", "shoulder_lift.pos", "elbow_flex.pos", "wrist_flex.pos",
              "wrist_roll.pos", "gripper.pos"]


@pytest.fixture
def follower():
    f = ArmctlFollower("so101", "sim", open_kwargs={"clock": SimClock()})
    f.connect(start_loop=False)  # the tests run the loop's cycles themselves
    yield f
    f.disconnect()


def run(f: ArmctlFollower, seconds: float) -> None:
    for _ in range(round(seconds / f.streamer.dt)):
        f.streamer.step()
        f.arm.clock.advance(f.streamer.dt)


def test_features_follow_lerobot_names_and_exist_before_connect():
    f = ArmctlFollower("so101")
    assert list(f.action_features()) == SO101_KEYS
    assert list(f.observation_features()) == [*SO101_KEYS, *POSE_KEYS]
    assert not f.connected


def test_acting_before_connect_says_connect_first_even_under_python_O():
    f = ArmctlFollower("so101")
    for door in (f.get_observation, lambda: f.send_action(dict.fromkeys(SO101_KEYS, 0.0))):
        with pytest.raises(ConnectionError, match="connect"):
            door()


def test_action_reaches_the_goal_within_the_arm_limits(follower):
    start = follower.get_observation()
    sent = follower.send_action({"shoulder_pan.pos": 20.0, "gripper.pos": 50.0})
    assert sent["shoulder_pan.pos"] == pytest.approx(20.0)
    assert sent["elbow_flex.pos"] == pytest.approx(start["elbow_flex.pos"])  # held
    run(follower, 0.1)
    early = follower.get_observation()["shoulder_pan.pos"]
    assert 0.0 < early < 15.0  # rate limited: no jump
    run(follower, 2.0)
    obs = follower.get_observation()
    assert obs["shoulder_pan.pos"] == pytest.approx(20.0, abs=0.2)
    assert obs["gripper.pos"] == pytest.approx(50.0, abs=0.5)
    pose = follower.arm.fk(follower.arm.joints())
    assert obs["ee.x"] == pytest.approx(pose[0, 3], abs=1e-3)


def test_a_goal_past_a_limit_is_clamped_and_reported(follower):
    sent = follower.send_action({"shoulder_pan.pos": 170.0, "gripper.pos": 140.0})
    soft_max = math.degrees(follower.arm.soft_upper[0])
    assert sent["shoulder_pan.pos"] == pytest.approx(soft_max) and soft_max < 110
    assert sent["gripper.pos"] == pytest.approx(100.0)
    run(follower, 3.0)
    assert follower.get_observation()["shoulder_pan.pos"] == pytest.approx(soft_max, abs=0.2)


def test_unknown_action_keys_are_refused(follower):
    with pytest.raises(ConfigError, match=r"shoulder\.pos"):
        follower.send_action({"shoulder.pos": 3.0})


def test_send_action_only_sets_the_target(follower):
    sent_packets = []
    bus = follower.arm.sim.bus
    original = bus.exchange

    def tapped(data, **kw):
        sent_packets.append(bytes(data))
        return original(data, **kw)

    bus.exchange = tapped
    for k in range(10):
        follower.send_action({"shoulder_pan.pos": float(k)})
        follower.get_observation()
    assert sent_packets == []  # LeRobot's calls never touch the bus
    run(follower, 0.2)
    assert sent_packets  # the loop does


def test_the_loop_thread_streams_and_the_keyboard_finds_the_follower():
    f = ArmctlFollower("so101", "sim", open_kwargs={"sim_speed": 20.0})
    f.connect()
    try:
        assert live_follower("so101") is f
        f.send_action({"wrist_flex.pos": 30.0})
        f.streamer.wait_ticks(120, timeout=30.0)  # a hang guard: the ticks, however slow
        assert f.get_observation()["wrist_flex.pos"] == pytest.approx(30.0, abs=0.5)
        assert f.streamer.stats.ticks >= 120
    finally:
        f.disconnect()
    assert live_follower("so101") is None


def test_an_arm_lerobot_calibrated_observes_lerobot_values(tmp_path):
    with lerobot_calibrated_so101(tmp_path) as (_cfg, clock, sim, path, data):
        for sid, actual in {1: 2400, 2: 1900, 3: 2200, 4: 1200, 5: 700, 6: 3950}.items():
            hand_to(sim.bus, sid, actual)
        f = ArmctlFollower("so101", sim.url, str(path), open_kwargs={"clock": clock})
        f.connect(start_loop=False)
        try:
            obs = f.get_observation()
        finally:
            f.disconnect()
        for name, entry in data.items():
            m = LeRobotMotor(**entry)
            present = sim.bus.servo(m.id).get("present_position")
            if name == "gripper":
                want = lerobot_percent(present, m, apply_drive_mode=True)
                assert obs["gripper.pos"] == pytest.approx(want, abs=1e-6)
            else:
                assert obs[f"{name}.pos"] == pytest.approx(lerobot_degrees(present, m, 4096),
                                                           abs=0.05)
        sim.bus.servo(4).set("max_position_limit", 4000)  # recalibrated since
        stale = ArmctlFollower("so101", sim.url, str(path), open_kwargs={"clock": clock})
        with pytest.raises(ConfigError, match=r"wrist_flex \(servo 4\): max_position_limit"):
            stale.connect(start_loop=False)
        assert not stale.connected


def test_the_simulator_runs_with_a_lerobot_calibration(tmp_path):
    """port "sim" builds the simulated arm from the calibration itself, LeRobot's JSON too."""
    with lerobot_calibrated_so101(tmp_path) as (_cfg, _clock, _sim, path, _data):
        f = ArmctlFollower("so101", "sim", str(path), open_kwargs={"clock": SimClock()})
        f.connect(start_loop=False)
        try:
            sent = f.send_action({"elbow_flex.pos": 30.0, "gripper.pos": 20.0})
            run(f, 2.0)
            obs = f.get_observation()
            assert obs["elbow_flex.pos"] == pytest.approx(sent["elbow_flex.pos"], abs=0.2)
            assert obs["gripper.pos"] == pytest.approx(20.0, abs=0.5)
        finally:
            f.disconnect()


def test_a_lost_gripper_reply_keeps_the_loop_going_a_silent_one_stops_it(follower):
    gripper = follower.arm.sim.servo("gripper")
    gripper.faults.drop("read", count=3)  # one cycle's reading, retries included
    run(follower, 0.1)
    assert follower.streamer.error is None
    gripper.faults.drop("read", count=1000)  # silent from now on
    follower.streamer.start()
    follower.streamer.wait_ticks(10, timeout=30.0)  # returns at the first error
    with pytest.raises(CommError, match="gripper"):
        follower.get_observation()
