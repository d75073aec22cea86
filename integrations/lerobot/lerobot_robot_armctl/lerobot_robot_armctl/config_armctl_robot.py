"""The LeRobot config of robot type ``armctl`` (``--robot.type=armctl``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.cameras import CameraConfig
from lerobot.robots.config import RobotConfig


@RobotConfig.register_subclass("armctl")
@dataclass
class ArmctlRobotConfig(RobotConfig):
    """``arm``: a bundled armctl config name (``so101``, ``koch``, ...) or a config path;
    ``port``: ``sim`` (the simulator, the default), a device or a pyserial URL;
    ``calibration``: an armctl calibration file or a LeRobot calibration JSON (optional);
    ``id`` (from LeRobot's RobotConfig): names this arm, as for LeRobot's own robots;
    ``cameras``: LeRobot cameras whose frames join the observation, as on its own robots."""

    arm: str = "so101"
    port: str = "sim"
    calibration: str | None = None
    cameras: dict[str, CameraConfig] = field(default_factory=dict)
