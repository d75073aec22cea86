"""Recognise the arm families that have closed-form IK, from the chain's geometry alone.

The joint axes and points at q = 0 (from the compiled :class:`KinModel`, i.e. from the chain's
``fk_frames``) decide the family — never joint names:

* ``planar``      2 or 3 parallel revolute joints, nothing else (the textbook planar arm);
* ``yaw_planar``  a yaw joint, then 2 or 3 pitch joints parallel to each other and perpendicular
                  to it, then optionally one roll joint perpendicular to the pitch axes
                  (SO-101, Koch, OpenManipulator-X, PincherX);
* ``spherical``   yaw + 2 pitch joints + three wrist axes through one point (Puma 560, WidowX 250);
* ``ur``          yaw + 3 pitch joints + a joint perpendicular to them + a last joint whose
                  axis meets the fifth (the Universal Robots family).

Geometry is expressed in the "shoulder frame" S: origin on the first axis, z along it (planar:
z is any direction in the plane), y along the pitch axes. Coordinates in the vertical plane are
complex numbers x + i z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from armctl.kinematics.ik.model import KinModel

__all__ = ["ArmGeometry", "detect_geometry"]

ANGLE_TOL = 1e-4  # rad: axes this close to parallel/perpendicular count as such (then polished)
LENGTH_TOL = 1e-4  # m: wrist axes this close to a common point count as intersecting
# rad / m: geometry this close to a family is exact (no polishing), and a spherical wrist this
# close to perpendicular axes gets the ZYZ closed form; wide enough for files that write π/2
# with 9-11 digits (1.570796327 is 2e-10 off), far below any tolerance of the IK itself
EXACT_TOL = 1e-9


@dataclass
class ArmGeometry:
    """What the closed-form solvers need, all in the shoulder frame S at q = 0."""

    family: str
    S: np.ndarray  # world←S 4x4
    has_yaw: bool
    pitch: list[int]  # joint indices of the pitch joints
    signs: np.ndarray  # +1/-1 per pitch joint: axis = sign * y_S
    pivots: list[complex]  # pitch axis positions in the S x-z plane
    wrist: list[int]  # joint indices after the pitch joints
    wrist_axes: np.ndarray  # (len(wrist), 3) unit axes, S frame
    wrist_points: np.ndarray  # (len(wrist), 3) points on them, S frame
    tip_p: np.ndarray  # TCP position at q = 0, S frame
    tip_R: np.ndarray  # TCP rotation at q = 0, S frame
    centre: np.ndarray | None = None  # spherical wrist centre / UR 5-6 axis crossing, S frame
    zyz: tuple | None = None  # spherical wrist with perpendicular axes: (W0, Ry(δ), δ)
    exact: bool = True  # False when the tolerances above were needed (answers get polished)
    notes: list[str] = field(default_factory=list)

    def to_s(self, p: np.ndarray, R: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        """A world position (and rotation, if any) in the S frame."""
        Rt = self.S[:3, :3].T
        return Rt @ (p - self.S[:3, 3]), (None if R is None else Rt @ R)

    def up_sign(self, up: np.ndarray) -> float:
        """+1 when S's z axis points along ``up``, else -1."""
        z = self.S[:3, 2]
        return 1.0 if z[0] * up[0] + z[1] * up[1] + z[2] * up[2] >= 0 else -1.0


def _parallel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(np.cross(a, b)))


def _line_distance(p1, a1, p2, a2) -> float:
    n = np.cross(a1, a2)
    nn = np.linalg.norm(n)
    if nn < 1e-9:
        d = p2 - p1
        return float(np.linalg.norm(d - a1 * (d @ a1)))
    return abs(float((p2 - p1) @ n)) / nn


