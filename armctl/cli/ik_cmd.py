"""``armctl ik CONFIG --position X Y Z [--rpy R P Y | --pitch P | --axis X Y Z] ...``.

Solves inverse kinematics for one target on a config (path or bundled name) and prints the
joint values. Exit 0 on success; 3 when the target is unreachable, with the reason on stderr.
``--json`` prints ``{"success", "joints", "position_error", "orientation_error", "iterations",
"method", "message", "diagnosis"}`` in SI units (rad, m) whatever ``--deg`` / ``--mm`` say
(``diagnosis``: null when solved, else why not, see armctl.kinematics.ik.diagnose). Bare numbers
follow the CLI's one rule (armctl.cli.units): metres and radians, ``--mm`` / ``--deg`` for the
command, or a unit on the value (``200mm``, ``90deg``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING

from armctl.cli import units
from armctl.errors import ArgumentError, ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Sequence

    import numpy as np

    from armctl.config_types import ArmConfig
    from armctl.kinematics.chain import Chain
    from armctl.kinematics.ik import IKResult
    from armctl.kinematics.ik.tasks import IKTargetLike

METHODS = ("auto", "analytic", "lm", "pinv", "jt", "ccd")
TASKS = ("auto", "pose", "position", "position+pitch", "position+axis")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "ik", help="inverse kinematics: joint values for a tool position / pose",
        description="Joint values (inside the limits) that put the tool at a target, or an "
        "honest 'unreachable' (exit 3). Bare lengths in metres and angles in radians (--mm / "
        "--deg change that); any value may carry its unit: 200mm, 0.2m, 90deg.")
    p.add_argument("config", metavar="CONFIG", help="arm config: a TOML path or a bundled name")
    p.add_argument("--position", nargs=3, type=units.token, required=True,
                   metavar=("X", "Y", "Z"), help="tool position in the world frame (m)")
    orient = p.add_mutually_exclusive_group()
    orient.add_argument("--rpy", nargs=3, type=units.token, metavar=("R", "P", "Y"),
                        help="full orientation, roll pitch yaw about fixed x y z (task pose)")
    orient.add_argument("--pitch", type=units.token, metavar="P",
                        help="approach pitch (not the rpy pitch): 0 horizontal, 90 deg "
                        "straight down (task position+pitch)")
    orient.add_argument("--axis", nargs=3, type=float, metavar=("X", "Y", "Z"),
                        help="direction of the tool z axis (task position+axis)")
    p.add_argument("--roll", type=units.token, metavar="R",
                   help="with --pitch: wrist-roll joint angle (arms with a wrist roll)")
    units.add_unit_switches(p, deg_help="bare angles (rpy, pitch, roll, seed) in degrees, and "
                            "the printed joints", mm_help="bare lengths (position, prismatic "
                            "seed values) in millimetres")
    p.add_argument("--seed", nargs="+", type=units.token, metavar="J",
                   help="start joint values (default: middle of the limits); the nearest "
                   "solution to them wins")
    p.add_argument("--method", choices=METHODS, default="auto", help="solver (default auto)")
    p.add_argument("--task", choices=TASKS, default="auto", help="task (default: from the "
                   "target options)")
    p.add_argument("--json", action="store_true", help="print the result as JSON (SI units)")
    p.add_argument("--plot", metavar="PNG", help="also draw the answer to this image file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from armctl.config import load_config
    from armctl.kinematics.ik import IKInputError, IKTarget, solve_ik
    from armctl.kinematics.spatial import rpy_to_matrix

    cfg = load_config(args.config)
    chain = cfg.chain
    deg = args.deg
    d = units.Defaults.of(args)
    pos = units.lengths(args.position, d, "--position")
    _check_plausible(cfg, chain, pos, args.position, d)
    if args.roll is not None and args.pitch is None:
        raise ArgumentError("--roll needs --pitch (the wrist roll of a position+pitch target)",
                            key="--roll")
    if args.rpy is not None:
        r, p_, y = units.angles(args.rpy, d, "--rpy")
        target: IKTargetLike = IKTarget(pos, rotation=rpy_to_matrix(r, p_, y))
    elif args.pitch is not None:
        pitch = units.angle(args.pitch, d, "--pitch")
        roll = units.angle(args.roll, d, "--roll") if args.roll is not None else None
        target = IKTarget(pos, pitch=pitch, roll=roll)
    elif args.axis is not None:
        target = IKTarget(pos, axis=np.array(args.axis, float))
    else:
        target = pos
    seed = None
    if args.seed is not None:
        if len(args.seed) != chain.dof:
            raise ArgumentError(f"--seed needs {chain.dof} values for {cfg.name} "
                                f"({', '.join(chain.joint_names)}), got {len(args.seed)}",
                                key="--seed")
        seed, _typed = units.joints(args.seed, chain.joint_types, d, "--seed")
    try:
        res = solve_ik(chain, target, seed=seed, task=args.task, method=args.method)
    except IKInputError as exc:
        raise ArgumentError(str(exc)) from exc

    if args.plot:
        _plot(chain, target, res, args.plot, seed)
    if args.json:
        print(json.dumps({
            "success": res.success,
            "joints": [float(v) for v in res.q],
            "position_error": res.position_error,
            "orientation_error": res.orientation_error,
            "iterations": res.iterations,
            "method": res.method,
            "message": res.message,
            "diagnosis": None if res.diagnosis is None else res.diagnosis.as_dict(),
        }))
    else:
        _print_human(cfg, chain, res, deg)
    if not res.success:
        print(f"armctl: unreachable: {res.message}", file=sys.stderr)
        return 3
    return 0


def _check_plausible(cfg: ArmConfig, chain: Chain, pos: np.ndarray,
                     toks: Sequence[units.Typed], d: units.Defaults) -> None:
    """A position whose numbers look like the wrong unit is refused with a hint."""
    import numpy as np

    from armctl.motion.safety import Workspace

    base_pos = np.linalg.solve(chain.base, np.append(pos, 1.0))[:3]
    units.check_plausible_position(base_pos, toks, chain, d, cfg.name, "--position")
    why = Workspace.from_safety(cfg.safety).violation(base_pos)
    if why:  # kinematics answers anyway; a move there would be refused
        print(f"armctl: warning: {why} ([safety] of {cfg.name}: `armctl move` refuses it)",
              file=sys.stderr)


def _print_human(cfg: ArmConfig, chain: Chain, res: IKResult, deg: bool) -> None:
    state = "solved" if res.success else "NOT solved (closest found)"
    print(f"{cfg.name}: {state} by {res.method} ({res.task}), {res.iterations} iteration(s)")
    for name, jt, v in zip(chain.joint_names, chain.joint_types, res.q):
        if jt == "revolute":
            print(f"  {name:<16} {math.degrees(v):10.3f} deg" if deg else
                  f"  {name:<16} {v:10.5f} rad")
        else:
            print(f"  {name:<16} {v:10.5f} m")
    print(f"  position error    {res.position_error * 1000:.4f} mm")
    if res.task != "position":
        print(f"  orientation error {res.orientation_error:.2e} rad")
    if res.success:
        print(f"  {res.message}")


def _plot(chain: Chain, target: IKTargetLike, res: IKResult, path: str,
          seed: np.ndarray | None) -> None:
    try:
        from armctl.viz import draw_ik
    except ImportError as exc:  # the pictures module or matplotlib (the [plot] extra) is missing
        raise ConfigError(f"--plot needs armctl's pictures and matplotlib "
                          f"(pip install 'armctl-servos[plot]'): {exc}", key="--plot") from exc
    draw_ik(chain, target, res, path, seed=seed)
