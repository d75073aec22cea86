"""Old name of :mod:`armctl.jog.jogged_arm` (``JogTarget`` is now :class:`JoggedArm`: in
armctl's words a *target* is what the IK is asked for, the jog drives an *arm*)."""

from armctl.jog.jogged_arm import JoggedArm as JogTarget
from armctl.jog.jogged_arm import JointHealth

__all__ = ["JogTarget", "JointHealth"]
