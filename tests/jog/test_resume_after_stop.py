"""Resume after a safety stop (issue 16.1): `r` never pushes on into what stopped the arm
with the key still held, and the first goal after it is where the arm is."""

from __future__ import annotations

import numpy as np
import pytest
from test_controller import hold, make, run

from armctl.errors import SafetyError
from armctl.jog.keymap import action_for


def _blocked_beyond(c, target, x_wall):
    good = target.send_goal

    def send(q):
        if c._fk_base(q)[0, 3] > x_wall:
            raise SafetyError("joint 2 is not following its goal: collision or stall")
        good(q)

    target.send_goal = send
    return good


def test_held_key_does_not_push_again_after_r_until_pressed_afresh():
    c, target = make()
    x0 = c._fk_base(c.q_goal)[0, 3]
    good = _blocked_beyond(c, target, x0 + 0.004)
    run(c, 1.0, hold("q", 1.0))  # +X into the obstacle
    assert c.stopped and c.status == "SAFETY_STOP"
    x_stop = max(c._fk_base(g)[0, 3] for g in target.goals)
    target.send_goal = good  # the obstacle is gone: only the key decides now
    n = len(target.goals)
    keys = hold("q", 0.6)
    keys[1] = "r"  # r pressed while q is still held (autorepeat goes on)
    run(c, 0.6, keys)
    assert not c.stopped
    xs = [c._fk_base(g)[0, 3] for g in target.goals[n:]]
    assert all(x <= x_stop + 1e-9 for x in xs), "pushed on into the obstacle after r"
    assert c.last_refusal.code == "SAFETY_STOP" and "release the key" in c.last_refusal.message
    # released (longer than the command timeout), then pressed again: it moves that way
    run(c, 0.5)
    run(c, 0.5, hold("q", 0.4))
    assert max(c._fk_base(g)[0, 3] for g in target.goals[n:]) > x_stop + 1e-3


def test_another_key_after_r_moves_at_once():
    c, target = make()
    x0 = c._fk_base(c.q_goal)[0, 3]
    good = _blocked_beyond(c, target, x0 + 0.004)
    run(c, 1.0, hold("q", 1.0))
    assert c.stopped
    target.send_goal = good
    c.press(action_for("r"))
    n = len(target.goals)
    run(c, 0.5, hold("a", 0.4))  # -X: away from the obstacle
    assert len(target.goals) > n
    assert c._fk_base(target.goals[-1])[0, 3] < x0


def test_resume_on_the_simulator_starts_from_the_present(open_sim_jog):
    """Jog shoulder_pan into a blocked joint until the Arm's following-error stop, press
    `r` with the key still held: the first goal on the wire is within one step of the
    present, the stop does not trip again, and no goal goes further into the obstacle."""
    arm, tap, c = open_sim_jog
    servo = arm.sim.bus.servo(1)
    stuck = servo.get("present_position")
    arm.executor.on_tick = lambda res: servo.set("present_position", stuck)
    c.press(action_for("1"))  # joint mode, shoulder_pan
    _tick(arm, c, 6.0, "up")
    assert c.stopped and c.status == "SAFETY_STOP"
    arm.executor.on_tick = None
    n = len(tap.goal_joints(arm))
    pan_stop = tap.goal_joints(arm)[:, 0].max()
    _tick(arm, c, 1.0, "up", resume_at=2)
    goals, present = tap.goal_joints(arm, with_present=True)
    assert not c.stopped, c.status_message
    assert len(goals) > n
    tick = arm.driver.cal["shoulder_pan"].calibration.radians_per_tick
    assert np.all(np.abs(goals[n] - present[n]) <= arm.executor.step_limit + tick)
    assert goals[n:, 0].max() <= pan_stop + 1e-9


def _tick(arm, c, seconds, key, resume_at=None):
    dt = c.p.period
    for i in range(round(seconds / dt)):
        t = arm.clock.now()
        if i % 2 == 0:
            c.press(action_for(key), t)
        if resume_at is not None and i == resume_at:
            c.press(action_for("r"), t)
        c.tick(t)
        arm.clock.sleep(dt)


@pytest.fixture
def open_sim_jog(tmp_path, monkeypatch):
    from armctl.arm import Arm
    from armctl.clock import SimClock
    from armctl.jog.controller import JogController
    from armctl.jog.live_arm import LiveArm
    from armctl.jog.params import JogParams
    from tests.arm.simtap import WireTap

    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path / "locks"))
    box = {}
    arm = Arm.open("so101", port="sim", clock=SimClock(),
                   sim_setup=lambda sim: box.setdefault("tap", WireTap(sim)))
    try:
        c = JogController(arm.chain, LiveArm(arm), JogParams.from_config(arm.cfg),
                          clock=arm.clock)
        c.speed = c.p.jog.speed_cap
        yield arm, box["tap"], c
    finally:
        arm.close()



