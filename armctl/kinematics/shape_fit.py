"""Covering capsules fitted to a triangle mesh (numpy only): the shapes a link is checked with.

A capsule covers a set of points when every point is within its radius of its segment; a
capsule is convex, so covering a triangle's corners covers the triangle. A mesh is cut into
slabs along its longest axis, each slab's part of the mesh (its corners inside the slab and
where its edges cross the cut planes) covered by one capsule; the cut into 1..``most`` slabs
with the least volume (each more capsule counted dearer: one more pair to check) wins.

Units are the mesh's (the callers scale to metres first); frames are the points' own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any  # Any: trimesh's loaded mesh (typed as any Geometry)

import numpy as np

EXTRA_CAPSULE_COST = 0.05  # each capsule beyond the first: 5 % dearer (one more pair per tick)


@dataclass(frozen=True)
class FittedCapsule:
    """A covering capsule: segment ``a``-``b`` (points, mesh units) and ``radius``."""

    a: np.ndarray
    b: np.ndarray
    radius: float

    @property
    def volume(self) -> float:
        length = float(np.linalg.norm(self.b - self.a))
        return math.pi * self.radius ** 2 * length + 4.0 / 3.0 * math.pi * self.radius ** 3


def read_stl(data: bytes) -> np.ndarray:
    """(m, 3, 3) triangles of an STL file's bytes (binary or ASCII), in the file's units."""
    if data[:5].lower() == b"solid" and b"facet" in data[:1000]:
        pts = [[float(v) for v in ln.split()[1:4]] for ln in data.decode(errors="ignore")
               .splitlines() if ln.strip().startswith("vertex")]
        return np.asarray(pts, float).reshape(-1, 3, 3)
    n = int(np.frombuffer(data[80:84], dtype="<u4")[0])
    rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    return np.frombuffer(data[84:84 + n * 50], dtype=rec)["v"].astype(float)


def load_triangles(path: Path) -> np.ndarray:
    """(m, 3, 3) triangles of a mesh file: STL with numpy; other formats (DAE, OBJ, ...)
    through trimesh, the optional mesh library (``pip install armctl-servos[mesh]``).
    Raises ImportError naming the extra when a non-STL mesh meets no trimesh."""
    if path.suffix.lower() == ".stl":
        return read_stl(path.read_bytes())
    try:
        import trimesh
    except ImportError as e:
        raise ImportError(f"{path.name}: reading a {path.suffix} mesh needs trimesh "
                          "(pip install armctl-servos[mesh])") from e
    mesh: Any = trimesh.load(path, force="mesh")  # a Trimesh (typed as any Geometry)
    return np.asarray(mesh.triangles, float)


def _capsule_on_axis(p: np.ndarray, c: np.ndarray, u: np.ndarray) -> FittedCapsule:
    """The least-volume capsule whose segment lies on the line ``c + t u`` and covers ``p``.

    For radius r every point allows the segment's ends within sqrt(r² - perp²) of its own
    projection: the low end at most at min(s + room), the high end at least at max(s - room)
    (a sphere when those cross). Radii from the farthest point's distance up to 1.6x it are
    tried: a fatter capsule may be shorter."""
    s = (p - c) @ u
    perp = np.linalg.norm((p - c) - np.outer(s, u), axis=1)
    r = perp.max() * np.linspace(1.0, 1.6, 25)[:, None]
    room = np.sqrt(np.maximum(r * r - perp * perp, 0.0))
    lo, hi = np.min(s + room, axis=1), np.max(s - room, axis=1)
    length = np.maximum(hi - lo, 0.0)
    vol = math.pi * r[:, 0] ** 2 * length + 4.0 / 3.0 * math.pi * r[:, 0] ** 3
    k = int(np.argmin(vol))
    a, b = (lo[k], hi[k]) if hi[k] >= lo[k] else ((lo[k] + hi[k]) / 2,) * 2
    return FittedCapsule(c + a * u, c + b * u, float(r[k, 0]))


def _basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors normal to ``u`` and to each other."""
    e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def fit_capsule(p: np.ndarray, rounds: int = 60, seed: int = 0) -> FittedCapsule:
    """The covering capsule of points ``p`` (n, 3) of least volume found: each principal axis
    through the centroid, then a seeded search that tilts and shifts the best line while it
    gains (the step halves when it stops gaining)."""
    full = np.unique(np.asarray(p, float), axis=0)
    p = _outer_points(full, seed)
    c = p.mean(axis=0)
    _, sv, vt = np.linalg.svd(p - c, full_matrices=False)
    best = min((_capsule_on_axis(p, c, u) for u in vt), key=lambda f: f.volume)
    line_c, line_u = c, (best.b - best.a) / max(np.linalg.norm(best.b - best.a), 1e-12)
    if np.linalg.norm(best.b - best.a) < 1e-12:
        line_u = vt[0]
    rng = np.random.default_rng(seed)
    tilt, shift = 0.2, 0.2 * float(sv[0]) / math.sqrt(len(p))
    for _ in range(rounds):
        e1, e2 = _basis(line_u)
        dt, ds = rng.normal(size=2), rng.normal(size=2)
        u = line_u + tilt * (dt[0] * e1 + dt[1] * e2)
        u /= np.linalg.norm(u)
        cc = line_c + shift * (ds[0] * e1 + ds[1] * e2)
        cand = _capsule_on_axis(p, cc, u)
        if cand.volume < best.volume:
            best, line_c, line_u = cand, cc, u
        else:
            tilt, shift = tilt * 0.93, shift * 0.93
    return _capsule_on_axis(full, line_c, line_u)  # the searched line, covering every point


