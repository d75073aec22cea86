"""Arm commands: ``move``, ``home``, ``park``, ``torque``, ``teach record|play|plot``,
``follow``, ``run``.

Plan fully, then act: every command checks its numbers and files, opens the arm without
touching torque (the handshake and present-position reads only), plans and checks its
whole motion (IK for every point, limits, workspace and table, speeds), and only then
switches torque on (goal = present) and moves. A refused command has written nothing
to the bus, says why and exits non-zero. The arm is left through the config's exit
policy. The default port is the simulator of the config; a real port is only used
when given.

Numbers on the command line follow the CLI's one rule (:mod:`armctl.cli.units`): bare
numbers are metres and radians, ``--mm`` / ``--deg`` change that for the command, and any
value may carry its unit (``200mm``, ``90deg``). Output is in mm and deg, each number with
its unit. ``--sim-speed`` runs the simulator faster than real time (``max``: a
stepped clock, as fast as the computer goes).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, TextIO, TypedDict

import numpy as np

from armctl.cli import units
from armctl.cli.scene_args import add_obstacle_arg, apply_obstacles
from armctl.config_types import ON_EXIT
from armctl.errors import ArgumentError

if TYPE_CHECKING:  # pragma: no cover
    from pathlib import Path

    from typing_extensions import Unpack

    from armctl.arm import Arm
    from armctl.armlike import ArmLike, PlanLike
    from armctl.clock import Clock
    from armctl.config_types import ArmConfig
    from armctl.motion.executor import MotionStats
    from armctl.motion.plan import Plan
    from armctl.motion.teach_ops import FollowStatus


# ----------------------------------------------------------------------------- helpers
def _add_port_args(p: argparse.ArgumentParser, *, port_flag: str = "--port",
                   dest: str = "port", calibration: bool = True) -> None:
    p.add_argument(port_flag, dest=dest, default="sim",
                   help="'sim' (default: the simulator of the config), a serial device "
                   "(/dev/ttyUSB0) or a pyserial URL")
    if calibration:
        p.add_argument("--calibration", default=None, metavar="FILE",
                       help="calibration file for this arm (`armctl calibrate`'s TOML or a "
                       "LeRobot calibration JSON)")


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sim-speed", default="1", metavar="X",
                   help="simulator speed: 1 = real time (default), 10 = ten times faster, "
                   "'max' = a stepped clock as fast as possible")
    p.add_argument("--on-exit", choices=ON_EXIT, default=None,
                   help="what the arm does when the command ends (default: the config's "
                   "safety.on_exit)")
    p.add_argument("--trace", default=None, metavar="FILE",
                   help="record every packet exchange to FILE (JSONL), e.g. to turn a run on "
                   "real hardware into a test fixture")
    add_physics_arg(p)
    add_obstacle_arg(p)


def add_physics_arg(p: argparse.ArgumentParser) -> None:
    """``--physics``: the simulated servos move a MuJoCo model (``Arm.open(physics=True)``)."""
    p.add_argument("--physics", action="store_true",
                   help="on the simulator: the servos move a MuJoCo model of the arm (mass, "
                   "gravity, table, contact, heat; needs the [physics] extra)")


class _ClockChoice(TypedDict, total=False):
    """How Arm.open keeps time: a given ``clock``, or the simulator at ``sim_speed`` x."""

    clock: Clock
    sim_speed: float


class _OpenOptions(TypedDict, total=False):
    """What :func:`_open` takes beside the config and port."""

    clock: Clock | None
    torque: bool
    calibration: str | None
    trace: str | Path | None


class _MoveTarget(TypedDict, total=False):
    """`armctl move`'s target in SI: ``joints`` (rad/m), or the tool at ``xyz`` (m) with
    ``rpy`` or ``pitch`` (rad), through the ``via`` points (m)."""

    joints: np.ndarray
    xyz: np.ndarray
    rpy: np.ndarray | None
    pitch: float | None
    via: list[np.ndarray]


def _clock_kwargs(args: argparse.Namespace) -> _ClockChoice:
    speed = str(getattr(args, "sim_speed", "1"))
    if speed == "max":
        from armctl.clock import SimClock

        return {"clock": SimClock()}
    try:
        value = float(speed)
    except ValueError:
        raise ArgumentError(f"--sim-speed must be a number > 0 or 'max', got {speed!r}") from None
    if not value > 0:
        raise ArgumentError(f"--sim-speed must be > 0, got {speed!r}")
    return {"sim_speed": value}


def _open(args: argparse.Namespace, config: ArmConfig | str | None = None,
          port: str | None = None, *,
          clock: Clock | None = None, torque: bool = True, calibration: str | None = None,
          trace: str | Path | None = "args") -> Arm:
    from armctl.arm import Arm

    if trace == "args":
        trace = getattr(args, "trace", None)
    kw: _ClockChoice = {"clock": clock} if clock is not None else _clock_kwargs(args)
    if getattr(args, "obstacle", None):  # checked before the port is opened (nothing written)
        from armctl.config import load_config
        from armctl.config_types import ArmConfig as Loaded
        from armctl.motion.safety import Scene

        source = config or args.config
        apply_obstacles(Scene(source if isinstance(source, Loaded) else load_config(source)),
                        args)
    arm = Arm.open(config or args.config, port=port or args.port,
                   calibration=calibration if calibration is not None else
                   getattr(args, "calibration", None),
                   on_exit=getattr(args, "on_exit", None), torque=torque,
                   trace=trace, physics=bool(getattr(args, "physics", False)), **kw)
    apply_obstacles(arm.scene, args)
    for warning in arm.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return arm


def _label(arm: ArmLike) -> str:
    return "SIMULATED" if arm.simulated else str(arm.port)


def format_pose(arm: ArmLike) -> str:
    """``X .. Y .. Z .. mm  rpy .. .. .. deg`` of the tool in the base frame (roll-pitch-yaw
    about fixed x y z; not the approach pitch)."""
    from armctl.kinematics.spatial import pose_to_xyz_rpy

    T = np.linalg.solve(arm.chain.base, arm.pose())
    xyz, rpy = pose_to_xyz_rpy(T)
    x, y, z = (float(v) * 1000.0 for v in xyz)
    r, p, w = (math.degrees(float(v)) for v in rpy)
    return (f"X {x:.1f} Y {y:.1f} Z {z:.1f} mm  rpy roll {r:.1f} pitch {p:.1f} yaw {w:.1f} deg")


def format_joints(arm: ArmLike, q: np.ndarray | None = None) -> str:
    q = arm.joints() if q is None else q
    parts = []
    for name, kind, v in zip(arm.names, arm.types, q):
        parts.append(f"{name} {v * 1000:.1f} mm" if kind == "prismatic"
                     else f"{name} {math.degrees(v):.1f} deg")
    return ", ".join(parts)


def _finish(arm: ArmLike, policy: str | None = None, out: TextIO | None = None) -> None:
    done = arm.close(policy=policy)
    print(f"exit policy: {done}", file=out or sys.stdout)


def _text(args: argparse.Namespace) -> TextIO:
    """Where a command's text lines go: stdout, or stderr when ``--json`` owns stdout."""
    return sys.stderr if getattr(args, "json", False) else sys.stdout


