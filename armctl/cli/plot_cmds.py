"""Pictures: ``armctl plot``, ``armctl workspace``, ``armctl teach plot``, ``armctl view``.

matplotlib (and viser for ``view``) are imported inside ``run`` functions only, so
``armctl --help`` works without the ``[plot]``/``[viz]`` extras. With ``-o`` a file is
written; without it a window opens where a display exists, else a file named after the
command is written in the current folder and its path printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from armctl.cli import units
from armctl.errors import ArgumentError, ConfigError


# ----------------------------------------------------------------------------- helpers
def _add_output_args(p: argparse.ArgumentParser, default_name: str) -> None:
    p.add_argument("-o", "--out", metavar="FILE",
                   help=f"write the picture here (PNG/SVG/PDF by suffix); without it a window "
                        f"opens if there is a display, else {default_name} is written")
    p.add_argument("--size", default=None, metavar="WxH",
                   help="picture size in pixels, e.g. 1200x700")


def _config_parser(subparsers, name: str, help_text: str, description: str):
    """A subcommand parser whose first argument is an arm CONFIG."""
    p = subparsers.add_parser(name, help=help_text, description=description)
    p.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
    return p


def _size(args, default: tuple[int, int]) -> tuple[int, int]:
    from armctl.viz.render import parse_size

    return parse_size(args.size) if args.size else default


def _window(args) -> bool:
    from armctl.viz.render import display_available

    return args.out is None and display_available()


def _load(config: str):
    from armctl.config import load_config

    return load_config(config)


def _soft_limits(cfg) -> np.ndarray | None:
    joints = getattr(cfg, "joints", None)
    if not joints:
        return None
    return np.array([j.soft_limits for j in joints], dtype=float)


def _table_z(cfg) -> float:
    """Table height (m, base frame) from [safety].table_z; the base plate (z = 0) otherwise."""
    z = getattr(getattr(cfg, "safety", None), "table_z", None)
    return 0.0 if z is None else float(z)


def joints_from_args(cfg, joints: list | None, pose: str | None,
                     d: units.Defaults) -> np.ndarray:
    """The joint vector to draw (SI): ``--joints`` (bare: rad/m, deg with ``--deg``, mm with
    ``--mm``; or each with its unit), a named ``--pose``, else the ``home`` pose, else zeros
    clipped into the limits."""
    chain = cfg.chain
    if joints is not None and pose is not None:
        raise ArgumentError("give either --joints or --pose, not both")
    if joints is not None:
        if len(joints) != chain.dof:
            raise ArgumentError(f"--joints: {cfg.name} has {chain.dof} joints "
                                f"({', '.join(chain.joint_names)}), got {len(joints)} values")
        q, _typed = units.joints(joints, chain.joint_types, d)
        units.check_plausible_joints(q, joints, chain.joint_types, chain.joint_names,
                                     chain.limits, d)
        return q
    named = getattr(cfg, "poses", {}) or {}
    if pose is not None:
        if pose not in named:
            known = ", ".join(sorted(named)) or "none"
            raise ArgumentError(f"--pose: {cfg.name} has no pose {pose!r} (known: {known})")
        return np.asarray(named[pose], dtype=float)
    if "home" in named:
        return np.asarray(named["home"], dtype=float)
    return np.clip(np.zeros(chain.dof), chain.limits[:, 0], chain.limits[:, 1])


def _warn_limits(chain, q: np.ndarray, d: units.Defaults) -> None:
    lim = np.asarray(chain.limits)
    for i, (name, jtype) in enumerate(zip(chain.joint_names, chain.joint_types)):
        if not lim[i, 0] - 1e-9 <= q[i] <= lim[i, 1] + 1e-9:
            unit = d.unit_of(jtype)
            v, a, b = (units.in_unit(x, unit) for x in (q[i], lim[i, 0], lim[i, 1]))
            print(f"armctl: warning: {name} = {v:.4g} {unit} is outside its limits "
                  f"[{a:.4g}, {b:.4g}] {unit} (drawn red)", file=sys.stderr)


def _check_out(args) -> None:
    """A given ``-o`` (its folder, its picture format) is checked before any work: a
    mistyped path is refused at once, not after the sampling or the arm's opening."""
    if args.out is not None:
        from armctl.viz.render import check_picture_path

        check_picture_path(args.out)