def _outer_points(p: np.ndarray, seed: int, directions: int = 200) -> np.ndarray:
    """The points of ``p`` farthest along ``directions`` random directions (and a few others):
    a small set the capsules are searched on (the final capsule covers all of ``p``)."""
    if len(p) <= 2 * directions:
        return p
    d = np.random.default_rng(seed).normal(size=(directions, 3))
    along = p @ d.T
    idx = np.unique(np.concatenate([np.argmax(along, axis=0), np.argmin(along, axis=0)]))
    return p[idx]


def _slab_points(tri: np.ndarray, s: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The corners of ``tri`` (m, 3, 3) whose coordinate ``s`` (m, 3) lies in [lo, hi], and
    where the triangles' edges cross the planes s = lo and s = hi: the convex hull of these
    holds the mesh's part in the slab."""
    out = [tri[(s >= lo) & (s <= hi)]]
    for i, j in ((0, 1), (1, 2), (2, 0)):
        si, sj = s[:, i], s[:, j]
        for plane in (lo, hi):
            cross = (si - plane) * (sj - plane) < 0
            t = (plane - si[cross]) / (sj[cross] - si[cross])
            out.append(tri[cross, i] + t[:, None] * (tri[cross, j] - tri[cross, i]))
    return np.concatenate(out)


def fit_capsules(tri: np.ndarray, most: int = 3) -> list[FittedCapsule]:
    """Capsules that together cover the mesh ``tri`` (m, 3, 3): 1..``most`` slabs of equal
    length along its principal axis, one capsule per slab; the least costly cut."""
    tri = np.asarray(tri, float)
    pts = tri.reshape(-1, 3)
    c = pts.mean(axis=0)
    u = np.linalg.svd(pts - c, full_matrices=False)[2][0]
    s = (tri - c) @ u
    best: list[FittedCapsule] = []
    best_cost = np.inf
    for n in range(1, most + 1):
        cuts = np.linspace(s.min(), s.max(), n + 1)
        caps = [fit_capsule(_slab_points(tri, s, cuts[k], cuts[k + 1])) for k in range(n)]
        cost = union_volume(caps) * (1.0 + EXTRA_CAPSULE_COST * (n - 1))
        if cost < best_cost:
            best, best_cost = caps, cost
    return best


def _inside(caps: list[FittedCapsule], p: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Per point of ``p`` (n, 3): inside some capsule of ``caps``."""
    inside = np.zeros(len(p), bool)
    for f in caps:
        d = f.b - f.a
        t = np.clip((p - f.a) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
        inside |= np.linalg.norm(p - (f.a + t[:, None] * d), axis=1) <= f.radius + tol
    return inside


def union_volume(caps: list[FittedCapsule], samples: int = 20000, seed: int = 0) -> float:
    """The volume of the union of ``caps`` (overlaps counted once), by seeded Monte Carlo over
    their bounding box: slabs' capsules overlap at their ends, so their sum overstates."""
    if len(caps) == 1:
        return caps[0].volume
    lo = np.min([np.minimum(f.a, f.b) - f.radius for f in caps], axis=0)
    hi = np.max([np.maximum(f.a, f.b) + f.radius for f in caps], axis=0)
    p = lo + np.random.default_rng(seed).random((samples, 3)) * (hi - lo)
    return float(np.prod(hi - lo) * _inside(caps, p).mean())


def covers(caps: list[FittedCapsule], p: np.ndarray, tol: float = 1e-9) -> bool:
    """Whether every point of ``p`` (n, 3) lies inside some capsule of ``caps``."""
    return bool(_inside(caps, p, tol).all())


@dataclass(frozen=True)
class FittedBox:
    """A covering box: ``center`` (point), ``size`` (full edge lengths) and ``rotation``
    (3x3, box axes as columns), mesh units."""

    center: np.ndarray
    size: np.ndarray
    rotation: np.ndarray

    @property
    def volume(self) -> float:
        return float(np.prod(self.size))


def fit_box(p: np.ndarray, axes: Sequence[np.ndarray] = ()) -> FittedBox:
    """The smallest box holding points ``p`` (n, 3) among the points' principal axes and the
    rotations ``axes`` (e.g. the carrying frame's own: a plate square to its frame)."""
    p = np.asarray(p, float).reshape(-1, 3)
    c = p.mean(axis=0)
    R = np.linalg.svd(p - c, full_matrices=False)[2].T
    if np.linalg.det(R) < 0:
        R[:, 2] *= -1
    boxes = []
    for Rk in [R, *axes]:
        loc = (p - c) @ Rk
        lo, hi = loc.min(axis=0), loc.max(axis=0)
        boxes.append(FittedBox(c + Rk @ (0.5 * (lo + hi)), hi - lo, np.asarray(Rk, float)))
    return min(boxes, key=lambda box: box.volume)
