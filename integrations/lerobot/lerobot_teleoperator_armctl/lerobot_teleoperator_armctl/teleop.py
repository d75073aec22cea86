"""LeRobot's ``Teleoperator`` classes: thin adapters over :mod:`.leader` and :mod:`.keyboard`."""

from __future__ import annotations

from functools import cached_property
from typing import Any

from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot_robot_armctl.follower import calibration_or_lerobot_file

from lerobot_teleoperator_armctl.config_armctl_teleop import (
    ArmctlKeyboardConfig,
    ArmctlLeaderConfig,
)
from lerobot_teleoperator_armctl.keyboard import ArmctlKeyboardJog
from lerobot_teleoperator_armctl.leader import ArmctlLeaderArm


class _Adapter(Teleoperator):
    """What both armctl teleoperators share: the core object does the work."""

    def __init__(self, config: Any):
        super().__init__(config)
        self.config = config
        self.core = self._make_core(config)

    def _make_core(self, config: Any) -> Any:
        raise NotImplementedError

    @cached_property
    def action_features(self) -> dict[str, Any]:
        return self.core.action_features()

    @cached_property
    def feedback_features(self) -> dict[str, Any]:
        return {}

    @property
    def is_connected(self) -> bool:
        return self.core.connected

    def connect(self, calibrate: bool = True) -> None:
        self.core.connect()

    @property
    def is_calibrated(self) -> bool:
        return True  # armctl reads the calibration it was given

    def calibrate(self) -> None:
        """Calibrate with `armctl calibrate CONFIG` (or LeRobot) and pass the file."""

    def configure(self) -> None:
        """Nothing to configure beyond what armctl does when it opens the arm."""

    def get_action(self) -> dict[str, Any]:
        return self.core.get_action()

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """No feedback channel."""

    def disconnect(self) -> None:
        self.core.disconnect()


class ArmctlLeader(_Adapter):
    """An armctl arm moved by hand (torque off) as a LeRobot leader."""

    config_class = ArmctlLeaderConfig
    name = "armctl_leader"

    def _make_core(self, config: ArmctlLeaderConfig) -> ArmctlLeaderArm:
        return ArmctlLeaderArm(config.arm, config.port,
                               calibration_or_lerobot_file(config.calibration,
                                                           self.calibration_fpath))


class ArmctlKeyboard(_Adapter):
    """armctl's Cartesian jog keys as a LeRobot teleoperator for the `armctl` robot."""

    config_class = ArmctlKeyboardConfig
    name = "armctl_keyboard"

    def _make_core(self, config: ArmctlKeyboardConfig) -> ArmctlKeyboardJog:
        return ArmctlKeyboardJog(config.arm)
