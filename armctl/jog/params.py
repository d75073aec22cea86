"""Everything the jog controller needs to know about an arm, in SI units.

Built from an :class:`armctl.config.ArmConfig` with :meth:`JogParams.from_config`, or directly
(tests, other front ends). The jog speeds/steps and the safety rules are the config's own
:class:`~armctl.config_types.JogConfig` and :class:`~armctl.config_types.SafetyConfig`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from armctl.config_types import JogConfig, SafetyConfig

if TYPE_CHECKING:  # pragma: no cover
    from armctl.armlike import GuardedScene
    from armctl.config_types import ArmConfig


@dataclass(frozen=True)
class JogParams:
    """Limits, speeds and steps of one arm for jogging (SI: m, rad, s).

    ``soft_limits`` (dof, 2) are what no goal may cross; ``max_velocity`` (dof,) per joint in rad/s
    (or m/s). ``jog`` holds speeds at 100 % and step sizes, ``safety`` the deadman
    (``command_timeout``), ``max_step_per_tick``, ``workspace`` / ``table_z`` (base frame) and the
    exit policy. ``rate_hz`` overrides ``safety.control_rate_hz``.
    """

    joint_names: tuple[str, ...]
    soft_limits: np.ndarray
    max_velocity: np.ndarray
    jog: JogConfig = field(default_factory=JogConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    rate_hz: float | None = None
    poses: Mapping[str, np.ndarray] = field(default_factory=dict)
    has_gripper: bool = False
    ramp_time: float = 0.1  # s from standstill to the set speed (bounds the acceleration)
    scene: GuardedScene | None = None  # the arm's collision scene (a served one too), shared

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    @property
    def rate(self) -> float:
        """Control rate (Hz)."""
        return float(self.rate_hz or self.safety.control_rate_hz)

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    @classmethod
    def from_config(cls, cfg: ArmConfig, *, rate_hz: float | None = None,
                    scene: GuardedScene | None = None) -> JogParams:
        """The jog-relevant parts of an ArmConfig (see the config contract); ``scene``: the
        Arm's collision scene (default: the config's own, obstacles from ``[[obstacle]]``)."""
        if scene is None:
            from armctl.motion.safety import Scene

            scene = Scene(cfg)
        return cls(
            joint_names=tuple(j.name for j in cfg.joints),
            soft_limits=np.array([tuple(j.soft_limits) for j in cfg.joints], dtype=float),
            max_velocity=np.array([float(j.max_velocity) for j in cfg.joints], dtype=float),
            jog=cfg.jog,
            safety=cfg.safety,
            rate_hz=rate_hz,
            poses={k: np.asarray(v, dtype=float) for k, v in dict(cfg.poses).items()},
            has_gripper=cfg.gripper is not None,
            scene=scene,
        )
