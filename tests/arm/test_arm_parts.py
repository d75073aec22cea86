"""The Arm's parts (``bus``, ``driver``, ``executor``) are named, documented, read-only
accessors over private storage (issue 23, item 5): users read them, nothing assigns them."""

from __future__ import annotations

import inspect

import pytest

from armctl.arm import Arm
from armctl.motion.driver import ServoDriver
from armctl.motion.executor import Executor
from armctl.servos.bus import ServoBus

PARTS = {"bus": ServoBus, "driver": ServoDriver, "executor": Executor}


@pytest.mark.parametrize("name", sorted(PARTS))
def test_each_part_is_a_read_only_documented_property(name):
    prop = inspect.getattr_static(Arm, name)
    assert isinstance(prop, property) and prop.fset is None and prop.fdel is None
    doc = prop.__doc__ or ""
    assert "read-only" in doc.lower() and "through the Arm" in doc  # what it is for, and not


@pytest.mark.parametrize("name", sorted(PARTS))
def test_the_parts_are_the_arm_s_own_and_cannot_be_replaced(open_sim, name):
    arm, _ = open_sim("so101")
    part = getattr(arm, name)
    assert isinstance(part, PARTS[name])
    assert part is getattr(arm, "_" + name)
    with pytest.raises(AttributeError):
        setattr(arm, name, object())
    assert getattr(arm, name) is part


def test_the_executor_is_the_motion_core_s(open_sim):
    arm, _ = open_sim("so101")
    assert arm.executor is arm.motion.executor and arm.driver is arm.motion.driver
