"""The LeRobot teleoperator ``armctl_keyboard`` without LeRobot: armctl's Cartesian jog keys
turned into joint actions through armctl's IK.

It jogs the arm of the ``armctl`` robot that runs in the same LeRobot command: armctl's jog
(:class:`armctl.KeyJog`, the controller and loop ``armctl jog`` uses) runs at the arm's
control rate on its own loop, starting from the follower's present pose; each key
moves a Cartesian reference (or one joint, in joint mode: Tab), IK warm-started from the last
goal turns it into joints, and every refusal (unreachable, a limit, a branch jump) is the
jog's own. ``get_action`` returns the latest goal in LeRobot's units. The keys are armctl's jog
keys (q/a, w/s, e/d: X, Y, Z; u/j, i/k, o/l: roll, pitch, yaw; arrows and PgUp/PgDn; z/x:
gripper; h/p then y: home/park; +/-: speed; space: stop; r: resume), read from the terminal.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from armctl import JointHealth
from armctl.errors import ConfigError, MotionRefusedError

if TYPE_CHECKING:
    from armctl import KeyJog


class _FollowerView:
    """The jog's :class:`armctl.JoggedArm`: reads the live follower, keeps the goal it is
    sent."""

    label = "LeRobot"

    def __init__(self, follower: Any, cfg: Any) -> None:
        self.follower = follower
        self.cfg = cfg
        self._lock = threading.Lock()
        self.goal = self.read_joints()
        self.gripper_fraction: float | None = None

    def read_joints(self) -> np.ndarray:
        return np.asarray(self.follower.latest().present, dtype=float).copy()

    def send_goal(self, q: np.ndarray) -> None:
        with self._lock:
            self.goal = np.asarray(q, dtype=float).copy()

    def goal_copy(self) -> np.ndarray:
        with self._lock:
            return self.goal.copy()

    def idle(self) -> None:
        """Nothing to finish: the follower's own loop streams."""

    def stop(self) -> None:
        self.send_goal(self.read_joints())

    def set_torque(self, on: bool) -> None:
        raise MotionRefusedError("torque belongs to the robot, not to the keyboard: stop the "
                                 "LeRobot command to leave the arm by its exit policy")

    def set_gripper(self, fraction: float) -> None:
        self.gripper_fraction = float(fraction)

    def read_health(self) -> list[JointHealth]:
        return [JointHealth() for _ in self.cfg.joints]

    def run_exit_policy(self, abort: threading.Event) -> str:
        return "the robot leaves by its own exit policy"


class ArmctlKeyboardJog:
    """Keys in, joint actions out, for the ``armctl`` robot of arm config ``arm``."""

    def __init__(self, arm: str, *, read_terminal: bool = True) -> None:
        from armctl import load_config

        self.cfg = load_config(arm)
        self.read_terminal = read_terminal
        self.view: _FollowerView | None = None
        self.jog: KeyJog | None = None  # attached to the follower at the first get_action
        self.keys: Any = None
        self._connected = False

    def action_features(self) -> dict[str, type]:
        from lerobot_robot_armctl.space import MotorSpace

        return {k: float for k in MotorSpace(self.cfg).action_keys}

    @property
    def connected(self) -> bool:
        return self._connected

    def connect(self) -> None:
        """Start reading keys. The follower is found at the first ``get_action``: LeRobot
        connects the teleoperator before the robot."""
        self._connected = True
        if self.read_terminal:
            from lerobot_teleoperator_armctl.keys import TerminalKeys

            if TerminalKeys.available():
                self.keys = TerminalKeys(self.press)
                self.keys.start()

    def _attach(self) -> None:
        from lerobot_robot_armctl.follower import live_follower

        from armctl import KeyJog

        follower = live_follower(self.cfg.name)
        if follower is None:
            raise ConfigError(f"armctl_keyboard jogs the arm of an `armctl` robot in the same "
                              f"command: use --robot.type=armctl --robot.arm={self.cfg.name}")
        self.follower = follower
        self.space = follower.space
        view = _FollowerView(follower, self.cfg)
        grip = follower.latest().gripper
        opening = None
        if grip is not None and self.space.gripper_key:  # the opening is LeRobot's % / 100
            opening = self.space.gripper_percent(grip) / 100.0
        # on a stepped clock (tests) the jog follows it and runs no thread: the caller ticks
        self.view = view
        self.jog = KeyJog(self.cfg, view, clock=follower.arm.clock, gripper=opening).start()

    def press(self, key: str) -> bool:
        """One key by its jog name; False when the key means nothing to the jog (LeRobot's
        Ctrl+C ends the command; torque is the robot's)."""
        return self.jog is not None and self.jog.press(key)

    @property
    def status(self) -> str:
        if self.jog is None:
            return "not attached: the first get_action attaches to the armctl robot"
        return self.jog.status

    def get_action(self) -> dict[str, float]:
        if self.view is None:
            self._attach()
        assert self.view is not None
        q = self.view.goal_copy()
        frac = self.view.gripper_fraction
        grip = None
        if self.space.gripper_key:
            grip = (self.follower.latest().gripper if frac is None
                    else self.space.gripper_q(100.0 * frac))
        return self.space.to_action(q, grip)

    def disconnect(self) -> None:
        if self.keys is not None:
            self.keys.stop()
            self.keys = None
        if self.jog is not None:
            self.jog.stop()  # kept: a stopped jog only queues keys, nothing moves
        self._connected = False