def _tell_changes(args: argparse.Namespace, plan: PlanLike) -> None:
    """Say, before anything moves, every change the planner made to what was asked."""
    for change in plan.changes:
        print(f"planned: {change}", file=_text(args), flush=True)


def _print_json(args: argparse.Namespace, arm: ArmLike, plan: PlanLike, stats: MotionStats
                ) -> None:
    """``--json``: the command's outcome in SI on stdout (joints rad/m, tool position m and
    rpy rad in the base frame, durations s) with ``changes``, the planner's
    (:meth:`armctl.motion.plan.PlanChange.as_dict`)."""
    if not getattr(args, "json", False):
        return
    from armctl.kinematics.spatial import pose_to_xyz_rpy

    xyz, rpy = pose_to_xyz_rpy(np.linalg.solve(arm.chain.base, arm.pose()))
    print(json.dumps({
        "arm": arm.cfg.name, "port": _label(arm), "joints": arm.joints().tolist(),
        "position": np.asarray(xyz).tolist(), "rpy": np.asarray(rpy).tolist(),
        "planned_duration": plan.duration, "duration": stats.duration,
        "changes": [c.as_dict() for c in plan.changes]}), flush=True)


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true",
                   help="print the outcome as JSON on stdout (SI units; the text goes to stderr)")


