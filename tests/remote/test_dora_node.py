"""The armctl dora node's logic on the stepped simulator (no dora needed): targets through the
Arm's safety chain, the watchdog, Cartesian targets, refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armctl import Arm
from armctl.clock import SimClock
from armctl.dora.node import ArmNode

HOME = np.array([0.0, -1.0, 1.0, 0.8, 0.0])
PAN = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
DT = 1.0 / 50.0  # so101's control period


@pytest.fixture
def arm():
    with Arm.open("so101", port="sim", clock=SimClock()) as a:
        yield a


def run(node: ArmNode, arm, ticks: int, feed: tuple[str, np.ndarray] | None = None) -> dict:
    out: dict = {}
    for _ in range(ticks):
        if feed is not None:
            node.on_input(*feed)
        out = node.tick()
        arm.clock.sleep(DT)
    return out


def test_joint_targets_stream_through_the_arm_and_state_comes_out(arm) -> None:
    node = ArmNode(arm, now=arm.clock.now)
    target = HOME + 0.1 * PAN
    out = run(node, arm, 100, ("joints", target))
    np.testing.assert_allclose(out["joints"], target, atol=0.005)
    np.testing.assert_allclose(out["pose"].reshape(4, 4), arm.fk(out["joints"]), atol=1e-12)
    assert json.loads(out["status"]) == {"held": None, "refused": None, "tick": 100}


def test_a_silent_input_holds_the_arm_and_a_new_target_restarts_from_rest(arm) -> None:
    node = ArmNode(arm, now=arm.clock.now)
    far = HOME + 1.5 * PAN  # seconds away at the joint's speed limit
    moving = run(node, arm, 10, ("joints", far))["joints"]
    assert 0.0 < moving[0] < 0.5
    out = run(node, arm, 10)  # nothing comes: after 0.1 s (5 periods) the arm holds
    status = json.loads(out["status"])
    assert "watchdog" in status["held"] and "0.10 s" in status["held"]
    held = out["joints"].copy()
    later = run(node, arm, 25)["joints"]
    np.testing.assert_allclose(later, held, atol=0.003)  # no old velocity goes on
    np.testing.assert_allclose(arm.state().goal, later, atol=0.003)  # goal = present
    assert later[0] < far[0] - 1.0
    resumed = run(node, arm, 10, ("joints", far))
    assert json.loads(resumed["status"])["held"] is None  # a new target takes over
    assert resumed["joints"][0] > later[0]


def test_cartesian_targets_and_refusals(arm) -> None:
    node = ArmNode(arm, now=arm.clock.now)
    p0 = arm.fk(HOME)[:3, 3]
    goal = p0 + np.array([0.01, 0.0, 0.0])
    out = run(node, arm, 60, ("position", goal))
    np.testing.assert_allclose(out["pose"].reshape(4, 4)[:3, 3], goal, atol=0.002)
    out = run(node, arm, 1, ("position", [2.0, 0.0, 0.1]))  # out of reach: keeps the last
    assert "unreachable" in json.loads(out["status"])["refused"]
    out = run(node, arm, 1, ("joints", [0.0, 0.0]))
    assert "needs 5 finite values" in json.loads(out["status"])["refused"]
    np.testing.assert_allclose(out["pose"].reshape(4, 4)[:3, 3], goal, atol=0.002)


def test_a_leader_only_reports() -> None:
    with Arm.open("so101", port="sim", clock=SimClock(), torque=False) as leader:
        node = ArmNode(leader, role="leader", now=leader.clock.now)
        out = run(node, leader, 3, ("joints", HOME + 0.3 * PAN))
        np.testing.assert_allclose(out["joints"], HOME, atol=0.005)
        assert not leader.torque_enabled
