"""Collision shapes and their distances, vectorised over a path's samples (pure numpy, no policy).

Shapes (SI, metres):

* :class:`Sphere` — a centre and a radius;
* :class:`Capsule` — a segment ``a``–``b`` swept by a radius (a sphere is a capsule with a = b);
* :class:`Box` — a centre, half extents and a rotation (its own axes);
* :class:`Cylinder` — a centre, a rotation whose z is the axis, a radius and a half height;
* :class:`HalfSpace` — ``n · x >= offset`` is free (the table: everything below it is solid).

Every distance is *signed*: the gap between two shapes when apart (exact), and ``<= 0`` when
they touch or overlap (then a penetration measure: the deepest point of one core inside the
other, minus the radii). Exact means the closed forms below, not a sampled or iterated guess,
except against cylinders, whose distance along a segment (convex) is minimised by a search
narrowing a bracket eightfold per round, to 1e-9 of the segment's length.

:class:`CollisionModel` holds an arm's shapes (each carried by one frame of the chain's FK) and
a scene's fixed shapes, and lists every pair worth checking: shapes of different bodies, not
both fixed, and not an allowed pair. :meth:`CollisionModel.distances` takes the frames of
``k`` joint vectors at once (``(k, F, 4, 4)``, world ← frame, e.g. ``ChainModel.frames_batch``)
and returns the ``(k, P)`` signed distances of those pairs; what a distance means (a clearance,
a refusal) is the safety policy's to decide (:mod:`armctl.motion.safety`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from armctl.errors import KinematicsError
from armctl.kinematics import kernels
from armctl.kinematics._collision_codes import EPS as _EPS
from armctl.kinematics.collision_bounds import PairBounds
from armctl.kinematics.collision_screen import ClearScreen
from armctl.kinematics.kernels import note_numpy_calls

if TYPE_CHECKING:  # pragma: no cover
    from armctl.kinematics.model import ChainModel

__all__ = ["Box", "Capsule", "CollisionModel", "Cylinder", "HalfSpace", "Pair", "Sphere",
           "box_box", "box_cylinder", "point_box", "point_cylinder", "posed", "segment_box",
           "segment_cylinder", "segment_segment", "shape_distance", "shape_points"]



# ----------------------------------------------------------------------------- shapes
@dataclass(frozen=True)
class Sphere:
    """A sphere: ``center`` (m, in its frame) and ``radius`` (m)."""

    center: tuple[float, float, float]
    radius: float
    kind = "sphere"


@dataclass(frozen=True)
class Capsule:
    """A capsule: the segment ``a``–``b`` (m, in its frame) swept by ``radius`` (m)."""

    a: tuple[float, float, float]
    b: tuple[float, float, float]
    radius: float
    kind = "capsule"


@dataclass(frozen=True)
class Box:
    """A box: ``center`` (m), ``size`` (full edge lengths along its own axes, m) and
    ``rotation`` (3x3, its frame ← box axes, row-major nested tuples)."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    rotation: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    kind = "box"


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder: ``center`` (m), ``radius`` and ``length`` (m) along the z axis of
    ``rotation`` (3x3, its frame ← cylinder axes)."""

    center: tuple[float, float, float]
    radius: float
    length: float
    rotation: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    kind = "cylinder"


@dataclass(frozen=True)
class HalfSpace:
    """Solid where ``normal · x < offset`` (m): a table top is ``normal = (0, 0, 1)``,
    ``offset = z`` of its surface. Only ever fixed (a scene shape)."""

    normal: tuple[float, float, float]
    offset: float
    kind = "halfspace"


Shape = Sphere | Capsule | Box | Cylinder | HalfSpace


def _size_problems(shape: Shape) -> list[str]:
    """What is wrong with a shape's numbers (empty when nothing is)."""
    out = []
    vals: dict[str, Iterable[float]] = {}
    if isinstance(shape, Sphere):
        vals = {"center": shape.center, "radius": [shape.radius]}
    elif isinstance(shape, Capsule):
        vals = {"a": shape.a, "b": shape.b, "radius": [shape.radius]}
    elif isinstance(shape, Box):
        vals = {"center": shape.center, "size": shape.size}
    elif isinstance(shape, Cylinder):
        vals = {"center": shape.center, "radius": [shape.radius], "length": [shape.length]}
    elif isinstance(shape, HalfSpace):
        vals = {"normal": shape.normal, "offset": [shape.offset]}
    for key, v in vals.items():
        arr = np.asarray(list(v), dtype=float)
        if not np.all(np.isfinite(arr)):
            out.append(f"{key} must be finite numbers, got {arr.tolist()}")
        elif key in ("radius", "size", "length") and np.any(arr <= 0.0):
            out.append(f"{key} must be > 0 m, got {arr.tolist()}")
    if isinstance(shape, HalfSpace) and not out and np.linalg.norm(shape.normal) < 1e-9:
        out.append("normal must not be zero")
    return out


def check_shape(shape: Shape) -> None:
    """Raise KinematicsError naming the first bad number of ``shape``."""
    bad = _size_problems(shape)
    if bad:
        raise KinematicsError(f"{shape.kind}: {bad[0]}")


