"""A config whose joints are fixtures/collision_primitives.urdf's (axis-position, metres), for
loading the shapes ``armctl shapes`` imports from it."""

from __future__ import annotations

from pathlib import Path

from armctl.config import parse_config
from armctl.config_types import ArmConfig

ARM = """
schema_version = 1

[arm]
name = "shapes_arm"
units = { length = "m", angle = "rad" }

[kinematics]
convention = "axis-position"

[bus]
protocol = "dxl2"
baudrate = 1000000

[[joints]]
name = "shoulder"
origin = { xyz = [0, 0, 0.05], rpy = [1.5707963267948966, 0, 0] }
axis = [0, 0, 1]
limits = { min = -1.5, max = 1.5 }
max_velocity = 1.0
max_acceleration = 2.0
servo = { id = 1, model = "XM430-W350" }

[[joints]]
name = "elbow"
origin = { xyz = [0.12, 0, 0] }
axis = [0, 0, 1]
limits = { min = -2, max = 2 }
max_velocity = 1.0
max_acceleration = 2.0
servo = { id = 2, model = "XM430-W350" }
"""


def config_for_fixture(shapes: str) -> ArmConfig:
    return parse_config(ARM + "\n" + shapes + "\n", path=Path("configs/shapes_arm.toml"))
