"""A command's whole motion, planned and checked before anything is written.

Planning (see :class:`armctl.motion.core.MotionCore`) validates every number, solves the
IK for every point, checks the soft limits, the workspace and the table, the speeds and
durations, with reads only. What comes out is a :class:`Plan`: a list of steps, each
ready to run. Only :meth:`MotionCore.execute` turns a plan into packets, so a refusal
always happens before the first write (torque included).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Step:
    """One part of a plan.

    ``kind``: ``"joints"`` (follow ``traj``, a timed joint trajectory; ``each_tick(t)``
    runs once per control cycle, e.g. a replayed gripper), ``"gripper"`` (move the
    gripper to the checked goal ``gripper`` (SI) at ``speed``, from wherever it is then),
    ``"wait"`` (``seconds``). ``note``: one line on
    what the step does, reported after it ran.
    """

    kind: str
    traj: Any = None
    seconds: float = 0.0
    note: str = ""
    each_tick: Callable[[float], None] | None = None
    after: Callable[[], None] | None = None  # runs once the step has ended (any way)
    gripper: float | None = None
    speed: float = 1.0


@dataclass
class Plan:
    """Steps to run in order; ``end``: the joints (rad/m) held when it is done."""

    steps: list[Step]
    end: np.ndarray
    warnings: list[str] = field(default_factory=list)

    @property
    def duration(self) -> float:
        """Planned time (s) of the joint moves and waits (gripper steps are timed when they run)."""
        return float(sum(s.seconds if s.kind == "wait" else float(s.traj.duration)
                         for s in self.steps if s.kind != "gripper"))
