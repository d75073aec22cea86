"""LeRobot's own ``calibrate()`` of an SO-101 follower, on a physics arm, through the
simulator's hand (when LeRobot and MuJoCo are installed).

LeRobot's FeetechMotorsBus talks the real bytes to the simulated servos (served on a
pseudo-terminal, which it opens as the device it is); where LeRobot asks the user to hold the
arm in the middle of its range and to sweep each joint, the hand turns the horns (through
what the table lets it: the middle half of each joint's range). With torque off the arm is
limp under gravity: between the hand's touches it drops, and LeRobot reads that. Stepped
clock: the world moves only when the test says so.
"""

from __future__ import annotations

import builtins

import pytest

pytest.importorskip("lerobot", reason="LeRobot is not installed in this Python (it needs "
                    "Python >= 3.12 and torch; see integrations/lerobot/README.md)")
pytestmark = pytest.mark.skipif(__import__("sys").platform == "win32",
                                reason="the simulator's ptys need POSIX")
pytest.importorskip("mujoco", reason="the [physics] extra (MuJoCo >= 4) is not installed")

from lerobot_sim import HALF_TURN, SO101_MIDDLE, hand_to  # noqa: E402

TOUCH_S = 0.02  # s between the hand's touches (LeRobot reads in between)
# what a limp joint may move in one TOUCH_S (~13 deg): the SO-101's shoulder_lift, swept
# to its upper end with the rest held at the middle, reads ~8 deg short of where the hand put it
DROP_TICKS = 150


@pytest.mark.slow
def test_lerobot_calibrate_on_a_physics_so101(tmp_path, monkeypatch):
    from lerobot.motors import motors_bus
    from lerobot.robots.so_follower import SO101Follower, SO101FollowerConfig

    from armctl.config import load_config
    from armctl.motion.sim_factory import build_sim_arm
    from armctl.servos.calibration import Calibration
    from armctl.sim import SimClock
    from armctl.sim.pty import PtyBridge

    cfg = load_config("so101")
    clock = SimClock()
    sim = build_sim_arm(cfg, Calibration.from_config(cfg), clock, physics=True)
    names = {sid: name for name, sid in sim.ids.items()}
    limits = {b.name: b.limits for b in sim.world.spec.bodies}  # the joints' mechanical range
    swept = [sid for sid in sorted(SO101_MIDDLE) if names[sid] != "wrist_roll"]  # full turn
    touches: list[tuple[int, float]] = []
    expected: dict[int, list[float]] = {}

    def user_input(prompt: str = "") -> str:
        if "middle of their range" in prompt:
            for sid, actual in SO101_MIDDLE.items():
                hand_to(sim.bus, sid, actual)
        return ""  # ENTER

    held: dict[int, float] = {}  # where the hand holds each joint (present ticks)

    def enter_pressed() -> bool:
        if not expected:  # recording starts: each joint swept to its ends and back
            for sid in SO101_MIDDLE:
                held[sid] = float(sim.bus.servo(sid).position)
            for sid in swept:
                drive = sim.bus.servo(sid).drive
                lo, hi = limits[names[sid]]
                ends = [drive.ticks(lo + 0.25 * (hi - lo)), drive.ticks(hi - 0.25 * (hi - lo))]
                expected[sid] = ends
                touches.extend((sid, t) for t in (*ends, held[sid]))
        clock.advance(TOUCH_S)  # the limp arm drops under gravity meanwhile
        if not touches:
            return True
        sid, ticks = touches.pop(0)
        held[sid] = ticks
        for i, t in held.items():  # the hand holds the whole arm, moving one joint
            sim.bus.servo(i).move_by_hand(t)  # present ticks, as the servo counts now
        return False

    monkeypatch.setattr(builtins, "input", user_input)
    monkeypatch.setattr(motors_bus, "enter_pressed", enter_pressed)
    bridge = PtyBridge(sim.bus).start()
    robot = SO101Follower(SO101FollowerConfig(port=bridge.path, id="physics",
                                              calibration_dir=tmp_path))
    try:
        robot.bus.connect()
        try:
            robot.calibrate()
        finally:
            robot.bus.disconnect(disable_torque=False)
        cal = robot.calibration
    finally:
        bridge.stop()
        sim.close()
    assert (tmp_path / "physics.json").exists()
    for sid, name in names.items():
        c = cal[name]
        assert c.id == sid
        # Feetech: present = actual - offset; the middle pose reads a half turn
        assert abs(SO101_MIDDLE[sid] - c.homing_offset - HALF_TURN) <= 2, name
        if sid in expected:
            lo, hi = sorted(expected[sid])
            lo, hi = min(lo, HALF_TURN), max(hi, HALF_TURN)  # it starts from the middle
            # the range is the sweep as LeRobot read it: each end off by at most what the
            # limp joint drops under gravity in one touch
            assert abs(c.range_min - lo) <= DROP_TICKS, (name, c, lo, hi)
            assert abs(c.range_max - hi) <= DROP_TICKS, (name, c, lo, hi)
        else:
            assert (c.range_min, c.range_max) == (0, 4095)