# ----------------------------------------------------------------------------- plot
def read_present(cfg, port: str) -> np.ndarray:
    """The arm's present joints (SI), read once through the Arm API with torque untouched
    (nothing is written to the servos)."""
    from armctl.arm import Arm

    arm = Arm.open(cfg, port, torque=False)
    try:
        return np.asarray(arm.joints(), dtype=float)
    finally:
        arm.close()


def run_plot(args) -> int:
    from armctl.viz.pose import collision_outlines, draw_pose
    from armctl.viz.render import DEFAULT_SIZE, output

    _check_out(args)
    cfg = _load(args.config)
    d = units.Defaults.of(args)
    if args.port is not None:
        if args.joints is not None or args.pose is not None:
            raise ArgumentError("--port draws the arm's present pose: drop --joints/--pose")
        q = read_present(cfg, args.port)
        label = f"present pose on {args.port}"
    else:
        q = joints_from_args(cfg, args.joints, args.pose, d)
        label = f"pose {args.pose}" if args.pose else ("given joints" if args.joints else "home")
    _warn_limits(cfg.chain, q, d)
    ghost = None
    if args.compare is not None:
        ghost = joints_from_args(cfg, None, args.compare, d)
        label += f" (faint: {args.compare})"
    fig = draw_pose(cfg.chain, q, soft_limits=_soft_limits(cfg), table_z=_table_z(cfg),
                    ghost=ghost, ghost_label=args.compare or "compare",
                    title=f"{cfg.name}: {label}", size=_size(args, DEFAULT_SIZE),
                    window=_window(args), outlines=collision_outlines(cfg, q))
    output(fig, args.out, f"{cfg.name}-pose.png")
    return 0


# ----------------------------------------------------------------------------- workspace
def run_workspace(args) -> int:
    from armctl.viz.render import DEFAULT_SIZE, output
    from armctl.viz.sampling import sample_workspace
    from armctl.viz.workspace import draw_workspace

    if args.samples < 100 or args.samples > 2_000_000:
        raise ArgumentError(f"--samples: {args.samples} is outside 100..2000000")
    _check_out(args)
    cfg = _load(args.config)
    d = units.Defaults.of(args)
    pitch = None if args.pitch is None else units.angle(args.pitch, d, "--pitch")
    if pitch is not None and args.pitch.unit is None and abs(pitch) > math.pi:
        raise ArgumentError(f"--pitch {args.pitch} is in radians and beyond ±π: add --deg for "
                            f"degrees or write {args.pitch}deg (e.g. --pitch 90 --deg)")
    tol = units.angle(args.pitch_tol, d, "--pitch-tol")
    if not 0 < tol <= math.pi:
        raise ArgumentError(f"--pitch-tol {args.pitch_tol}: must be in (0, 180deg] (bare numbers "
                            "are radians unless --deg; e.g. --pitch-tol 5deg)")
    target = None
    if args.target is not None:  # checked before the sampling, as every input
        target = units.lengths(args.target, d, "--target")
        units.check_plausible_position(target, args.target, cfg.chain, d, cfg.name, "--target")
    from armctl.kinematics.reach import arm_reach
    from armctl.motion.safety import CollisionGuard

    guard = CollisionGuard.from_config(cfg)  # self-colliding poses are not workspace
    keep = None if guard is None else guard.clear_mask
    ws = sample_workspace(cfg.chain, args.samples, pitch=pitch, pitch_tol=tol, seed=args.seed,
                          keep=keep)
    # the one reach figure (docs/kinematics.md), not the farthest of these samples
    ws = dataclasses.replace(ws, reach=arm_reach(cfg.chain))
    title = cfg.name + (f": reachable at approach pitch {math.degrees(pitch):.0f} deg"
                        if pitch is not None else ": reachable workspace")
    box = getattr(getattr(cfg, "safety", None), "workspace", None)
    fig = draw_workspace(ws, title=title, target=target, table_z=_table_z(cfg), box=box,
                         size=_size(args, DEFAULT_SIZE), window=_window(args))
    print(f"reach {ws.reach * 1000:.0f} mm from the shoulder; sampled: "
          f"{ws.reach_xy * 1000:.0f} mm horizontally from the base axis, dead zone "
          f"{ws.dead_zone * 1000:.0f} mm")
    if pitch is not None:
        print(f"{len(ws.task_points)} of {ws.drawn} joint samples have the approach pitch "
              f"{math.degrees(pitch):.0f} deg ± {math.degrees(tol):g} deg")
    if target is not None:
        print(ws.explain(target)[1])
        print(f"  IK: {_ik_verdict(cfg.chain, target, pitch)}")
        if box is not None and not np.all((np.asarray(box[0]) <= target)
                                          & (target <= np.asarray(box[1]))):
            print("  and it lies outside the configured workspace box ([safety].workspace)")
    output(fig, args.out, f"{cfg.name}-workspace.png")
    return 0


