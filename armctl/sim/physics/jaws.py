"""Revolute jaws' gripping faces (SO-101, Koch): where a box touches them.

An arm's physics file (``armctl/data/physics/<arm>.toml``) may give a ``[jaws]`` table: the
flat gripping faces of the fixed jaw and of the moving one, each face a rectangle of four
corners in order around it (m), in the frame of the body the fixed jaw belongs to (the
gripper joint's parent) with the moving jaw at its joint's zero. Each face touches through
a sphere at each corner, set into the jaw by its radius so its surface is the face
(one contact per sphere: few and steady, what a held grasp costs to step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armctl.errors import ConfigError
from armctl.sim.physics.inertia import read_table, toml_list, toml_number, toml_numbers

Face = tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class Jaws:
    """The ``[jaws]`` table: ``fixed`` and ``moving`` faces (4 corners each, m, parent frame,
    jaw at zero), ``sphere_radius`` m, and ``palm`` (m, parent frame): where the wrist's
    capsule ends, above the faces, so the space between the jaws is free."""

    fixed: tuple[Face, ...]
    moving: tuple[Face, ...]
    sphere_radius: float
    palm: tuple[float, float, float]

    def spheres(self, moving: bool) -> list[np.ndarray]:
        """Sphere centres (m, parent frame, jaw at zero) of the fixed or the moving jaw:
        each corner moved ``sphere_radius`` inward along both edges and into the jaw."""
        mine, other = (self.moving, self.fixed) if moving else (self.fixed, self.moving)
        target = np.mean([np.mean(f, axis=0) for f in other], axis=0)
        r = self.sphere_radius
        out = []
        for face in mine:
            c = np.asarray(face, dtype=float)
            n = np.cross(c[1] - c[0], c[3] - c[0])
            n /= np.linalg.norm(n)
            if np.dot(target - c.mean(axis=0), n) < 0:
                n = -n  # toward the other jaw
            for k in range(4):
                a, b = c[k - 1] - c[k], c[(k + 1) % 4] - c[k]
                out.append(c[k] + r * (a / np.linalg.norm(a) + b / np.linalg.norm(b) - n))
        return out


def _face(value: object) -> Face:
    try:
        corners = [toml_numbers(p, 3) for p in toml_list(value, 4)]
    except ValueError:
        raise ValueError("a face is 4 corners [x, y, z]") from None
    return tuple((x, y, z) for x, y, z in corners)


def load_jaws(path: str | Path) -> Jaws | None:
    """The ``[jaws]`` table of physics file ``path`` (None: the file has none)."""
    p = Path(path)
    table = read_table(p, "jaws", "jaws")
    if table is None:
        return None
    try:
        px, py, pz = toml_numbers(table["palm"], 3)
        out = Jaws(tuple(_face(f) for f in toml_list(table["fixed"])),
                   tuple(_face(f) for f in toml_list(table["moving"])),
                   toml_number(table["sphere_radius"]), (px, py, pz))
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{p}: [jaws] needs fixed and moving (lists of faces, each 4 "
                          "corners [x, y, z] m), sphere_radius m and palm [x, y, z] m "
                          f"({exc})") from exc
    nums = [v for f in out.fixed + out.moving for c in f for v in c]
    if not out.fixed or not out.moving or not all(math.isfinite(v) for v in nums) \
            or not 0 < out.sphere_radius < 0.01:
        raise ConfigError(f"{p}: [jaws] needs at least one face per jaw, finite corners and "
                          "a sphere_radius between 0 and 0.01 m")
    return out
