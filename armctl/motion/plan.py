"""A command's whole motion, planned and checked before anything is written.

Planning (see :class:`armctl.motion.core.MotionCore`) validates every number, solves the
IK for every point, checks the soft limits, the workspace and the table, the speeds and
durations, with reads only. What comes out is a :class:`Plan`: a list of steps, each
ready to run. Only :meth:`MotionCore.execute` turns a plan into packets, so a refusal
always happens before the first write (torque included).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from armctl.kinematics.trajectory import Trajectory
    from armctl.motion.safety import CollisionGuard


@dataclass(frozen=True)
class PlanChange:
    """One change the planner made to what was asked, and the limit that made it.

    ``kind``: ``"duration_lengthened"`` (a move asked to take ``asked`` s takes ``planned``
    s), ``"keyframes_slowed"`` (timed keyframes), ``"recording_slowed"`` (a replay at the
    asked speed); ``asked`` / ``planned``: the durations (s) asked for and planned;
    ``what``: the part of the command it is about; ``limit``: ``"velocity"``,
    ``"acceleration"`` or ``"tool speed"``; ``joint``: the joint whose limit it is (None for
    the tool speed); ``limit_value``: the limit as applied (SI: rad/s, m/s, rad/s^2, m/s^2,
    see ``limit_unit``), which is ``speed`` times the configured one.
    """

    kind: str
    what: str
    asked: float
    planned: float
    limit: str
    joint: str | None
    limit_value: float
    limit_unit: str
    speed: float = 1.0

    def as_dict(self) -> dict[str, str | float | None]:
        """The change as JSON-ready numbers (SI)."""
        return asdict(self)

    def __str__(self) -> str:
        longer = (f", {self.planned / self.asked:.2f}x as long" if self.asked > 0 else "")
        told = _readable(self.limit_value, self.limit_unit)
        if self.speed != 1.0:
            told += (f" = speed {self.speed:g} x the configured "
                     f"{_readable(self.limit_value / self.speed, self.limit_unit)}")
        whose = "the tool speed" if self.joint is None else f"joint {self.joint}'s {self.limit}"
        return (f"{self.what}: {self.asked:.2f} s asked, {self.planned:.2f} s planned{longer}, "
                f"by {whose} limit ({told})")


_READABLE = {"rad/s": ("deg/s", math.degrees(1.0)), "rad/s^2": ("deg/s^2", math.degrees(1.0)),
             "m/s": ("mm/s", 1000.0), "m/s^2": ("mm/s^2", 1000.0)}


def _readable(value: float, unit: str) -> str:
    """An SI limit in the units the CLI prints (deg, mm)."""
    shown, factor = _READABLE.get(unit, (unit, 1.0))
    return f"{value * factor:.1f} {shown}"


@dataclass
class Step:
    """One part of a plan.

    ``kind``: ``"joints"`` (follow ``traj``, a timed joint trajectory; ``each_tick(t)``
    runs once per control cycle, e.g. a replayed gripper), ``"gripper"`` (move the
    gripper to the checked goal ``gripper`` (SI) at ``speed``, from wherever it is then),
    ``"wait"`` (``seconds``). ``note``: one line on
    what the step does, reported after it ran. ``changes``: what the planner changed of
    what was asked for this step (:class:`PlanChange`).
    """

    kind: str
    traj: Trajectory | None = None
    seconds: float = 0.0
    note: str = ""
    each_tick: Callable[[float], None] | None = None
    after: Callable[[], None] | None = None  # runs once the step has ended (any way)
    gripper: float | None = None
    speed: float = 1.0
    changes: tuple[PlanChange, ...] = ()

    @property
    def trajectory(self) -> Trajectory:
        """The timed joint trajectory a ``"joints"`` step follows (ValueError for a step
        that has none: a gripper or wait step)."""
        if self.traj is None:
            raise ValueError(f"a {self.kind!r} step has no joint trajectory")
        return self.traj


@dataclass
class Plan:
    """Steps to run in order; ``end``: the joints (rad/m) held when it is done."""

    steps: list[Step]
    end: np.ndarray
    warnings: list[str] = field(default_factory=list)
    # the collision guard (the scene as it was) every sample was checked against; None: not
    # yet. A plan checked when it was made is not checked again unless the scene changed.
    checked_against: CollisionGuard | None = field(default=None, repr=False, compare=False)

    @classmethod
    def of_step(cls, step: Step) -> Plan:
        """The plan of one joint step: it ends where the step's trajectory does."""
        return cls([step], np.asarray(step.trajectory.end, dtype=float))

    @property
    def changes(self) -> tuple[PlanChange, ...]:
        """Every change the planner made to what was asked (:class:`PlanChange`), in step
        order; a repeated pass's are told once."""
        return tuple(dict.fromkeys(c for s in self.steps for c in s.changes))

    @property
    def duration(self) -> float:
        """Planned time (s) of the joint moves and waits (gripper steps are timed when they run)."""
        return float(sum(s.seconds if s.kind == "wait" else float(s.trajectory.duration)
                         for s in self.steps if s.kind != "gripper"))
