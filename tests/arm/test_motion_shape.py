"""The motion machinery's shape (issue 12): one clock, no reaching into the Arm's
private state, the gripper as an axis of the executor."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import armctl
from armctl.errors import ServoFaultError

MOTION = Path(armctl.__file__).parent / "motion"


@pytest.mark.parametrize("module", ["teach_ops.py", "cartesian.py", "exit_policy.py"])
def test_motion_helpers_use_the_core_not_the_arms_private_members(module):
    text = (MOTION / module).read_text(encoding="utf-8")
    assert not re.findall(r"\barm\._\w+", text)
    # nobody writes another object's private attribute (self._x = ... is its own)
    assert not re.findall(r"\b(?!self\b|cls\b)\w+\._[a-z]\w*\s*=(?!=)", text)


def test_one_clock_module_below_sim_and_arm():
    from armctl import clock, sim

    assert clock.SimClock is armctl.SimClock and clock.WallClock is armctl.WallClock
    assert sim.SimClock is clock.SimClock


def test_gripper_fault_stops_like_a_joint(open_sim):
    arm, _ = open_sim("so101")
    arm.sim.bus.servo(6).faults.hardware_error("overload")
    with pytest.raises(ServoFaultError) as e:
        arm.gripper(0.2)
    assert e.value.servo_id == 6


class _StuckGripper:
    """A gripper driver whose fingers stopped on an object at 0.4 rad."""

    gripper_entry = object()
    gripper_span = (0.0, 1.5)  # so101's closed, open

    def __init__(self) -> None:
        self.written: list[float] = []

    def read_gripper(self) -> float:
        return 0.4

    def write_gripper(self, q: float) -> list:
        self.written.append(q)
        return []


def test_gripper_goal_never_runs_more_than_the_following_error_ahead():
    from armctl.config import load_config
    from armctl.kinematics.trajectory import plan_joint_move
    from armctl.motion.gripper_axis import GripperAxis

    g = load_config("so101").gripper
    drv = _StuckGripper()
    axis = GripperAxis(drv, g, 0.02, following_error=0.1)
    axis.aim(plan_joint_move([0.4], [g.closed], [g.max_velocity], [4 * g.max_velocity]), 0.0)
    t = 0.0
    while axis.active and t < 10:
        goal = axis.next_goal(t)
        drv.write_gripper(goal)
        axis.wrote(goal, drv.read_gripper(), t)
        t += 0.02
    assert not axis.active  # the motion ended (an object in the fingers is no fault)
    assert min(drv.written) >= 0.4 - 0.1 - 1e-12
    assert np.all(np.abs(np.diff(drv.written)) <= g.max_velocity * 0.02 * 1.5)


def test_every_error_class_lives_in_errors_and_is_exported():
    """Every exception class armctl defines is an ArmctlError from armctl.errors (the
    internal SdkFailure and the test-only TraceMismatchError aside), exported by armctl."""
    import inspect
    import pkgutil

    import armctl.errors as errors

    internal = {"SdkFailure"}
    for info in pkgutil.walk_packages(armctl.__path__, "armctl."):
        if info.name.startswith(("armctl.__main__", "armctl.viz", "armctl.jog.app",
                                 "armctl.remote.link", "armctl.remote.server",
                                 "armctl.remote.client", "armctl.kinematics.ik._")):
            continue  # optional extras need their own packages to import
        try:
            module = __import__(info.name, fromlist=["_"])
        except ImportError:
            continue
        for name, obj in vars(module).items():
            if (inspect.isclass(obj) and issubclass(obj, BaseException)
                    and obj.__module__ == info.name and name not in internal):
                assert info.name == "armctl.errors", f"{info.name}.{name} defined outside errors"
    for name, obj in vars(errors).items():
        if (inspect.isclass(obj) and issubclass(obj, Exception)
                and obj.__module__ == errors.__name__):
            assert getattr(armctl, name) is obj
            assert issubclass(obj, errors.ArmctlError) or name == "TraceMismatchError"


def test_move_handle_timeout_is_an_armctl_error():
    import threading

    from armctl.errors import ArmctlError, MotionTimeoutError
    from armctl.motion.handle import MoveHandle

    release = threading.Event()
    h = MoveHandle(lambda cancel: release.wait(5))
    with pytest.raises(MotionTimeoutError) as e:
        h.wait(timeout=0.01)
    assert isinstance(e.value, ArmctlError) and isinstance(e.value, TimeoutError)
    release.set()
    h.wait(5)
