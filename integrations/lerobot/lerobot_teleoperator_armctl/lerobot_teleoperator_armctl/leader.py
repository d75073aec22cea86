"""The LeRobot teleoperator ``armctl_leader`` without LeRobot: an armctl arm moved by hand.

The leader is opened with torque off (it is moved by hand, so its servos must not resist) and
read on every ``get_action``: its joints in LeRobot's units (see
:mod:`lerobot_robot_armctl.space`), the same keys the ``armctl`` robot takes, so a leader and a
follower of one design pair up joint to joint.

A reading that fails (a lost status packet, after the bus's own retries) repeats the last good
one, up to the config's ``safety.max_consecutive_failures`` in a row; then the error is raised
and LeRobot stops: a silent leader never keeps a follower moving.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from lerobot_robot_armctl.space import MotorSpace

log = logging.getLogger("lerobot_teleoperator_armctl")


class ArmctlLeaderArm:
    """A leader arm read through armctl (torque off)."""

    def __init__(self, arm: str, port: str = "sim", calibration: str | None = None, *,
                 open_kwargs: Mapping[str, Any] | None = None) -> None:
        from armctl import load_config

        self.cfg = load_config(arm)
        self.port = port
        self.calibration = calibration or None
        self.space = MotorSpace(self.cfg, self.calibration)
        self.open_kwargs = dict(open_kwargs or {})
        self.arm: Any = None
        self._last: dict[str, float] | None = None
        self._failures = 0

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
        from armctl.errors import CommError

        try:
            q = self.arm.joints()
            grip = self.arm.read_gripper() if self.space.gripper_key else None
        except CommError as exc:
            self._failures += 1
            if self._last is None or self._failures >= self.cfg.safety.max_consecutive_failures:
                raise
            log.warning("leader reading failed (%s); repeating the last one (%d in a row)",
                        exc, self._failures)
            return dict(self._last)
        self._failures = 0
        self._last = self.space.to_action(q, grip)
        return dict(self._last)

    def disconnect(self) -> None:
        if self.arm is not None:
            self.arm.close()  # torque is off: nothing moves
            self.arm = None
