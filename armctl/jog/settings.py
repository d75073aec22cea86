"""The jog's settings, as the keys change them: mode, frame, speed, step, selected joint.

Each change returns the status words it shows. :meth:`JogSettings.step` and
:meth:`JogSettings.speed_for` turn them into the size of one step (m or rad) and the speed of a
glide (m/s or rad/s) for a motion key.
"""

from __future__ import annotations

from armctl.jog.frames import FRAMES, next_frame
from armctl.jog.latch import MotionKey
from armctl.jog.params import JogParams

SPEED_STEP = 0.1  # +/- change the speed fraction by this much
SPEED_MIN = 0.05


class JogSettings:
    """``mode`` ("cartesian" | "joint"), ``frame``, ``speed`` (fraction of the configured jog
    speeds), ``continuous`` (tap = step, hold = glide; else one step per press), ``step_index``
    (into the config's step sizes) and ``selected_joint`` of one jog."""

    def __init__(self, params: JogParams) -> None:
        self.p = params
        jog = params.jog
        self.mode = "cartesian"
        self.frame = jog.default_frame if jog.default_frame in FRAMES else "base"
        self.speed = min(jog.initial_speed, jog.speed_cap)
        self.continuous = True
        self.step_index = min(1, len(jog.linear_steps) - 1)
        self.selected_joint = 0

    # ------------------------------------------------------------------ changes
    def set_speed(self, fraction: float) -> None:
        """The speed fraction, bounded to [SPEED_MIN, the config's cap]."""
        self.speed = min(max(float(fraction), SPEED_MIN), self.p.jog.speed_cap)

    def nudge_speed(self, sign: int) -> str:
        self.set_speed(round(self.speed + sign * SPEED_STEP, 3))
        capped = sign > 0 and self.speed >= self.p.jog.speed_cap
        return f"speed {self.speed:.0%}" + (" (config cap)" if capped else "")

    def nudge_step(self, sign: int) -> None:
        n = len(self.p.jog.linear_steps)
        self.step_index = min(max(self.step_index + sign, 0), n - 1)

    def select(self, joint: int) -> str:
        self.selected_joint = joint
        self.mode = "joint"
        return f"joint mode: {self.p.joint_names[joint]}"

    def toggle_mode(self) -> str:
        self.mode = "joint" if self.mode == "cartesian" else "cartesian"
        return f"{self.mode} mode"

    def cycle_frame(self) -> str:
        self.frame = next_frame(self.frame)
        return f"frame {self.frame}"

    def toggle_continuous(self) -> str:
        self.continuous = not self.continuous
        return ("continuous: tap = step, hold = glide" if self.continuous
                else "step mode: one step per key press")

    # ------------------------------------------------------------------ figures
    @property
    def linear_step(self) -> float:
        """The step size (m) of a linear key."""
        return self.p.jog.linear_steps[self.step_index]

    @property
    def angular_step(self) -> float:
        """The step size (rad) of a rotation or joint key."""
        steps = self.p.jog.angular_steps
        return steps[min(self.step_index, len(steps) - 1)]

    def step(self, key: MotionKey) -> float:
        """One step of ``key`` (m for a linear axis, else rad); coarse: the largest size."""
        space, axis, _sign, coarse = key
        i = len(self.p.jog.linear_steps) - 1 if coarse else self.step_index
        if space == "cart" and axis < 3:
            return self.p.jog.linear_steps[i]
        steps = self.p.jog.angular_steps
        return steps[min(i, len(steps) - 1)]

    def speed_for(self, key: MotionKey) -> float:
        """The glide speed of ``key`` (m/s or rad/s); coarse: twice, within the cap."""
        space, axis, _sign, coarse = key
        jog = self.p.jog
        if space == "aim":
            return self.speed * jog.linear_speed
        frac = min(self.speed * (2.0 if coarse else 1.0), jog.speed_cap)
        if space == "joint":
            return frac * min(jog.joint_speed, float(self.p.max_velocity[axis]))
        return frac * (jog.linear_speed if axis < 3 else jog.angular_speed)
