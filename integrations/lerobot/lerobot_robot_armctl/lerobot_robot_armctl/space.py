"""LeRobot's view of an armctl arm, without LeRobot: names, units and the gripper scale.

LeRobot robots speak flat dicts of floats. For an armctl arm:

* ``<motor>.pos`` per joint, ``<motor>`` being LeRobot's motor name from the config's
  ``[lerobot].motors`` (else the joint name): revolute joints in degrees (armctl's joint angle,
  which for a LeRobot calibration is LeRobot's degree value, see
  :mod:`armctl.servos.lerobot_calibration`), prismatic joints in metres;
* ``<gripper>.pos`` 0..100 as LeRobot's grippers: 100 times armctl's gripper opening (0 closed,
  1 open), whose span is the calibration's (:func:`armctl.gripper_span`). With a LeRobot
  calibration that is LeRobot's recorded range, so the number is the one LeRobot shows (drive
  mode included); with armctl's calibration its recorded range; without one the config's
  ``closed`` .. ``open``;
* observations add the tool pose in the world frame: ``ee.x``, ``ee.y``, ``ee.z`` (m) and the
  rotation vector ``ee.wx``, ``ee.wy``, ``ee.wz`` (rad, :func:`armctl.rotation_vector`),
  LeRobot's end-effector names.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from armctl import rotation_vector

POSE_KEYS = ("ee.x", "ee.y", "ee.z", "ee.wx", "ee.wy", "ee.wz")


class MotorSpace:
    """Joint vectors (SI) <-> LeRobot action/observation dicts for one arm config."""

    def __init__(self, cfg: Any, calibration: Any = None) -> None:
        from armctl import gripper_span  # the calibration files' reader, when needed

        self.cfg = cfg
        motor_of = {joint: motor for motor, joint in (cfg.lerobot_motors or {}).items()}
        self.joint_names = tuple(j.name for j in cfg.joints)
        self.prismatic = tuple(j.type == "prismatic" for j in cfg.joints)
        self.keys = tuple(f"{motor_of.get(n, n)}.pos" for n in self.joint_names)
        g = cfg.gripper
        self.gripper_key = None if g is None or g.servo is None else \
            f"{motor_of.get(g.name, g.name)}.pos"
        self.gripper_range: tuple[float, float] | None = None  # q at 0 % and at 100 %
        if self.gripper_key is None:
            return
        # armctl's gripper opening 0..1 spans exactly LeRobot's 0..100 (one rule: the
        # calibration's span, armctl.gripper_span)
        self.gripper_range = gripper_span(cfg, calibration)

    # -- features
    @property
    def action_keys(self) -> tuple[str, ...]:
        return self.keys + ((self.gripper_key,) if self.gripper_key else ())

    @property
    def observation_keys(self) -> tuple[str, ...]:
        return self.action_keys + POSE_KEYS

    # -- conversions
    def _to_unit(self, i: int, q: float) -> float:
        return float(q) if self.prismatic[i] else math.degrees(float(q))

    def _from_unit(self, i: int, v: float) -> float:
        return float(v) if self.prismatic[i] else math.radians(float(v))

    def gripper_percent(self, q: float) -> float:
        assert self.gripper_range is not None
        q0, q100 = self.gripper_range
        return float(min(max(100.0 * (q - q0) / (q100 - q0), 0.0), 100.0))

    def gripper_q(self, percent: float) -> float:
        assert self.gripper_range is not None
        q0, q100 = self.gripper_range
        return float(q0 + (q100 - q0) * min(max(float(percent), 0.0), 100.0) / 100.0)

    def to_action(self, q: np.ndarray, gripper_q: float | None = None) -> dict[str, float]:
        """``<motor>.pos`` values for joints ``q`` (SI) and the gripper (SI), LeRobot's units."""
        out = {k: self._to_unit(i, v) for i, (k, v) in enumerate(zip(self.keys, q))}
        if self.gripper_key and gripper_q is not None:
            out[self.gripper_key] = self.gripper_percent(gripper_q)
        return out

    def from_action(self, action: Mapping[str, Any], q_default: np.ndarray,
                    gripper_default: float | None) -> tuple[np.ndarray, float | None]:
        """Joints (SI) and gripper (SI) asked for by ``action``; absent keys keep the defaults.
        Unknown keys are refused (a misnamed motor would otherwise be silently ignored)."""
        known = set(self.action_keys) | set(POSE_KEYS)
        unknown = sorted(k for k in action if k not in known)
        if unknown:
            from armctl.errors import ConfigError

            raise ConfigError(f"unknown action key(s) {', '.join(unknown)} (this arm takes "
                              f"{', '.join(self.action_keys)})")
        q = np.array(q_default, dtype=float, copy=True)
        for i, key in enumerate(self.keys):
            if key in action:
                q[i] = self._from_unit(i, action[key])
        grip = gripper_default
        if self.gripper_key and self.gripper_key in action:
            grip = self.gripper_q(action[self.gripper_key])
        return q, grip

    def observation(self, q: np.ndarray, gripper_q: float | None, pose: np.ndarray
                    ) -> dict[str, float]:
        obs = self.to_action(q, gripper_q)
        if self.gripper_key and gripper_q is None:
            obs[self.gripper_key] = float("nan")
        w = rotation_vector(pose)
        for key, value in zip(POSE_KEYS, (*pose[:3, 3], *w)):
            obs[key] = float(value)
        return obs
