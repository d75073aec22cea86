"""Old name of :mod:`armctl.jog.live_arm` (``ArmTarget`` is now :class:`LiveArm`)."""

from armctl.jog.live_arm import LiveArm as ArmTarget

__all__ = ["ArmTarget"]