def _check_outputs(args: argparse.Namespace, *names: str) -> None:
    """Every output file the command will write (``--trace`` and ``names``) can be
    written, before anything opens."""
    from armctl.teach_files import check_writable

    for name in ("trace", *names):
        path = getattr(args, name, None)
        if path is not None:
            check_writable(path)


@contextlib.contextmanager
def _planned(args: argparse.Namespace, plan: Callable[[Arm], Plan]
             ) -> Iterator[tuple[Arm, Plan]]:
    """Open the arm of ``args`` without touching torque, build the command's whole plan
    with ``plan(arm)`` (reads only), and only then switch torque on (goal = present) and
    hand over ``(arm, plan)``; the arm is closed with its exit policy however the command
    ends. A refusal while planning closes the arm with nothing written."""
    _check_outputs(args)
    arm = _open(args, torque=False)
    try:
        planned = plan(arm)
        # the collision check of every tick sample, before torque (execute checks it again
        # for a plan run later, after the scene may have changed)
        arm.motion.checks.collisions(planned)
    except BaseException:
        arm.close()  # torque untouched: the exit policy has nothing to do, nothing is written
        raise
    try:
        _tell_changes(args, planned)
        arm.torque(True)
        yield arm, planned
    finally:
        _finish(arm, out=_text(args))


# ----------------------------------------------------------------------------- move / home / park
def _move_target(args: argparse.Namespace) -> _MoveTarget:
    """The move's numbers in SI, checked against the arm's size before anything opens."""
    from armctl.config import load_config

    cfg = load_config(args.config)
    d = units.Defaults.of(args)
    if args.joints is not None:
        types = [j.type for j in cfg.joints]
        if len(args.joints) != cfg.dof:
            raise ArgumentError(f"--joints: {cfg.name} has {cfg.dof} joints "
                                f"({', '.join(cfg.joint_names)}), got {len(args.joints)} values")
        q, _typed = units.joints(args.joints, types, d)
        units.check_plausible_joints(q, args.joints, types, cfg.joint_names, cfg.chain.limits, d)
        return {"joints": q}
    xyz = units.lengths(args.xyz, d, "--xyz")
    units.check_plausible_position(xyz, args.xyz, cfg.chain, d, cfg.name)
    rpy = units.angles(args.rpy, d, "--rpy") if args.rpy is not None else None
    pitch = units.angle(args.pitch, d, "--pitch") if args.pitch is not None else None
    vias = []
    for v in args.via or []:
        p = units.lengths(v, d, "--via")
        units.check_plausible_position(p, v, cfg.chain, d, cfg.name, "--via")
        vias.append(p)
    return {"xyz": xyz, "rpy": rpy, "pitch": pitch, "via": vias}


def _typed(flag: str, toks: Sequence[units.Typed], unit: str) -> str:
    """An option as the user typed it, with the unit its bare numbers were read in."""
    bare = any(not (isinstance(t, units.Token) and t.unit is not None) for t in toks)
    return f"{flag} {' '.join(str(t) for t in toks)}" + (f" ({unit})" if bare else "")


@contextlib.contextmanager
def _asked_first(args: argparse.Namespace) -> Iterator[None]:
    """A refusal while planning a move names what the user typed first, in the units they
    typed it in (``--xyz 0.2 0 -0.0578 (m): target (200.0, 0.0, -57.8) mm refused: ...``)."""
    from armctl.errors import MotionRefusedError

    try:
        yield
    except MotionRefusedError as exc:
        d = units.Defaults.of(args)
        if args.joints is not None:
            asked = _typed("--joints", args.joints, d.angle_unit)
        else:
            asked = " ".join([*(_typed("--via", v, d.length_unit) for v in args.via or []),
                              _typed("--xyz", args.xyz, d.length_unit)])
        if exc.args:
            exc.args = (f"{asked}: {exc.args[0]}", *exc.args[1:])
        raise