def _ik_verdict(chain, target_base: np.ndarray, pitch: float | None) -> str:
    """What the IK says about a base-frame target (m, at ``pitch`` rad if given): the same
    diagnosis as ``ik`` / ``move`` / ``run`` give (armctl.kinematics.ik.diagnose)."""
    from armctl.kinematics.ik import IKTarget, solve_ik

    p = (np.asarray(chain.base) @ np.append(target_base, 1.0))[:3]
    res = solve_ik(chain, p if pitch is None else IKTarget(p, pitch=pitch))
    if res.success:
        return "solved (reachable)"
    return res.diagnosis.message if res.diagnosis is not None else res.message


# ----------------------------------------------------------------------------- teach plot
def _planned_sequence(path: str, config: str | None):
    """A sequence file planned on the simulator (reads only, nothing moves), as a recording."""
    from armctl.arm import Arm
    from armctl.clock import SimClock
    from armctl.viz.planned import plan_recording

    if not config:
        raise ArgumentError("a sequence file is planned on an arm: give --config CONFIG",
                            path=path)
    with Arm.open(config, port="sim", clock=SimClock()) as arm:
        start = arm.joints()
        plan = arm.plan_sequence(path)
        rec = plan_recording(plan, start, arm=arm.cfg.name, joints=arm.names,
                             joint_types=[j.type for j in arm.cfg.joints])
    rec.path = Path(path)
    return rec


def run_teach_plot(args) -> int:
    from armctl.teach_files import load_recording
    from armctl.viz.render import output
    from armctl.viz.teach import TEACH_SIZE, draw_teach

    _check_out(args)
    if str(args.recording).endswith(".toml"):  # a keyframe sequence: draw its plan
        rec = _planned_sequence(args.recording, args.config)
    else:
        rec = load_recording(args.recording)
    name = args.config or rec.arm
    chain = cfg = None
    if name:
        try:
            cfg = _load(name)
            chain = cfg.chain
        except ConfigError as exc:
            if rec.xyz is None or args.config:
                raise
            print(f"armctl: warning: {exc}; drawing without joint limits", file=sys.stderr)
    elif rec.xyz is None:
        raise ArgumentError("the recording names no arm and has no xyz: give --config CONFIG",
                            path=str(args.recording))
    if cfg is not None and chain is not None and chain.dof != rec.q.shape[1]:
        raise ConfigError(f"recording has {rec.q.shape[1]} joints, config {cfg.name} has "
                            f"{chain.dof}", path=str(args.recording))
    title = (f"planned motion of {cfg.name}: {Path(args.recording).name} ({rec.duration:.2f} s)"
             if rec.planned and cfg is not None else None)
    fig = draw_teach(rec, chain, title=title,
                     table_z=_table_z(cfg) if cfg is not None else 0.0,
                     size=_size(args, TEACH_SIZE), window=_window(args))
    stem = getattr(rec.path, "stem", None) or "recording"
    output(fig, args.out, f"{stem}.png")
    return 0


def add_teach_plot(teach_subparsers) -> argparse.ArgumentParser:
    """Add ``teach plot RECORDING`` to the ``teach`` command's subparsers (called by
    ``armctl.cli.arm_cmds``, which owns ``teach``)."""
    p = teach_subparsers.add_parser(
        "plot", help="plot a recording: joints over time with limits, and the tool path",
        description="Joint angles against time with the joint limits, and the tool path in "
                    "3D and in the side view. The arm config is taken from the recording's "
                    "header unless --config is given. A keyframe sequence (.toml, as `run` "
                    "takes) is planned on the simulator with --config and its planned motion "
                    "drawn (tool splines and lines included); nothing moves.")
    p.add_argument("recording", metavar="RECORDING", help="a .jsonl file from `teach record`, "
                   "or a .toml keyframe sequence")
    p.add_argument("--config", default=None, metavar="CONFIG",
                   help="arm config (path or bundled name) for the limits and fk")
    _add_output_args(p, "RECORDING.png")
    p.set_defaults(func=run_teach_plot)
    return p


