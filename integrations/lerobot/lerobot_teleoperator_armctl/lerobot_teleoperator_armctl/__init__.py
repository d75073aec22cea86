"""LeRobot teleoperators ``armctl_leader`` (an armctl arm moved by hand, torque off) and
``armctl_keyboard`` (armctl's Cartesian jog keys through armctl's IK). Importing the package
registers them with LeRobot when LeRobot is installed; the logic lives in :mod:`.leader`,
:mod:`.keyboard` and :mod:`.keys`, which never import LeRobot."""

from importlib.util import find_spec

__all__: list[str] = []

_spec = find_spec("lerobot")
if _spec is not None and _spec.origin is not None:  # not a bare folder named lerobot
    from lerobot_teleoperator_armctl.config_armctl_teleop import (
        ArmctlKeyboardConfig,
        ArmctlLeaderConfig,
    )
    from lerobot_teleoperator_armctl.teleop import ArmctlKeyboard, ArmctlLeader

    __all__ = ["ArmctlKeyboard", "ArmctlKeyboardConfig", "ArmctlLeader", "ArmctlLeaderConfig"]
