"""One arm's gripper moves: the opening asked turned into a checked goal, its timed motion,
and running it as an axis of the control loop. Owned by the
:class:`~armctl.motion.core.MotionCore` as ``core.gripper``; the Arm's ``gripper``,
``plan_gripper`` and the gripper steps of plans come here.

Units: SI (the gripper joint's unit, rad or m; widths in m, times in s); an opening
``fraction`` is 0 closed .. 1 open over the calibrated range.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

from armctl.clock import Rate
from armctl.errors import ArgumentError, JointLimitError, MotionRefusedError, best_effort
from armctl.kinematics.trajectory import JointMove, plan_joint_move
from armctl.motion.handle import MoveHandle
from armctl.motion.plan import Step

if TYPE_CHECKING:  # pragma: no cover
    from armctl.clock import Clock
    from armctl.config_types import ArmConfig, GripperConfig
    from armctl.motion.driver import ServoDriver
    from armctl.motion.executor import Executor
    from armctl.motion.gripper_axis import GripperAxis

log = logging.getLogger(__name__)

NO_GRIPPER = "this arm has no gripper in its config"


def ended_at(goal: float | None) -> float:
    """What a waited gripper move returns: the goal it ended at (SI). None means no control
    cycle wrote one (a stop came before its first cycle): nothing moved, a refusal."""
    if goal is None:
        raise MotionRefusedError("the gripper did not move: the arm was stopped before its "
                                 "first control cycle; command the gripper again")
    return goal


def _number(value: object, what: str) -> float:
    from armctl.motion.core import finite_number  # core imports this module

    return finite_number(value, what)


class GripperMotion:
    """The gripper part of one arm's motion machinery (see module doc).

    ``speed(s)``: the core's check of a speed fraction (a refusal outside (0, 1]);
    ``ready()``: raises unless the arm is open with torque on. ``lock``: the one bus lock.
    """

    def __init__(self, cfg: ArmConfig, driver: ServoDriver, executor: Executor, clock: Clock,
                 lock: threading.RLock, *, speed: Callable[[float | None], float],
                 ready: Callable[[], None]) -> None:
        self.cfg = cfg
        self.driver = driver
        self.executor = executor
        self.clock = clock
        self.lock = lock
        self._speed = speed
        self._ready = ready
        self._move: MoveHandle[float | None] | None = None

    @property
    def axis(self) -> GripperAxis | None:
        """The executor's gripper axis (:mod:`armctl.motion.gripper_axis`), None without
        a gripper."""
        return self.executor.gripper

    def _config(self) -> GripperConfig:
        """The config's gripper, or an ArgumentError: a gripper call on an arm without one."""
        g = self.cfg.gripper
        if g is None or self.driver.gripper_entry is None:
            raise ArgumentError(NO_GRIPPER, key="gripper")
        return g

    def _span(self) -> tuple[float, float]:
        """(closed, open) gripper joint values (SI), or the refusal of :meth:`_config`."""
        span = self.driver.gripper_span  # None exactly when the arm has no gripper servo
        if span is None:
            raise ArgumentError(NO_GRIPPER, key="gripper")
        return span

    # ------------------------------------------------------------------ planning
    def q_for(self, fraction: float | None, width: float | None) -> float:
        """The gripper joint value (SI) for an opening ``fraction`` (0 closed .. 1 open)
        or a ``width`` (m), checked."""
        g = self._config()
        if width is not None:
            width = _number(width, "gripper width")
            if not g.width:
                raise ArgumentError("the config gives no gripper width: use a fraction 0..1",
                                    key="gripper.width")
            if not 0.0 <= width <= g.width + 1e-9:
                raise JointLimitError(f"gripper width {width * 1000:.1f} mm outside 0.."
                                      f"{g.width * 1000:.1f} mm", joint=g.name, value=width)
            fraction = width / g.width
        f = None if fraction is None else _number(fraction, "gripper opening")
        if f is None or not 0.0 <= f <= 1.0:
            raise JointLimitError(f"gripper opening is a fraction 0 (closed) .. 1 (open), got "
                                  f"{fraction}", joint=g.name, value=fraction)
        return self.q_at(f)

    def q_at(self, fraction: float) -> float:
        """The gripper joint value (SI) at opening ``fraction``: 0 and 1 are the ends of
        its calibrated range (the config's ``closed`` / ``open`` without a calibration)."""
        closed, opened = self._span()
        return float(closed + (opened - closed) * fraction)

    def step(self, fraction: float | None = None, *, width: float | None = None,
             speed: float | None = None) -> Step:
        """A checked gripper move to ``fraction`` (or ``width``), no faster than its
        ``max_velocity`` times ``speed`` (default 1); timed from where it is when it runs."""
        target = self.q_for(fraction, width)
        s = 1.0 if speed is None else self._speed(speed)
        return Step("gripper", gripper=target, speed=s)

    def traj(self, step: Step) -> JointMove:
        """The 1-D trajectory of a gripper step from where the gripper is now (a read)."""
        g = self._config()
        with self.lock:
            start = self.driver.read_gripper()
        if start is None or step.gripper is None:  # a gripper is configured: a wrong step
            raise ArgumentError(f"not a gripper step (kind {step.kind!r}, no gripper goal)")
        v = g.max_velocity * step.speed
        a = (g.max_acceleration or 4.0 * g.max_velocity) * step.speed
        return plan_joint_move([start], [step.gripper], [v], [a])

    def fraction(self) -> float | None:
        """Present gripper opening, 0 closed .. 1 open (None without a gripper)."""
        ends = self.driver.gripper_span  # None without a gripper servo
        if self.cfg.gripper is None or ends is None:
            return None
        q = self.driver.read_gripper()
        closed, opened = ends
        span = opened - closed
        return None if q is None or span == 0 else float((q - closed) / span)

    # ------------------------------------------------------------------ running
    def run(self, step: Step, cancel: threading.Event | None = None) -> float | None:
        """Run a gripper step as an axis of the executor; returns the goal it ended at
        (SI; a :class:`~armctl.motion.gripper_axis.GripperResult` saying how it ended).
        Whoever ticks the executor (a move, the jog's stream) advances it; when nothing
        does for 1.5 periods, this loop runs gripper-only cycles. Bounded like a joint
        motion: after its duration plus ``safety.settle_timeout`` it ends where it is."""
        axis = self.axis
        if axis is None:
            raise ArgumentError(NO_GRIPPER, key="gripper")
        traj = self.traj(step)
        t0 = self.clock.now()
        axis.aim(traj, t0)
        deadline = t0 + float(traj.duration) + self.executor.settle_timeout
        ex = self.executor
        rate = Rate(ex.rate_hz, self.clock)  # gripper-only cycles at the control rate
        mine: float | None = None  # clock time of this loop's own last cycle
        while axis.active:
            if cancel is not None and cancel.is_set():
                axis.finish()  # a cancel ends it where its goal is
                break
            if self.clock.now() > deadline:  # its cycles kept failing: end where it is
                axis.finish()
                break
            # Tick unless someone else does: nobody ticked since our own last cycle, or
            # nothing ticked at all for 1.5 periods.
            if ex.last_cycle_at == mine or ex.idle_for() > 1.5 * rate.period:
                ex.tick_gripper()
                mine = ex.last_cycle_at
            if axis.active:
                rate.sleep()
        return axis.result

    def move(self, step: Step, wait: bool) -> float | MoveHandle[float | None] | None:
        """Run a planned gripper step (see :meth:`run`); a new one replaces one still
        running. ``wait=False`` returns a MoveHandle at once."""
        self._ready()
        self.cancel()
        if wait:
            return self.run(step)
        self._move = MoveHandle(lambda cancel: self.run(step, cancel), name="armctl-gripper")
        return self._move

    def cancel(self) -> None:
        """Stop a background gripper move and wait for it to end."""
        h = self._move
        if h is not None and not h.done:
            h.cancel()
            with best_effort("the cancelled gripper move", log, "it was cancelled: its "
                             "error is no longer the caller's"):
                h.wait(5.0)
        self._move = None
