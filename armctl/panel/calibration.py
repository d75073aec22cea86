"""The panel's calibration sweep: ``armctl calibrate`` on a page (LeRobot's flow).

The user was warned and confirmed that torque goes off. Then, on the loop thread:
:meth:`armctl.servos.calibrate.CalibrationSession.begin` (torque off), the zero pose when
the user says the arm is there, then one sample per loop tick while they sweep every joint
(ticks unwrapped across the 0 / resolution-1 seam, each joint's live minimum and maximum
shown), and on "finish" the same checks and files as the command: armctl's calibration
file, optionally the homing offsets in EEPROM and LeRobot's JSON. Nothing is written when a
joint has a problem (not swept, a full turn, a seam a position-mode servo cannot cross).
Only an arm on this machine (its bus) can be calibrated.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from armctl.errors import MotionRefusedError
from armctl.servos.calibrate import (
    CalibrationSession,
    JointResult,
    JointSweep,
    calibration_file,
    specs_from_config,
)
from armctl.servos.calibration import JointCalibration
from armctl.servos.calibration_file import load_calibration, save_calibration
from armctl.servos.lerobot_calibration import export_for_lerobot
from armctl.teach_files import check_writable

if TYPE_CHECKING:  # pragma: no cover
    from armctl.armlike import ArmLike
    from armctl.config_types import ArmConfig


class CalibrationSweep:
    """One calibration on the panel's arm (an :class:`armctl.arm.Arm`, not a served one).

    ``path``: armctl's calibration file (TOML); ``lerobot``: also LeRobot's JSON there;
    ``eeprom``: also write the homing offsets (then the arm must be reopened with the new
    file before it moves again: its present calibration no longer matches the servos).
    """

    name = "calibration"

    def __init__(self, arm: ArmLike, cfg: ArmConfig, path: str | Path, *, pose: str = "zero",
                 lerobot: str | Path | None = None, eeprom: bool = False,
                 arm_id: str | None = None) -> None:
        from armctl.arm import Arm

        if not isinstance(arm, Arm):  # a served arm: its bus is the server's
            raise MotionRefusedError("calibration needs the arm on this machine (its bus): "
                                     "run the panel where the arm is plugged in")
        bus = arm.bus
        self.arm: Arm = arm
        self.cfg = cfg
        self.path = check_writable(path)
        self.lerobot = None if lerobot is None else check_writable(lerobot)
        self.eeprom = eeprom
        self.arm_id = arm_id or cfg.name
        self.session = CalibrationSession(bus, specs_from_config(cfg, pose))
        self.pose = pose
        self.stage = "start"  # start -> zero (waiting for the pose) -> sweep -> done
        self.live: dict[str, tuple[int, int, int]] = {}  # name -> (present, min, max) ticks
        self.results: list[JointResult] = []
        self.written: list[Path] = []
        self.reopen = False  # EEPROM written: the open arm's calibration is stale
        self.status = "calibration: starting (torque goes off)"
        self._zero = self._finish = self._stop = False

    # --------------------------------------------------------------- from the page
    def zero_here(self) -> None:
        self._zero = True

    def finish(self) -> None:
        self._finish = True

    def stop(self) -> None:
        self._stop = True

    # --------------------------------------------------------------- loop thread
    def tick(self, now: float) -> bool:
        lock = self.arm.motion.lock
        if self._stop:
            self.status = "calibration cancelled: nothing written (torque stays off)"
            return False
        with lock:
            if self.stage == "start":
                self.session.begin()
                self.stage = "zero"
                where = "the zero pose (every joint at 0)" if self.pose == "zero" else \
                    f"the pose {self.pose!r}"
                self.status = (f"calibration: torque is OFF. Move the arm to {where}, then "
                               "press 'zero pose here'")
            elif self.stage == "zero":
                if self._zero:
                    self.session.capture_zero()
                    self.live = self.session.sample()
                    self.stage = "sweep"
                    self.status = ("calibration: move every joint slowly through its whole "
                                   "range, then press 'finish'")
            elif self.stage == "sweep":
                self.live = self.session.sample()
                if self._finish:
                    self._write()
                    return False
        return True

    def _write(self) -> None:
        self.stage = "done"
        self.results = self.session.result()
        problems = [f"{r.spec.name}: {p}" for r in self.results for p in r.problems]
        if problems:
            self.status = "calibration not written: " + "; ".join(problems)
            return
        written: set[int] = set()
        if self.eeprom:
            written = set(self.session.write_offsets(self.results))
            self.reopen = bool(written)
        save_calibration(calibration_file(self.cfg.name, self.arm_id, self.results, written),
                         self.path)
        self.written = [self.path]
        if self.lerobot is not None:
            export_for_lerobot(self.session.bus, load_calibration(self.path), self.cfg,
                               self.lerobot)
            self.written.append(self.lerobot)
        seam = [r.spec.name for r in self.results if r.wrapped and r.spec.servo_id not in written]
        self.status = (f"calibration written: {', '.join(map(str, self.written))}; use it with "
                       f"--calibration {self.path}")
        if seam:
            self.status += (f". Joints {', '.join(seam)} cross the encoder seam: the file is "
                            "usable once their homing offsets are written (tick EEPROM)")

    # --------------------------------------------------------------- what the page draws
    def rows(self) -> list[tuple[str, float, int, int, int, int]]:
        """Per joint: (name, degrees the servo turned from the zero pose, then present, min
        and max in unwrapped encoder ticks, and the ticks of one turn). A min below 0 or a max
        at or above one turn is a sweep across the encoder's seam."""
        out = []
        for s in self.session.sweeps:
            if s.spec.name not in self.live:
                continue
            present, lo, hi = self.live[s.spec.name]
            turned = self._from_zero(s).to_q(present)  # rad of the servo, unwrapped ticks
            out.append((s.spec.name, math.degrees(turned), present, lo, hi,
                        int(s.table.resolution)))
        return out

    @staticmethod
    def _from_zero(sweep: JointSweep) -> JointCalibration:
        """The servo's own scale (no direction, gear or seam window: nothing is calibrated
        yet), zero where the sweep's zero pose read ``zero_raw``."""
        scale = JointCalibration(sweep.table, name=sweep.spec.name)
        scale.offset = scale.offset_for(sweep.zero_raw, 0.0)
        return scale