# ----------------------------------------------------------------------------- kernels
def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products over the last axis (3). Small arrays in one einsum call (numpy's cost there
    is per call); large ones written out, as numpy reduces a short last axis several times
    slower than it adds three columns."""
    if a.size + b.size <= _SMALL:
        return np.einsum("...i,...i->...", a, b)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


_SMALL = 4096  # elements: below it, numpy's time goes to calls, not to numbers
_EYE = np.eye(4)


def segment_segment(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
                    ) -> np.ndarray:
    """Distance (m) between segments ``p0–p1`` and ``q0–q1`` (``(..., 3)`` each, broadcast).

    The closest pair by the clamped normal equations (both parameters in [0, 1]; a segment of
    zero length is a point; parallel segments take the first clamp and correct the other)."""
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    f = _dot(d2, r)
    c = _dot(d1, r)
    b = _dot(d1, d2)
    a_ok = a > _EPS
    e_ok = e > _EPS
    a_s = np.where(a_ok, a, 1.0)
    e_s = np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    par = denom <= _EPS * np.maximum(a * e, _EPS)
    s = np.where(par, 0.0, np.clip((b * f - c * e) / np.where(par, 1.0, denom), 0.0, 1.0))
    t = (b * s + f) / e_s
    # t out of [0, 1]: clamp it and take s again for the clamped t
    s = np.where(t < 0.0, np.clip(-c / a_s, 0.0, 1.0),
                 np.where(t > 1.0, np.clip((b - c) / a_s, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    # degenerate segments: a point against a segment (or a point)
    s = np.where(a_ok, s, 0.0)
    t = np.where(a_ok, t, np.clip(f / e_s, 0.0, 1.0))
    t = np.where(e_ok, t, 0.0)
    s = np.where(e_ok | ~a_ok, s, np.clip(-c / a_s, 0.0, 1.0))
    diff = (p0 + d1 * s[..., None]) - (q0 + d2 * t[..., None])
    return np.sqrt(_dot(diff, diff))


def point_box(p: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distance (m) of points ``p`` (box frame) to a box of half extents ``half``."""
    q = np.abs(p) - half
    out = np.maximum(q, 0.0)
    inside = np.maximum(np.maximum(q[..., 0], q[..., 1]), q[..., 2])
    return np.sqrt(_dot(out, out)) + np.minimum(inside, 0.0)


