"""The LeRobot teleoperator ``armctl_leader`` without LeRobot: an armctl arm moved by hand.

The leader is opened with torque off (it is moved by hand, so its servos must not resist) and
read on every ``get_action``: its joints in LeRobot's units (see
:mod:`lerobot_robot_armctl.space`), the same keys the ``armctl`` robot takes, so a leader and a
follower of one design pair up joint to joint.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from lerobot_robot_armctl.space import MotorSpace


class ArmctlLeaderArm:
    """A leader arm read through armctl (torque off)."""

    def __init__(self, arm: str, port: str = "sim", calibration: str | None = None, *,
                 open_kwargs: Mapping[str, Any] | None = None) -> None:
        from armctl.config import load_config

        self.cfg = load_config(arm)
        self.port = port
        self.calibration = calibration or None
        self.space = MotorSpace(self.cfg, self.calibration)
        self.open_kwargs = dict(open_kwargs or {})
        self.arm: Any = None

    def action_features(self) -> dict[str, type]:
        return {k: float for k in self.space.action_keys}

    @property
    def connected(self) -> bool:
        return self.arm is not None and not self.arm.closed

    def connect(self) -> None:
        from armctl import Arm

        self.arm = Arm.open(self.cfg, port=self.port, calibration=self.calibration,
                            torque=False, **self.open_kwargs)
        try:
            # moved by hand: a servo left with torque on from an earlier program lets go now
            self.arm.torque(False, force=True)
        except BaseException:
            self.arm.close()
            self.arm = None
            raise

    def get_action(self) -> dict[str, float]:
        q = self.arm.joints()
        grip = self.arm.driver.read_gripper() if self.space.gripper_key else None
        return self.space.to_action(q, grip)

    def disconnect(self) -> None:
        if self.arm is not None:
            self.arm.close()  # torque is off: nothing moves
            self.arm = None
