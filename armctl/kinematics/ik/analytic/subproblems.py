"""Closed-form building blocks: the two-link planar arm and the Paden–Kahan subproblems.

Planar vectors are complex numbers ``x + i z`` in the arm's vertical plane; a rotation by ψ
(counter-clockwise in that plane) is multiplication by ``exp(iψ)``. Rotation helpers work on plain
3-vectors through the origin (all axes here pass through a common point the caller subtracted).
"""

from __future__ import annotations

import math

from armctl.kinematics.ik import _cf_core
from armctl.kinematics.ik._cf_core import wrap

__all__ = ["pk1", "pk2", "two_link", "two_link_margin", "wrap"]


def two_link_margin(D: complex, l1: complex, l2: complex) -> float:
    """How far (m) the point D lies outside the annulus the two links can reach (<= 0: inside)."""
    return _cf_core.two_link_margin(abs(D), abs(l1), abs(l2))


def two_link(D: complex, l1: complex, l2: complex, slack: float = 1e-9
             ) -> list[tuple[float, float]]:
    """Both elbow solutions (ψa, ψb) of ``D = e^{iψa} (l1 + e^{iψb} l2)``.

    ``l1`` and ``l2`` are the two link vectors at zero joint angles (any direction, so link
    offsets such as an L-shaped upper arm are handled exactly). Returns [] when |D| is outside
    the reachable annulus by more than ``slack`` metres; on the boundary both branches coincide.
    The closed forms' core computes it (:func:`armctl.kinematics.ik._cf_core.two_link`).
    """
    out = [0.0] * 4
    k = _cf_core.two_link(D.real, D.imag, l1.real, l1.imag, l2.real, l2.imag, slack, out)
    return [(out[2 * i], out[2 * i + 1]) for i in range(k)]


# Small-vector maths in plain floats: numpy's per-call cost dwarfs 3-element arithmetic.
def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def pk1(w, p, q, default: float = 0.0) -> float:
    """Paden–Kahan subproblem 1: the angle θ with ``rotation_about(w, θ) p ≈ q`` (least squares).

    When p (or q) is parallel to w every θ fits; ``default`` is returned then (the caller
    passes the seed's value, so a singular wrist keeps its current angle). The closed forms'
    core computes it (:func:`armctl.kinematics.ik._cf_core.pk1`).
    """
    return _cf_core.pk1(w, p, q, default)


def pk2(w1, w2, p, q, defaults: tuple[float, float] = (0.0, 0.0)) -> list[tuple[float, float]]:
    """Paden–Kahan subproblem 2: all (θ1, θ2) with ``R(w1, θ1) R(w2, θ2) p = q``
    (``R`` is :func:`armctl.kinematics.spatial.rotation_about`).

    Axes through the origin, not parallel. Returns 0, 1 (tangent) or 2 solutions.
    """
    a12 = _dot(w1, w2)
    den = a12 * a12 - 1.0
    if abs(den) < 1e-12:
        return []
    u, v = _dot(w2, p), _dot(w1, q)
    alpha = (a12 * u - v) / den
    beta = (a12 * v - u) / den
    cr = _cross(w1, w2)
    g2 = (_dot(p, p) - alpha * alpha - beta * beta - 2.0 * alpha * beta * a12) / _dot(cr, cr)
    if g2 < -1e-9:
        return []
    g = math.sqrt(max(g2, 0.0))
    out = []
    for gamma in ((g, -g) if g > 0.0 else (0.0,)):
        c = tuple(alpha * w1[i] + beta * w2[i] + gamma * cr[i] for i in range(3))
        out.append((pk1(w1, c, q, defaults[0]), pk1(w2, p, c, defaults[1])))
    return out
