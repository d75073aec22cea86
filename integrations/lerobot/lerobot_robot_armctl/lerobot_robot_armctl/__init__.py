"""LeRobot robot ``armctl``: any armctl arm (a bundled config name or a config file) as a
LeRobot robot. Importing the package registers it with LeRobot when LeRobot is installed;
the logic lives in :mod:`.follower`, :mod:`.space` and :mod:`.streaming`, which never import
LeRobot (so armctl's own test suite runs them without it)."""

from importlib.util import find_spec

__all__: list[str] = []

_spec = find_spec("lerobot")
if _spec is not None and _spec.origin is not None:  # not a bare folder named lerobot
    from lerobot_robot_armctl.config_armctl_robot import ArmctlRobotConfig
    from lerobot_robot_armctl.robot import ArmctlRobot

    __all__ = ["ArmctlRobot", "ArmctlRobotConfig"]
