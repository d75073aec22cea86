"""What a virtual servo is made of, and the optional physics world behind it.

``models`` holds each servo model's datasheet facts (speed, voltage, torque, current) and
power-on register values; it is always loaded. The physics world (``world``, ``mjcf``,
``drive``, ``inertia``) needs the ``[physics]`` extra (MuJoCo) only when a world is built:
importing this package never imports MuJoCo.
"""

from armctl.sim.physics.models import PHYSICS, ModelPhysics, physics

__all__ = ["PHYSICS", "ModelPhysics", "physics"]