# ----------------------------------------------------------------------------- view
def run_view(args) -> int:
    from armctl.viz.live import serve

    return serve(args.config, port=args.port, host=args.host, http_port=args.http_port,
                 duration=args.duration)


# ----------------------------------------------------------------------------- register
def register(subparsers) -> None:
    p = _config_parser(
        subparsers, "plot", "draw the arm at a pose (3D stick figure + side view)",
        "Draw the arm as a 3D stick figure and a side view in its vertical plane, with joint "
        "frames, tool frame, table plane, joints coloured by closeness to their limits, and "
        "the joint values and tool pose written in.")
    p.add_argument("--joints", nargs="+", type=units.token, metavar="J",
                   help="joint values (bare: rad, m for prismatic; or with a unit: 30deg)")
    units.add_unit_switches(p, deg_help="bare revolute --joints in degrees",
                            mm_help="bare prismatic --joints in millimetres")
    p.add_argument("--pose", metavar="NAME", help="a named pose of the config (home, park, ...)")
    p.add_argument("--port", default=None, metavar="P",
                   help="draw the present pose of the arm on this port (sim or a serial device; "
                        "read only)")
    p.add_argument("--compare", metavar="NAME",
                   help="also draw this named pose, faint, for comparison")
    _add_output_args(p, "NAME-pose.png")
    p.set_defaults(func=run_plot)

    w = _config_parser(
        subparsers, "workspace", "draw the reachable workspace (top and side views)",
        "Sample joint vectors inside the limits and draw where the tool can go, from above "
        "and from the side, with the reach circle and dead zone. --pitch restricts to poses "
        "that approach at that pitch (+90 = straight down): the picture that tells why a "
        "target at that pitch is refused.")
    w.add_argument("--pitch", type=units.token, default=None, metavar="P",
                   help="approach pitch of the tool below horizontal (not the rpy pitch), as "
                        "`ik --pitch` (bare: rad; deg with --deg; or 90deg)")
    w.add_argument("--pitch-tol", type=units.token, default=units.token("5deg"), metavar="P",
                   help="pitch tolerance (default 5deg; bare numbers follow --deg)")
    w.add_argument("--target", type=units.token, nargs=3, metavar=("X", "Y", "Z"),
                   help="mark a target position (base frame; bare: m, mm with --mm; or 250mm) "
                        "and say if it is inside")
    units.add_unit_switches(w, deg_help="bare --pitch / --pitch-tol in degrees",
                            mm_help="bare --target in millimetres")
    w.add_argument("--samples", type=int, default=40_000, metavar="N",
                   help="joint samples (default 40000)")
    w.add_argument("--seed", type=int, default=0, help="random seed of the sampling (default 0)")
    _add_output_args(w, "NAME-workspace.png")
    w.set_defaults(func=run_workspace)

    v = _config_parser(
        subparsers, "view", "live 3D view in the browser (needs the [viz] extra: viser)",
        "Serve a live 3D view of the arm on http://127.0.0.1:PORT following the simulated or "
        "real arm's present positions.")
    v.add_argument("--port", default="sim", help="servo port: sim (default) or a serial device")
    v.add_argument("--host", default="127.0.0.1",
                   help="address to serve on (default 127.0.0.1: this machine only)")
    v.add_argument("--http-port", type=int, default=8080, help="web port (default 8080)")
    v.add_argument("--duration", type=float, default=None,
                   help="stop after this many seconds (default: until Ctrl-C)")
    v.set_defaults(func=run_view)

    # `teach plot` hangs off the arm engineer's `teach` command; if that command is not
    # there (arm_cmds missing), offer `teach plot` on its own.
    if "teach" not in subparsers.choices:
        t = subparsers.add_parser("teach", help="teach recordings (plot)")
        add_teach_plot(t.add_subparsers(dest="teach_command", metavar="ACTION", required=True))