def _box_candidates(p0: np.ndarray, d: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Parameters t in [0, 1] along ``p0 + t d`` (box frame) among which the box's signed
    distance takes its minimum: the ends, the face crossings, each piece's quadratic minimum
    (outside) and every kink of max_k(|x_k| - h_k) (inside)."""
    d_safe = np.where(np.abs(d) > _EPS, d, _EPS)
    cross = np.concatenate([(half - p0) / d_safe, (-half - p0) / d_safe], axis=-1)  # (..., 6)
    shape = p0.shape[:-1]
    ends = np.broadcast_to(np.array([0.0, 1.0]), (*shape, 2))
    brk = np.sort(np.concatenate([ends, np.clip(cross, 0.0, 1.0)], axis=-1), axis=-1)  # (..., 8)
    mid = 0.5 * (brk[..., 1:] + brk[..., :-1])  # (..., 7)
    pm = p0[..., None, :] + mid[..., None] * d[..., None, :]  # (..., 7, 3)
    sgn = np.sign(pm)
    active = np.abs(pm) > half[..., None, :]
    sd = np.where(active, sgn * d[..., None, :], 0.0)
    num = _dot(np.where(active, sgn * p0[..., None, :] - half[..., None, :], 0.0), sd)
    den = _dot(sd, sd)
    tq = np.clip(-num / np.where(den > _EPS, den, 1.0), brk[..., :-1], brk[..., 1:])
    # inside: kinks where two of the six planes +-x_k - h_k meet (all 12 at once)
    zero = -p0 / d_safe  # x_k = 0
    J, K, SJ, SK = _KINKS
    den2 = SK * d[..., K] - SJ * d[..., J]
    num2 = half[..., K] - half[..., J] - SK * p0[..., K] + SJ * p0[..., J]
    kinks = np.concatenate([zero, num2 / np.where(np.abs(den2) > _EPS, den2, np.inf)], axis=-1)
    return np.concatenate([brk, tq, np.minimum(np.maximum(kinks, 0.0), 1.0)], axis=-1)


# the 12 pairs of planes s_j x_j - h_j = s_k x_k - h_k of _box_candidates: j, k, s_j, s_k
_KINKS = tuple(np.array(v) for v in zip(*[(j, k, sj, sk) for j, k in ((0, 1), (0, 2), (1, 2))
                                          for sj in (1.0, -1.0) for sk in (1.0, -1.0)]))


def segment_box(p0: np.ndarray, p1: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distance (m) of segments ``p0–p1`` (box frame) to boxes of half extents ``half``
    (exact: the minimum over the candidate parameters of :func:`_box_candidates`)."""
    half = np.broadcast_to(half, p0.shape)
    d = p1 - p0
    t = _box_candidates(p0, d, half)
    pts = p0[..., None, :] + t[..., None] * d[..., None, :]
    return np.min(point_box(pts, half[..., None, :]), axis=-1)


def point_cylinder(p: np.ndarray, radius: np.ndarray, half_length: np.ndarray) -> np.ndarray:
    """Signed distance (m) of points ``p`` (cylinder frame, axis z) to a solid cylinder."""
    dr = np.hypot(p[..., 0], p[..., 1]) - radius
    dz = np.abs(p[..., 2]) - half_length
    out = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
    return out + np.minimum(np.maximum(dr, dz), 0.0)


def segment_cylinder(p0: np.ndarray, p1: np.ndarray, radius: np.ndarray,
                     half_length: np.ndarray) -> np.ndarray:
    """Signed distance (m) of segments ``p0–p1`` (cylinder frame) to solid cylinders. It is
    convex along the segment, so its minimum lies within one grid step of the least of
    :data:`_GRID` evenly spaced samples: each round samples that bracket again, shrinking it
    eightfold, to 1e-8 of the segment's length after :data:`_ROUNDS` rounds."""
    radius = np.asarray(radius, dtype=float)[..., None]
    half_length = np.asarray(half_length, dtype=float)[..., None]
    d = (p1 - p0)[..., None, :]
    p0g = p0[..., None, :]
    shape = p0.shape[:-1]
    lo = np.zeros((*shape, 1))
    width = np.ones((*shape, 1))
    steps = np.linspace(0.0, 1.0, _GRID)
    best = np.full((*shape, 1), np.inf)
    for _ in range(_ROUNDS):
        t = lo + width * steps  # (..., G)
        f = point_cylinder(p0g + t[..., None] * d, radius, half_length)
        best = np.minimum(best, f.min(axis=-1, keepdims=True))
        tk = lo + width * steps[np.argmin(f, axis=-1)][..., None]
        step = width / (_GRID - 1)
        lo = np.clip(tk - step, 0.0, 1.0)
        width = np.minimum(tk + step, 1.0) - lo
    return best[..., 0]


_GRID = 17
_ROUNDS = 9


_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
_EDGES = np.array([(i, j) for i in range(8) for j in range(i + 1, 8)
                   if np.sum(_CORNERS[i] != _CORNERS[j]) == 1])  # (12, 2)


def _box_edges(center: np.ndarray, R: np.ndarray, half: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """The 12 edges of boxes (world) as (start, end) arrays of shape (..., 12, 3)."""
    corners = center[..., None, :] + np.einsum("...ij,...kj->...ki", R,
                                               _CORNERS * half[..., None, :])
    return corners[..., _EDGES[:, 0], :], corners[..., _EDGES[:, 1], :]


def _to_local(p: np.ndarray, center: np.ndarray, R: np.ndarray) -> np.ndarray:
    """World points ``p`` (..., m, 3) in the frame (center, R) (..., 3), (..., 3, 3)."""
    return np.einsum("...ji,...kj->...ki", R, p - center[..., None, :])


def box_box(ca: np.ndarray, Ra: np.ndarray, ha: np.ndarray,
            cb: np.ndarray, Rb: np.ndarray, hb: np.ndarray) -> np.ndarray:
    """Signed distance (m) of two boxes (world centre, rotation, half extents): the least of
    each box's 12 edges against the other box (exact when apart: the closest features of two
    polytopes are an edge or a vertex of one against the other; <= 0 whenever they meet, as
    then an edge of one crosses the other)."""
    ea0, ea1 = _box_edges(ca, Ra, ha)
    eb0, eb1 = _box_edges(cb, Rb, hb)
    d_a = segment_box(_to_local(ea0, cb, Rb), _to_local(ea1, cb, Rb), hb[..., None, :])
    d_b = segment_box(_to_local(eb0, ca, Ra), _to_local(eb1, ca, Ra), ha[..., None, :])
    return np.minimum(np.min(d_a, axis=-1), np.min(d_b, axis=-1))


def box_cylinder(cb: np.ndarray, Rb: np.ndarray, hb: np.ndarray,
                 cc: np.ndarray, Rc: np.ndarray, radius: np.ndarray, half_length: np.ndarray
                 ) -> np.ndarray:
    """Signed distance (m) of a box and a cylinder: the box's edges against the cylinder, and
    the cylinder's farthest point toward each box face when it lies over that face."""
    e0, e1 = _box_edges(cb, Rb, hb)
    r_ = np.asarray(radius)[..., None]
    h_ = np.asarray(half_length)[..., None]
    d_edges = np.min(segment_cylinder(_to_local(e0, cc, Rc), _to_local(e1, cc, Rc), r_, h_), -1)
    axis = Rc[..., :, 2]
    best = d_edges
    for k in range(3):
        for sgn in (1.0, -1.0):
            n = sgn * Rb[..., :, k]  # outward face normal (world)
            along = _dot(-n, axis)
            perp = -n - along[..., None] * axis
            pn = np.linalg.norm(perp, axis=-1)
            perp_u = perp / np.where(pn > 1e-12, pn, 1.0)[..., None]
            support = (cc + (np.sign(along) * half_length)[..., None] * axis
                       + (np.where(pn > 1e-12, radius, 0.0))[..., None] * perp_u)
            loc = np.einsum("...ji,...j->...i", Rb, support - cb)
            others = [i for i in range(3) if i != k]
            over = np.all(np.abs(loc[..., others]) <= hb[..., others], axis=-1)
            gap = sgn * loc[..., k] - hb[..., k]
            # over the face and outside it: the gap; inside the box: how deep
            use = over & ((gap >= 0.0) | (np.abs(loc[..., k]) <= hb[..., k]))
            best = np.where(use, np.minimum(best, gap), best)
    # a cylinder through the box that touches no edge and no face point: its axis is inside
    ends = np.stack([cc - half_length[..., None] * axis, cc + half_length[..., None] * axis], -2)
    loc = _to_local(ends, cb, Rb)
    through = segment_box(loc[..., 0, :], loc[..., 1, :], hb)
    return np.where(through < 0.0, np.minimum(best, through - radius), best)


# ----------------------------------------------------------------------------- one pair
def _as_world(shape: Shape, T: np.ndarray) -> dict[str, np.ndarray]:
    """A shape's numbers in the world, for the frames ``T`` (..., 4, 4) world ← its frame."""
    R, p = T[..., :3, :3], T[..., :3, 3]

    def at(x: Sequence[float]) -> np.ndarray:
        return np.einsum("...ij,j->...i", R, np.asarray(x, float)) + p

    if isinstance(shape, Sphere):
        c = at(shape.center)
        return {"a": c, "b": c, "r": np.asarray(shape.radius, float)}
    if isinstance(shape, Capsule):
        return {"a": at(shape.a), "b": at(shape.b), "r": np.asarray(shape.radius, float)}
    if isinstance(shape, Box | Cylinder):
        rot = R @ np.asarray(shape.rotation, float)
        out = {"c": at(shape.center), "R": rot}
        if isinstance(shape, Box):
            out["h"] = 0.5 * np.asarray(shape.size, float)
        else:
            out["r"] = np.asarray(shape.radius, float)
            out["hl"] = np.asarray(0.5 * shape.length, float)
        return out
    n = np.asarray(shape.normal, float)
    n = n / np.linalg.norm(n)
    # the plane through the point offset*n (own frame), moved by T
    return {"n": np.einsum("...ij,j->...i", R, n),
            "o": np.asarray(shape.offset, float) + _dot(np.einsum("...ij,j->...i", R, n), p)}


def _family(kind: str) -> str:
    return "round" if kind in ("sphere", "capsule") else kind


def _pair_distance(fa: str, A: dict[str, np.ndarray], fb: str, B: dict[str, np.ndarray]
                   ) -> np.ndarray:
    """Signed distance of shapes in world numbers (see :func:`_as_world`); ``fa`` <= ``fb``
    in the order round, box, cylinder, halfspace."""
    if fa == "round" and fb == "round":
        return segment_segment(A["a"], A["b"], B["a"], B["b"]) - A["r"] - B["r"]
    if fa == "round" and fb == "box":
        pts = np.stack([A["a"], A["b"]], axis=-2)
        loc = _to_local(pts, B["c"], B["R"])
        return segment_box(loc[..., 0, :], loc[..., 1, :], B["h"]) - A["r"]
    if fa == "round" and fb == "cylinder":
        pts = np.stack([A["a"], A["b"]], axis=-2)
        loc = _to_local(pts, B["c"], B["R"])
        return segment_cylinder(loc[..., 0, :], loc[..., 1, :], B["r"], B["hl"]) - A["r"]
    if fa == "round" and fb == "halfspace":
        return np.minimum(_dot(A["a"], B["n"]), _dot(A["b"], B["n"])) - B["o"] - A["r"]
    if fa == "box" and fb == "box":
        return box_box(A["c"], A["R"], A["h"], B["c"], B["R"], B["h"])
    if fa == "box" and fb == "cylinder":
        return box_cylinder(A["c"], A["R"], A["h"], B["c"], B["R"], B["r"], B["hl"])
    if fa == "box" and fb == "halfspace":
        corners = A["c"][..., None, :] + np.einsum("...ij,...kj->...ki", A["R"],
                                                   _CORNERS * A["h"][..., None, :])
        return np.min(_dot(corners, B["n"][..., None, :]), axis=-1) - B["o"]
    raise KinematicsError(f"no distance between a {fa} and a {fb} (one of them must be fixed "
                          "in the scene and the other carried by the arm)")


_ORDER = {"round": 0, "box": 1, "cylinder": 2, "halfspace": 3}


def shape_distance(a: Shape, Ta: np.ndarray, b: Shape, Tb: np.ndarray) -> np.ndarray:
    """Signed distance (m) of shape ``a`` posed by ``Ta`` and ``b`` posed by ``Tb``
    ((..., 4, 4) world ← each shape's frame, broadcast)."""
    fa, fb = _family(a.kind), _family(b.kind)
    A, B = _as_world(a, np.asarray(Ta, float)), _as_world(b, np.asarray(Tb, float))
    if _ORDER[fa] > _ORDER[fb]:
        fa, fb, A, B = fb, fa, B, A
    return _pair_distance(fa, A, fb, B)


def posed(shape: Shape, T: np.ndarray) -> Shape:
    """``shape`` moved by the 4x4 ``T`` (its numbers in the frame ``T`` maps it into)."""
    T = np.asarray(T, float)
    R, p = T[:3, :3], T[:3, 3]

    def at(x: Sequence[float]) -> tuple[float, float, float]:
        return _three(R @ np.asarray(x, float) + p)

    if isinstance(shape, Sphere):
        return Sphere(at(shape.center), shape.radius)
    if isinstance(shape, Capsule):
        return Capsule(at(shape.a), at(shape.b), shape.radius)
    if isinstance(shape, Box | Cylinder):
        rot = tuple(map(tuple, R @ np.asarray(shape.rotation, float)))
        if isinstance(shape, Box):
            return Box(at(shape.center), shape.size, rot)
        return Cylinder(at(shape.center), shape.radius, shape.length, rot)
    W = _as_world(shape, T)
    return HalfSpace(_three(W["n"]), float(W["o"]))


def _three(v: np.ndarray) -> tuple[float, float, float]:
    """A 3-vector as three plain floats (a shape's numbers)."""
    x, y, z = (float(c) for c in v)
    return x, y, z


def shape_points(shape: Shape, T: np.ndarray, n: int = 12) -> np.ndarray:
    """Points (m, world) outlining ``shape`` posed by ``T`` (4x4): for drawing."""
    W = _as_world(shape, np.asarray(T, float))
    if shape.kind in ("sphere", "capsule"):
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(n)], 1) * float(W["r"])
        pts = [W["a"] + ring[:, [0, 2, 1]], W["a"] + ring, W["b"] + ring,
               W["b"] + ring[:, [2, 0, 1]]]
        return np.concatenate(pts)
    if shape.kind == "box":
        return W["c"] + (_CORNERS * W["h"]) @ W["R"].T
    if shape.kind == "cylinder":
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        r, hl = float(W["r"]), float(W["hl"])
        ring = np.stack([np.cos(ang) * r, np.sin(ang) * r, np.zeros(n)], 1)
        lift = np.array([0.0, 0.0, 1.0])
        return np.concatenate([W["c"] + (ring + z * lift) @ W["R"].T for z in (-hl, hl)])
    raise KinematicsError("a half space has no outline")


