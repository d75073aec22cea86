"""The LeRobot robot ``armctl`` without LeRobot: open the arm, stream, observe, act.

:class:`ArmctlFollower` holds everything the LeRobot ``Robot`` subclass in :mod:`.robot` does;
that class only adapts it to LeRobot's base class, so this logic is tested without LeRobot.
"""

from __future__ import annotations

import logging
import threading
import weakref
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_robot_armctl.space import MotorSpace
from lerobot_robot_armctl.streaming import ArmStreamer, Snapshot

log = logging.getLogger("lerobot_robot_armctl")

# live followers of this process by arm config name: armctl_keyboard jogs from their pose
_LIVE: weakref.WeakValueDictionary[str, ArmctlFollower] = weakref.WeakValueDictionary()
_LIVE_LOCK = threading.Lock()


def live_follower(arm_name: str) -> ArmctlFollower | None:
    """The connected follower driving arm config ``arm_name`` in this process, if any."""
    with _LIVE_LOCK:
        return _LIVE.get(arm_name)


def calibration_or_lerobot_file(named: str | None, lerobot_file: Path) -> str | None:
    """The calibration to use: the one named, else LeRobot's file for this device id
    (``HF_LEROBOT_CALIBRATION/<robots|teleoperators>/<type>/<id>.json``) when it exists."""
    if named:
        return named
    return str(lerobot_file) if lerobot_file.is_file() else None


class ArmctlFollower:
    """One armctl arm as a LeRobot follower: observation = joints (LeRobot units) + tool pose;
    action = joint goals, through armctl's limits and safety pipeline, streamed by armctl's
    own control loop (``send_action`` only sets the target)."""

    def __init__(self, arm: str, port: str = "sim", calibration: str | None = None, *,
                 open_kwargs: Mapping[str, Any] | None = None) -> None:
        from armctl import load_config

        self.cfg = load_config(arm)  # refuses a bad config before anything is opened
        self.port = port
        self.calibration = calibration or None
        self.space = MotorSpace(self.cfg, self.calibration)
        self.open_kwargs = dict(open_kwargs or {})
        self.arm: Any = None
        self.streamer: ArmStreamer | None = None
        self._warned: set[str] = set()

    # -- features (valid before connect)
    def observation_features(self) -> dict[str, type]:
        return {k: float for k in self.space.observation_keys}

    def action_features(self) -> dict[str, type]:
        return {k: float for k in self.space.action_keys}

    @property
    def connected(self) -> bool:
        return self.arm is not None and not self.arm.closed

    # -- life cycle
    def connect(self, *, start_loop: bool = True) -> None:
        from armctl import Arm

        self.arm = Arm.open(self.cfg, port=self.port, calibration=self.calibration,
                            **self.open_kwargs)
        try:  # Arm.open refused a LeRobot calibration the servos no longer hold
            self.streamer = ArmStreamer(self.arm)
            if start_loop:
                self.streamer.start()
        except BaseException:
            self.arm.close()
            self.arm = None
            raise
        with _LIVE_LOCK:
            _LIVE[self.cfg.name] = self
        for w in self.arm.warnings:
            log.warning("%s", w)

    def disconnect(self) -> str:
        """Stop the loop and leave the arm by its configured exit policy; says what was done."""
        with _LIVE_LOCK:
            if _LIVE.get(self.cfg.name) is self:
                del _LIVE[self.cfg.name]
        if self.streamer is not None:
            self.streamer.stop()
            stats = self.streamer.stats
            log.info("armctl loop: %d cycles at %.1f Hz (target %.0f Hz), period p50 %.1f ms "
                     "p99 %.1f ms, %d overruns", stats.ticks, stats.rate_hz,
                     1.0 / self.streamer.dt, stats.percentile_ms(50), stats.percentile_ms(99),
                     stats.overruns)
        done = "not connected"
        if self.arm is not None:
            done = self.arm.close()
            self.arm = None
        return done

    # -- the loop's two doors
    def _connected(self) -> ArmStreamer:
        """The running stream; not connected is the caller's mistake, said as LeRobot says
        it (its DeviceNotConnectedError is a ConnectionError too)."""
        if self.streamer is None or self.arm is None:
            raise ConnectionError("the armctl follower is not connected: call connect() "
                                  "before get_observation() or send_action()")
        return self.streamer

    def latest(self) -> Snapshot:
        """The stream's latest cycle (present and goal joints, gripper, arm time), for the
        keyboard teleoperator; raises the loop's fault, or ConnectionError before connect."""
        if self.streamer is None:
            raise ConnectionError("the armctl follower is not connected: call connect() first")
        return self.streamer.latest()

    def get_observation(self) -> dict[str, float]:
        snap = self._connected().latest()
        return self.space.observation(snap.present, snap.gripper, self.arm.fk(snap.present))

    def send_action(self, action: Mapping[str, Any]) -> dict[str, float]:
        """Set the target; returns the action as it will be applied (clamped to the soft
        limits and the gripper's 0..100), which is what LeRobot records."""
        streamer = self._connected()
        snap = streamer.latest()
        q, grip = self.space.from_action(action, snap.present, streamer.gripper_target)
        lo, hi = self.arm.soft_lower, self.arm.soft_upper
        applied = np.clip(q, lo, hi)
        clamped = [self.arm.names[i] for i in np.flatnonzero(applied != q)]
        for name in clamped:
            if name not in self._warned:
                self._warned.add(name)
                log.warning("%s: goal clamped to its soft limits (reported in the returned "
                            "action)", name)
        if snap.refused and "workspace" not in self._warned:
            self._warned.add("workspace")
            log.warning("armctl held the arm at the workspace boundary: %s", snap.refused)
        streamer.set_target(applied, grip)
        return self.space.to_action(applied, grip)
