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

Simulation: ``port="sim"`` builds the config's servos on a simulated bus and talks to it
through ``sim://`` like any port. ``sim_speed=10`` runs the simulator ten times faster
than real time; ``clock=armctl.sim.SimClock()`` makes it stepped and deterministic (the
control loop advances it), which is what the tests use.
"""

from __future__ import annotations

import atexit
import contextlib
import math
import threading
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from armctl.errors import (
    ArmctlError,
    BusError,
    ConfigError,
    JointLimitError,
    MotionRefusedError,
    SafetyError,
    UnreachableError,
)
from armctl.kinematics.trajectory import (
    plan_joint_move,
)
from armctl.motion.driver import ServoDriver
from armctl.motion.executor import Executor, MotionStats, TickResult, WallClock
from armctl.motion.exit_policy import POLICIES, SigtermGuard
from armctl.motion.handle import MoveHandle
from armctl.motion.portlock import PortLock

DEFAULT_SPEED = 0.5  # fraction of the configured joint limits when a move gives none
_RAISED_MARGIN = 0.03  # m above the park pose's tool height that counts as "raised"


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


def _load(config: Any) -> Any:
    if hasattr(config, "joints") and hasattr(config, "chain"):
        return config
    from armctl.config import load_config

    return load_config(config)


class Arm:
    """A connected arm. Make one with :meth:`Arm.open`; use it as a context manager."""

    # ------------------------------------------------------------------ opening, closing
    def __init__(self, cfg: Any, bus: Any, driver: ServoDriver, clock: Any, *, port: str,
                 sim: Any = None, lock: PortLock | None = None, on_exit: str | None = None):
        self.cfg = cfg
        self.chain = cfg.chain
        self.bus = bus
        self.driver = driver
        self.clock = clock
        self.port = port
        self.sim = sim
        self._port_lock = lock
        self.on_exit = on_exit or cfg.safety.on_exit
        if self.on_exit not in POLICIES:
            raise ConfigError(f"on_exit must be one of {POLICIES}, got {self.on_exit!r}",
                              key="safety.on_exit")
        self.names = tuple(j.name for j in cfg.joints)
        self.types = tuple(j.type for j in cfg.joints)
        self.soft_lower = np.array([j.soft_limits[0] for j in cfg.joints], dtype=float)
        self.soft_upper = np.array([j.soft_limits[1] for j in cfg.joints], dtype=float)
        self.v_max = np.array([j.max_velocity for j in cfg.joints], dtype=float)
        self.a_max = np.array([j.max_acceleration for j in cfg.joints], dtype=float)
        # IK searches inside the soft limits only, so no solution ever needs clamping.
        self.ik_chain = self.chain.with_limits(np.stack([self.soft_lower, self.soft_upper], 1))
        self._lock = threading.RLock()
        self.executor = Executor(driver, cfg, clock, fk=self._base_pose_of, lock=self._lock)
        self._torque_on = False
        self._move: MoveHandle | None = None
        self._gripper_move: MoveHandle | None = None
        self._closed = False
        self._last_stream: float | None = None
        self._sigterm = SigtermGuard()
        self._sigterm.install()
        self.warnings: list[str] = []
        ref = weakref.ref(self)
        self._atexit = lambda: (a := ref()) is not None and a.close()
        atexit.register(self._atexit)

    @classmethod
    def open(cls, config: Any, port: str = "sim", *, calibration: Any = None,
             sim_speed: float = 1.0, clock: Any = None, torque: bool = True,
             on_exit: str | None = None, baudrate: int | None = None,
             sim_start: Sequence[float] | None = None, retries: int | None = None,
             sim_setup: Callable[[Any], None] | None = None,
             trace: str | Path | None = None) -> Arm:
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
        """
        from armctl.servos import open_bus
        from armctl.servos.calibration import Calibration

        cfg = _load(config)
        cal = Calibration.from_config(cfg, calibration)
        sim = None
        if port == "sim":
            from armctl.motion.sim_factory import build_sim_arm
            from armctl.sim.clock import RealTimeClock

            clock = clock if clock is not None else RealTimeClock(sim_speed)
            sim = build_sim_arm(cfg, cal, clock, start=sim_start)
            url = sim.url
        else:
            url = str(port)
            clock = clock if clock is not None else WallClock()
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
            kwargs: dict[str, Any] = {
                "baudrate": int(baudrate or cfg.bus.baudrate), "servos": cal.servo_models(),
                "joints": cal.joint_names_by_id(),  # errors then name the joint
                "retries": int(cfg.safety.read_retries if retries is None else retries)}
            bus = open_bus(cfg.bus.protocol, url, **kwargs)
            driver = ServoDriver(bus, cfg, cal)
            present = driver.handshake()  # no write before this succeeded
            arm = cls(cfg, bus, driver, clock, port="sim" if sim else url, sim=sim, lock=lock,
                      on_exit=on_exit)
        except BaseException:
            if bus is not None:
                with contextlib.suppress(Exception):
                    bus.close()
            lock.release()
            if sim is not None:
                sim.close()
            raise
        arm.executor.sync(present)
        if cfg.safety.max_tool_speed < 0.01:
            arm.warnings.append(
                f"safety.max_tool_speed is {cfg.safety.max_tool_speed * 1000:.2f} mm/s: every "
                "move will crawl (is the number in the file's length unit?)")
        outside = arm.executor.soft.violations(present, tol=1e-6)
        if outside:
            arm.warnings.append(
                "started outside the soft limits: " + ", ".join(arm.names[i] for i in outside)
                + " (only motion back toward the range is allowed)")
        if torque:
            try:
                arm._torque_on_hold()
            except BaseException:
                arm._shutdown(run_policy=False)
                raise
        return arm

    def _torque_on_hold(self) -> None:
        """Goal = present first, then torque on: nothing jumps."""
        with self._lock:
            q = self.driver.hold()
            self.driver.hold_gripper()
            self.driver.torque(True)
            self._torque_on = True
            self.executor.sync(q)

    def __enter__(self) -> Arm:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        self.close()

    def close(self, policy: str | None = None) -> str:
        """Run the exit policy (default the configured one), then close the bus and the
        port lock. Safe to call twice. Returns what was done, in words."""
        if self._closed:
            return "already closed"
        done = "nothing (torque was off)"
        try:
            done = self.run_exit_policy(policy=policy)
        finally:
            self._shutdown(run_policy=False)
        return done

    def _shutdown(self, *, run_policy: bool) -> None:
        self._closed = True
        with contextlib.suppress(Exception):
            atexit.unregister(self._atexit)
        self._sigterm.remove()
        with contextlib.suppress(Exception):
            self.bus.close()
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

        return run_exit_policy(self, abort, policy=policy)

    # ------------------------------------------------------------------ reading
    @property
    def dof(self) -> int:
        return len(self.names)

    @property
    def on_tick(self) -> Callable[[TickResult], None] | None:
        """Called after every control cycle with its TickResult (goal written, present
        read, clamps): to log or plot what the arm really did. Runs in the control loop:
        keep it short."""
        return self.executor.on_tick

    @on_tick.setter
    def on_tick(self, callback: Callable[[TickResult], None] | None) -> None:
        self.executor.on_tick = callback

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def simulated(self) -> bool:
        return self.sim is not None

    @property
    def moving(self) -> bool:
        return self._move is not None and not self._move.done

    def joints(self) -> np.ndarray:
        """Present joint values (rad, m for prismatic), chain order.

        While a background move runs this is the latest value the control loop read.
        """
        if self.moving and self.executor.present is not None:
            return self.executor.present.copy()
        with self._lock:
            q = self.driver.read_q()
        return q

    def fk(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Tool pose (4x4, world frame) at joints ``q``."""
        return self.chain.fk(np.asarray(q, dtype=float))

    def pose(self) -> np.ndarray:
        """Present tool pose (4x4, m, world frame)."""
        return self.fk(self.joints())

    def _base_pose_of(self, q: np.ndarray) -> np.ndarray:
        """Tool pose in the arm's base frame (where the workspace box is given)."""
        return np.linalg.solve(self.chain.base, self.chain.fk(q))

    def state(self) -> ArmState:
        """Joints, pose, goal, temperatures, loads, voltages, torque and errors, now.

        Never raises for a faulted or silent servo: its decoded error flags (or "no
        answer") are in ``errors`` by joint name, which is what a status display needs.
        A few ms on a real bus (positions plus the bus's health reads).
        """
        with self._lock:
            if self.moving:
                q, flags = self.joints(), {}
            else:
                q, flags = self.driver.read_q_lenient()
            try:
                health = self.bus.health(list(self.driver.all_ids))
            except BusError as exc:  # the whole bus is gone
                health = {}
                flags.setdefault(exc.servo_id, [str(exc)])
            grip = None
            with contextlib.suppress(BusError):
                grip = self.driver.read_gripper()
        errors: dict[str, str] = {}
        for sid, h in health.items():
            problems = list(h.errors) if h.reachable else ["no answer"]
            if problems:
                errors[self.driver.name_of(sid)] = ", ".join(problems)
        for sid, f in flags.items():
            errors.setdefault(self.driver.name_of(sid), ", ".join(f))
        by_name = {self.driver.name_of(i): h for i, h in health.items() if h.reachable}
        return ArmState(
            time=self.clock.now(), joints=q, pose=self.fk(q),
            goal=None if self.executor.goal is None else self.executor.goal.copy(),
            torque=self._torque_on, moving=self.moving,
            temperatures={k: h.temperature_c for k, h in by_name.items()
                          if h.temperature_c is not None},
            loads={k: h.load for k, h in by_name.items() if h.load is not None},
            voltages={k: h.voltage_v for k, h in by_name.items() if h.voltage_v is not None},
            errors=errors, gripper=grip)

    # ------------------------------------------------------------------ checks and planning
    def _speed(self, speed: float | None) -> float:
        s = DEFAULT_SPEED if speed is None else float(speed)
        if not 0.0 < s <= 1.0 or not math.isfinite(s):
            raise ConfigError(f"speed is a fraction of the configured limits in (0, 1], got "
                              f"{speed}", key="speed")
        return s

    def _check_target(self, q: np.ndarray, what: str) -> np.ndarray:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (self.dof,):
            raise ConfigError(f"{what}: expected {self.dof} joint values ({', '.join(self.names)}),"
                              f" got {q.size}")
        if not np.all(np.isfinite(q)):
            raise ConfigError(f"{what}: joint values must be finite numbers, got {q.tolist()}")
        self.executor.soft.check(q, what)
        return q

    def _start(self) -> np.ndarray:
        """Where the next move starts: the goal now held (else the present position),
        inside the soft limits (a joint started outside them is brought back first)."""
        q = self.executor.goal.copy() if self.executor.goal is not None else self.executor.sync()
        return np.clip(q, self.soft_lower, self.soft_upper)

    def _plan_joints(self, q: np.ndarray, *, speed: float | None = None,
                     duration: float | None = None, profile: str = "minjerk") -> Any:
        s = self._speed(speed)
        start = self._start()
        traj = plan_joint_move(start, q, self.v_max * s, self.a_max * s, duration=duration,
                               profile=profile)
        # The tool speed limit holds for joint moves too: slow the whole move down until
        # the fastest point of the tool (sampled) is within it.
        cap = self.cfg.safety.max_tool_speed * s
        for _ in range(4):
            ratio = self._tool_speed(traj) / cap
            if ratio <= 1.0:
                break
            traj = plan_joint_move(start, q, self.v_max * s, self.a_max * s,
                                   duration=traj.duration * ratio * 1.02, profile=profile)
        return traj

    def _tool_speed(self, traj: Any, n: int = 100) -> float:
        """Largest tool speed (m/s) along a joint trajectory, from ``n`` samples."""
        if traj.duration <= 0:
            return 0.0
        ts = np.linspace(0.0, traj.duration, n + 1)
        p = np.array([self.fk(q)[:3, 3] for q in traj.sample(ts)])
        return float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) / (ts[1] - ts[0]))

    def _check_workspace(self, qs: np.ndarray, what: str) -> None:
        ws = self.executor.workspace
        if not ws.active:
            return
        pts = np.array([self._base_pose_of(q)[:3, 3] for q in qs])
        ws.check_points(pts, what)

    def _require_torque(self) -> None:
        if self._closed:
            raise ArmctlError("this arm is closed")
        if not self._torque_on:
            raise MotionRefusedError("torque is off: call arm.torque(True) first (the goal is "
                                     "set to the present position, so nothing jumps)")
        if self.moving:
            raise MotionRefusedError("a move is still running: wait() for it or cancel() it "
                                     "first (or call arm.stop())")

    def _execute(self, traj: Any, wait: bool) -> MotionStats | MoveHandle:
        if wait:
            return self.executor.run(traj)
        self._move = MoveHandle(lambda cancel: self.executor.run(traj, cancel=cancel))
        return self._move

    # ------------------------------------------------------------------ joint moves
    def move_joints(self, q: Sequence[float] | np.ndarray, speed: float | None = None,
                    duration: float | None = None, wait: bool = True, *,
                    profile: str = "minjerk") -> MotionStats | MoveHandle:
        """Move to joints ``q`` (rad/m) along a straight joint-space line, all joints
        arriving together, at ``speed`` (fraction of the limits, default 0.5) or taking
        ``duration`` s (lengthened if that would break a limit). Refuses targets outside
        the soft limits (JointLimitError) and paths leaving the workspace (SafetyError).

        Blocks and returns MotionStats; ``wait=False`` returns a MoveHandle at once.
        """
        self._require_torque()
        q = self._check_target(q, "move_joints target")
        traj = self._plan_joints(q, speed=speed, duration=duration, profile=profile)
        n = max(2, min(200, int(traj.duration * 50) + 2))
        self._check_workspace(traj.sample(np.linspace(0, traj.duration, n)), "joint move")
        return self._execute(traj, wait)

    def go(self, name: str, speed: float | None = None, wait: bool = True
           ) -> MotionStats | MoveHandle:
        """Move to the named pose ``name`` of the config (``home``, ``park``, ...)."""
        poses = self.cfg.poses or {}
        if name not in poses:
            raise ConfigError(f"no pose named {name!r} in the config (has: "
                              f"{', '.join(sorted(poses)) or 'none'})", key=f"poses.{name}")
        return self.move_joints(poses[name], speed=speed, wait=wait)

    def home(self, speed: float | None = None, wait: bool = True) -> MotionStats | MoveHandle:
        """Move to the config's ``home`` pose."""
        return self.go("home", speed=speed, wait=wait)

    def park(self, speed: float | None = None, wait: bool = True) -> MotionStats | MoveHandle:
        """Move to the config's ``park`` pose."""
        return self.go("park", speed=speed, wait=wait)

    # ------------------------------------------------------------------ Cartesian moves
    def _to_world(self, T: np.ndarray, frame: str) -> np.ndarray:
        if frame == "world":
            return T
        if frame == "base":
            return self.chain.base @ T
        if frame == "tool":
            return self.pose_at_goal() @ T
        raise ConfigError(f"frame must be 'base', 'world' or 'tool', got {frame!r}", key="frame")

    def pose_at_goal(self) -> np.ndarray:
        """Tool pose (world) of the goal now held: where the arm is commanded to be."""
        return self.fk(self._start())

    def _ik_target(self, T: np.ndarray, *, rotation: bool, pitch: float | None,
                   axis: Any) -> Any:
        from armctl.kinematics.ik import IKTarget

        p = T[:3, 3].copy()
        if rotation:
            return T.copy()
        if pitch is not None:
            return IKTarget(position=p, pitch=float(pitch))
        if axis is not None:
            return IKTarget(position=p, axis=np.asarray(T[:3, :3] @ [0, 0, 1.0]))
        return p

    def solve(self, target: Any, seed: np.ndarray | None = None) -> np.ndarray:
        """IK within the soft limits, seeded at the held goal; UnreachableError if none."""
        from armctl import solve_ik

        seed = self._start() if seed is None else seed
        res = solve_ik(self.ik_chain, target, seed=seed)
        if not res.success:
            raise UnreachableError(
                f"target unreachable within the soft limits: {res.message} (closest: "
                f"{res.position_error * 1000:.1f} mm, {math.degrees(res.orientation_error):.1f}"
                " deg away)", result=res)
        return np.asarray(res.q, dtype=float)

    def move_to(self, position: Sequence[float], rpy: Sequence[float] | None = None, *,
                pitch: float | None = None, axis: Sequence[float] | None = None,
                frame: str = "base", path: str = "joint", speed: float | None = None,
                wait: bool = True) -> MotionStats | MoveHandle:
        """Move the tool to ``position`` (m) in ``frame`` ("base" | "world" | "tool").

        Orientation: ``rpy`` (rad, full pose), or ``pitch`` (approach pitch, rad: 0
        horizontal, pi/2 pointing down - what a 4/5-DOF arm can do), or ``axis`` (tool z
        direction), or none (position only; a 6+ DOF arm keeps its present tool
        orientation). ``path="joint"`` solves the end and moves
        in joint space; ``path="line"`` moves the tool on a straight line (orientation
        slerped) no faster than ``safety.max_tool_speed * speed``, and runs only if every
        point of it solves within the limits without a jump - otherwise it refuses
        before moving, saying where.
        """
        self._require_torque()
        from armctl.kinematics.spatial import rpy_to_matrix

        T = np.eye(4)
        T[:3, 3] = np.asarray(position, dtype=float).reshape(3)
        if rpy is not None:
            T[:3, :3] = rpy_to_matrix(*np.asarray(rpy, dtype=float).reshape(3))
        elif axis is not None:
            z = np.asarray(axis, dtype=float).reshape(3)
            z = z / np.linalg.norm(z)
            x = np.cross([0, 1.0, 0], z) if abs(z[1]) < 0.9 else np.cross(z, [1.0, 0, 0])
            x /= np.linalg.norm(x)
            T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        # Position only on a 6+ DOF arm: keep the tool orientation the arm has now (a
        # redundant arm would otherwise drift in orientation along the way).
        keep = rpy is None and pitch is None and axis is None and self.dof >= 6
        if frame == "tool" and rpy is None and axis is None:
            T[:3, :3] = np.eye(3)  # relative to the tool: its own orientation
        Tw = self._to_world(T, frame)
        if keep and frame != "tool":
            Tw[:3, :3] = self.pose_at_goal()[:3, :3]
        return self._move_pose(Tw, rotation=rpy is not None or keep, pitch=pitch, axis=axis,
                               path=path, speed=speed, wait=wait)

    def move_relative(self, dxyz: Sequence[float] = (0.0, 0.0, 0.0),
                      drpy: Sequence[float] | None = None, *, frame: str = "base",
                      path: str = "line", speed: float | None = None,
                      wait: bool = True) -> MotionStats | MoveHandle:
        """Move the tool by ``dxyz`` (m) and rotate by ``drpy`` (rad), in the base frame
        (axes of the base, about the tool point) or the tool frame; a straight line by
        default. On arms with fewer than 6 joints a rotation keeps what the arm can do
        (position plus approach pitch) and says so if it cannot."""
        self._require_torque()
        from armctl.kinematics.spatial import rpy_to_matrix

        # Relative to where the tool really is (read back), so repeated small moves do not
        # accumulate the goals' tick rounding.
        T0 = self.pose()
        d = np.asarray(dxyz, dtype=float).reshape(3)
        R = rpy_to_matrix(*np.asarray(drpy, dtype=float).reshape(3)) if drpy is not None \
            else np.eye(3)
        T1 = T0.copy()
        if frame == "tool":
            T1[:3, 3] = T0[:3, 3] + T0[:3, :3] @ d
            T1[:3, :3] = T0[:3, :3] @ R
        elif frame in ("base", "world"):
            Rb = self.chain.base[:3, :3] if frame == "base" else np.eye(3)
            T1[:3, 3] = T0[:3, 3] + Rb @ d
            T1[:3, :3] = Rb @ R @ Rb.T @ T0[:3, :3]
        else:
            raise ConfigError(f"frame must be 'base', 'world' or 'tool', got {frame!r}",
                              key="frame")
        full = self.dof >= 6
        return self._move_pose(T1, rotation=full, pitch=None, axis=None if full else
                               (T1[:3, :3] @ [0, 0, 1.0] if drpy is not None else None),
                               path=path, speed=speed, wait=wait)

    def _move_pose(self, Tw: np.ndarray, *, rotation: bool, pitch: float | None, axis: Any,
                   path: str, speed: float | None, wait: bool) -> MotionStats | MoveHandle:
        s = self._speed(speed)
        if path == "joint":
            q = self.solve(self._ik_target(Tw, rotation=rotation, pitch=pitch, axis=axis))
            q = self.snap_to_ticks(q, Tw, rotation=rotation)
            return self.move_joints(q, speed=s, wait=wait)
        if path != "line":
            raise ConfigError(f"path must be 'joint' or 'line', got {path!r}", key="path")
        traj = self.plan_line(Tw, rotation=rotation, pitch=pitch, axis=axis, speed=s)
        return self._execute(traj, wait)

    def snap_to_ticks(self, q: np.ndarray, Tw: np.ndarray, *, rotation: bool = False
                      ) -> np.ndarray:
        """The joints on the servos' tick grid next to ``q`` whose tool pose is closest
        to world pose ``Tw`` (see :func:`armctl.motion.cartesian.snap_to_ticks`)."""
        from armctl.motion.cartesian import snap_to_ticks

        return snap_to_ticks(self, q, Tw, rotation=rotation)

    def plan_line(self, Tw: np.ndarray, *, rotation: bool = True, pitch: float | None = None,
                  axis: Any = None, speed: float | None = None) -> Any:
        """Plan a straight tool line from the held goal to world pose ``Tw``: every point
        solved within the soft limits with no jump and in the workspace, or a refusal
        naming the first bad point (see :func:`armctl.motion.cartesian.plan_line`)."""
        from armctl.motion.cartesian import plan_line

        return plan_line(self, Tw, rotation=rotation, pitch=pitch, axis=axis, speed=speed)

    # ------------------------------------------------------------------ gripper
    def _gripper_q(self, fraction: float | None, width: float | None) -> float:
        g = self.cfg.gripper
        if g is None or self.driver.gripper_entry is None:
            raise ConfigError("this arm has no gripper in its config", key="gripper")
        if width is not None:
            if not g.width:
                raise ConfigError("the config gives no gripper width: use a fraction 0..1",
                                  key="gripper.width")
            if not 0.0 <= width <= g.width + 1e-9:
                raise JointLimitError(f"gripper width {width * 1000:.1f} mm outside 0.."
                                      f"{g.width * 1000:.1f} mm", joint=g.name, value=width)
            fraction = width / g.width
        if fraction is None or not 0.0 <= float(fraction) <= 1.0:
            raise JointLimitError(f"gripper opening is a fraction 0 (closed) .. 1 (open), got "
                                  f"{fraction}", joint=g.name, value=fraction)
        return float(g.closed + (g.open - g.closed) * float(fraction))

    def gripper(self, fraction: float | None = None, *, width: float | None = None,
                wait: bool = True, speed: float | None = None) -> float | MoveHandle:
        """Open the gripper to ``fraction`` (0 closed .. 1 open), or to ``width`` (m) when
        the config gives the full-open width, never faster than the gripper's
        ``max_velocity`` times ``speed`` (default 1). Closing on an object simply stops
        there. Returns the goal (SI); ``wait=False`` returns a MoveHandle at once (a new
        gripper command replaces one still running). The arm may move meanwhile."""
        if self._closed or not self._torque_on:
            raise MotionRefusedError("torque is off: call arm.torque(True) first")
        target = self._gripper_q(fraction, width)
        g = self.cfg.gripper
        s = 1.0 if speed is None else self._speed(speed)
        self._cancel_gripper()
        with self._lock:
            start = self.driver.read_gripper()
        v = g.max_velocity * s
        a = (g.max_acceleration or 4.0 * g.max_velocity) * s
        traj = plan_joint_move([start], [target], [v], [a])

        def run(cancel: threading.Event) -> float:
            t0 = self.clock.now()
            while not cancel.is_set():
                t = self.clock.now() - t0
                with self._lock:
                    self.driver.write_gripper(float(traj.sample(min(t, traj.duration))[0]))
                if t >= traj.duration:
                    break
                self.clock.sleep(self.executor.dt)
            return target

        if wait:
            return run(threading.Event())
        self._gripper_move = MoveHandle(run, name="armctl-gripper")
        return self._gripper_move

    def _cancel_gripper(self) -> None:
        h = getattr(self, "_gripper_move", None)
        if h is not None and not h.done:
            h.cancel()
            with contextlib.suppress(Exception):
                h.wait(5.0)
        self._gripper_move = None

    # ------------------------------------------------------------------ stop, torque
    def _cancel_move(self) -> None:
        self._cancel_gripper()
        if self._move is not None and not self._move.done:
            self._move.cancel()
            with contextlib.suppress(Exception):
                self._move.wait(5.0)
        self._move = None

    def stop(self) -> None:
        """Hold where the arm is, now (goal = present for every joint)."""
        self._cancel_move()
        if self._torque_on:
            self.executor.hold()
        self._last_stream = None

    def is_raised(self, q: np.ndarray | None = None) -> bool:
        """Whether torque off would let the arm fall: the tool is more than 3 cm above
        its height in the ``park`` pose (always True without a park pose)."""
        park = (self.cfg.poses or {}).get("park")
        if park is None:
            return True
        q = self.joints() if q is None else q
        if np.max(np.abs(np.asarray(q) - np.asarray(park))) < math.radians(5):
            return False
        return bool(self.fk(q)[2, 3] > self.fk(park)[2, 3] + _RAISED_MARGIN)

    def torque(self, on: bool, *, force: bool = False) -> None:
        """Torque on (goal = present first: nothing jumps) or off. Off while the arm is
        raised (see :meth:`is_raised`) needs ``force=True``: it would fall."""
        if on:
            self._torque_on_hold()
            return
        self._cancel_move()
        if self._torque_on and not force and self.is_raised():
            raise SafetyError("torque off refused: the arm is raised and would fall. Park it "
                              "first (arm.park()), or support it and pass force=True")
        with self._lock:
            self.driver.torque(False)
        self._torque_on = False

    def recover(self) -> dict[int, str]:
        """Clear latched servo faults after a ServoFaultError: reboot (Protocol 2.0) or
        torque-cycle (1.0, Feetech) each faulted servo, then goal = present and torque on
        as before, so nothing jumps. Returns ``{servo id: what was done}``; raises
        ServoFaultError if a servo stays faulted."""
        self._cancel_move()
        with self._lock:
            report = self.bus.recover(list(self.driver.all_ids))
        if self._torque_on:
            self._torque_on_hold()
        return report

    @property
    def torque_enabled(self) -> bool:
        return self._torque_on

    # ------------------------------------------------------------------ streaming (jog)
    def stream_goal(self, q: Sequence[float] | np.ndarray, *, speed: float = 1.0) -> TickResult:
        """One control cycle toward joints ``q``: soft limits (clamped, reported), rate
        limit (``speed`` x velocity/acceleration limits, braking to stop at ``q``), step
        limit, workspace; writes the goal, reads the present. Call once per tick (at
        ``safety.control_rate_hz``); after ``safety.command_timeout`` without a call the
        next one restarts from rest at the present position.

        Returns a TickResult: ``goal`` written, ``present`` read, ``clamps`` applied,
        ``refused`` (why the workspace stopped it, if it did). Raises like a move on faults.
        """
        self._require_torque()
        now = self.clock.now()
        gap = None if self._last_stream is None else now - self._last_stream
        if gap is None or gap > self.cfg.safety.command_timeout:
            with self._lock:
                self.executor.sync(self.executor.goal)
        elif gap > 1.5 * self.executor.dt:
            # The goal stood still for a while: the commanded velocity was zero meanwhile,
            # so accelerate again from rest rather than resume the old speed at once.
            self.executor.filter.rate.velocity[:] = 0.0
        self._last_stream = now
        wanted = np.asarray(q, dtype=float).reshape(-1)
        if wanted.shape != (self.dof,) or not np.all(np.isfinite(wanted)):
            raise ConfigError(f"stream_goal: expected {self.dof} finite joint values")
        return self.executor.tick(wanted, scale=float(min(max(speed, 1e-3), 1.0)), brake=True)

    # ------------------------------------------------------------------ teach, follow, run
    def record(self, path: str | Path, *, rate_hz: float = 50.0, duration: float | None = None,
               stop: threading.Event | None = None,
               on_sample: Callable[[int, float, np.ndarray], None] | None = None) -> Any:
        """Record hand-guided motion to ``path`` (JSONL): torque off, sample joints and the
        tool pose at ``rate_hz``, each sample written and flushed at once. Ends after
        ``duration`` s, when ``stop`` is set, or on Ctrl-C (the file stays complete).
        Torque stays off afterwards. Returns the loaded Recording."""
        from armctl.motion.teach_ops import record

        return record(self, path, rate_hz=rate_hz, duration=duration, stop=stop,
                      on_sample=on_sample)

    def play(self, recording: Any, speed: float = 1.0, *, on_limit: str = "slow",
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

        return play(self, recording, speed=speed, on_limit=on_limit,
                    approach_speed=approach_speed)

    def follow(self, leader: Arm, *, duration: float | None = None,
               stop: threading.Event | None = None, approach_speed: float = 0.25,
               on_status: Callable[[Any], None] | None = None, mapping: str = "auto") -> Any:
        """Mirror a hand-moved ``leader`` arm (opened with ``torque=False``) live: a slow
        approach to its pose first, then one goal per control tick within this arm's
        limits. ``mapping``: "joints" (joint to joint), "pose" (leader fk -> this arm's
        IK) or "auto" (joints for two arms of one design). Ends after ``duration`` s,
        when ``stop`` is set or on Ctrl-C; returns a FollowStatus (rate, lag)."""
        from armctl.motion.teach_ops import follow

        return follow(self, leader, duration=duration, stop=stop,
                      approach_speed=approach_speed, on_status=on_status, mapping=mapping)

    def run_sequence(self, sequence: Any, *, speed: float | None = None,
                     on_step: Callable[[str], None] | None = None) -> list[str]:
        """Run a keyframe sequence (path or KeyframeSequence); returns one line per step."""
        from armctl.motion.teach_ops import run_sequence

        return run_sequence(self, sequence, speed=speed, on_step=on_step)

    def __repr__(self) -> str:
        return (f"<Arm {self.cfg.name} on {self.port}{' (SIMULATED)' if self.sim else ''}, "
                f"torque {'on' if self._torque_on else 'off'}>")