# ----------------------------------------------------------------------------- the model
@dataclass(frozen=True)
class Pair:
    """One checked pair: shape indices ``i``, ``j`` into :attr:`CollisionModel.shapes`."""

    i: int
    j: int


@dataclass(frozen=True)
class Body:
    """Shapes of one body: a link carried by frame ``frame`` (an index into the frames given
    to :meth:`CollisionModel.distances`), or a fixed scene object (``frame`` None, world)."""

    name: str
    shapes: tuple[Shape, ...]
    frame: int | None = None


@dataclass
class _Group:
    """Pairs of one kind of shape against one kind, as index arrays for one vectorised call."""

    fa: str
    fb: str
    rows: list[int] = field(default_factory=list)  # index into the model's pair list
    ia: list[int] = field(default_factory=list)
    ib: list[int] = field(default_factory=list)
    # the three lists as index arrays, once the model is built (its shapes per family)
    rows_a: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    ia_a: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    ib_a: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


class CollisionModel:
    """An arm's link shapes and a scene's fixed shapes, with the pairs to check.

    ``bodies``: every body (links and scene objects); ``allowed``: body-name pairs that are never
    checked (they touch by design). Pairs of two fixed bodies are not checked either (they never
    move: a scene is checked against the base once, when it is built).
    """

    def __init__(self, bodies: Sequence[Body], allowed: Iterable[tuple[str, str]] = ()) -> None:
        names = [b.name for b in bodies]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise KinematicsError(f"collision bodies named twice: {dup}")
        self.bodies = tuple(bodies)
        allow = {frozenset(p) for p in allowed}
        unknown = sorted({n for p in allow for n in p} - set(names))
        if unknown:
            raise KinematicsError(f"allowed pairs name unknown bodies {unknown} "
                                  f"(known: {', '.join(names)})")
        self.allowed = frozenset(allow)
        shapes: list[Shape] = []
        owner: list[int] = []
        for bi, body in enumerate(self.bodies):
            for s in body.shapes:
                check_shape(s)
                if body.frame is not None and s.kind in ("cylinder", "halfspace"):
                    raise KinematicsError(f"{body.name}: a link carries capsules, spheres and "
                                          f"boxes, not a {s.kind}")
                shapes.append(s)
                owner.append(bi)
        self.shapes = tuple(shapes)
        self.owner = np.array(owner, dtype=int)
        self.labels = tuple(self._label(k) for k in range(len(shapes)))
        pairs: list[Pair] = []
        for i in range(len(shapes)):
            for j in range(i + 1, len(shapes)):
                body_i, body_j = self.bodies[owner[i]], self.bodies[owner[j]]
                if body_i is body_j or (body_i.frame is None and body_j.frame is None):
                    continue
                if frozenset((body_i.name, body_j.name)) in self.allowed:
                    continue
                pairs.append(Pair(i, j))
        self.pairs = tuple(pairs)
        self._frame_of = np.array([-1 if self.body_of(k).frame is None else self.body_of(k).frame
                                   for k in range(len(shapes))], dtype=int)
        self._groups = self._group()
        fams = [_family(x.kind) for x in shapes]
        # each family's shapes once (local numbers), posed once per call, then gathered per pair
        self._fam_index = {f: [k for k in range(len(shapes)) if fams[k] == f] for f in _ORDER}
        self._packs = {f: self._pack_of(ix) for f, ix in self._fam_index.items() if ix}
        where = {k: n for ix in self._fam_index.values() for n, k in enumerate(ix)}
        for g in self._groups:
            g.ia = [where[i] for i in g.ia]
            g.ib = [where[j] for j in g.ib]
            g.rows_a = np.array(g.rows, dtype=int)
            g.ia_a = np.array(g.ia, dtype=int)
            g.ib_a = np.array(g.ib, dtype=int)
        self._bounds_of()

    def _bounds_of(self) -> None:
        """The prefilter (:class:`~armctl.kinematics.collision_bounds.PairBounds`) and the
        compiled kernel's tables."""
        self._bounds = PairBounds(self.shapes, self._frame_of, [(p.i, p.j) for p in self.pairs],
                                  self.owner)
        self._inexact = ~self._bounds.exact
        self._table = self._bounds.kernel_table([_family(s.kind) for s in self.shapes])
        self._joined: tuple[ChainModel, np.ndarray] | None = None  # (chain, table with its numbers)
        self._screen: tuple[ChainModel, ClearScreen] | None = None  # (chain, its screen)

    def _table_at(self, chain: ChainModel) -> np.ndarray:
        """The kernel table with ``chain``'s numbers (made once per chain: a model serves one)."""
        joined = self._joined
        if joined is None or joined[0] is not chain:
            joined = (chain, PairBounds.with_chain(self._table, chain.packed, chain.align3))
            self._joined = joined
        return joined[1]

    def _label(self, k: int) -> str:
        """``"<body> <kind>"``, numbered when the body has more than one shape."""
        body = self.bodies[self.owner[k]]
        kind = self.shapes[k].kind
        if len(body.shapes) == 1:
            return f"{body.name} {kind}"
        first = int(np.flatnonzero(self.owner == self.owner[k])[0])
        return f"{body.name} {kind} {k - first + 1}"

    def body_of(self, k: int) -> Body:
        """The body that shape ``k`` belongs to."""
        return self.bodies[self.owner[k]]

    def pair_names(self, p: int) -> tuple[str, str]:
        """The two shapes' labels of pair ``p`` (e.g. ``("wrist capsule", "base box 2")``)."""
        pr = self.pairs[p]
        return self.labels[pr.i], self.labels[pr.j]

    def pair_bodies(self, p: int) -> tuple[str, str]:
        """The two bodies' names of pair ``p``."""
        pr = self.pairs[p]
        return self.body_of(pr.i).name, self.body_of(pr.j).name


    def _group(self) -> list[_Group]:
        groups: dict[tuple[str, str], _Group] = {}
        for row, pr in enumerate(self.pairs):
            i, j = pr.i, pr.j
            fi, fj = _family(self.shapes[i].kind), _family(self.shapes[j].kind)
            if _ORDER[fi] > _ORDER[fj]:
                i, j, fi, fj = j, i, fj, fi
            g = groups.setdefault((fi, fj), _Group(fi, fj))
            g.rows.append(row)
            g.ia.append(i)
            g.ib.append(j)
        return list(groups.values())

    def distances(self, frames: np.ndarray, below: float | None = None) -> np.ndarray:
        """(k, P) signed distances (m) of every checked pair, for ``frames`` (k, F, 4, 4) world
        ← frame (index as each body's ``frame``), or (F, 4, 4) for one configuration.

        ``below`` (m, >= 0): only pairs that may be closer than it are measured exactly; every
        other entry is a lower bound of its distance that is itself >= ``below`` (the prefilter
        of :mod:`armctl.kinematics.collision_bounds`). Every verdict against a
        clearance <= ``below``, and every distance under it, is then exact; ``None`` measures
        every pair."""
        frames = np.asarray(frames, dtype=float)
        one = frames.ndim == 3
        out = None if below is None else self._compiled(frames[None] if one else frames,
                                                        max(float(below), 0.0))
        if out is None:
            ext, _ = self._extended(frames)
            if below is None:
                out = np.empty((ext.shape[0], len(self.pairs)))
                self._measure(ext, None, out)
            else:
                note_numpy_calls()
                out = self._bounds.below(ext, max(float(below), 0.0))
                need = (out < max(float(below), 0.0)) & self._inexact
                if need.any():
                    self._measure(ext, need, out)
        return out[0] if one else out

    def _compiled(self, frames: np.ndarray, below: float) -> np.ndarray | None:
        """:meth:`distances` under the bar ``below`` by the compiled kernel (near pairs of a
        box or a cylinder measured by numpy), or None while it is not loaded (or for an argument
        type other than the one compiled: then the numpy path)."""
        kernel = kernels.get("collision_below")
        if kernel is None:
            return None
        out = np.empty((frames.shape[0], len(self.pairs)))
        need = np.empty(out.shape, dtype=bool)
        try:
            _, needs = kernel(self._table, frames, below, out, need)
        except (TypeError, ValueError):
            return None
        if needs:
            self._measure(self._extended(frames)[0], need, out)
        return out

    def compiled_at(self, chain: ChainModel, Q: np.ndarray, below: float
                    ) -> tuple[np.ndarray, bool] | None:
        """(k, P) :meth:`distances` under the bar ``below`` (m) at joint vectors ``Q`` (k, dof,
        float64) of ``chain`` (a :class:`~armctl.kinematics.model.ChainModel` whose frames
        carry the bodies), FK and check in one compiled call, and whether any distance is under
        the bar; None while the kernels are not loaded (or for other argument types, or a wrong
        number of joints: then FK and :meth:`distances`)."""
        kernel = kernels.get("collision_below_at")
        if kernel is None:
            return None
        frames = np.empty((Q.shape[0], chain.dof + 2, 4, 4))
        out = np.empty((Q.shape[0], len(self.pairs)))
        need = np.empty(out.shape, dtype=bool)
        try:
            near, needs = kernel(self._table_at(chain), Q, max(float(below), 0.0), frames, out,
                                 need)
        except (TypeError, ValueError):
            return None
        if needs:
            self._measure(self._extended(frames)[0], need, out)
            near = int(np.count_nonzero(out < below))
        return out, near > 0

    def clear_at(self, chain: ChainModel, q: np.ndarray, below: float) -> bool:
        """True when the compiled kernel finds every pair at least ``below`` (m) apart at the
        joint vector ``q`` (dof, float64) of ``chain`` (as :meth:`compiled_at`): the common
        tick, answered without a distance array. False when some pair is nearer, and while the
        kernels are not loaded (or for other argument types): then ask :meth:`compiled_at` or
        :meth:`distances`."""
        kernel = kernels.get("collision_clear_at")
        return kernel is not None and self._clear_by(kernel, chain, q, below)

    def _clear_by(self, kernel: Callable[[np.ndarray, np.ndarray, float], object],
                  chain: ChainModel, q: np.ndarray, below: float) -> bool:
        """:meth:`clear_at` by the loaded ``kernel`` (a compiled function of the pair table,
        the joints and the clearance; False for other argument types)."""
        try:
            return bool(kernel(self._table_at(chain), q, below))
        except (TypeError, ValueError):
            return False

    def proved_clear(self, chain: ChainModel, q: np.ndarray, below: float) -> bool:
        """True when every pair is at least ``below`` (m) apart at the joint vector ``q`` (dof)
        of ``chain``: :meth:`clear_at` once the kernels are loaded, else the numpy screen
        (:class:`~armctl.kinematics.collision_screen.ClearScreen`: a few calls, no pair
        measured). False when some pair is nearer or may be (the screen's bounds are not the
        distances): then ask :meth:`distances`."""
        return self.screened(chain, q, below)[0]

    def screened(self, chain: ChainModel, q: np.ndarray, below: float
                 ) -> tuple[bool, np.ndarray | None]:
        """:meth:`proved_clear`, and when the numpy screen could not prove it, ``chain``'s
        frames at ``q`` (1, F, 4, 4) from the FK it ran on, for :meth:`distances` (None once
        the kernels are loaded: then :meth:`compiled_at`, as for any argument type)."""
        kernel = kernels.get("collision_clear_at")
        if kernel is not None:
            return self._clear_by(kernel, chain, q, below), None
        internal = chain.internal_frames(q)
        if self.screen_at(chain).clear(internal, max(float(below), 0.0)):
            return True, None
        return False, chain.frames_of_internal(internal)[None]

    def screen_at(self, chain: ChainModel) -> ClearScreen:
        """The numpy screen for ``chain``'s internal frames (made once per chain, some ms for
        hundreds of pairs: a guard makes it when it is made, not on its first tick)."""
        screen = self._screen
        if screen is None or screen[0] is not chain:
            solid = np.array([s.kind in ("box", "cylinder") for s in self.shapes], bool)
            screen = (chain, ClearScreen(self._bounds, solid, chain.base, chain.align))
            self._screen = screen
        return screen[1]

    def nearest(self, frames: np.ndarray, n: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The ``n`` nearest pairs at one configuration (``frames`` (F, 4, 4)): their indices
        and exact signed distances (m), nearest first. Measures the ``n`` pairs of least bound
        first: the farthest of them bounds the answer, so only pairs bounded below it follow."""
        ext, _ = self._extended(np.asarray(frames, dtype=float)[None])
        d = self.lower_bounds(ext)
        lb = d[0].copy()
        n = min(int(n), lb.size)
        if n <= 0:
            return np.zeros(0, dtype=int), np.zeros(0)
        first = np.zeros(lb.size, dtype=bool)
        first[np.argpartition(lb, n - 1)[:n]] = True
        self._measure(ext, first[None], d)
        more = (lb <= d[0, first].max()) & ~first
        self._measure(ext, more[None], d)
        order = np.argsort(d[0], kind="stable")[:n]
        return order, d[0, order]

    def lower_bounds(self, ext: np.ndarray) -> np.ndarray:
        """(k, P) lower bounds (m) of every pair's distance, for frames ``ext`` (k, F + 1, 4, 4)
        whose first is the identity (the fixed shapes): one shape's field at the other's
        bounding centre (:class:`~armctl.kinematics.collision_bounds.PairBounds`; exact for a
        half space and for a sphere against a sphere, capsule or box). A true bound of the gap
        whenever it is >= 0 (and < 0 whenever the shapes meet)."""
        return self._bounds.dense(ext)

    @staticmethod
    def _extended(frames: np.ndarray) -> tuple[np.ndarray, bool]:
        """(k, F + 1, 4, 4): the identity first (it carries the fixed shapes, already in the
        world), then ``frames``; and whether one configuration (F, 4, 4) was given."""
        frames = np.asarray(frames, dtype=float)
        one = frames.ndim == 3
        if one:
            frames = frames[None]
        ext = np.empty((frames.shape[0], frames.shape[1] + 1, 4, 4))
        ext[:, 0] = _EYE
        ext[:, 1:] = frames
        return ext, one

    def _measure(self, ext: np.ndarray, need: np.ndarray | None, out: np.ndarray) -> None:
        """Exact distances into ``out`` (k, P) where ``need`` (k, P) is True (every entry when
        None): each family's shapes posed once (when some pair needs them), then each kind of
        pair in one call."""
        if need is not None:
            rows = np.flatnonzero(need.any(axis=1))
            if rows.size < need.shape[0]:  # only the configurations that need one (a path)
                part = out[rows]
                self._measure(ext[rows], need[rows], part)
                out[rows] = part
                return
        world: dict[str, dict[str, np.ndarray]] = {}

        def posed_family(f: str) -> dict[str, np.ndarray]:
            if f not in world:
                world[f] = self._posed(ext, f, self._packs[f])
            return world[f]

        for g in self._groups:
            kk: slice | np.ndarray
            if need is None:
                kk, ia, ib, rows = slice(None), g.ia_a, g.ib_a, g.rows_a
            else:
                hit, pp = np.nonzero(need[:, g.rows_a])
                if not hit.size:
                    continue
                kk, ia, ib, rows = hit, g.ia_a[pp], g.ib_a[pp], g.rows_a[pp]
            A = {key: v[kk, ia] if v.ndim > 1 else v[ia] for key, v in posed_family(g.fa).items()}
            B = {key: v[kk, ib] if v.ndim > 1 else v[ib] for key, v in posed_family(g.fb).items()}
            out[kk, rows] = _pair_distance(g.fa, A, g.fb, B)

    def _pack_of(self, idx: Sequence[int]) -> dict[str, np.ndarray]:
        """Local numbers of shapes ``idx`` (all one family) as stacked arrays."""
        fam = _family(self.shapes[idx[0]].kind)
        frame = self._frame_of[list(idx)] + 1  # 0: the identity put first by distances()
        pack = {"frame": frame}
        # one family's shapes, by their classes (each list is all of them or empty)
        group = [self.shapes[i] for i in idx]
        rounds = [s for s in group if isinstance(s, Sphere | Capsule)]
        solids = [s for s in group if isinstance(s, Box | Cylinder)]
        boxes = [s for s in solids if isinstance(s, Box)]
        cylinders = [s for s in solids if isinstance(s, Cylinder)]
        planes = [s for s in group if isinstance(s, HalfSpace)]
        if fam == "round":
            pack["a"] = np.array([s.center if isinstance(s, Sphere) else s.a for s in rounds],
                                 float)
            pack["b"] = np.array([s.center if isinstance(s, Sphere) else s.b for s in rounds],
                                 float)
            pack["r"] = np.array([s.radius for s in rounds], float)
        elif fam in ("box", "cylinder"):
            pack["c"] = np.array([s.center for s in solids], float)
            pack["R"] = np.array([s.rotation for s in solids], float)
            if fam == "box":
                pack["h"] = 0.5 * np.array([s.size for s in boxes], float)
            else:
                pack["r"] = np.array([s.radius for s in cylinders], float)
                pack["hl"] = 0.5 * np.array([s.length for s in cylinders], float)
        else:
            n = np.array([s.normal for s in planes], float)
            pack["n"] = n / np.linalg.norm(n, axis=1, keepdims=True)
            pack["o"] = np.array([s.offset for s in planes], float)
        return pack

    @staticmethod
    def _posed(frames: np.ndarray, fam: str, pack: dict[str, np.ndarray]
               ) -> dict[str, np.ndarray]:
        """World numbers (k, m, ...) of family ``fam``'s pack for frames (k, F + 1, 4, 4), the
        first one the identity that carries the fixed shapes."""
        frame = pack["frame"]

        def at(x: np.ndarray, w: float = 1.0) -> np.ndarray:
            return _moved(frames, x, frame, w)

        if fam == "round":
            return {"a": at(pack["a"]), "b": at(pack["b"]), "r": pack["r"]}
        if fam in ("box", "cylinder"):
            out = {"c": at(pack["c"]), "R": _turned(frames, pack["R"], frame)}
            if fam == "box":
                out["h"] = np.broadcast_to(pack["h"], (frames.shape[0], *pack["h"].shape))
            else:
                out["r"], out["hl"] = pack["r"], pack["hl"]
            return out
        n = at(pack["n"], 0.0)
        return {"n": n, "o": pack["o"] + _dot(n, at(np.zeros_like(pack["n"])))}


def _moved(ext: np.ndarray, local: np.ndarray, frame: np.ndarray, w: float) -> np.ndarray:
    """(k, m, 3) world points (``w`` = 1) or directions (``w`` = 0) of ``local`` (m, 3), each
    carried by its ``frame`` (m,) (an index into ``ext`` (k, F + 1, 4, 4)). Written out per
    coordinate: numpy's matmul on stacks of tiny matrices costs more than the sums."""
    T = ext.take(frame, axis=1)[:, :, :3]  # (k, m, 3, 4); take: cheaper than an index
    if T.size <= 3 * _SMALL:
        out = np.einsum("kmij,mj->kmi", T[..., :3], local)
    else:
        out = (T[..., 0] * local[:, 0, None] + T[..., 1] * local[:, 1, None]
               + T[..., 2] * local[:, 2, None])
    return out + T[..., 3] if w else out


def _turned(ext: np.ndarray, rot: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """(k, m, 3, 3) world rotations of ``rot`` (m, 3, 3), each carried by its ``frame`` (as
    :func:`_moved`)."""
    return np.matmul(ext[:, frame, :3, :3], rot)