def run_move(args: argparse.Namespace) -> int:
    if (args.joints is None) == (args.xyz is None):
        raise ArgumentError("move: give exactly one of --joints or --xyz")
    if args.rpy is not None and args.pitch is not None:
        raise ArgumentError("move: give --rpy or --pitch, not both")
    units.check_duration(args.duration, "--duration", long=args.long)
    _check_number(args.speed, "--speed", low=0.0, high=1.0, low_open=True)
    if args.via and (args.joints is not None or args.line):
        raise ArgumentError("move: --via makes a tool spline to --xyz; it goes with --xyz, "
                            "not with --joints or --line")
    target = _move_target(args)

    def plan(arm: Arm) -> Plan:
        with _asked_first(args):
            if args.joints is not None:
                return arm.plan_move_joints(target["joints"], speed=args.speed,
                                            duration=args.duration)
            if target["via"]:
                points = [*target["via"], target["xyz"]]
                rpys = None if target["rpy"] is None else [target["rpy"]] * len(points)
                return arm.plan_move_spline(points, rpys, pitch=target["pitch"],
                                            speed=args.speed)
            rpy = target["rpy"]
            return arm.plan_move_to(target["xyz"].tolist(),
                                    rpy=None if rpy is None else rpy.tolist(),
                                    pitch=target["pitch"],
                                    path="line" if args.line else "joint", speed=args.speed)

    with _planned(args, plan) as (arm, p):
        out = _text(args)
        print(f"{arm.cfg.name} on {_label(arm)}: from {format_pose(arm)}", file=out)
        stats = arm.execute(p)
        print(f"joints: {format_joints(arm)}", file=out)
        print(f"tool:   {format_pose(arm)}", file=out)
        _print_json(args, arm, p, stats)
    return 0


def _check_number(value: float | None, flag: str, *, low: float | None = None,
                  high: float | None = None, low_open: bool = False, unit: str = "") -> None:
    """A command-line number is finite and in range, or an ArgumentError naming the flag."""
    if value is None:
        return
    u = f" {unit}" if unit else ""
    if not math.isfinite(value):
        raise ArgumentError(f"{flag} must be a finite number, got {value}")
    if low is not None and (value <= low if low_open else value < low):
        raise ArgumentError(f"{flag} must be {'>' if low_open else '>='} {low:g}{u}, got "
                            f"{value:g}{u}")
    if high is not None and value > high:
        raise ArgumentError(f"{flag} must be <= {high:g}{u}, got {value:g}{u}")


def run_named(args: argparse.Namespace) -> int:
    _check_number(args.speed, "--speed", low=0.0, high=1.0, low_open=True)
    with _planned(args, lambda arm: arm.plan_go(args.pose_name, speed=args.speed)) as (arm, p):
        stats = arm.execute(p)
        out = _text(args)
        print(f"{arm.cfg.name} on {_label(arm)}: at {args.pose_name}: {format_joints(arm)}",
              file=out)
        print(f"tool:   {format_pose(arm)}", file=out)
        _print_json(args, arm, p, stats)
    return 0


def run_torque(args: argparse.Namespace) -> int:
    from armctl.errors import SafetyError

    on = args.state == "on"
    arm = _open(args, torque=False)
    try:
        if on:
            arm.torque(True)
            print(f"{arm.cfg.name} on {_label(arm)}: torque on (goal = present, nothing moved)")
            arm.close(policy="hold")
            return 0
        if not args.force and arm.is_raised():
            raise SafetyError("torque off refused: the arm is raised and would fall. Run "
                              "`armctl park` first, or support the arm and pass --force")
        arm.torque(False, force=True)
        print(f"{arm.cfg.name} on {_label(arm)}: torque off")
    finally:
        if not arm.closed:
            arm.close()
    return 0


# ----------------------------------------------------------------------------- teach
def _enter_stops(stop: threading.Event) -> None:
    """Set ``stop`` when the user presses Enter (only with a terminal on stdin)."""
    if not sys.stdin or not sys.stdin.isatty():
        return

    def wait() -> None:
        try:
            sys.stdin.readline()
        except (OSError, ValueError):
            return
        stop.set()

    threading.Thread(target=wait, name="armctl-enter", daemon=True).start()


