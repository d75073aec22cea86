"""Sliding fingers driven by a gripper servo's horn through a linkage (Interbotix X-series).

The horn turns a crank of radius ``r``; a rod of length ``L`` joins the crank pin to a finger
that slides along a straight rail through the horn's axis (a crank-slider). With the horn at
``q`` rad (0: the pin across the rail) the pin sits ``r sin q`` along the rail and
``r cos q`` off it, so the finger is ``r sin q + sqrt(L^2 - (r cos q)^2)`` m from the centre.
One such rod per finger, on opposite ends of the horn: both fingers travel alike, mirrored.

An arm's physics file (``armctl/data/physics/<arm>.toml``) describes the mechanism in a
``[fingers]`` table (sources beside it); :func:`load_fingers` reads it. Units m, rad; the
finger frame is the vendor's: x along the tool, y the slide (toward the first finger).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armctl.errors import ConfigError
from armctl.sim.physics.inertia import read_table, toml_list, toml_number, toml_numbers

# MuJoCo couples two joints by a polynomial of degree 4 at most (its joint equality)
COUPLING_DEGREE = 4


@dataclass(frozen=True)
class Linkage:
    """A crank-slider: crank (horn) radius ``horn_radius`` m, rod ``arm_length`` m."""

    horn_radius: float
    arm_length: float

    def travel(self, q: float | np.ndarray) -> float | np.ndarray:
        """Finger distance from the centre (m) with the horn at ``q`` rad."""
        along = self.horn_radius * np.sin(q)
        across = self.horn_radius * np.cos(q)
        return along + np.sqrt(self.arm_length ** 2 - across ** 2)

    def coupling(self, lo: float, hi: float) -> tuple[float, ...]:
        """Coefficients c0..c4 (m / rad^k) of the least-squares polynomial travel(q) over the
        horn's range ``lo``..``hi`` rad, and nothing else: MuJoCo's joint coupling."""
        q = np.linspace(lo, hi, 256)
        coef = np.polynomial.polynomial.polyfit(q, self.travel(q), COUPLING_DEGREE)
        return tuple(float(c) for c in coef)


@dataclass(frozen=True)
class Fingers:
    """The ``[fingers]`` table of an arm's physics file.

    ``horn``: the gripper joint whose servo drives them; ``names``: the two fingers (their
    masses are ``[links.<name>]`` in the same file, in the finger frame at travel 0);
    ``origin``: the finger frame's origin in the tool frame (m; same axes as the tool);
    ``travel``: the rail's stops (m from the centre); ``pad_x``: where the pad's gripping
    face runs along x (m, finger frame); ``pad_inset``: how far the face lies inward of the
    finger's travel (m); ``pad_height``: its extent along z (m); ``pad_thickness`` (m).
    """

    horn: str
    names: tuple[str, str]
    origin: tuple[float, float, float]
    linkage: Linkage
    travel: tuple[float, float]
    pad_x: tuple[float, float]
    pad_inset: float
    pad_height: float
    pad_thickness: float


def load_fingers(path: str | Path) -> Fingers | None:
    """The ``[fingers]`` table of physics file ``path`` (None: the file has none)."""
    p = Path(path)
    table = read_table(p, "fingers", "fingers")
    if table is None:
        return None
    try:
        left, right = (str(n) for n in toml_list(table["names"], 2))
        ox, oy, oz = toml_numbers(table["origin"], 3)
        lo, hi = toml_numbers(table["travel"], 2)
        x0, x1 = toml_numbers(table["pad_x"], 2)
        out = Fingers(str(table["horn"]), (left, right), (ox, oy, oz),
                      Linkage(toml_number(table["horn_radius"]), toml_number(table["arm_length"])),
                      (lo, hi), (x0, x1), toml_number(table["pad_inset"]),
                      toml_number(table["pad_height"]), toml_number(table["pad_thickness"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{p}: [fingers] needs horn, names (2), origin [x, y, z] m, "
                          "horn_radius m, arm_length m, travel [lo, hi] m, pad_x [x0, x1] m, "
                          f"pad_inset m, pad_height m, pad_thickness m ({exc})") from exc
    sizes = [out.linkage.horn_radius, out.linkage.arm_length, out.pad_height,
             out.pad_thickness, hi - lo, x1 - x0]
    if not all(math.isfinite(v) and v > 0 for v in sizes) \
            or out.linkage.arm_length <= out.linkage.horn_radius:
        raise ConfigError(f"{p}: [fingers] sizes must be finite and > 0 (travel and pad_x "
                          "rising), and the rod longer than the horn's radius")
    return out
