"""Open everything a jog needs — config, Arm, target, controller, loop — and close it safely.

    with open_session("so101", port="sim") as s:   # s.controller, s.loop, s.arm, s.cfg
        ...                                         # leaving: loop stopped, exit policy run

Closing always leaves the arm in the configured exit state: if the controller already ran the
exit policy (the user quit with Ctrl+C / Ctrl+Q), the Arm is closed holding whatever state that
left (so a park interrupted by a second Ctrl+C is not restarted); otherwise — an exception, a
crashed loop, a closed terminal — the configured policy runs now.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, cast

from armctl.errors import ArgumentError
from armctl.jog.controller import JogController
from armctl.jog.live_arm import LiveArm
from armctl.jog.loop import JogLoop
from armctl.jog.params import JogParams

if TYPE_CHECKING:  # pragma: no cover
    import os

    from typing_extensions import Unpack

    from armctl.arm import OpenOptions
    from armctl.armlike import ArmLike
    from armctl.config_types import ArmConfig
    from armctl.servos.calibration_file import CalibrationFile

MIN_RATE_HZ = 5.0
MAX_RATE_HZ = 500.0


def _with_rate(cfg: ArmConfig, rate_hz: float | None) -> ArmConfig:
    """``cfg`` with ``safety.control_rate_hz = rate_hz``, so the Arm's rate limiter uses the
    jog's real tick period (its per-tick limits are velocity × period)."""
    if rate_hz is None:
        return cfg
    if not MIN_RATE_HZ <= rate_hz <= MAX_RATE_HZ:
        raise ArgumentError(f"--rate must be between {MIN_RATE_HZ:g} and {MAX_RATE_HZ:g} Hz, "
                            f"got {rate_hz:g}")
    safety = dataclasses.replace(cfg.safety, control_rate_hz=float(rate_hz))
    return dataclasses.replace(cfg, safety=safety)


class JogSession:
    """An open arm with its jog controller and (not yet started) control loop. ``label``:
    what the screen calls the arm (default: see :class:`LiveArm`)."""

    def __init__(self, cfg: ArmConfig, arm: ArmLike, *, label: str | None = None) -> None:
        self.cfg = cfg
        self.arm = arm
        self.jogged = LiveArm(arm, label)
        self.params = JogParams.from_config(cfg, scene=arm.scene)
        clock = getattr(arm, "clock", None)
        if getattr(clock, "stepped", False):  # the jog's times follow the Arm's stepped clock
            self.controller = JogController(arm.chain, self.jogged, self.params,
                                            clock=clock)
            self.loop = JogLoop(self.controller, clock=clock)
        else:
            self.controller = JogController(arm.chain, self.jogged, self.params)
            self.loop = JogLoop(self.controller)
        self.exit_message = ""

    def close(self) -> str:
        """Stop the loop, then close the Arm in the configured exit state (see module doc)."""
        self.loop.stop(timeout=float(self.cfg.safety.park_timeout) + 2.0)
        if self.controller.finished:
            self.exit_message = self.controller.exit_message
            self.arm.close(policy="hold")
        else:
            self.exit_message = self.arm.close()
        return self.exit_message

    def __enter__(self) -> JogSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_session(config: ArmConfig | str | os.PathLike[str] = "so101", port: str = "sim", *,
                 rate_hz: float | None = None,
                 calibration: CalibrationFile | str | os.PathLike[str] | None = None,
                 **arm_kwargs: Unpack[OpenOptions]) -> JogSession:
    """Load ``config`` (a path or a bundled name), open the Arm on ``port`` ("sim" = the
    simulator of this config) and build the jog controller and loop at ``rate_hz``
    (default the config's ``safety.control_rate_hz``)."""
    from armctl.arm import Arm
    from armctl.config import load_config

    cfg = cast("ArmConfig", config) if hasattr(config, "chain") else load_config(config)
    cfg = _with_rate(cfg, rate_hz)
    arm = Arm.open(cfg, port=port, calibration=calibration, **arm_kwargs)
    try:
        return JogSession(cfg, arm)
    except BaseException:
        arm.close()
        raise
