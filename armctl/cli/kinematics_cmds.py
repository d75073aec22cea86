"""``armctl info``, ``armctl fk`` and ``armctl urdf``: look at an arm config's kinematics.

    armctl info so101
    armctl fk so101 --joints 0 -45 45 30 0 --deg
    armctl fk so101 --joints 0 -45deg 0.8 30deg 0
    armctl fk ur5 --pose home --json
    armctl urdf wx250s > wx250s.urdf
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING, cast

import numpy as np

from armctl.cli import units
from armctl.errors import ArgumentError, ConfigError, JointLimitError

if TYPE_CHECKING:  # pragma: no cover
    from armctl.config_types import ArmConfig, JointGeometry, ServoConfig


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("info", help="show an arm config: joints, limits, servos, reach",
                              description="Show an arm config as a table (values in the "
                              "config's own units), its DOF and its reach.")
    p.add_argument("config", metavar="CONFIG", help="config file or bundled name (e.g. so101)")
    p.set_defaults(func=run_info)

    p = subparsers.add_parser("fk", help="forward kinematics: tool pose for joint values",
                              description="Tool pose (metres, roll-pitch-yaw radians) for a "
                              "joint vector. Bare joint values are radians (metres for "
                              "prismatic joints); --deg / --mm change that, and each value may "
                              "carry its unit (45deg, 0.8rad, 20mm).")
    add_joint_source(p)
    p.add_argument("--json", action="store_true",
                   help='print {"position", "rpy", "matrix", "frames"} as JSON (m, rad)')
    p.add_argument("--strict", action="store_true",
                   help="a value outside the joint limits is an error (exit 3), not a warning")
    p.set_defaults(func=run_fk)

    p = subparsers.add_parser("urdf", help="export an arm config as URDF (kinematics only)",
                              description="Write the config's chain as a URDF (links without "
                              "geometry) to stdout or a file, for any URDF viewer.")
    p.add_argument("config", metavar="CONFIG", help="config file or bundled name (e.g. so101)")
    p.add_argument("--output", "-o", metavar="FILE", help="write to FILE instead of stdout")
    p.set_defaults(func=run_urdf)


# ------------------------------------------------------------------------------ fk
def add_joint_source(p: argparse.ArgumentParser,
                     mm_help: str = "bare prismatic joint values in millimetres") -> None:
    """CONFIG and one joint vector: ``--joints Q...`` or ``--pose NAME``, with --deg / --mm."""
    p.add_argument("config", metavar="CONFIG", help="config file or bundled name (e.g. so101)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--joints", "-j", nargs="+", type=units.token, metavar="Q",
                     help="one value per joint, in chain order")
    src.add_argument("--pose", metavar="NAME", help="a named pose of the config (home, park, ...)")
    units.add_unit_switches(p, deg_help="bare revolute joint values in degrees", mm_help=mm_help)


def _joint_vector(cfg: ArmConfig, args: argparse.Namespace) -> tuple[np.ndarray, list[str]]:
    """The joints (SI) and the unit each is reported in: the unit typed, else the default."""
    d = units.Defaults.of(args)
    types = [j.type for j in cfg.joints]
    if args.pose is not None:
        return cfg.pose(args.pose), [d.unit_of(t) for t in types]
    values = list(args.joints)
    if len(values) != cfg.dof:
        names = ", ".join(cfg.joint_names)
        raise ArgumentError(f"--joints: {cfg.name} has {cfg.dof} joints ({names}), got "
                          f"{len(values)} value(s)")
    q, typed = units.joints(values, types, d)
    units.check_plausible_joints(q, values, types, cfg.joint_names, cfg.chain.limits, d)
    return q, typed


def _check_limits(cfg: ArmConfig, q: np.ndarray, typed: list[str], strict: bool) -> None:
    """Warn (or with ``strict`` refuse) a joint outside its limits, in the unit it was typed."""
    for name, value, lo, hi in cfg.chain.limit_violations(q):
        unit = typed[cfg.joint_names.index(name)]
        v, a, b = (units.in_unit(x, unit) for x in (value, lo, hi))
        text = (f"joint {name} = {v:g} {unit} is outside its limits [{a:.4g}, {b:.4g}] {unit}")
        if strict:
            raise JointLimitError(text, joint=name, value=value, limits=(lo, hi))
        print(f"armctl: warning: {text}", file=sys.stderr)


def run_fk(args: argparse.Namespace) -> int:
    from armctl.config import load_config
    from armctl.kinematics.spatial import matrix_to_rpy

    cfg = load_config(args.config)
    q, typed = _joint_vector(cfg, args)
    _check_limits(cfg, q, typed, args.strict)
    frames = cfg.chain.fk_frames(q)
    T = frames[-1]
    rpy = matrix_to_rpy(T[:3, :3])
    if args.json:
        out = {"position": [float(v) for v in T[:3, 3]], "rpy": [float(v) for v in rpy],
               "matrix": T.tolist(), "frames": frames.tolist()}
        print(json.dumps(out))
        return 0
    x, y, z = T[:3, 3]
    print(f"{cfg.name}: tool pose (world frame)")
    print(f"  position  x {x:+.6f}  y {y:+.6f}  z {z:+.6f}  m")
    print(f"  rpy       roll {rpy[0]:+.6f}  pitch {rpy[1]:+.6f}  yaw {rpy[2]:+.6f}  rad"
          f"   ({math.degrees(rpy[0]):+.3f}, {math.degrees(rpy[1]):+.3f}, "
          f"{math.degrees(rpy[2]):+.3f} deg)")
    print("            (roll-pitch-yaw about the fixed x, y, z axes; not the approach pitch)")
    print("  matrix    (rotation | position m)")
    for row in T:
        print("    " + "  ".join(f"{v:+.6f}" for v in row))
    return 0


# ---------------------------------------------------------------------------- info
def _geometry_text(cfg: ArmConfig, g: JointGeometry) -> str:
    u = cfg.units
    L = u.length_scale
    A = u.angle_scale
    if g.dh is not None:
        a, alpha, d, theta = g.dh
        return (f"a={a / L:g} {u.length} alpha={alpha / A:g} {u.angle} d={d / L:g} {u.length} "
                f"theta={theta / A:g} {u.angle}")
    # a joint's geometry is given by its DH row or by its origin: no DH row, so an origin
    (xyz, rpy) = cast("tuple[tuple[float, ...], tuple[float, ...]]", g.origin)
    text = (f"xyz=({', '.join(f'{v / L:g}' for v in xyz)}) {u.length} "
            f"rpy=({', '.join(f'{v / A:g}' for v in rpy)}) {u.angle}")
    if g.axis is not None:
        text += f" axis=({', '.join(f'{v:g}' for v in g.axis)})"
    if g.parent:
        text += f" parent={g.parent}"
    return text


def _table(rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for k, r in enumerate(rows):
        lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
        if k == 0:
            lines.append("  " + "  ".join("-" * w for w in widths))
    return lines


def _servo_text(s: ServoConfig | None) -> str:
    if s is None:
        return "-"
    text = f"{s.id} {s.model}"
    if s.direction != 1:
        text += " rev"
    if s.gear_ratio != 1.0:
        text += f" x{s.gear_ratio:g}"
    if s.shadow is not None:
        text += f" +shadow {s.shadow.id} ({s.shadow.mode})"
    return text


def run_info(args: argparse.Namespace) -> int:
    from armctl.config import load_config

    cfg = load_config(args.config)
    u = cfg.units
    print(f"{cfg.name}: {cfg.description}")
    print(f"  file        {cfg.path}")
    print(f"  units       length {u.length}, angle {u.angle}   convention {cfg.convention}")
    print(f"  bus         {cfg.bus.protocol} at {cfg.bus.baudrate} bit/s, "
          f"{len(cfg.servo_ids())} servo(s)")
    print(f"  DOF         {cfg.dof}")
    moving = {j.name: j for j in cfg.joints}
    rows = [["#", "joint", "type", "geometry", "limits", "max vel", "servo"]]
    k = 0
    for g in cfg.geometry:
        j = moving.get(g.name)
        if j is None:  # fixed joint or side branch
            rows.append(["", g.name, g.type, _geometry_text(cfg, g), "", "", ""])
            continue
        k += 1
        unit = u.joint_unit(j.type)
        lo, hi = (u.to_file(v, j.type) for v in j.limits)
        rows.append([str(k), j.name, j.type, _geometry_text(cfg, g), f"[{lo:g}, {hi:g}] {unit}",
                     f"{u.to_file(j.max_velocity, j.type):g} {unit}/s", _servo_text(j.servo)])
    print()
    for line in _table(rows):
        print(line)
    if cfg.gripper is not None:
        grip = cfg.gripper
        unit = u.joint_unit(grip.type)
        lo, hi = (u.to_file(v, grip.type) for v in grip.limits)
        print(f"\n  gripper     {grip.name} ({grip.type}) [{lo:g}, {hi:g}] {unit}, open "
              f"{u.to_file(grip.open, grip.type):g} {unit}, closed "
              f"{u.to_file(grip.closed, grip.type):g} {unit}, servo {_servo_text(grip.servo)}")
    if cfg.poses:
        print()
        for name, q in cfg.poses.items():
            vals = ", ".join(f"{u.to_file(v, j.type):g}" + (
                f" {u.length}" if j.type == "prismatic" else "") for v, j in zip(q, cfg.joints))
            print(f"  pose {name:<8} [{vals}] {u.angle}")
    from armctl.kinematics.reach import arm_reach

    print(f"\n  reach       {arm_reach(cfg.chain):.3f} m from the shoulder "
          "(docs/kinematics.md: Reach)")
    return 0


# ---------------------------------------------------------------------------- urdf
def run_urdf(args: argparse.Namespace) -> int:
    from armctl.config import load_config
    from armctl.kinematics.urdf import chain_to_urdf

    cfg = load_config(args.config)
    velocities = {j.name: j.max_velocity for j in cfg.joints}
    if cfg.gripper is not None:
        velocities[cfg.gripper.name] = cfg.gripper.max_velocity
    text = chain_to_urdf(cfg.chain, robot_name=cfg.name, velocities=velocities)
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as fh:
                fh.write(text)
        except OSError as exc:
            raise ConfigError(f"cannot write: {exc}", path=args.output) from None
        print(f"wrote {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0
