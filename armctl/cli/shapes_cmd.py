"""``armctl shapes URDF``: a URDF's ``<collision>`` elements as ``[[link]]`` collision shapes.

    armctl shapes my_arm.urdf --mesh-dir meshes/ > shapes.toml

Prints TOML to paste into an arm config (metres, radians, each shape in the frame of the moving
joint that carries it, named by the URDF's joint names): boxes and spheres as they are, cylinders
and capsules as capsules, meshes as covering capsules (STL read with numpy; DAE, OBJ, ... with
trimesh: ``pip install armctl-servos[mesh]``). Links that get no shape are named on stderr with
the reason; exit 0 when at least one link has shapes, 2 when none has.
"""

from __future__ import annotations

import argparse
import sys

from armctl.errors import ArgumentError, ConfigError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("shapes", help="import a URDF's collision shapes as [[link]] TOML",
                              description="Print a URDF's <collision> geometry as armctl "
                              "[[link]] collision shapes; meshes become covering capsules.")
    p.add_argument("urdf", help="URDF file (expand a .xacro first)")
    p.add_argument("--mesh-dir", action="append", default=[], metavar="DIR",
                   help="where the meshes are (found by file name; repeatable)")
    p.add_argument("--joints", nargs="+", default=None, metavar="NAME",
                   help="the arm's moving joints (URDF names; default all): links moved by any "
                   "other joint (fingers) get no shapes")
    p.add_argument("--most", type=int, default=3, metavar="N",
                   help="covering capsules per mesh at most (default 3)")
    p.set_defaults(func=run_shapes)


def run_shapes(args: argparse.Namespace) -> int:
    from armctl.kinematics.urdf_collision import shapes_from_urdf, shapes_toml

    if args.most < 1:
        raise ArgumentError(f"--most must be >= 1, got {args.most}")
    imported = shapes_from_urdf(args.urdf, joints=args.joints, mesh_dirs=args.mesh_dir,
                                most=args.most)
    for link, why in imported.lacking:
        print(f"armctl shapes: link {link!r} has no shape: {why}", file=sys.stderr)
    if not imported.links:
        raise ConfigError(f"{args.urdf}: no link got a collision shape (see above)")
    print(f"# Collision shapes imported by `armctl shapes` from {args.urdf}")
    print(shapes_toml(imported))
    return 0
