"""LeRobot's ``Robot`` for type ``armctl``: a thin adapter over :class:`ArmctlFollower`."""

from __future__ import annotations

from functools import cached_property
from typing import Any

from lerobot.cameras import make_cameras_from_configs
from lerobot.robots.robot import Robot

from lerobot_robot_armctl.config_armctl_robot import ArmctlRobotConfig
from lerobot_robot_armctl.follower import ArmctlFollower, calibration_or_lerobot_file


class ArmctlRobot(Robot):
    """Any armctl arm as a LeRobot robot (see the package README)."""

    config_class = ArmctlRobotConfig
    name = "armctl"

    def __init__(self, config: ArmctlRobotConfig):
        super().__init__(config)
        self.config = config
        self.follower = ArmctlFollower(config.arm, config.port, calibration_or_lerobot_file(
            config.calibration, self.calibration_fpath))
        self.cameras = make_cameras_from_configs(config.cameras)

    @cached_property
    def observation_features(self) -> dict[str, Any]:
        frames = {key: (cam.height, cam.width, 3) for key, cam in self.config.cameras.items()}
        return {**self.follower.observation_features(), **frames}

    @cached_property
    def action_features(self) -> dict[str, Any]:
        return self.follower.action_features()

    @property
    def is_connected(self) -> bool:
        return self.follower.connected and all(c.is_connected for c in self.cameras.values())

    def connect(self, calibrate: bool = True) -> None:
        self.follower.connect()
        try:
            for cam in self.cameras.values():
                cam.connect()
        except BaseException:
            self.follower.disconnect()
            raise

    @property
    def is_calibrated(self) -> bool:
        return True  # armctl reads the calibration it was given; `armctl calibrate` makes one

    def calibrate(self) -> None:
        """Nothing to do here: calibrate with `armctl calibrate CONFIG` (or LeRobot's own
        calibration of the same arm) and pass the file as ``--robot.calibration``."""

    def configure(self) -> None:
        """armctl configures the servos it needs when it opens the arm."""

    def get_observation(self) -> dict[str, Any]:
        obs: dict[str, Any] = self.follower.get_observation()
        for key, cam in self.cameras.items():
            read = getattr(cam, "read_latest", None) or cam.async_read  # LeRobot 0.7 / 0.6
            obs[key] = read()
        return obs

    def send_action(self, action: dict[str, Any]) -> dict[str, Any]:
        return self.follower.send_action(action)

    def disconnect(self) -> None:
        for cam in self.cameras.values():
            cam.disconnect()
        self.follower.disconnect()
