"""The motion machinery's own surface: one arm's held goal, speeds, planning, checks,
torque state and execution, owned by the :class:`~armctl.arm.Arm`.

The Arm is a facade over this object; :mod:`armctl.motion.cartesian`,
:mod:`armctl.motion.teach_ops` and :mod:`armctl.motion.exit_policy` take a
:class:`MotionCore` and use only its public members. Two jobs are parts of their own:
``core.checks`` (:class:`~armctl.motion.plan_checks.PlanChecks`: soft limits, workspace,
collisions, a plan still fresh) and ``core.gripper``
(:class:`~armctl.motion.gripper_motion.GripperMotion`: the gripper's goals and moves).
It keeps the rule of :mod:`armctl.motion.plan`: every ``plan_*`` method validates and
plans with reads only, and only :meth:`MotionCore.execute` (and the streaming and torque
methods) write.

Units: SI (rad, m for prismatic joints, s); poses are 4x4 arrays in the world frame,
``base_pose_of`` gives the tool pose in the arm's base frame (where the workspace box
and the table are given).
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, SupportsFloat, SupportsIndex

import numpy as np

from armctl.errors import (
    ArgumentError,
    ArmctlError,
    IKInputError,
    MotionRefusedError,
    SafetyError,
    UnreachableError,
    best_effort,
)
from armctl.kinematics.trajectory import PROFILES, JointMove, Trajectory, plan_joint_move
from armctl.motion.executor import Executor, MotionStats, TickResult
from armctl.motion.gripper_motion import GripperMotion
from armctl.motion.handle import MoveHandle
from armctl.motion.plan import Plan, PlanChange, Step
from armctl.motion.plan_checks import PlanChecks

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import ArrayLike

    from armctl.clock import Clock
    from armctl.config_types import ArmConfig
    from armctl.kinematics.chain import Chain
    from armctl.kinematics.ik.tasks import IKTargetLike
    from armctl.motion.driver import ServoDriver
    from armctl.motion.safety import CollisionGuard

log = logging.getLogger(__name__)

RAISED_MARGIN = 0.03  # m of tool height over the table (or park, without one): "raised"


def solve_within_limits(ik_chain: Chain, target: IKTargetLike, seed: np.ndarray,
                        guard: CollisionGuard | None = None,
                        tool_ok: Callable[[np.ndarray], bool] | None = None) -> np.ndarray:
    """IK for ``target`` on ``ik_chain`` (soft limits) seeded at ``seed``; the joint vector,
    or UnreachableError saying why and how close the best pose came.

    With a collision ``guard`` (:class:`~armctl.motion.safety.CollisionGuard`) a solution whose
    shapes come within the clearance gives way to the nearest closed-form branch that does not.
    When every branch collides: a SafetyError naming the pair of the branch that comes
    closest to clear, unless ``tool_ok(q)`` (joints -> the tool is in the workspace) says the
    solution breaks a workspace rule too; then it is returned for the plan's checks to refuse
    in those words (the table, the keep-out), which say more about what to change."""
    from armctl.kinematics.ik import analytic_solutions, solve_ik

    res = solve_ik(ik_chain, target, seed=seed)
    if not res.success:
        # the IK's diagnosis already says why and how close the best pose came, and names
        # the target first
        lead = "" if res.message.startswith("target ") else "target: "
        raise UnreachableError(f"{lead}{res.message} (unreachable within the soft limits)",
                               result=res)
    q = np.asarray(res.q, dtype=float)
    if guard is None or guard.violation(q) is None:
        return q
    try:
        branches = [np.asarray(b, dtype=float) for b in analytic_solutions(ik_chain, target,
                                                                           seed=seed)]
    except IKInputError:  # no closed form for this arm or task: the one numeric answer
        branches = []
    for b in branches:
        if guard.violation(b) is None:
            return b
    if tool_ok is not None and not tool_ok(q):
        return q
    tried = [q, *branches]
    best = max(tried, key=lambda b: float(guard.distances(b, guard.clearance).min()))
    raise SafetyError(f"target refused: every IK solution ({len(tried)} tried) brings the arm "
                      f"into itself or its scene; the one closest to clear: "
                      f"{guard.violation(best)}: choose another target or tool orientation, "
                      "or move the obstacle")


def is_raised(cfg: ArmConfig, fk: Callable[[np.ndarray], np.ndarray], q: np.ndarray) -> bool:
    """Whether torque off at ``q`` would let the arm fall: the tool more than
    :data:`RAISED_MARGIN` above the table (``safety.table_z``; without one, above its height
    in the ``park`` pose), unless ``q`` is within 5 deg of ``park`` (the rest it is built
    to drop into). True without a park pose.

    The table, not the park height, is the floor: a limp arm falls until its links rest on
    the table, and a park folded high (the Koch's tool rests 3.4 cm up) says nothing of how
    far an arm elsewhere falls (the Koch at home, 2.8 cm over that, fell 4.5 cm)."""
    park = (cfg.poses or {}).get("park")
    if park is None:
        return True
    if np.max(np.abs(np.asarray(q) - np.asarray(park))) < math.radians(5):
        return False
    table = cfg.safety.table_z
    floor = fk(np.asarray(park))[2, 3] if table is None else table  # m, base frame
    return bool(fk(q)[2, 3] > floor + RAISED_MARGIN)


DEFAULT_SPEED = 0.5  # fraction of the configured joint limits when a move gives none


def finite_vector(values: object, n: int, what: str) -> np.ndarray:
    """``values`` as ``n`` finite floats, or an ArgumentError saying what is wrong."""
    try:
        v = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ArgumentError(f"{what}: expected {n} numbers, got {values!r}") from None
    if v.size != n:
        raise ArgumentError(f"{what}: expected {n} numbers, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise ArgumentError(f"{what}: every value must be a finite number, got {v.tolist()}")
    return v


def finite_number(value: object, what: str) -> float:
    """``value`` (a user's or a message's, of any type) as a finite float, or an
    ArgumentError."""
    try:
        if not isinstance(value, (SupportsFloat, SupportsIndex, str, bytes)):
            raise TypeError
        x = float(value)
    except (TypeError, ValueError):
        raise ArgumentError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ArgumentError(f"{what} must be a finite number, got {value!r}")
    return x


class MotionCore:
    """One arm's motion state and machinery (see module doc).

    ``cfg``: the ArmConfig; ``driver``: its :class:`~armctl.motion.driver.ServoDriver`;
    ``clock``: the one clock (:mod:`armctl.clock`) of the control loop.
    """

    def __init__(self, cfg: ArmConfig, driver: ServoDriver, clock: Clock) -> None:
        self.cfg = cfg
        self.chain = cfg.chain
        self.driver = driver
        self.clock = clock
        self.names = tuple(j.name for j in cfg.joints)
        self.types = tuple(j.type for j in cfg.joints)
        self.soft_lower = np.array([j.soft_limits[0] for j in cfg.joints], dtype=float)
        self.soft_upper = np.array([j.soft_limits[1] for j in cfg.joints], dtype=float)
        self.v_max = np.array([j.max_velocity for j in cfg.joints], dtype=float)
        self.a_max = np.array([j.max_acceleration for j in cfg.joints], dtype=float)
        # IK searches inside the soft limits only, so no solution ever needs clamping.
        self.ik_chain = self.chain.with_limits(np.stack([self.soft_lower, self.soft_upper], 1))
        self.lock = threading.RLock()  # one bus user at a time (background moves, state())
        self.executor = Executor(driver, cfg, clock, fk=self.base_pose_of, lock=self.lock)
        self._torque_on = False
        self._closed = False
        self._move: MoveHandle[MotionStats] | None = None
        # the checks every plan passes (reads only), and the gripper's planning and moves:
        # parts of their own
        self.checks = PlanChecks(self.executor, self.names, self.types,
                                 base_pose_of=self.base_pose_of, start=self.start)
        self.gripper = GripperMotion(cfg, driver, self.executor, clock, self.lock,
                                     speed=self.speed, ready=self._gripper_ready)
        self._last_stream: float | None = None

    # ------------------------------------------------------------------ state
    @property
    def dof(self) -> int:
        return len(self.names)

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return self.executor.dt

    @property
    def torque_on(self) -> bool:
        """Whether this arm has switched torque on (and not off since)."""
        return self._torque_on

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def moving(self) -> bool:
        """Whether a background joint motion is running."""
        return self._move is not None and not self._move.done

    def close(self) -> None:
        self._closed = True

    def read_q(self) -> np.ndarray:
        """Present joints read from the bus (rad/m)."""
        with self.lock:
            return self.driver.read_q()

    def joints(self) -> np.ndarray:
        """Present joints: the control loop's latest read while a move runs, else a read."""
        if self.moving and self.executor.present is not None:
            return self.executor.present.copy()
        return self.read_q()

    def start(self) -> np.ndarray:
        """Where the next motion starts: the goal now held (else the present position),
        inside the soft limits (a joint started outside them is brought back first)."""
        q = self.executor.goal.copy() if self.executor.goal is not None else self.executor.sync()
        return np.clip(q, self.soft_lower, self.soft_upper)

    def forget_goal(self) -> None:
        """The arm moved without us (by hand): the next motion starts from the present."""
        self.executor.forget()

    def goal(self) -> np.ndarray | None:
        """The goal now held (rad/m), if any."""
        return None if self.executor.goal is None else self.executor.goal.copy()

    def fk(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Tool pose (4x4, world frame) at joints ``q``."""
        return self.chain.fk(np.asarray(q, dtype=float))

    def base_pose_of(self, q: np.ndarray) -> np.ndarray:
        """Tool pose in the arm's base frame (where the workspace box is given)."""
        return np.linalg.solve(self.chain.base, self.chain.fk(q))

    # ------------------------------------------------------------------ torque
    def torque_on_hold(self) -> None:
        """Goal = present first, then torque on: nothing jumps."""
        with self.lock:
            q = self.driver.hold()
            self.driver.hold_gripper()
            self.driver.torque(True)
            self._torque_on = True
            self.executor.sync(q)

    def torque_off(self) -> None:
        """Torque off on every servo; the next motion starts from the present read back."""
        with self.lock:
            self.driver.torque(False)
            self._torque_on = False
            self.executor.forget()

    # ------------------------------------------------------------------ checks
    def speed(self, speed: float | None) -> float:
        """A speed fraction in (0, 1] (default 0.5), or an ArgumentError."""
        s = DEFAULT_SPEED if speed is None else finite_number(speed, "speed")
        if not 0.0 < s <= 1.0:
            raise ArgumentError(f"speed is a fraction of the configured limits in (0, 1], got "
                                f"{speed}", key="speed")
        return s

    def _gripper_ready(self) -> None:
        """A gripper move needs the arm open with torque on (the arm may move meanwhile)."""
        if self._closed or not self._torque_on:
            raise MotionRefusedError("torque is off: call arm.torque(True) first")

    def require_torque(self) -> None:
        """Refuse unless this arm is open, has torque on and runs no background move."""
        if self._closed:
            raise ArmctlError("this arm is closed")
        if not self._torque_on:
            raise MotionRefusedError("torque is off: call arm.torque(True) first (the goal is "
                                     "set to the present position, so nothing jumps)")
        if self.moving:
            raise MotionRefusedError("a move is still running: wait() for it or cancel() it "
                                     "first (or call arm.stop())")

    # ------------------------------------------------------------------ IK
    def ik_target(self, T: np.ndarray, *, rotation: bool, pitch: float | None,
                  axis: ArrayLike | None) -> IKTargetLike:
        """The IK target for world pose ``T``: full pose, position + approach pitch,
        position + tool axis, or position only."""
        from armctl.kinematics.ik import IKTarget

        p = T[:3, 3].copy()
        if rotation:
            return T.copy()
        if pitch is not None:
            return IKTarget(position=p, pitch=float(pitch))
        if axis is not None:
            return IKTarget(position=p, axis=np.asarray(T[:3, :3] @ [0, 0, 1.0]))
        return p

    def solve(self, target: IKTargetLike, seed: np.ndarray | None = None) -> np.ndarray:
        """IK within the soft limits, seeded at the held goal; UnreachableError if none."""
        ws = self.executor.workspace
        return solve_within_limits(self.ik_chain, target,
                                   self.start() if seed is None else seed,
                                   self.executor.scene.guard,
                                   lambda q: ws.violation(self.base_pose_of(q)[:3, 3]) is None)

    # ------------------------------------------------------------------ planning
    def plan_joints(self, q: np.ndarray, *, start: np.ndarray | None = None,
                    speed: float | None = None, duration: float | None = None,
                    profile: str = "minjerk") -> JointMove:
        """A timed joint move from ``start`` (default: the held goal) to ``q`` within the
        joint limits times ``speed`` and the tool speed limit; ``duration`` (s) slows it."""
        return self.timed_joint_move(q, start=start, speed=speed, duration=duration,
                                     profile=profile)[0]

    def timed_joint_move(self, q: np.ndarray, *, start: np.ndarray | None = None,
                         speed: float | None = None, duration: float | None = None,
                         profile: str = "minjerk", what: str = "joint move"
                         ) -> tuple[JointMove, PlanChange | None]:
        """:meth:`plan_joints` and what it changed: a ``duration`` too short for the
        limits is lengthened, told as a :class:`PlanChange` naming the limit (else None)."""
        s = self.speed(speed)
        if duration is not None:
            duration = finite_number(duration, "duration")
            if duration < 0:
                raise ArgumentError(f"duration is a time in seconds >= 0, got {duration:g} s",
                                    key="duration")
        if profile not in PROFILES:
            raise ArgumentError(f"profile must be one of {PROFILES}, got {profile!r}",
                                key="profile")
        start = self.start() if start is None else np.asarray(start, dtype=float)
        traj = plan_joint_move(start, q, self.v_max * s, self.a_max * s, duration=duration,
                               profile=profile)
        # The tool speed limit holds for joint moves too: slow the whole move down until
        # the fastest point of the tool (sampled) is within it.
        cap = self.cfg.safety.max_tool_speed * s
        by_tool = False
        for _ in range(4):
            ratio = self.tool_speed(traj) / cap
            if ratio <= 1.0:
                break
            by_tool = True
            traj = plan_joint_move(start, q, self.v_max * s, self.a_max * s,
                                   duration=traj.duration * ratio * 1.02, profile=profile)
        if duration is None or traj.duration <= duration + 1e-9 or traj.bound is None:
            return traj, None  # (no bound: nothing moves, nothing was lengthened)
        if by_tool:
            return traj, PlanChange("duration_lengthened", what, duration, traj.duration,
                                    "tool speed", None, cap, "m/s", s)
        return traj, self.limit_change("duration_lengthened", what, duration, traj.duration,
                                       traj.bound, s)

    def limit_change(self, kind: str, what: str, asked: float, planned: float,
                     bound: tuple[str, int], speed: float) -> PlanChange:
        """A :class:`PlanChange` made by joint ``bound[1]``'s ``bound[0]`` limit
        (``"velocity"`` | ``"acceleration"``) at ``speed`` times the configured one."""
        limit, j = bound
        base = "m" if self.types[j] == "prismatic" else "rad"
        value, unit = ((self.v_max[j], f"{base}/s") if limit == "velocity"
                       else (self.a_max[j], f"{base}/s^2"))
        return PlanChange(kind, what, float(asked), float(planned), limit, self.names[j],
                          float(value * speed), unit, float(speed))

    def tool_speed(self, traj: Trajectory, n: int = 100) -> float:
        """Largest tool speed (m/s) along a joint trajectory, from ``n`` samples."""
        if traj.duration <= 0:
            return 0.0
        ts = np.linspace(0.0, traj.duration, n + 1)
        p = np.array([self.fk(q)[:3, 3] for q in traj.sample(ts)])
        return float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) / (ts[1] - ts[0]))

    def joint_step(self, q: ArrayLike, *, start: np.ndarray | None = None,
                   speed: float | None = None,
                   duration: float | None = None, profile: str = "minjerk",
                   what: str = "move_joints target", note: str = "",
                   target_named: bool = False) -> Step:
        """A checked joint move to ``q``: finite, inside the soft limits, planned within
        every speed limit, and the tool in the workspace at the target and all along. A
        refusal names ``what`` and the joint values asked first (``target_named``: ``what``
        names the target already, e.g. a tool position)."""
        q = self.checks.joints(q, what)
        asked = what if target_named else f"{what} {self.checks.describe(q)}"
        from_q = self.start() if start is None else np.asarray(start, dtype=float)
        self.checks.tool_target(self.base_pose_of(q)[:3, 3], from_q, asked)
        traj, change = self.timed_joint_move(q, start=start, speed=speed, duration=duration,
                                             profile=profile, what=f"joint move ({what})")
        n = max(2, min(200, int(traj.duration * 50) + 2))
        ts = np.linspace(0, traj.duration, n)
        self.checks.workspace(traj.sample(ts), f"joint move to {asked}",
                             lambda k: f"{100.0 * k / (n - 1):.0f} % of the way "
                             f"(t = {ts[k]:.2f} s)")
        return Step("joints", traj, note=note, changes=() if change is None else (change,))

    def plan_move_joints(self, q: ArrayLike, *, speed: float | None = None,
                         duration: float | None = None, profile: str = "minjerk",
                         what: str = "move_joints target") -> Plan:
        step = self.joint_step(q, speed=speed, duration=duration, profile=profile, what=what)
        return self.checks.checked(Plan.of_step(step))

    def named_pose(self, name: str) -> np.ndarray:
        """The config's pose ``name`` (rad/m), or an ArgumentError listing the ones there are."""
        named = self.cfg.poses or {}
        if name not in named:
            raise ArgumentError(f"no pose named {name!r} in the config (has: "
                                f"{', '.join(sorted(named)) or 'none'})", key=f"poses.{name}")
        return np.asarray(named[name], dtype=float)

    # ------------------------------------------------------------------ executing
    def execute(self, plan: Plan, wait: bool = True, *,
                on_step: Callable[[str], None] | None = None) -> MotionStats | MoveHandle:
        """Run a checked plan: the only place a planned command starts writing.
        Blocks and returns MotionStats; ``wait=False`` returns a MoveHandle at once.
        A plan made before the arm moved elsewhere (it starts more than a few control
        steps away from the goal held now) is refused: plan it again."""
        self.require_torque()
        self.checks.fresh(plan)
        self.checks.collisions(plan)
        if wait:
            return self._run_plan(plan, threading.Event(), on_step)
        self._move = MoveHandle(lambda cancel: self._run_plan(plan, cancel, on_step),
                                changes=plan.changes)
        return self._move

    def _run_plan(self, plan: Plan, cancel: threading.Event,
                  on_step: Callable[[str], None] | None) -> MotionStats:
        total = MotionStats()
        runs = 0
        for step in plan.steps:
            if cancel.is_set():
                total.cancelled = True
                break
            try:
                if step.kind == "joints":
                    st = self.executor.run(step.trajectory, cancel=cancel, each_tick=step.each_tick)
                    runs += 1
                    total = st if runs == 1 else _merge(total, st)
                elif step.kind == "gripper":
                    self.gripper.run(step, cancel)
                else:
                    self.clock.sleep(step.seconds)
            finally:
                if step.after is not None:
                    step.after()
            if on_step is not None and step.note:
                on_step(step.note)
        total.warnings = list(total.warnings) + list(plan.warnings)
        total.changes = plan.changes
        return total

    def cancel(self) -> None:
        """Stop every background motion (joints and gripper) and wait for it to end."""
        self.gripper.cancel()
        if self._move is not None and not self._move.done:
            self._move.cancel()
            with best_effort("the cancelled move", log, "it was cancelled: its error is no "
                             "longer the caller's"):
                self._move.wait(5.0)
        self._move = None

    def stop(self) -> None:
        """Hold where the arm is, now: goal, filters and counters from the present."""
        self.cancel()
        if self._torque_on:
            self.executor.hold()
        self._last_stream = None

    def hold(self) -> None:
        """Goal = present for every joint (never raises)."""
        self.executor.hold()

    def run(self, traj: Trajectory, *, cancel: threading.Event | None = None,
            each_tick: Callable[[float], None] | None = None,
            settle_timeout: float | None = None) -> MotionStats:
        """Follow a planned trajectory now (blocking; see Executor.run), never longer than
        its duration plus ``settle_timeout`` (s, default ``safety.settle_timeout``)."""
        return self.executor.run(traj, cancel=cancel, each_tick=each_tick,
                                 settle_timeout=settle_timeout)

    # ------------------------------------------------------------------ streaming
    def stream(self, q: ArrayLike, speed: float = 1.0, gripper: float | None = None) -> TickResult:
        """One control cycle toward joints ``q`` and, when given, the gripper toward
        ``gripper`` (see :meth:`armctl.arm.Arm.stream_goal`)."""
        self.require_torque()
        wanted = np.asarray(q, dtype=float).reshape(-1)
        if wanted.shape != (self.dof,) or not np.all(np.isfinite(wanted)):
            raise ArgumentError(f"stream_goal: expected {self.dof} finite joint values")
        scale = finite_number(speed, "stream_goal speed")
        axis = self.executor.gripper
        if gripper is not None:
            if axis is None:
                raise ArgumentError("stream_goal: this arm has no gripper in its config",
                                    key="gripper")
            grip = finite_number(gripper, "stream_goal gripper")
        now = self.clock.now()
        gap = None if self._last_stream is None else now - self._last_stream
        if gap is None or gap > self.cfg.safety.command_timeout:
            # A new stream starts at rest from the goal held (after any stop that is the
            # present read back; after a lost link, a fresh read).
            self.executor.sync(self.executor.goal)
        elif gap > 1.5 * self.dt:
            self.executor.rest()
        self._last_stream = now
        if gripper is not None and axis is not None:
            axis.track(grip)  # after a restart's sync (it ends gripper motions); clipped per cycle
        return self.executor.tick(wanted, scale=float(min(max(scale, 1e-3), 1.0)), brake=True)

    def end_stream(self) -> None:
        """The next stream cycle starts afresh from the present position."""
        self._last_stream = None


def _merge(a: MotionStats, b: MotionStats) -> MotionStats:
    return MotionStats(
        ticks=a.ticks + b.ticks, duration=a.duration + b.duration,
        max_following_error=max(a.max_following_error, b.max_following_error),
        clamps=a.clamps + b.clamps, cancelled=a.cancelled or b.cancelled,
        settled=b.settled, final_error=b.final_error, warnings=a.warnings + b.warnings,
        bound=a.bound + b.bound, final_errors=b.final_errors, held=b.held, reason=b.reason)
