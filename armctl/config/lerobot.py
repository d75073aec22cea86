"""``[lerobot].motors``: LeRobot's motor names → the arm's servo-driven joints."""

from __future__ import annotations

from armctl import config_schema as S
from armctl.config.reader import Keys
from armctl.config_types import GripperConfig, JointConfig


def read_lerobot(keys: Keys, raw: S.LeRobotRaw | None, joints: list[JointConfig],
                 gripper: GripperConfig | None) -> dict[str, str]:
    """[lerobot].motors: every value a servo-driven joint or the gripper, each used once."""
    if raw is None:
        return {}
    driven = [j.name for j in joints if j.servo is not None]
    if gripper is not None and gripper.servo is not None:
        driven.append(gripper.name)
    seen: dict[str, str] = {}
    for motor, joint in raw.motors.items():
        key = f"lerobot.motors.{motor}"
        if joint not in driven:
            raise keys.fail(key, f"{joint!r} is not a servo-driven joint or the gripper "
                            f"(known: {', '.join(driven)})")
        if joint in seen:
            raise keys.fail(key, f"joint {joint!r} is already LeRobot motor {seen[joint]!r}")
        seen[joint] = motor
    return dict(raw.motors)
