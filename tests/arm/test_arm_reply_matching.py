"""A misaddressed reply never becomes another joint's position (issue 16.2), on the Arm:
the wire tap checks every goal against the soft and step limits after each test."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.errors import IdClashError

from .test_arm_faults import _at_tick, _home


@pytest.mark.parametrize("config", ["so101", "koch"])
def test_stop_never_holds_a_joint_at_another_joints_position(open_sim, config):
    # The elbow servo (3) answers one sync read with the wrist's id (4): before the fix the
    # wrist took the elbow's position as its own and stop() commanded it there at once.
    arm, tap = open_sim(config)
    arm.move_joints(_home(arm, [0.3, -0.2, -0.6, 0.5, 0]), speed=1.0)  # above the table
    arm.sim.bus.servo(3).faults.wrong_id(4, "sync_read", count=1)
    arm.stop()
    np.testing.assert_allclose(tap.goal_joints(arm)[-1], arm.joints(), atol=2e-3)
    assert arm.bus.stats.id_clashes == 1


@pytest.mark.parametrize("config,liar,victim", [("so101", 3, 4), ("koch", 3, 4)])
def test_id_clash_mid_move_is_a_fault_and_stop_does_not_jump(open_sim, config, liar, victim):
    arm, tap = open_sim(config)
    knob = []
    _at_tick(arm, 6, lambda: knob.append(arm.sim.bus.servo(liar).faults.wrong_id(victim)))
    with pytest.raises(IdClashError) as err:
        arm.move_joints(_home(arm, [0.4, -0.2, -0.5, 0.6, 0]), speed=1.0)
    assert err.value.ids == [victim]
    arm.stop()  # the clash still on: the hold cannot read, and must not write a guess
    arm.sim.bus.servo(liar).faults.clear()
    arm.stop()
    here = arm.joints()
    np.testing.assert_allclose(tap.goal_joints(arm)[-1], here, atol=2e-3)
    assert arm.bus.stats.id_clashes >= 1
    # (the fixture's teardown asserts no goal on the wire broke the step or soft limits)


@pytest.mark.parametrize("config", ["so101", "koch"])
def test_one_misaddressed_reply_mid_move_is_absorbed(open_sim, config):
    arm, _tap = open_sim(config)
    _at_tick(arm, 6, lambda: arm.sim.bus.servo(3).faults.wrong_id(4, "sync_read", count=1))
    stats = arm.move_joints(_home(arm, [0.3, 0, 0, 0.3, 0]), speed=1.0)
    assert stats.settled
    assert arm.bus.stats.id_clashes == 1 and arm.bus.stats.stray_ids.get(4) == 1
