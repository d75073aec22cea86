"""The Arm: one object that ties config, kinematics, calibration and bus together, safely.

    from armctl import Arm
    with Arm.open("so101", port="sim") as arm:      # the simulated SO-101, real time
        arm.move_to([0.20, 0.0, 0.12], pitch=1.2)    # metres, radians, base frame
        arm.move_relative(dxyz=(0, 0.05, 0), path="line")
        arm.home()

Units: SI everywhere (m, rad, s); poses are 4x4 numpy arrays in the world frame
(``chain.base`` maps the arm's base frame into it; targets default to the base frame).

Safety (see docs/arm.md): the handshake writes nothing until every servo answered with
the right model; torque comes on with goal = present; every goal goes through soft
limits, a rate limiter and a per-tick step limit; moves are planned within each joint's
velocity/acceleration limit (times ``speed``) and the tool speed; workspace box and table
plane are checked before moving; a joint that stops following, a servo fault, lost
communication or over-temperature stop the arm and raise naming the servo; on exit the
configured policy (hold / release / park_then_release) runs.

Plan fully, then act: every command first validates its input and plans its whole motion
(IK for every point, limits, workspace and table, speeds, durations) with reads only; a
refusal raises before the first write. The machinery (held goal, speeds, planning,
checks, torque state, execution) is the Arm's :class:`~armctl.motion.core.MotionCore`,
``arm.motion``; the Arm is a facade over it. ``arm.plan_*`` return the checked
:class:`~armctl.motion.plan.Plan` of a command without moving, ``arm.execute(plan)`` runs it.

Simulation: ``port="sim"`` builds the config's servos on a simulated bus and talks to it
through ``sim://`` like any port. ``sim_speed=10`` runs the simulator ten times faster
than real time; ``clock=armctl.SimClock()`` makes it stepped and deterministic (the
control loop advances it), which is what the tests use.
"""

from __future__ import annotations

import atexit
import contextlib
import logging
import threading
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal, TypedDict, cast, overload

import numpy as np

from armctl.config_types import ON_EXIT
from armctl.endings import SignalGuard
from armctl.errors import (
    ArgumentError,
    BusError,
    ConfigError,
    MotionRefusedError,
    SafetyError,
    best_effort,
)
from armctl.motion.core import DEFAULT_SPEED, MotionCore, is_raised
from armctl.motion.driver import ServoDriver
from armctl.motion.executor import Executor, MotionStats, TickResult
from armctl.motion.gripper_motion import ended_at
from armctl.motion.handle import MoveHandle
from armctl.motion.plan import Plan
from armctl.motion.portlock import PortLock
from armctl.motion.safety import Scene

if TYPE_CHECKING:  # pragma: no cover
    import os
    from types import TracebackType

    from numpy.typing import ArrayLike

    from armctl.armlike import ArmLike, PlanLike, RecordingSource, SequenceSource
    from armctl.clock import Clock
    from armctl.config_types import ArmConfig
    from armctl.kinematics.ik.tasks import IKTargetLike
    from armctl.kinematics.trajectory import PathTrajectory
    from armctl.motion.sim_factory import SimArm
    from armctl.motion.teach_ops import FollowStatus
    from armctl.remote.client import RemoteArm
    from armctl.servos.bus import ServoBus
    from armctl.servos.calibration_file import CalibrationFile
    from armctl.teach_files import Recording

log = logging.getLogger(__name__)

__all__ = ["DEFAULT_SPEED", "Arm", "ArmState"]


@dataclass
class ArmState:
    """A snapshot of the arm (SI): joints (rad/m), tool pose (4x4, world), last goal,
    per-joint temperature (degC), load (fraction), voltage (V), torque, errors."""

    time: float
    joints: np.ndarray
    pose: np.ndarray
    goal: np.ndarray | None
    torque: bool
    moving: bool
    temperatures: dict[str, float] = field(default_factory=dict)
    loads: dict[str, float] = field(default_factory=dict)
    voltages: dict[str, float] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    gripper: float | None = None


def _load(config: ArmConfig | str | os.PathLike[str]) -> ArmConfig:
    if hasattr(config, "joints") and hasattr(config, "chain"):
        return cast("ArmConfig", config)  # an ArmConfig, or one built alike by hand
    from armctl.config import load_config

    return load_config(config)


class OpenOptions(TypedDict, total=False):
    """The keywords of :meth:`Arm.open` after ``calibration``, each as there: what a caller
    that opens the arm for you (a jog session, the panel) passes on (tests/test_typing.py
    holds the two lists equal)."""

    sim_speed: float
    clock: Clock | None
    torque: bool
    on_exit: str | None
    baudrate: int | None
    sim_start: Sequence[float] | None
    retries: int | None
    sim_setup: Callable[[SimArm], None] | None
    trace: str | Path | None
    physics: bool


