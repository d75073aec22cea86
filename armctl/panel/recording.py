"""Recordings on the panel: record by hand, plot the joints, play back.

Both are :class:`armctl.panel.driver.Activity` objects over the Arm's own teach operations
(``Arm.record``, ``Arm.plan_play`` + ``Arm.execute``, i.e. :mod:`armctl.motion.teach_ops`):
a playback is planned whole before it moves and refused, with the same words, exactly when
``armctl teach play`` refuses it. Only an arm on this machine records and plays here.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from armctl.errors import MotionRefusedError
from armctl.teach_files import check_writable, load_recording

if TYPE_CHECKING:  # pragma: no cover
    from armctl.armlike import ArmLike, MoveLike
    from armctl.motion.executor import MotionStats

RECORD_RATE_HZ = 50.0
VIEW_EVERY = 3  # loop ticks between present-joint reads for the 3D view during a playback


def _local(arm: ArmLike, what: str) -> None:
    if not hasattr(arm, "motion"):
        raise MotionRefusedError(f"{what} needs the arm on this machine: run the panel where "
                                 "the arm is plugged in")


class HandRecording:
    """Record the arm moved by hand to ``path`` (JSONL) until stopped; torque is off (the
    user was warned). ``t``, ``q``: the samples so far (s, rad / m) for the plot."""

    name = "recording"

    def __init__(self, arm: ArmLike, path: str | Path, *, rate_hz: float = RECORD_RATE_HZ) -> None:
        _local(arm, "recording")
        self.arm = arm
        self.path = check_writable(path)
        self.rate_hz = rate_hz
        self.t: list[float] = []
        self.q: list[np.ndarray] = []
        self.status = f"recording to {self.path}: move the arm by hand, STOP or 'stop' ends it"
        self._stop = threading.Event()

    @property
    def present(self) -> np.ndarray | None:
        return self.q[-1] if self.q else None

    def _sample(self, _k: int, t: float, q: np.ndarray) -> None:
        self.t.append(float(t))
        self.q.append(np.array(q, dtype=float))

    def tick(self, now: float) -> bool:
        # Arm.record samples at its own rate until the stop event (this tick lasts as long)
        # force: the page refused a raised arm unless its user ticked "I am holding the arm"
        rec = self.arm.record(self.path, rate_hz=self.rate_hz, stop=self._stop,
                              on_sample=self._sample, force=True)
        self.status = f"recorded {len(rec)} samples ({rec.duration:.1f} s) to {self.path}"
        return False

    def stop(self) -> None:
        self._stop.set()


class Playback:
    """Play the recording at ``path`` at ``speed`` x its timing, planned (and refused)
    as ``armctl teach play`` plans it."""

    name = "playback"

    def __init__(self, arm: ArmLike, path: str | Path, *, speed: float = 1.0) -> None:
        _local(arm, "playback")
        self.arm = arm
        self.recording = load_recording(path)
        self.speed = float(speed)
        self.handle: MoveLike[MotionStats] | None = None
        self.present: np.ndarray | None = None
        self.status = f"playback of {path}: planning"
        self._cycles = 0
        self._cancel = False

    def tick(self, now: float) -> bool:
        if self._cancel:
            if self.handle is not None:
                self.handle.cancel()
            self.status = "playback stopped"
            return False
        if self.handle is None:
            if not self.arm.torque_enabled:
                raise MotionRefusedError("torque is off: turn it on before a playback")
            plan = self.arm.plan_play(self.recording, speed=self.speed)  # may refuse
            self.handle = cast("MoveLike[MotionStats]", self.arm.execute(plan, wait=False))
            self.status = (f"playing {self.recording.path} ({self.recording.duration:.1f} s "
                           f"recorded, x{self.speed:g})" + "".join(
                               f"; {w}" for w in plan.warnings))
        self._cycles += 1
        if self._cycles % VIEW_EVERY == 0:
            self.present = np.asarray(self.arm.joints(), dtype=float)
        if not self.handle.done:
            return True
        result = self.handle.wait(0)
        self.status = "playback " + ("cancelled" if getattr(result, "cancelled", False)
                                     else "finished")
        return False

    def stop(self) -> None:
        self._cancel = True
        if self.handle is not None:
            self.handle.cancel()