def run_record(args: argparse.Namespace) -> int:
    # Everything the recording needs is checked before the arm opens: the file (so a
    # missing folder never leaves a limp arm behind), the rate and the duration.
    _check_outputs(args, "out")
    _check_number(args.rate, "--rate", low=1.0, high=1000.0, unit="Hz")
    units.check_duration(args.duration, "--duration", long=args.long, of="a recording")
    arm = _open(args, torque=False)
    try:
        interactive = sys.stdin is not None and sys.stdin.isatty()
        print(f"{arm.cfg.name} on {_label(arm)}: recording to {args.out} at {args.rate:g} Hz. "
              "Torque goes OFF: support the arm.", file=sys.stderr)
        if interactive and not args.yes:
            input("Press Enter to start (then Enter or Ctrl-C to stop) ")
        stop = threading.Event()
        _enter_stops(stop)
        last = {"t": -1.0}

        def progress(k: int, t: float, q: np.ndarray) -> None:
            if t - last["t"] >= 0.5:
                last["t"] = t
                print(f"\r  {t:6.1f} s  {k + 1} samples", end="", file=sys.stderr, flush=True)

        rec = arm.record(args.out, rate_hz=args.rate, duration=args.duration, stop=stop,
                         on_sample=progress)
        print(file=sys.stderr)
        print(f"recorded {len(rec)} samples over {rec.duration:.2f} s to {args.out}")
    finally:
        arm.close()
    return 0


def run_play(args: argparse.Namespace) -> int:
    from armctl.motion.teach_ops import run_play
    from armctl.teach_files import load_recording

    _check_number(args.speed, "--speed", low=0.0, low_open=True)
    rec = load_recording(args.recording)
    with _planned(args, lambda arm: arm.plan_play(rec, speed=args.speed,
                                                  on_limit=args.on_limit)) as (arm, p):
        stats = run_play(arm.motion, p)
        for w in stats.warnings:
            if w not in p.warnings:  # the plan's own (a slowdown) were told as changes
                print(f"warning: {w}", file=sys.stderr)
        print(f"played {len(rec)} samples ({rec.duration:.2f} s recorded) in "
              f"{stats.duration:.2f} s on {_label(arm)}; ends at {format_pose(arm)}",
              file=_text(args))
        _print_json(args, arm, p, stats)
    return 0


# ----------------------------------------------------------------------------- follow
def _remote_or_open(args: argparse.Namespace, which: str, **kw: Unpack[_OpenOptions]
                    ) -> ArmLike:
    """The leader or follower: served elsewhere (``--leader-remote`` / ``--follower-remote``:
    the positional is then the served name) or opened here on its ``--*-port``."""
    endpoint = getattr(args, f"{which}_remote", None)
    if endpoint:
        from armctl.remote import connect

        return connect(endpoint, arm=getattr(args, which))
    return _open(args, getattr(args, which), getattr(args, f"{which}_port"), **kw)


def run_follow(args: argparse.Namespace) -> int:
    units.check_duration(args.duration, "--duration", long=args.long, of="a follow session")
    _check_outputs(args)
    kw = _clock_kwargs(args)
    clock = kw.get("clock")
    if clock is None and (args.leader_port == "sim" or args.follower_port == "sim"):
        from armctl.clock import RealTimeClock

        clock = RealTimeClock(kw["sim_speed"])
    leader = _remote_or_open(args, "leader", clock=clock, torque=False,
                             calibration=args.leader_calibration, trace=None)
    try:
        # A follower opened here keeps its torque as it is until the session is checked.
        follower = _remote_or_open(args, "follower", clock=clock, torque=False,
                                   calibration=args.follower_calibration)
    except BaseException:
        leader.close()
        raise
    local = not getattr(args, "follower_remote", None)  # a served follower checks itself
    try:
        # The whole session is checked (leader torque, mapping, the approach) before the
        # follower's torque comes on.
        if local:
            follower.plan_follow(leader, duration=args.duration, mapping=args.mapping)
    except BaseException:
        try:
            follower.close()
        finally:
            leader.close()
        raise
    try:
        if local:
            follower.torque(True)
        print(f"follow: {leader.cfg.name} ({_label(leader)}) -> {follower.cfg.name} "
              f"({_label(follower)}); move the leader by hand, Ctrl-C to stop", file=sys.stderr)
        stop = threading.Event()
        _enter_stops(stop)

        def show(st: FollowStatus) -> None:
            clamped = f"  clamped: {', '.join(st.clamped)}" if st.clamped else ""
            print(f"\r  {st.t:6.1f} s  rate {st.rate_hz:5.1f} Hz  lag {st.lag_s * 1000:4.0f} ms "
                  f"({math.degrees(st.lag_rad):4.1f} deg){clamped}   ", end="", file=sys.stderr,
                  flush=True)

        st = follower.follow(leader, duration=args.duration, stop=stop, on_status=show,
                             mapping=args.mapping)
        print(file=sys.stderr)
        print(f"followed for {st.t:.1f} s at {st.rate_hz:.1f} Hz ({st.ticks} ticks)")
    finally:
        try:
            _finish(follower)
        finally:
            leader.close()
    return 0


