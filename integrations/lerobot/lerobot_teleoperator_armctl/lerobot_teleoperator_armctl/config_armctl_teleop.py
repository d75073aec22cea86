"""LeRobot configs of teleoperator types ``armctl_leader`` and ``armctl_keyboard``."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig


@TeleoperatorConfig.register_subclass("armctl_leader")
@dataclass
class ArmctlLeaderConfig(TeleoperatorConfig):
    """``arm``: bundled armctl config name or config path; ``port``: ``sim``, a device or a
    pyserial URL; ``calibration``: an armctl calibration file or a LeRobot calibration JSON."""

    arm: str = "so101"
    port: str = "sim"
    calibration: str | None = None


@TeleoperatorConfig.register_subclass("armctl_keyboard")
@dataclass
class ArmctlKeyboardConfig(TeleoperatorConfig):
    """``arm``: the arm config of the ``armctl`` robot it jogs (the same name or path)."""

    arm: str = "so101"
