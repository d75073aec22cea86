"""The remote contract across two processes: an `armctl serve` subprocess and this client."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from armctl import (
    Arm,
    ConfigError,
    JointLimitError,
    MotionRefusedError,
    MotionTimeoutError,
    UnreachableError,
)
from armctl.arm import ArmState
from armctl.motion.executor import MotionStats
from tests.remote.conftest import Served, serve

HOME = np.array([0.0, -1.0, 1.0, 0.8, 0.0])
PAN = np.array([1.0, 0.0, 0.0, 0.0, 0.0])  # shoulder_pan only


def test_serve_prints_one_ready_line_with_endpoint_and_name(served: Served) -> None:
    ready = [ln for ln in served.lines if ln.startswith("serving ")]
    assert len(ready) == 1
    assert served.endpoint in ready[0] and "'so101'" in ready[0] and "SIMULATED" in ready[0]


def test_reads_and_moves_return_what_a_local_arm_returns(served: Served) -> None:
    with Arm.remote(served.endpoint, arm="so101") as arm:
        q0 = arm.joints()
        assert q0.shape == (5,)
        np.testing.assert_allclose(arm.pose(), arm.fk(q0), atol=1e-3)
        target = q0 + 0.1 * PAN
        stats = arm.move_joints(target, speed=1.0)
        assert isinstance(stats, MotionStats) and stats.settled and not stats.cancelled
        np.testing.assert_allclose(arm.joints(), target, atol=0.01)
        st = arm.state()
        assert isinstance(st, ArmState) and st.torque and not st.moving
        np.testing.assert_allclose(st.goal, target, atol=1e-6)
        assert set(st.temperatures) >= set(arm.names)
        handle = arm.home(speed=1.0, wait=False)
        assert isinstance(handle.wait(), MotionStats) and handle.done
        np.testing.assert_allclose(arm.joints(), HOME, atol=0.01)
        assert arm.gripper(0.5) == pytest.approx(0.75)  # halfway between closed 0 and open 1.5
        stats = arm.move_relative(dxyz=(0.0, 0.0, 0.01), speed=1.0)
        assert stats.settled
        arm.go("home", speed=1.0)
        slow = arm.move_joints(HOME + 0.5 * PAN, speed=0.05, wait=False)
        with pytest.raises(MotionTimeoutError):
            slow.wait(0.2)
        slow.cancel()
        assert slow.wait().cancelled  # held where it was, as a local MoveHandle
        arm.home(speed=1.0)


def test_errors_cross_the_wire_with_type_message_and_fields(served: Served) -> None:
    with Arm.remote(served.endpoint, arm="so101") as arm:
        goal = arm.state().goal  # where the last test left it (it need not be HOME)
        with pytest.raises(UnreachableError, match="unreachable within the soft limits") as ei:
            arm.move_to([1.0, 0.0, 0.1])
        assert ei.value.result is not None and ei.value.result.position_error > 0.3
        assert ei.value.result.q.shape == (5,)
        with pytest.raises(JointLimitError) as ji:
            arm.move_joints([3.0, -1.0, 1.0, 0.8, 0.0])
        assert ji.value.joint == "shoulder_pan" and ji.value.value == pytest.approx(3.0)
        with pytest.raises(ConfigError, match="no pose named 'nowhere'") as ci:
            arm.go("nowhere")
        assert ci.value.key == "poses.nowhere"
        with pytest.raises(ConfigError, match="speed is a fraction"):
            arm.move_joints(HOME, speed=2.0)
        np.testing.assert_allclose(arm.state().goal, goal, atol=1e-4)  # nothing moved


def test_one_client_drives_others_watch_and_take_over_after_it_leaves(served: Served) -> None:
    a = Arm.remote(served.endpoint, arm="so101")
    b = Arm.remote(served.endpoint, arm="so101")
    try:
        a.move_joints(HOME + 0.05 * PAN, speed=1.0)
        with pytest.raises(MotionRefusedError, match="another client"):
            b.move_joints(HOME, speed=1.0)
        r = b.stream_goal(HOME)  # a streaming target from a watcher is not taken either
        assert b.last_state().driver == a.client_id
        assert b.joints().shape == (5,) and b.state().torque  # watching is fine
        b.stop()  # and anyone may stop the arm
        assert a.close().startswith("released")
        assert b.move_joints(HOME, speed=1.0).settled  # the arm is free: b takes over
        assert b.last_state().driver == b.client_id
        assert r.refused is None or "another client" in r.refused
    finally:
        a.close()
        b.close()


def test_streaming_targets_reach_the_arm_through_its_limits(served: Served) -> None:
    import time

    with Arm.remote(served.endpoint, arm="so101") as arm:
        arm.home(speed=1.0)
        target = HOME + 0.05 * PAN
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            res = arm.stream_goal(target)
            if np.max(np.abs(res.present - target)) < 0.01:
                break
            time.sleep(1.0 / arm.rate_hz)
        np.testing.assert_allclose(arm.joints(), target, atol=0.01)
        with pytest.raises(ConfigError, match=r"stream_goal: a joint target \(5 values.*finite"):
            arm.stream_goal([0.0, math.nan, 0, 0, 0])
        arm.home(speed=1.0)


def test_the_gripper_streams_with_the_joints_over_the_link(served: Served) -> None:
    import time

    with Arm.remote(served.endpoint, arm="so101") as arm:
        arm.home(speed=1.0)
        lo, hi = arm.cfg.gripper.limits
        start = arm.read_gripper()
        assert start is not None and lo - 1e-3 <= start <= hi + 1e-3
        wanted = lo + 0.25 * (hi - lo)
        deadline = time.monotonic() + 30.0  # a hang guard, never a speed bound
        while time.monotonic() < deadline:
            arm.stream_goal(HOME, gripper=wanted)
            if abs(arm.read_gripper() - wanted) < 0.02:
                break
            time.sleep(1.0 / arm.rate_hz)
        assert arm.read_gripper() == pytest.approx(wanted, abs=0.02)  # the served gripper went
        with pytest.raises(ConfigError, match=r"stream_goal: gripper .*finite"):
            arm.stream_goal(HOME, gripper=math.nan)  # refused here, nothing sent
        arm.gripper(1.0)


def test_a_server_that_goes_away_raises_link_lost_and_never_hangs() -> None:
    from armctl.remote import LinkLostError

    with serve() as s:
        arm = Arm.remote(s.endpoint, arm="so101", timeout=2.0)
        handle = arm.move_joints(HOME + 0.5 * PAN, speed=0.05, wait=False)  # slow
        s.proc.kill()
        s.proc.wait(30)
        with pytest.raises(LinkLostError, match="did not answer"):
            handle.wait()
        with pytest.raises(LinkLostError):
            arm.joints()
        assert "unreachable" in arm.close()


def test_no_arm_at_an_endpoint_is_a_clear_error() -> None:
    from armctl.remote import LinkLostError
    from tests.remote.conftest import free_endpoint

    with pytest.raises(LinkLostError, match=r"no answer from arm .so101. .* `armctl serve`"):
        Arm.remote(free_endpoint(), arm="so101", timeout=0.5)


def test_several_arms_each_served_under_its_own_name(pair: tuple[Served, Served]) -> None:
    from armctl.remote import list_arms

    lead, fol = pair
    eps = [lead.endpoint, fol.endpoint]
    arms = list_arms(eps)
    assert [a["name"] for a in arms] == ["follower", "leader"]
    with pytest.raises(ConfigError, match=re.escape("2 arms are served")):
        Arm.remote(",".join(eps))
    with Arm.remote(",".join(eps), arm="follower") as f, Arm.remote(eps, arm="leader") as ld:
        q = f.joints()
        f.move_joints(q + 0.05 * PAN, speed=1.0)  # each arm has its own driver
        np.testing.assert_allclose(f.joints(), q + 0.05 * PAN, atol=0.01)
        assert not ld.torque_enabled and ld.joints().shape == (5,)
        with pytest.raises(MotionRefusedError, match="torque is off"):
            ld.move_joints(HOME)  # the leader is served with torque off: hand-moved only


def test_a_servo_fault_mid_move_reaches_the_client_with_its_fields() -> None:
    from armctl import ServoFaultError
    from armctl.remote import ArmServer
    from tests.remote.conftest import free_endpoint

    endpoint = free_endpoint()
    with Arm.open("so101", port="sim") as local, ArmServer(local, listen=endpoint, watchdog=1.0), \
            Arm.remote(endpoint, arm="so101") as arm:
        handle = arm.move_joints(HOME + 0.5 * PAN, speed=0.05, wait=False)
        local.sim.bus.servo(3).faults.hardware_error("overload")  # servo 3: elbow_flex
        with pytest.raises(ServoFaultError) as info:
            handle.wait()
        assert info.value.servo_id == 3 and "overload" in info.value.flags
        assert info.value.exit_code == 4 and "elbow_flex" in str(info.value)
        assert "overload" in arm.state().errors["elbow_flex"]
        with pytest.raises(ServoFaultError, match="power") as again:  # a latched STS alarm
            arm.recover()
        assert again.value.servo_id == 3 and again.value.joint == "elbow_flex"