# ----------------------------------------------------------------------------- run
def run_sequence(args: argparse.Namespace) -> int:
    from armctl.config import load_config
    from armctl.teach_files import load_sequence

    _check_number(args.speed, "--speed", low=0.0, high=1.0, low_open=True)
    # Parsed and checked against the arm's size before the arm opens; every keyframe
    # solved and every move planned before torque comes on.
    cfg = load_config(args.config)
    seq = load_sequence(args.sequence, dof=cfg.dof, joint_types=[j.type for j in cfg.joints])
    units.check_plausible_sequence(seq, cfg.chain, cfg.name)
    units.check_sequence_times(seq, long=args.long)
    with _planned(args, lambda arm: arm.plan_sequence(seq, speed=args.speed)) as (arm, p):
        out = _text(args)
        stats = arm.execute(p, on_step=lambda s: print(s, file=out, flush=True))
        print(f"done: {format_pose(arm)}", file=out)
        _print_json(args, arm, p, stats)
    return 0


# ----------------------------------------------------------------------------- register
def _long_arg(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--long", action="store_true",
                   help=f"allow {what} longer than {units.span(units.LONG_S)} (longer ones are "
                   "refused as a likely typo; a week at most)")


def _speed_arg(p: argparse.ArgumentParser, default: float | None = None) -> None:
    p.add_argument("--speed", type=float, default=default, metavar="F",
                   help="fraction (0..1] of the configured joint velocity/acceleration and tool "
                   "speed limits (default 0.5)" if default is None else
                   f"playback speed factor (default {default})")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "move", help="move the arm to joints or a tool position (m, rad; --mm, --deg)",
        description="Move to joint values (--joints) or a tool position in the base frame "
        "(--xyz) with an optional orientation (--rpy, or --pitch: the approach pitch); --line "
        "moves the tool on a straight line, --via X Y Z (repeatable) on a smooth spline through "
        "those points. Bare numbers are metres and radians; --mm / --deg "
        "change that, and any value may carry its unit (200mm, 90deg). Prints the joints and "
        "tool pose at the end.")
    p.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
    p.add_argument("--joints", type=units.token, nargs="+", metavar="J", default=None)
    p.add_argument("--xyz", type=units.token, nargs=3, metavar=("X", "Y", "Z"), default=None)
    p.add_argument("--rpy", type=units.token, nargs=3, metavar=("R", "P", "Y"), default=None,
                   help="roll pitch yaw about the fixed x y z axes")
    p.add_argument("--pitch", type=units.token, default=None, metavar="P",
                   help="approach pitch (not the rpy pitch): 0 horizontal, 90deg pointing down")
    units.add_unit_switches(p)
    p.add_argument("--line", action="store_true", help="straight tool line (else joint move)")
    p.add_argument("--via", type=units.token, nargs=3, action="append", metavar=("X", "Y", "Z"),
                   default=None, help="a tool position to pass through on the way to --xyz "
                   "(repeat for more): a smooth tool spline through them, not stopping")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="take this long (joint moves; lengthened if it would break a limit, "
                   "and the limit told before it moves)")
    _long_arg(p, "a move")
    _speed_arg(p)
    _add_json(p)
    _add_port_args(p)
    _add_common(p)
    p.set_defaults(func=run_move)

    for name, text in (("home", "move to the config's home pose"),
                       ("park", "move to the config's park pose")):
        q = subparsers.add_parser(name, help=text, description=text + ".")
        q.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
        _speed_arg(q)
        _add_json(q)
        _add_port_args(q)
        _add_common(q)
        q.set_defaults(func=run_named, pose_name=name)

    t = subparsers.add_parser(
        "torque", help="switch torque on (goal = present) or off (refused when raised)",
        description="Torque on holds the arm where it is (goal = present first). Torque off "
        "lets it go limp, refused while the arm is raised unless --force.")
    t.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
    t.add_argument("state", choices=("on", "off"))
    t.add_argument("--force", action="store_true", help="torque off even when raised")
    _add_port_args(t)
    _add_common(t)
    t.set_defaults(func=run_torque)

    teach = subparsers.add_parser(
        "teach", help="record hand-guided motion and play it back",
        description="teach record: torque off, move the arm by hand, samples go to a JSONL "
        "file. teach play: replay a recording with every limit enforced.")
    teach_sub = teach.add_subparsers(dest="teach_command", metavar="ACTION")
    teach.set_defaults(func=lambda a: (teach.print_help(), 0)[1])
    r = teach_sub.add_parser("record", help="record hand-guided motion (torque off)")
    r.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
    r.add_argument("--out", required=True, metavar="FILE", help="recording to write (.jsonl)")
    r.add_argument("--rate", type=float, default=50.0, metavar="HZ", help="samples/s (50)")
    r.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after this long (default: Enter or Ctrl-C)")
    _long_arg(r, "a recording")
    r.add_argument("--yes", action="store_true", help="start without waiting for Enter")
    _add_port_args(r)
    _add_common(r)
    r.set_defaults(func=run_record)
    pl = teach_sub.add_parser("play", help="play a recording back (limits enforced)")
    pl.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
    pl.add_argument("recording", metavar="RECORDING", help="a .jsonl file from `teach record`")
    _speed_arg(pl, default=1.0)
    pl.add_argument("--on-limit", choices=("refuse", "slow"), default="slow",
                    help="a recording too fast for the limits: slow it just enough (default, "
                         "says by how much) or refuse it")
    _add_json(pl)
    _add_port_args(pl)
    _add_common(pl)
    pl.set_defaults(func=run_play)
    try:
        from armctl.cli.plot_cmds import add_teach_plot
    except ImportError:  # the pictures extra is optional
        pass
    else:
        add_teach_plot(teach_sub)

    f = subparsers.add_parser(
        "follow", help="leader-follower: a hand-moved leader arm drives the follower live",
        description="The leader (torque off) is moved by hand; the follower mirrors it at the "
        "control rate, joint to joint (or through fk/ik when the arms differ), after a slow "
        "approach, within all of its own limits. Shows loop rate and lag.")
    f.add_argument("leader", metavar="LEADER_CONFIG")
    f.add_argument("follower", metavar="FOLLOWER_CONFIG")
    _add_port_args(f, port_flag="--leader-port", dest="leader_port", calibration=False)
    _add_port_args(f, port_flag="--follower-port", dest="follower_port", calibration=False)
    f.add_argument("--leader-remote", default=None, metavar="ENDPOINT",
                   help="the leader is served (`armctl serve ... --no-torque`) at this Zenoh "
                   "endpoint; LEADER_CONFIG is then its served name")
    f.add_argument("--follower-remote", default=None, metavar="ENDPOINT",
                   help="the follower is served at this Zenoh endpoint; FOLLOWER_CONFIG is "
                   "then its served name")
    f.add_argument("--leader-calibration", default=None, metavar="FILE")
    f.add_argument("--follower-calibration", default=None, metavar="FILE")
    f.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after this long (default: Enter or Ctrl-C)")
    _long_arg(f, "a follow session")
    f.add_argument("--mapping", choices=("auto", "joints", "pose"), default="auto",
                   help="joint to joint, or the leader's tool pose through the follower's IK "
                   "(auto: joints for two arms of one design)")
    _add_common(f)
    f.set_defaults(func=run_follow)

    s = subparsers.add_parser(
        "run", help="run a keyframe sequence (TOML)",
        description="Run a keyframe sequence file: named poses, joint values and tool "
        "positions with times, gripper and waits; timed keyframes are joined by one smooth "
        "spline. See docs/arm.md for the format.")
    s.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
    s.add_argument("sequence", metavar="SEQUENCE", help="keyframe sequence (.toml)")
    _long_arg(s, "a keyframe or a run")
    _speed_arg(s)
    _add_json(s)
    _add_port_args(s)
    _add_common(s)
    s.set_defaults(func=run_sequence)