class Arm:
    """A connected arm. Make one with :meth:`Arm.open`; use it as a context manager."""

    # ------------------------------------------------------------------ opening, closing
    def __init__(self, cfg: ArmConfig, bus: ServoBus, driver: ServoDriver, clock: Clock, *,
                 port: str, sim: SimArm | None = None, lock: PortLock | None = None,
                 on_exit: str | None = None):
        self.cfg = cfg
        self.chain = cfg.chain
        self._bus = bus
        self._driver = driver
        self.clock = clock
        self.port = port
        self.sim = sim
        self._port_lock = lock
        if on_exit and on_exit not in ON_EXIT:  # the caller's argument
            raise ArgumentError(f"on_exit must be one of {ON_EXIT}, got {on_exit!r}",
                                key="on_exit")
        self.on_exit = on_exit or cfg.safety.on_exit
        if self.on_exit not in ON_EXIT:  # a config built by hand, past the file's checks
            raise ConfigError(f"on_exit must be one of {ON_EXIT}, got {self.on_exit!r}",
                              key="safety.on_exit")
        self.motion = MotionCore(cfg, driver, clock)  # the motion machinery's own surface
        m = self.motion
        self.names, self.types = m.names, m.types
        self.soft_lower, self.soft_upper = m.soft_lower, m.soft_upper
        self.v_max, self.a_max = m.v_max, m.a_max
        self.ik_chain = m.ik_chain
        self._executor = m.executor
        self._signals = SignalGuard()  # Ctrl-C, SIGTERM, SIGHUP unwind to the exit policy
        self._signals.install()
        self.warnings: list[str] = []
        ref = weakref.ref(self)
        self._atexit = lambda: (a := ref()) is not None and a.close()
        atexit.register(self._atexit)

    @classmethod
    def open(cls, config: ArmConfig | str | os.PathLike[str], port: str = "sim", *,
             calibration: CalibrationFile | str | os.PathLike[str] | None = None,
             sim_speed: float = 1.0, clock: Clock | None = None, torque: bool = True,
             on_exit: str | None = None, baudrate: int | None = None,
             sim_start: Sequence[float] | None = None, retries: int | None = None,
             sim_setup: Callable[[SimArm], None] | None = None,
             trace: str | Path | None = None, physics: bool = False) -> Arm:
        """Connect to an arm and make it ready to move (see module doc).

        ``config``: an ArmConfig, a path or a bundled name ("so101"). ``port``: "sim"
        (the simulator of this config), a device path or a pyserial URL (``sim://name``,
        ``replay://trace.jsonl``). ``calibration``: a calibration file for this arm.
        ``sim_speed``: real-time factor of the simulator; ``clock``: a clock for the
        simulator and the control loop (``SimClock()`` = stepped, deterministic).
        ``torque=False`` leaves torque as it is (a leader arm, recording by hand).
        ``on_exit`` overrides the config's exit policy. ``sim_start``: start joints of
        the simulated arm (default the ``home`` pose); ``sim_setup(sim_arm)`` is called
        before the first packet (tests use it to inject faults or tap the wire).
        ``trace``: record every exchange on the wire to this JSONL file (through a
        ``record://`` port), to turn a session on real hardware into a test fixture.
        ``physics=True`` (``port="sim"`` only): the simulated servos move a MuJoCo model of
        the arm (masses, gravity, table, contact; the ``[physics]`` extra); ``arm.sim.world``
        pushes links, places boxes, sets a payload.
        """
        from armctl.clock import RealTimeClock, WallClock, as_clock
        from armctl.servos import open_bus
        from armctl.servos.calibration import Calibration

        cfg = _load(config)
        cal = Calibration.from_config(cfg, calibration)
        sim = None
        if physics and port != "sim":
            raise ArgumentError(f"physics=True needs port='sim' (a real arm has its own), "
                                f"got port={port!r}")
        if port == "sim":
            from armctl.motion.sim_factory import build_sim_arm

            clock = as_clock(clock) if clock is not None else RealTimeClock(sim_speed)
            sim = build_sim_arm(cfg, cal, clock, start=sim_start, physics=physics)
            url = sim.url
        else:
            url = str(port)
            clock = as_clock(clock) if clock is not None else WallClock()
        lock = PortLock(url)
        if trace is not None:
            from urllib.parse import quote

            url = (f"record://{Path(trace)}?port={quote(url, safe='/:')}"
                   f"&protocol={cfg.bus.protocol}")
        bus = None
        try:
            if sim is not None and sim_setup is not None:
                sim_setup(sim)
            lock.acquire()
            bus = open_bus(cfg.bus.protocol, url, int(baudrate or cfg.bus.baudrate),
                           cal.servo_models(),
                           joints=cal.joint_names_by_id(),  # errors then name the joint
                           retries=int(cfg.safety.read_retries if retries is None else retries))
            driver = ServoDriver(bus, cfg, cal)
            present = driver.handshake()  # no write before this succeeded
            if sim is None:  # the simulator is built from the calibration itself
                cal.check_servos(bus)
            arm = cls(cfg, bus, driver, clock, port="sim" if sim else url, sim=sim, lock=lock,
                      on_exit=on_exit)
        except BaseException:
            if bus is not None:
                with best_effort("closing the bus of an arm that did not open", log,
                                 "the error that stopped the opening is raised"):
                    bus.close()
            lock.release()
            if sim is not None:
                sim.close()
            raise
        arm._executor.sync(present)
        if cfg.safety.max_tool_speed < 0.01:
            arm.warnings.append(
                f"safety.max_tool_speed is {cfg.safety.max_tool_speed * 1000:.2f} mm/s: every "
                "move will crawl (is the number in the file's length unit?)")
        outside = arm.motion.checks.outside_soft(present, tol=1e-6)
        if outside:
            arm.warnings.append(
                "started outside the soft limits: " + ", ".join(arm.names[i] for i in outside)
                + " (only motion back toward the range is allowed)")
        if torque:
            try:
                arm.motion.torque_on_hold()
            except BaseException:
                arm._shutdown()
                raise
        return arm

    @staticmethod
    def remote(endpoint: str | Sequence[str], *, arm: str | None = None,
               timeout: float = 2.0, zenoh_config: str | Path | None = None) -> RemoteArm:
        """The arm served as ``arm`` by ``armctl serve`` at Zenoh ``endpoint``
        (``"tcp/127.0.0.1:7447"``): an object with this class's API whose calls run on the
        server; a server gone raises LinkLostError within ``timeout`` s. Needs the
        ``[remote]`` extra; see :mod:`armctl.remote` and docs/remote.md."""
        from armctl.remote.client import connect

        return connect(endpoint, arm=arm, timeout=timeout, zenoh_config=zenoh_config)

    def __enter__(self) -> Arm:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self, policy: str | None = None) -> str:
        """Run the exit policy (default the configured one), then close the bus and the
        port lock. Safe to call twice. Returns what was done, in words."""
        if self.motion.closed:
            return "already closed"
        done = "nothing (torque was off)"
        try:
            done = self.run_exit_policy(policy=policy)
        finally:
            self._shutdown()
        return done

    def _shutdown(self) -> None:
        self.motion.close()
        atexit.unregister(self._atexit)  # never raises (a function not registered is a no-op)
        self._signals.remove()
        with best_effort("closing the bus", log, "the arm is closed either way (a lost port "
                         "cannot be closed twice)"):
            self._bus.close()
        if self._port_lock is not None:
            self._port_lock.release()
        if self.sim is not None:
            self.sim.close()

    def run_exit_policy(self, abort: threading.Event | None = None, *,
                        policy: str | None = None) -> str:
        """Run ``policy`` (default ``on_exit``) now, bounded by ``safety.park_timeout``;
        ``abort`` (or a second Ctrl-C while parking) holds at once. Returns what was done,
        in words. The bus stays open (see :mod:`armctl.motion.exit_policy`)."""
        from armctl.motion.exit_policy import run_exit_policy

        return run_exit_policy(self.motion, abort, policy=policy or self.on_exit)

    # ------------------------------------------------------------------ parts (read-only)
    @property
    def bus(self) -> ServoBus:
        """The servo bus this arm talks through (:class:`~armctl.servos.bus.ServoBus`, raw
        registers, ids): for diagnostics, register reads and settings. Not for motion: a goal
        written here bypasses the limits, the rate limiter and the collision checks, and the
        control loop overwrites it; move through the Arm. Read-only (the Arm owns it)."""
        return self._bus

    @property
    def driver(self) -> ServoDriver:
        """The joint-level view of the bus (:class:`~armctl.motion.driver.ServoDriver`: SI
        joint values to and from ticks, the calibration, joint names by servo id): for reading
        and converting. Motion goes through the Arm; read-only (the Arm owns it)."""
        return self._driver

    @property
    def executor(self) -> Executor:
        """The control loop (:class:`~armctl.motion.executor.Executor`: the goal held, the
        per-tick limits, the workspace, the scene): for looking at its state. Motion goes
        through the Arm (``move_*``, ``execute``, ``stream_goal``), which keeps the loop's
        lock and torque state right; read-only (the Arm owns it)."""
        return self._executor

    # ------------------------------------------------------------------ reading
    @property
    def dof(self) -> int:
        return len(self.names)

    @property
    def on_tick(self) -> Callable[[TickResult], None] | None:
        """Called after every control cycle with its TickResult (goal written, present
        read, clamps): to log or plot what the arm really did. Runs in the control loop:
        keep it short."""
        return self._executor.on_tick

    @on_tick.setter
    def on_tick(self, callback: Callable[[TickResult], None] | None) -> None:
        self._executor.on_tick = callback

    @property
    def scene(self) -> Scene:
        """The obstacles around this arm (base frame, m) and its own collision shapes:
        ``arm.scene.add_box("monitor", size=(0.4, 0.1, 0.3), center=(0.3, 0.0, 0.15))``.
        Every motion planned, and every tick, afterwards keeps clear of them."""
        return self._executor.scene

    @property
    def closed(self) -> bool:
        return self.motion.closed

    @property
    def simulated(self) -> bool:
        return self.sim is not None

    @property
    def moving(self) -> bool:
        return self.motion.moving

    def joints(self) -> np.ndarray:
        """Present joint values (rad, m for prismatic), chain order.

        While a background move runs this is the latest value the control loop read.
        """
        return self.motion.joints()

    def fk(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Tool pose (4x4, world frame) at joints ``q``."""
        return self.motion.fk(q)

    def pose(self) -> np.ndarray:
        """Present tool pose (4x4, m, world frame)."""
        return self.fk(self.joints())

    def state(self) -> ArmState:
        """Joints, pose, goal, temperatures, loads, voltages, torque and errors, now.

        Never raises for a faulted or silent servo: its decoded error flags (or "no
        answer") are in ``errors`` by joint name, which is what a status display needs.
        A few ms on a real bus (positions plus the bus's health reads).
        """
        with self.motion.lock:
            flags: dict[int | None, list[str]] = {}  # by servo id (None: the whole bus)
            if self.moving:
                q = self.joints()
            else:
                q, lenient = self._driver.read_q_lenient()
                flags.update(lenient.items())
            try:
                health = self._bus.health(list(self._driver.all_ids))
            except BusError as exc:  # the whole bus is gone
                health = {}
                flags.setdefault(exc.servo_id, [str(exc)])
            grip = None
            with contextlib.suppress(BusError):
                grip = self._driver.read_gripper()
        errors: dict[str, str] = {}
        for sid, h in health.items():
            problems = list(h.errors) if h.reachable else ["no answer"]
            if problems:
                errors[self._driver.name_of(sid)] = ", ".join(problems)
        for bad, f in flags.items():
            errors.setdefault(self._driver.name_of(bad), ", ".join(f))
        by_name = {self._driver.name_of(i): h for i, h in health.items() if h.reachable}
        return ArmState(
            time=self.clock.now(), joints=q, pose=self.fk(q), goal=self.motion.goal(),
            torque=self.motion.torque_on, moving=self.moving,
            temperatures={k: h.temperature_c for k, h in by_name.items()
                          if h.temperature_c is not None},
            loads={k: h.load for k, h in by_name.items() if h.load is not None},
            voltages={k: h.voltage_v for k, h in by_name.items() if h.voltage_v is not None},
            errors=errors, gripper=grip)

    # ------------------------------------------------------------------ planning (reads only)
    def plan_move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = None,
                         duration: float | None = None, *, profile: str = "minjerk") -> Plan:
        """The checked plan of :meth:`move_joints`, without moving (reads only)."""
        return self.motion.plan_move_joints(q, speed=speed, duration=duration, profile=profile)

    def plan_go(self, name: str, speed: float | None = None) -> Plan:
        """The checked plan of :meth:`go` (``home``, ``park``, ...), without moving."""
        return self.motion.plan_move_joints(self.motion.named_pose(name), speed=speed,
                                            what=f"pose {name!r}")

    def plan_move_to(self, position: Sequence[float], rpy: Sequence[float] | None = None, *,
                     pitch: float | None = None, axis: Sequence[float] | None = None,
                     frame: str = "base", path: str = "joint",
                     speed: float | None = None) -> Plan:
        """The checked plan of :meth:`move_to`, without moving (reads only)."""
        from armctl.motion.cartesian import pose_step, pose_target

        Tw, rotation, pitch, axis = pose_target(self.motion, position, rpy, pitch=pitch,
                                                axis=axis, frame=frame)
        step = pose_step(self.motion, Tw, rotation=rotation, pitch=pitch, axis=axis, path=path,
                         speed=speed)
        return self.motion.checks.checked(Plan.of_step(step))

    def plan_move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = None, *,
                         pitch: ArrayLike | None = None, frame: str = "base",
                         speed: float | None = None) -> Plan:
        """The checked plan of :meth:`move_spline`, without moving (reads only)."""
        from armctl.motion.cartesian import spline_step

        step = spline_step(self.motion, positions, rpys, pitch=pitch, frame=frame, speed=speed)
        return self.motion.checks.checked(Plan.of_step(step))

    def plan_move_relative(self, dxyz: Sequence[float] = (0.0, 0.0, 0.0),
                           drpy: Sequence[float] | None = None, *, frame: str = "base",
                           path: str = "line", speed: float | None = None) -> Plan:
        """The checked plan of :meth:`move_relative`, without moving (reads only)."""
        from armctl.motion.cartesian import pose_step, relative_target

        # Relative to where the tool really is (read back), so repeated small moves do not
        # accumulate the goals' tick rounding.
        T1, rotation, axis = relative_target(self.motion, self.pose(), dxyz, drpy, frame)
        step = pose_step(self.motion, T1, rotation=rotation, pitch=None, axis=axis, path=path,
                         speed=speed)
        return self.motion.checks.checked(Plan.of_step(step))

    def plan_sequence(self, sequence: SequenceSource, *, speed: float | None = None) -> Plan:
        """The checked plan of :meth:`run_sequence`: parsed, every keyframe solved and
        every move checked (a refusal names the keyframe), without moving."""
        from armctl.motion.teach_ops import plan_sequence

        return plan_sequence(self.motion, sequence, speed=speed)

    def plan_play(self, recording: RecordingSource, speed: float = 1.0, *, on_limit: str = "slow",
                  approach_speed: float = 0.25) -> Plan:
        """The checked plan of :meth:`play`, without moving."""
        from armctl.motion.teach_ops import plan_play

        return plan_play(self.motion, recording, speed=speed, on_limit=on_limit,
                         approach_speed=approach_speed)

    def plan_follow(self, leader: ArmLike, *, duration: float | None = None,
                    approach_speed: float = 0.25, mapping: str = "auto") -> Plan:
        """Check a :meth:`follow` session and plan its approach, without moving."""
        from armctl.motion.teach_ops import plan_follow

        return plan_follow(self.motion, leader, duration=duration,
                           approach_speed=approach_speed, mapping=mapping)[0]

    def plan_gripper(self, fraction: float | None = None, *, width: float | None = None,
                     speed: float | None = None) -> Plan:
        """The checked plan of :meth:`gripper`, without moving."""
        step = self.motion.gripper.step(fraction, width=width, speed=speed)
        return Plan([step], self.motion.start())

    @overload
    def execute(self, plan: PlanLike, wait: Literal[True] = ..., *,
                on_step: Callable[[str], None] | None = ...) -> MotionStats: ...

    @overload
    def execute(self, plan: PlanLike, wait: Literal[False], *,
                on_step: Callable[[str], None] | None = ...) -> MoveHandle[MotionStats]: ...

    @overload
    def execute(self, plan: PlanLike, wait: bool = ..., *,
                on_step: Callable[[str], None] | None = ...
                ) -> MotionStats | MoveHandle[MotionStats]: ...

    def execute(self, plan: PlanLike, wait: bool = True, *,
                on_step: Callable[[str], None] | None = None
                ) -> MotionStats | MoveHandle[MotionStats]:
        """Run a plan from ``plan_*`` (torque must be on). ``on_step(note)`` after each
        step. Blocks and returns MotionStats; ``wait=False`` returns a MoveHandle. A plan
        that is no :class:`~armctl.motion.plan.Plan` (a served arm's) is refused
        (ArgumentError, nothing written), as :meth:`RemoteArm.execute` refuses this one's."""
        if not isinstance(plan, Plan):
            raise ArgumentError(f"execute takes a plan made by this arm's plan_*, got "
                                f"{type(plan).__name__}", key="plan")
        return self.motion.execute(plan, wait, on_step=on_step)

    def snap_to_ticks(self, q: np.ndarray, Tw: np.ndarray, *, rotation: bool = False
                      ) -> np.ndarray:
        """The joints on the servos' tick grid next to ``q`` whose tool pose is closest
        to world pose ``Tw`` (see :func:`armctl.motion.cartesian.snap_to_ticks`)."""
        from armctl.motion.cartesian import snap_to_ticks

        return snap_to_ticks(self.motion, q, Tw, rotation=rotation)

    def plan_line(self, Tw: np.ndarray, *, rotation: bool = True, pitch: float | None = None,
                  axis: Sequence[float] | None = None, speed: float | None = None
                  ) -> PathTrajectory:
        """Plan a straight tool line from the held goal to world pose ``Tw``: every point
        solved within the soft limits with no jump and in the workspace, or a refusal
        naming the first bad point (see :func:`armctl.motion.cartesian.plan_line`)."""
        from armctl.motion.cartesian import plan_line

        traj = plan_line(self.motion, Tw, rotation=rotation, pitch=pitch, axis=axis, speed=speed)
        self.motion.checks.trajectory(traj, "tool line")
        return traj

    def pose_at_goal(self) -> np.ndarray:
        """Tool pose (world) of the goal now held: where the arm is commanded to be."""
        return self.fk(self.motion.start())

    def solve(self, target: IKTargetLike, seed: np.ndarray | None = None) -> np.ndarray:
        """IK within the soft limits, seeded at the held goal; UnreachableError if none."""
        return self.motion.solve(target, seed=seed)

    # ------------------------------------------------------------------ joint moves
    @overload
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = ...,
                    duration: float | None = ..., wait: Literal[True] = ..., *,
                    profile: str = ...) -> MotionStats: ...

    @overload
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = ...,
                    duration: float | None = ..., *, wait: Literal[False],
                    profile: str = ...) -> MoveHandle[MotionStats]: ...

    @overload
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = ...,
                    duration: float | None = ..., wait: bool = ..., *,
                    profile: str = ...) -> MotionStats | MoveHandle[MotionStats]: ...

    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = None,
                    duration: float | None = None, wait: bool = True, *,
                    profile: str = "minjerk") -> MotionStats | MoveHandle[MotionStats]:
        """Move to joints ``q`` (rad/m) along a straight joint-space line, all joints
        arriving together, at ``speed`` (fraction of the limits, default 0.5) or taking
        ``duration`` s (lengthened if that would break a limit). Refuses targets outside
        the soft limits (JointLimitError), paths leaving the workspace (SafetyError) and
        numbers that are not finite (ArgumentError), before anything is written.

        Blocks and returns MotionStats; ``wait=False`` returns a MoveHandle at once.
        """
        self.motion.require_torque()
        plan = self.plan_move_joints(q, speed=speed, duration=duration, profile=profile)
        return self.motion.execute(plan, wait)

    @overload
    def go(self, name: str, speed: float | None = ..., wait: Literal[True] = ...
           ) -> MotionStats: ...

    @overload
    def go(self, name: str, speed: float | None = ..., *, wait: Literal[False]
           ) -> MoveHandle[MotionStats]: ...

    @overload
    def go(self, name: str, speed: float | None = ..., wait: bool = ...
           ) -> MotionStats | MoveHandle[MotionStats]: ...

    def go(self, name: str, speed: float | None = None, wait: bool = True
           ) -> MotionStats | MoveHandle[MotionStats]:
        """Move to the named pose ``name`` of the config (``home``, ``park``, ...)."""
        return self._go(name, speed, wait)

    def _go(self, name: str, speed: float | None, wait: bool
            ) -> MotionStats | MoveHandle[MotionStats]:
        plan = self.plan_go(name, speed=speed)
        self.motion.require_torque()
        return self.motion.execute(plan, wait)

    @overload
    def home(self, speed: float | None = ..., wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def home(self, speed: float | None = ..., *, wait: Literal[False]
             ) -> MoveHandle[MotionStats]: ...

    @overload
    def home(self, speed: float | None = ..., wait: bool = ...
             ) -> MotionStats | MoveHandle[MotionStats]: ...

    def home(self, speed: float | None = None, wait: bool = True
             ) -> MotionStats | MoveHandle[MotionStats]:
        """Move to the config's ``home`` pose."""
        return self._go("home", speed, wait)

    @overload
    def park(self, speed: float | None = ..., wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def park(self, speed: float | None = ..., *, wait: Literal[False]
             ) -> MoveHandle[MotionStats]: ...

    @overload
    def park(self, speed: float | None = ..., wait: bool = ...
             ) -> MotionStats | MoveHandle[MotionStats]: ...

    def park(self, speed: float | None = None, wait: bool = True
             ) -> MotionStats | MoveHandle[MotionStats]:
        """Move to the config's ``park`` pose."""
        return self._go("park", speed, wait)

    # ------------------------------------------------------------------ Cartesian moves
    @overload
    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = ..., *,
                pitch: float | None = ..., axis: Sequence[float] | None = ...,
                frame: str = ..., path: str = ..., speed: float | None = ...,
                wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = ..., *,
                pitch: float | None = ..., axis: Sequence[float] | None = ...,
                frame: str = ..., path: str = ..., speed: float | None = ...,
                wait: Literal[False]) -> MoveHandle[MotionStats]: ...

    @overload
    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = ..., *,
                pitch: float | None = ..., axis: Sequence[float] | None = ...,
                frame: str = ..., path: str = ..., speed: float | None = ...,
                wait: bool = ...) -> MotionStats | MoveHandle[MotionStats]: ...

    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = None, *,
                pitch: float | None = None, axis: Sequence[float] | None = None,
                frame: str = "base", path: str = "joint", speed: float | None = None,
                wait: bool = True) -> MotionStats | MoveHandle[MotionStats]:
        """Move the tool to ``position`` (m) in ``frame`` ("base" | "world" | "tool").

        Orientation: ``rpy`` (rad, full pose), or ``pitch`` (approach pitch, rad: 0
        horizontal, pi/2 pointing down - what a 4/5-DOF arm can do), or ``axis`` (tool z
        direction), or none (position only; a 6+ DOF arm keeps its present tool
        orientation). ``path="joint"`` solves the end and moves
        in joint space; ``path="line"`` moves the tool on a straight line (orientation
        slerped) no faster than ``safety.max_tool_speed * speed``, and runs only if every
        point of it solves within the limits without a jump - otherwise it refuses
        before moving, saying where. Numbers that are not finite are refused at the door.
        """
        self.motion.require_torque()
        plan = self.plan_move_to(position, rpy, pitch=pitch, axis=axis, frame=frame, path=path,
                                 speed=speed)
        return self.motion.execute(plan, wait)

    @overload
    def move_relative(self, dxyz: Sequence[float] = ..., drpy: Sequence[float] | None = ...,
                      *, frame: str = ..., path: str = ..., speed: float | None = ...,
                      wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def move_relative(self, dxyz: Sequence[float] = ..., drpy: Sequence[float] | None = ...,
                      *, frame: str = ..., path: str = ..., speed: float | None = ...,
                      wait: Literal[False]) -> MoveHandle[MotionStats]: ...

    @overload
    def move_relative(self, dxyz: Sequence[float] = ..., drpy: Sequence[float] | None = ...,
                      *, frame: str = ..., path: str = ..., speed: float | None = ...,
                      wait: bool = ...) -> MotionStats | MoveHandle[MotionStats]: ...

    def move_relative(self, dxyz: Sequence[float] = (0.0, 0.0, 0.0),
                      drpy: Sequence[float] | None = None, *, frame: str = "base",
                      path: str = "line", speed: float | None = None,
                      wait: bool = True) -> MotionStats | MoveHandle[MotionStats]:
        """Move the tool by ``dxyz`` (m) and rotate by ``drpy`` (rad), in the base frame
        (axes of the base, about the tool point) or the tool frame; a straight line by
        default. On arms with fewer than 6 joints a rotation keeps what the arm can do
        (position plus approach pitch) and says so if it cannot."""
        self.motion.require_torque()
        plan = self.plan_move_relative(dxyz, drpy, frame=frame, path=path, speed=speed)
        return self.motion.execute(plan, wait)

    @overload
    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = ..., *,
                    pitch: ArrayLike | None = ..., frame: str = ...,
                    speed: float | None = ..., wait: Literal[True] = ...) -> MotionStats: ...

    @overload
    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = ..., *,
                    pitch: ArrayLike | None = ..., frame: str = ...,
                    speed: float | None = ..., wait: Literal[False]
                    ) -> MoveHandle[MotionStats]: ...

    @overload
    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = ..., *,
                    pitch: ArrayLike | None = ..., frame: str = ...,
                    speed: float | None = ..., wait: bool = ...
                    ) -> MotionStats | MoveHandle[MotionStats]: ...

    def move_spline(self, positions: ArrayLike, rpys: ArrayLike | None = None, *,
                    pitch: ArrayLike | None = None, frame: str = "base",
                    speed: float | None = None, wait: bool = True
                    ) -> MotionStats | MoveHandle[MotionStats]:
        """Move the tool on a smooth path from where it is through ``positions`` (K x 3, m,
        in ``frame``: "base" or "world"), without stopping at them: a C2 position spline,
        the orientation interpolated smoothly (SQUAD), timed under
        ``safety.max_tool_speed * speed`` and the joint limits. Orientation: ``rpys`` (K x 3,
        rad), or ``pitch`` (approach pitch, rad: one, or one per position), or neither
        (position only; a 6+ DOF arm keeps its tool orientation). Every point is solved
        before the arm moves; the first that cannot be reached (or would make a joint jump)
        refuses the whole path, naming it and the keyframes it lies between."""
        self.motion.require_torque()
        plan = self.plan_move_spline(positions, rpys, pitch=pitch, frame=frame, speed=speed)
        return self.motion.execute(plan, wait)

    # ------------------------------------------------------------------ gripper
    @overload
    def gripper(self, fraction: float | None = ..., *, width: float | None = ...,
                wait: Literal[True] = ..., speed: float | None = ...) -> float: ...

    @overload
    def gripper(self, fraction: float | None = ..., *, width: float | None = ...,
                wait: Literal[False], speed: float | None = ...) -> MoveHandle[float | None]: ...

    @overload
    def gripper(self, fraction: float | None = ..., *, width: float | None = ...,
                wait: bool = ..., speed: float | None = ...
                ) -> float | MoveHandle[float | None]: ...

    def gripper(self, fraction: float | None = None, *, width: float | None = None,
                wait: bool = True, speed: float | None = None
                ) -> float | MoveHandle[float | None]:
        """Open the gripper to ``fraction`` (0 closed .. 1 open), or to ``width`` (m) when
        the config gives the full-open width, never faster than the gripper's
        ``max_velocity`` times ``speed`` (default 1). The gripper is an axis of the
        control loop: a servo fault or lost link stops it like a joint, and closing on
        an object stops there (its goal never runs more than ``safety.following_error``
        ahead of the fingers). Returns the goal (SI); ``wait=False`` returns a MoveHandle
        at once (a new gripper command replaces one still running). The arm may move
        meanwhile."""
        if self.motion.closed or not self.motion.torque_on:
            raise MotionRefusedError("torque is off: call arm.torque(True) first")
        step = self.motion.gripper.step(fraction, width=width, speed=speed)
        moved = self.motion.gripper.move(step, wait)
        return moved if isinstance(moved, MoveHandle) else ended_at(moved)

    # ------------------------------------------------------------------ stop, torque
    def stop(self) -> None:
        """Hold where the arm is, now (goal = present for every joint; the next motion
        starts from there)."""
        self.motion.stop()

    def is_raised(self, q: np.ndarray | None = None) -> bool:
        """Whether torque off would let the arm fall: the tool more than 3 cm above the
        table, away from the ``park`` pose (see :func:`armctl.motion.core.is_raised`).

        Without ``q`` both the measured pose and the goal held are asked: an arm sagging
        under its own weight (a servo gives way by its gain) measures lower than the pose
        it holds up, and is raised if either is."""
        if q is not None:
            return is_raised(self.cfg, self.fk, q)
        goal = self.motion.goal()
        return (is_raised(self.cfg, self.fk, self.joints())
                or (goal is not None and is_raised(self.cfg, self.fk, goal)))

    def torque(self, on: bool, *, force: bool = False) -> None:
        """Torque on (goal = present first: nothing jumps) or off. Off while the arm is
        raised (see :meth:`is_raised`) needs ``force=True``: it would fall."""
        if on:
            self.motion.torque_on_hold()
            return
        self.motion.cancel()
        self._refuse_dropping("torque off", force=force)
        self.motion.torque_off()

    def _refuse_dropping(self, what: str, *, force: bool) -> None:
        """SafetyError when ``what`` switches torque off under a raised arm (see
        :meth:`is_raised`) without ``force``: the arm would fall. Nothing is written."""
        if self.motion.torque_on and not force and self.is_raised():
            raise SafetyError(f"{what} refused: the arm is raised and would fall. Park it "
                              "first (arm.park()), or support it and pass force=True")

    def recover(self) -> dict[int, str]:
        """Clear latched servo faults after a ServoFaultError: reboot (Protocol 2.0) or
        torque-cycle (1.0, Feetech) each faulted servo, then goal = present and torque on
        as before, so nothing jumps. Returns ``{servo id: what was done}``; raises
        ServoFaultError if a servo stays faulted."""
        self.motion.cancel()
        with self.motion.lock:
            report = self._bus.recover(list(self._driver.all_ids))
        if self.motion.torque_on:
            self.motion.torque_on_hold()
        return report

    @property
    def torque_enabled(self) -> bool:
        """Whether this Arm has switched torque on (the state it commands, not a read)."""
        return self.motion.torque_on

    def read_gripper(self) -> float | None:
        """The gripper's present position, read now (SI: its joint unit, rad or m); None
        when the config has no gripper. Raises a BusError when it does not answer."""
        with self.motion.lock:
            return self._driver.read_gripper()

    # ------------------------------------------------------------------ streaming (jog)
    def stream_goal(self, q: Sequence[float] | np.ndarray, *, speed: float = 1.0,
                    gripper: float | None = None) -> TickResult:
        """One control cycle toward joints ``q``: soft limits (clamped, reported), rate
        limit (``speed`` x velocity/acceleration limits, braking to stop at ``q``), step
        limit, workspace; writes the goal, reads the present. Call once per tick (at
        ``safety.control_rate_hz``); after ``safety.command_timeout`` without a call the
        next one restarts from rest at the goal held (after a stop: the present).

        ``gripper`` (SI: the gripper joint's unit, rad or m): the gripper heads there in the
        same cycle, through the same loop as a planned gripper move (its limits, its
        ``max_velocity``, never ahead of the fingers by more than its following error).

        Returns a TickResult: ``goal`` written, ``present`` read, ``clamps`` applied,
        ``refused`` (why the workspace stopped it, if it did), ``gripper`` (its present,
        once the stream moves it). Raises like a move on faults.
        """
        return self.motion.stream(q, speed=speed, gripper=gripper)

    # ------------------------------------------------------------------ teach, follow, run
    def record(self, path: str | Path, *, rate_hz: float = 50.0, duration: float | None = None,
               stop: threading.Event | None = None,
               on_sample: Callable[[int, float, np.ndarray], None] | None = None,
               force: bool = False) -> Recording:
        """Record hand-guided motion to ``path`` (JSONL): torque off, sample joints and the
        tool pose at ``rate_hz``, each sample written and flushed at once. Ends after
        ``duration`` s, when ``stop`` is set, or on Ctrl-C (the file stays complete).
        The file is created first: a path that cannot be written is refused before
        torque changes. Torque stays off afterwards. Returns the loaded Recording.

        As :meth:`torque` off: with torque on and the arm raised (see :meth:`is_raised`)
        it is refused (SafetyError, nothing written) unless ``force=True``, given when a
        hand holds the arm; an arm opened with ``torque=False`` or parked needs nothing."""
        from armctl.motion.teach_ops import record

        return record(self.motion, path, rate_hz=rate_hz, duration=duration, stop=stop,
                      on_sample=on_sample, may_drop=lambda: self._refuse_dropping(
                          "record (it turns torque off)", force=force))

    def play(self, recording: RecordingSource, speed: float = 1.0, *, on_limit: str = "slow",
             approach_speed: float = 0.25) -> MotionStats:
        """Replay a recording (path or Recording): move slowly to its start, then follow it
        with its timing (``speed`` x).

        The samples are fitted first (a smoothing spline over the recorded time base:
        timestamp jitter, encoder-tick noise and lost samples do not count as motion), at
        rest at both ends. A fitted motion that would exceed a velocity or acceleration
        limit is slowed by one factor just enough (``on_limit="slow"``, reported in
        ``stats.warnings``) or refused (``"refuse"``). A discontinuity (a jump no hand
        makes, named by time and joint) and a path outside the soft limits are always
        refused, before anything moves."""
        from armctl.motion.teach_ops import play

        return play(self.motion, recording, speed=speed, on_limit=on_limit,
                    approach_speed=approach_speed)

    def follow(self, leader: ArmLike, *, duration: float | None = None,
               stop: threading.Event | None = None, approach_speed: float = 0.25,
               on_status: Callable[[FollowStatus], None] | None = None,
               mapping: str = "auto") -> FollowStatus:
        """Mirror a hand-moved ``leader`` arm (opened with ``torque=False``) live: a slow
        approach to its pose first, then one goal per control tick within this arm's
        limits. ``mapping``: "joints" (joint to joint), "pose" (leader fk -> this arm's
        IK) or "auto" (joints for two arms of one design). Ends after ``duration`` s,
        when ``stop`` is set or on Ctrl-C; returns a FollowStatus (rate, lag)."""
        from armctl.motion.teach_ops import follow

        return follow(self.motion, leader, duration=duration, stop=stop,
                      approach_speed=approach_speed, on_status=on_status, mapping=mapping)

    def run_sequence(self, sequence: SequenceSource, *, speed: float | None = None,
                     on_step: Callable[[str], None] | None = None) -> list[str]:
        """Run a keyframe sequence (path or KeyframeSequence); returns one line per step.
        Every keyframe is solved and every move checked before the arm moves."""
        from armctl.motion.teach_ops import run_sequence

        return run_sequence(self.motion, sequence, speed=speed, on_step=on_step)

    def __repr__(self) -> str:
        return (f"<Arm {self.cfg.name} on {self.port}{' (SIMULATED)' if self.sim else ''}, "
                f"torque {'on' if self.motion.torque_on else 'off'}>")
