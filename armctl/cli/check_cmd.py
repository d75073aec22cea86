"""``armctl check CONFIG --joints ...``: the nearest pairs of collision shapes at a joint vector.

    armctl check so101 --pose home
    armctl check so101 --joints 0 -45 45 30 0 --deg --json
    armctl check so101 --pose home --obstacle box block 0.06 0.1 0.06 0.32 0 0.03

Reads nothing from a bus and moves nothing: it loads the config, poses its link shapes (and the
table and the obstacles) and prints the closest pairs with their gaps. Exit 0 when every pair
keeps the clearance, 3 when one does not (the verdict a motion would get).
"""

from __future__ import annotations

import argparse
import json

from armctl.cli.kinematics_cmds import _check_limits, _joint_vector, add_joint_source
from armctl.cli.scene_args import add_obstacle_arg, apply_obstacles
from armctl.errors import ArgumentError, ConfigError

EXIT_COLLIDES = 3


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("check", help="collision check: nearest pairs of shapes at joints",
                              description="The nearest pairs of the arm's collision shapes "
                              "(itself, the table, obstacles) at a joint vector, with their gaps "
                              "(mm). Exit 3 when a pair is within the clearance.")
    add_joint_source(p, mm_help="bare lengths in millimetres")
    add_obstacle_arg(p)
    p.add_argument("--top", type=int, default=5, metavar="N", help="pairs to print (default 5)")
    p.add_argument("--json", action="store_true",
                   help='print {"clear", "clearance", "pairs": [{"a", "b", "distance"}]} (m)')
    p.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    from armctl.config import load_config
    from armctl.motion.safety import Scene

    cfg = load_config(args.config)
    q, typed = _joint_vector(cfg, args)
    _check_limits(cfg, q, typed, strict=False)
    scene = Scene(cfg)
    apply_obstacles(scene, args)
    if scene.guard is None:
        raise ConfigError(f"{cfg.name} declares no collision shapes ([[link]] in its config): "
                          "nothing to check", key="link")
    if args.top < 1:
        raise ArgumentError(f"--top must be >= 1, got {args.top}")
    g = scene.guard
    pairs = g.nearest(q, args.top)
    clear = g.violation(q) is None
    if args.json:
        print(json.dumps({"clear": clear, "clearance": g.clearance,
                          "pairs": [{"a": a, "b": b, "distance": d} for a, b, d in pairs]}))
        return 0 if clear else EXIT_COLLIDES
    print(f"{cfg.name}: {'clear' if clear else 'IN COLLISION'} (clearance "
          f"{g.clearance * 1000:.1f} mm), nearest pairs:")
    width = max(len(a) for a, _, _ in pairs)
    for a, b, d in pairs:
        flag = "" if d >= g.clearance else ("   < clearance" if d > 0 else "   CONTACT")
        print(f"  {a.ljust(width)}  {b}  {d * 1000:+.1f} mm{flag}")
    return 0 if clear else EXIT_COLLIDES
