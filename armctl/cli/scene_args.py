"""``--obstacle KIND NAME NUMBERS...``: scene obstacles from the command line (base frame).

    --obstacle box block 0.06 0.1 0.06 0.32 0 0.03      size x y z, then centre x y z
    --obstacle cylinder post 0.02 0.3 0.25 0.1 0.15     radius, length, then centre x y z
    --obstacle sphere ball 30mm 0.3 0 0.1               radius, then centre x y z

Lengths follow the one command-line rule (bare numbers are metres, ``--mm`` or a unit such as
``30mm`` change that); the shapes stand upright in the base frame. Each is checked like a
config's ``[[obstacle]]`` (sizes, not inside the base) before anything is written.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from armctl.cli import units
from armctl.errors import ArgumentError

if TYPE_CHECKING:  # pragma: no cover
    from armctl.armlike import SceneLike

#: how many lengths each kind takes after its name
_COUNTS = {"box": 6, "cylinder": 5, "sphere": 4}


def add_obstacle_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--obstacle", nargs="+", action="append", default=[],
                        metavar="KIND NAME ...",
                        help="a fixed obstacle (base frame): 'box NAME SX SY SZ X Y Z', "
                        "'cylinder NAME R LENGTH X Y Z' or 'sphere NAME R X Y Z' "
                        "(repeatable; lengths in m unless --mm or a unit)")


def apply_obstacles(scene: SceneLike, args: argparse.Namespace) -> None:
    """Add every ``--obstacle`` of ``args`` to ``scene`` (a ConfigError on a bad one)."""
    d = units.Defaults.of(args)
    for words in getattr(args, "obstacle", []) or []:
        kind = str(words[0])
        if kind not in _COUNTS or len(words) < 2:
            raise ArgumentError(f"--obstacle: start with box, cylinder or sphere and a name, got "
                                f"{' '.join(map(str, words))!r}")
        name, nums = str(words[1]), words[2:]
        if len(nums) != _COUNTS[kind]:
            raise ArgumentError(f"--obstacle {kind} {name}: expected {_COUNTS[kind]} lengths, got "
                                f"{len(nums)}")
        try:
            toks = [units.token(t) for t in nums]
        except argparse.ArgumentTypeError as exc:
            raise ArgumentError(f"--obstacle {kind} {name}: {exc}") from None
        v = [units.length(t, d, f"--obstacle {kind} {name}") for t in toks]
        if kind == "box":
            scene.add_box(name, size=v[:3], center=v[3:])
        elif kind == "cylinder":
            scene.add_cylinder(name, radius=v[0], length=v[1], center=v[2:])
        else:
            scene.add_sphere(name, radius=v[0], center=v[1:])