def _common_point(points: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares point nearest to several lines, and its largest distance to them."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for p, a in zip(points, axes):
        P = np.eye(3) - np.outer(a, a)
        A += P
        b += P @ p
    c = np.linalg.lstsq(A, b, rcond=None)[0]
    dist = max(float(np.linalg.norm((c - p) - a * ((c - p) @ a))) for p, a in zip(points, axes))
    return c, dist


def detect_geometry(model: KinModel) -> ArmGeometry | None:
    """The closed-form family of ``model`` (see module doc), or None."""
    n = model.dof
    if n < 2 or model.prismatic.any():
        return None
    P, A = model.points0, model.axes0
    worst = 0.0
    # Planar arm: every joint parallel to the first.
    if n <= 3 and all(_parallel(A[0], A[i]) < ANGLE_TOL for i in range(n)):
        worst = max(_parallel(A[0], A[i]) for i in range(n))
        y = A[0]
        z = _perp(y)
        return _build(model, "planar", P[0], z, y, False, list(range(n)), [], worst)
    # Everything else starts with a yaw joint followed by a run of parallel pitch joints.
    run = [1]
    while run[-1] + 1 < n and _parallel(A[1], A[run[-1] + 1]) < ANGLE_TOL:
        run.append(run[-1] + 1)
    if len(run) < 2 or abs(float(A[0] @ A[1])) > ANGLE_TOL:
        return None
    worst = max([abs(float(A[0] @ A[1]))] + [_parallel(A[1], A[i]) for i in run])
    y = A[1] - A[0] * float(A[0] @ A[1])
    wrist = list(range(run[-1] + 1, n))
    k, w = len(run), len(wrist)
    if (k, w) in ((2, 0), (3, 0)):
        family = "yaw_planar"
    elif (k, w) == (3, 1) and abs(float(A[wrist[0]] @ y) / np.linalg.norm(y)) < ANGLE_TOL:
        family = "yaw_planar"
        worst = max(worst, abs(float(A[wrist[0]] @ y) / np.linalg.norm(y)))
    elif (k, w) == (2, 3):
        _, d = _common_point(P[wrist], A[wrist])
        if d > LENGTH_TOL or _parallel(A[wrist[0]], A[wrist[1]]) < 0.1 \
                or _parallel(A[wrist[1]], A[wrist[2]]) < 0.1:
            return None
        family = "spherical"
        worst = max(worst, d)
    elif (k, w) == (3, 2):
        a5, a6 = A[wrist[0]], A[wrist[1]]
        ortho = abs(float(a5 @ y) / np.linalg.norm(y))
        d = _line_distance(P[wrist[0]], a5, P[wrist[1]], a6)
        if ortho > ANGLE_TOL or d > LENGTH_TOL or _parallel(a5, a6) < 0.1:
            return None
        family = "ur"
        worst = max(worst, ortho, d)
    else:
        return None
    return _build(model, family, P[0], A[0], y, True, run, wrist, worst)


def _perp(v: np.ndarray) -> np.ndarray:
    h = np.array([0.0, 0.0, 1.0]) if abs(v[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    z = h - v * float(h @ v)
    return z / np.linalg.norm(z)


def _build(model: KinModel, family: str, origin, z, y, has_yaw: bool, pitch: list[int],
           wrist: list[int], worst: float) -> ArmGeometry:
    z = np.asarray(z, float) / np.linalg.norm(z)
    y = np.asarray(y, float) - z * float(np.dot(y, z))
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    S = np.eye(4)
    S[:3, 0], S[:3, 1], S[:3, 2], S[:3, 3] = x, y, z, origin
    Rs = S[:3, :3]
    to_s = lambda p: Rs.T @ (p - origin)  # noqa: E731
    P, A = model.points0, model.axes0
    signs = np.array([1.0 if float(A[i] @ y) > 0 else -1.0 for i in pitch])
    pivots = [complex(*to_s(P[i])[[0, 2]]) for i in pitch]
    geo = ArmGeometry(
        family=family, S=S, has_yaw=has_yaw, pitch=pitch, signs=signs, pivots=pivots,
        wrist=wrist,
        wrist_axes=np.array([Rs.T @ A[i] for i in wrist]).reshape(-1, 3),
        wrist_points=np.array([to_s(P[i]) for i in wrist]).reshape(-1, 3),
        tip_p=to_s(model.tip0[:3, 3]), tip_R=Rs.T @ model.tip0[:3, :3],
        exact=worst < EXACT_TOL,
    )
    if family == "spherical":
        c, _ = _common_point(geo.wrist_points, geo.wrist_axes)
        geo.centre = c
        u4, u5, u6 = geo.wrist_axes
        if abs(float(u4 @ u5)) < EXACT_TOL and abs(float(u5 @ u6)) < EXACT_TOL:
            # wrist frame W0 (z = u4, y = u5): u6 = (sin δ, 0, cos δ) there, so the wrist
            # rotation is W0 Rz(q4) Ry(q5 + δ) Rz(q6) Ry(-δ) W0ᵀ: ZYZ Euler angles.
            W0 = np.column_stack([np.cross(u5, u4), u5, u4])
            delta = math.atan2(float(u6 @ W0[:, 0]), float(u6 @ u4))
            cd, sd = math.cos(delta), math.sin(delta)
            geo.zyz = (W0, np.array([[cd, 0.0, sd], [0.0, 1.0, 0.0], [-sd, 0.0, cd]]), delta)
    elif family == "ur":
        geo.centre = _closest_on_first(geo.wrist_points[0], geo.wrist_axes[0],
                                       geo.wrist_points[1], geo.wrist_axes[1])
    if not geo.exact:
        geo.notes.append(f"geometry matches the {family} family to {worst:.1e}; "
                         "closed-form answers are polished numerically")
    return geo


def _closest_on_first(p1, a1, p2, a2) -> np.ndarray:
    """Point on line 1 closest to line 2 (their crossing when they meet)."""
    w = p1 - p2
    b = float(a1 @ a2)
    d, e = float(a1 @ w), float(a2 @ w)
    den = 1.0 - b * b
    t = (b * e - d) / den if den > 1e-12 else 0.0
    return p1 + t * a1
