"""The collision prefilter: a cheap lower bound of every checked pair's distance (m), vectorised
over a path's samples (pure numpy, no policy).

Each shape is seen as a *core* (a box of half extents ``h``, in its own frame: a point for a
sphere, a segment for a capsule, itself for a box) swept by a radius ``r``; its signed distance
field is then ``point_box(x_core, h) - r``, exact, for spheres, capsules and boxes. A cylinder's
core is its bounding box (``h = (r, r, l/2)``, ``r = 0``): a field no larger than its own. Each
shape also has a bounding sphere (centre the core's, radius ``rho``).

A pair's bound is the field of one shape (the *body side*) at the other's bounding-sphere centre,
minus that sphere's radius: the field is 1-Lipschitz, so no point of the other shape is nearer.
The point side is the shape whose core is the smaller (a box is always the body side: its own
bounding sphere is loose). The bound *is* the distance when the point side is a sphere and the
body side's field is exact; a pair with a fixed half space is always exact: the plane's distance
to the lowest point of the core, ``n · c - sum_k h_k |n · axis_k| - offset - r``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, cast

import numpy as np

from armctl.kinematics._collision_codes import (
    GROUP_COLUMNS,
    HEADER,
    OTHER,
    PAIR_COLUMNS,
    PLANE,
    ROUND,
    ROUND_BOX,
    ROUND_CYLINDER,
    SHAPE_COLUMNS,
)
from armctl.kinematics.spatial import frame_from_z

if TYPE_CHECKING:  # geometry imports this module: the types only
    from armctl.kinematics.geometry import Box, Capsule, Cylinder, HalfSpace, Shape, Sphere

__all__ = ["PairBounds", "core_of"]


def core_of(shape: Shape) -> tuple[np.ndarray, np.ndarray, float, float, bool]:
    """A shape's core: its frame (4x4, shape frame ← core), half extents ``h`` (3,), radius
    ``r``, bounding radius ``rho`` (all m) and whether ``point_box - r`` is its exact field."""
    T = np.eye(4)
    h = np.zeros(3)
    kind = shape.kind  # each shape class names its kind: the casts below only tell mypy
    if kind == "sphere":
        sphere = cast("Sphere", shape)
        T[:3, 3] = sphere.center
        return T, h, float(sphere.radius), float(sphere.radius), True
    if kind == "capsule":
        capsule = cast("Capsule", shape)
        a, b = np.asarray(capsule.a, float), np.asarray(capsule.b, float)
        half = 0.5 * float(np.linalg.norm(b - a))
        if half > 0.0:
            T = frame_from_z(b - a)
            h[2] = half
        T[:3, 3] = 0.5 * (a + b)
        return T, h, float(capsule.radius), half + float(capsule.radius), True
    if kind in ("box", "cylinder"):
        solid = cast("Box | Cylinder", shape)
        T[:3, :3] = np.asarray(solid.rotation, float)
        T[:3, 3] = solid.center
        if kind == "box":
            h[:] = 0.5 * np.asarray(cast("Box", solid).size, float)
            return T, h, 0.0, float(np.linalg.norm(h)), True
        cyl = cast("Cylinder", solid)
        h[:] = (cyl.radius, cyl.radius, 0.5 * cyl.length)
        return T, h, 0.0, math.hypot(cyl.radius, 0.5 * cyl.length), False
    # a half space: z along its normal, through its plane (its own bound)
    plane = cast("HalfSpace", shape)
    n = np.asarray(plane.normal, float)
    n = n / np.linalg.norm(n)
    return frame_from_z(n, float(plane.offset) * n), h, 0.0, 0.0, True


class PairBounds:
    """The prefilter's numbers for ``shapes`` carried by ``frame_of`` (index into the chain's
    frames, -1 fixed) and the checked ``pairs`` (i, j). :meth:`dense` gives every bound.

    Attributes: ``point``, ``body`` (P,) the two sides of each pair (for a half space pair:
    the other shape, then the plane); ``plane`` (P,) whether the pair has a half space;
    ``exact`` (P,) whether its bound is its exact distance; and per shape ``local`` (S, 4, 4),
    ``h`` (S, 3), ``r``, ``rho`` (S,) (see :func:`core_of`)."""

    def __init__(self, shapes: Sequence[Shape], frame_of: np.ndarray,
                 pairs: Sequence[tuple[int, int]], owner: np.ndarray | None = None) -> None:
        cores = [core_of(s) for s in shapes]
        S = len(shapes)
        self.local = np.array([c[0] for c in cores]).reshape(S, 4, 4)
        self.h = np.array([c[1] for c in cores]).reshape(S, 3)
        self.r = np.array([c[2] for c in cores], float)
        self.rho = np.array([c[3] for c in cores], float)
        field_exact = np.array([c[4] for c in cores], bool)
        is_plane = np.array([s.kind == "halfspace" for s in shapes], bool)
        self.frame = np.asarray(frame_of, dtype=int) + 1  # 0: the identity (fixed shapes)
        point, body = [], []
        for i, j in pairs:
            if is_plane[i] or is_plane[j]:
                i, j = (j, i) if is_plane[i] else (i, j)
            elif self.rho[j] - self.r[j] < self.rho[i] - self.r[i]:
                i, j = j, i  # the smaller core is the point side
            point.append(i)
            body.append(j)
        self.point = np.array(point, dtype=int)
        self.body = np.array(body, dtype=int)
        self.plane = is_plane[self.body] if len(pairs) else np.zeros(0, bool)
        point_core = ~np.any(self.h[self.point] > 0.0, axis=1)
        self.exact = self.plane | (point_core & field_exact[self.body])
        # the rows of each kind, and their constants
        self._pl_rows = np.flatnonzero(self.plane)
        self._pl_shape = self.point[self._pl_rows]
        planes = [cast("HalfSpace", s) for s in shapes]  # read only where is_plane says so
        normals = np.array([np.asarray(planes[k].normal, float) if is_plane[k] else np.zeros(3)
                            for k in range(S)]).reshape(S, 3)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
        offsets = np.array([float(planes[k].offset) if is_plane[k] else 0.0 for k in range(S)])
        pl = self.body[self._pl_rows]
        self._pl_n = normals[pl]
        self._pl_h = self.h[self._pl_shape]
        self._pl_off = offsets[pl] + self.r[self._pl_shape]
        self._pl_sphere = offsets[pl] + self.rho[self._pl_shape]  # a bounding sphere's lowest
        self._pt_rows = np.flatnonzero(~self.plane)
        self._pt_of = np.full(self.point.size, -1)  # pair -> its place in the _pt_ arrays
        self._pt_of[self._pt_rows] = np.arange(self._pt_rows.size)
        self._pt_i = self.point[self._pt_rows]
        self._pt_j = self.body[self._pt_rows]
        self._pt_h = self.h[self._pt_j]
        self._pt_minus = self.r[self._pt_j] + self.rho[self._pt_i]
        self._groups, self._order = self._body_pairs(
            np.arange(S) if owner is None else np.asarray(owner, dtype=int), is_plane,
            normals, offsets)
        self._pt_rho = self.rho[self._pt_i] + self.rho[self._pt_j]
        # coordinate-first copies for :meth:`dense`
        self._local_soa = self.local.transpose(1, 2, 0)[:, :, None, :].copy()  # (4, 4, 1, S)
        self._pt_h = np.ascontiguousarray(self._pt_h.T)[:, None, :]  # (3, 1, p)
        self._pl_h = np.ascontiguousarray(self._pl_h.T)[:, None, :]
        self._pl_n = np.ascontiguousarray(self._pl_n.T)[:, None, :]  # (3, 1, p)

    def _body_pairs(self, owner: np.ndarray, is_plane: np.ndarray, normals: np.ndarray,
                    offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bodies' bounding spheres (each holding its shapes' own) and the pairs grouped by
        their two bodies: ``groups`` (G, 17): per pair of bodies frame, local centre (3) and
        radius of the first, then of the second (a half space: its frame -1, normal (3) and
        offset), 1 when the second is a half space, the range [start, end) of its pairs in
        ``order`` (P,) (the pairs' indices grouped), and the first shape and the number of
        shapes of each of the two bodies. A group's pairs are every shape of the first body
        against every shape of the second, in that order (the first's shape major): the
        shape against the other body's sphere is a bound of a whole row or column."""
        first: dict[int, tuple[int, int]] = {}
        sphere: dict[int, tuple[int, np.ndarray, float]] = {}
        for b in np.unique(owner):
            ks = np.flatnonzero(owner == b)
            if ks[-1] - ks[0] != len(ks) - 1:
                raise ValueError("the shapes of a body must be numbered in one run")
            first[int(b)] = int(ks[0]), len(ks)
            cs = self.local[ks, :3, 3]
            c = cs.mean(axis=0)
            radius = float(np.max(np.linalg.norm(cs - c, axis=1) + self.rho[ks]))
            sphere[int(b)] = int(self.frame[ks[0]]) - 1, c, radius
        members: dict[tuple[int, int], dict[tuple[int, int], int]] = {}
        for p, (i, j) in enumerate(zip(self.point, self.body)):
            a, b = int(owner[i]), int(owner[j])
            if not self.plane[p] and a > b:
                a, b, i, j = b, a, j, i
            members.setdefault((a, b), {})[(int(i) - first[a][0], int(j) - first[b][0])] = p
        groups: list[list[float]] = []
        order: list[int] = []
        for (a, b), ps in members.items():
            (a0, na), (b0, nb) = first[a], first[b]
            if len(ps) != na * nb:
                raise ValueError("a pair of bodies checks every pair of their shapes")
            fa, ca, ra = sphere[a]
            if self.plane[next(iter(ps.values()))]:
                plane_shape = int(self.body[next(iter(ps.values()))])
                second = [-1.0, *normals[plane_shape], float(offsets[plane_shape]), 1.0]
            else:
                fb, cb, rb = sphere[b]
                second = [float(fb), *cb, rb, 0.0]
            groups.append([float(fa), *ca, ra, *second, len(order), len(order) + len(ps),
                           a0, na, b0, nb])
            order += [ps[(x, y)] for x in range(na) for y in range(nb)]
        return (np.array(groups, dtype=float).reshape(-1, GROUP_COLUMNS),
                np.array(order, dtype=int))

    def kernel_table(self, families: Sequence[str]) -> np.ndarray:
        """The one flat table (C-contiguous float64: the one compiled signature) of
        :func:`armctl.kinematics._collision_kernel.distances_below`: the header, then
        ``shapes`` (S, 18), ``pairs`` (P, 7, in the groups' order) and ``groups`` (G, 17), no
        chain (layout in :mod:`armctl.kinematics._collision_codes`), for the shapes'
        ``families`` (round, box, cylinder, halfspace). One argument, not four: numba checks
        each one on every call."""
        S = self.frame.size
        shapes = np.column_stack([self.frame - 1, self.local[:, :3, :].reshape(S, 12), self.h,
                                  self.r, self.rho]).reshape(S, SHAPE_COLUMNS)
        order = {"round": 0, "box": 1, "cylinder": 2, "halfspace": 3}
        kinds = {("round", "round"): ROUND, ("round", "box"): ROUND_BOX,
                 ("round", "cylinder"): ROUND_CYLINDER}
        rows = []
        for p in self._order:  # in the groups' order, each row naming its pair
            i, j = int(self.point[p]), int(self.body[p])
            ei, ej = sorted((i, j), key=lambda k: order[families[k]])
            kind = (PLANE if self.plane[p]
                    else kinds.get((families[ei], families[ej]), OTHER))
            rows.append((i, j, ei, ej, kind, float(self.exact[p]), p))
        pairs = np.array(rows, dtype=float).reshape(-1, PAIR_COLUMNS)
        blocks = [shapes.ravel(), pairs.ravel(), self._groups.ravel()]
        starts = np.cumsum([HEADER] + [b.size for b in blocks])
        head = np.full(HEADER, -1.0)
        head[:6] = [S, len(pairs), len(self._groups), *starts[:3]]
        return np.ascontiguousarray(np.concatenate([head, *blocks]), dtype=float)

    @staticmethod
    def with_chain(table: np.ndarray, packed: np.ndarray, align3: np.ndarray) -> np.ndarray:
        """``table`` (:meth:`kernel_table`) with a chain's numbers after it: its ``packed``
        (dof + 2, 4, 4) and ``align3`` (dof, 3, 3) of
        :class:`~armctl.kinematics.model.ChainModel`, for the kernels that run FK too."""
        out = np.concatenate([table, [float(len(align3))], np.ravel(packed), np.ravel(align3)])
        out[6] = table.size  # where the chain starts
        return np.ascontiguousarray(out, dtype=float)

    def _cores(self, ext: np.ndarray) -> np.ndarray:
        """(3, 4, k, S) rows 0..2 of every shape's world ← core frame, for frames ``ext``
        (k, F + 1, 4, 4), the first the identity. Coordinates first: every product and every
        sum over a coordinate then runs over whole rows, not short last axes."""
        if ext.shape[0] <= _FEW:  # one stacked product: fewer calls (per call costs, here)
            return np.matmul(ext.take(self.frame, axis=1)[..., :3, :],
                             self.local).transpose(2, 3, 0, 1)
        T = ext[:, :, :3].transpose(2, 3, 0, 1).take(self.frame, axis=-1)  # (3, 4, k, S)
        L = self._local_soa  # (4, 4, 1, S)
        C = T[:, 0:1] * L[0] + T[:, 1:2] * L[1] + T[:, 2:3] * L[2]
        C[:, 3] += T[:, 3]
        return C

    def dense(self, ext: np.ndarray) -> np.ndarray:
        """(k, P) the bounds (m) for frames ``ext`` (k, F + 1, 4, 4), the first the identity.
        Exact where :attr:`exact`; elsewhere no larger than the distance when >= 0, and < 0
        whenever the shapes meet."""
        C = self._cores(ext)
        out = np.empty((ext.shape[0], self.point.size))
        if self._pt_rows.size:
            out[:, self._pt_rows] = _field(C[:, 3].take(self._pt_i, axis=-1),
                                           C.take(self._pt_j, axis=-1), self._pt_h,
                                           self._pt_minus)
        if self._pl_rows.size:
            out[:, self._pl_rows] = _support(C.take(self._pl_shape, axis=-1), self._pl_n,
                                             self._pl_h, self._pl_off)
        return out

    def below(self, ext: np.ndarray, bar: float) -> np.ndarray:
        """(k, P) bounds (m) as :meth:`dense` under the bar ``bar`` (m); elsewhere a lower bound
        >= ``bar``. Many configurations at once (a path) first take the shapes' bounding
        spheres (:meth:`_path_bounds`; a sphere's height over a half space), then the field or
        the support only where that is under the bar: on a path most pairs are far, and posing
        every core and measuring every pair would cost more than the spheres save."""
        k = ext.shape[0]
        if k * self.point.size <= _SPHERES_FIRST:
            return self.dense(ext)
        c = self._centres(ext)
        out = self._path_bounds(c, bar)
        if self._pt_rows.size:
            kk, pp = np.nonzero(out < bar)  # the half space rows are +inf here
            if kk.size:
                q = self._pt_of[pp]
                i, j = self._pt_i[q], self._pt_j[q]
                out[kk, pp] = _field(c[:, kk, i], self._cores_at(ext, kk, j), self.h[j].T,
                                     self.r[j] + self.rho[i])
        if self._pl_rows.size:
            s = self._pl_shape
            n = self._pl_n[:, 0]  # (3, p)
            height = (c[0].take(s, axis=1) * n[0] + c[1].take(s, axis=1) * n[1]
                      + c[2].take(s, axis=1) * n[2]) - self._pl_sphere
            kk, pp = np.nonzero(height < bar)
            if kk.size:
                height[kk, pp] = _support(self._cores_at(ext, kk, s[pp]), n[:, pp],
                                          self._pl_h[:, 0, pp], self._pl_off[pp])
            out[:, self._pl_rows] = height
        return out

    def _path_bounds(self, c: np.ndarray, bar: float) -> np.ndarray:
        """(k, P) lower bounds (m) of the pairs without a half space along a path (+inf in the
        half space rows), from the centres ``c`` (3, k, S) of its configurations in order: the
        two bounding spheres' gap wherever it is under ``bar``, and >= ``bar`` elsewhere.

        A path's samples come close together, so the gap is taken at the first sample of each
        window of :data:`_WINDOW`, less how far each of the two centres strays from there
        within the window (the gap cannot shrink by more); only the windows where that falls
        under the bar take the gap at each of their samples. When most windows do (a path
        that moves fast between samples) every sample takes it. The result is the one (k, P)
        array made (a gather of the windows' rows): each large temporary costs its page faults,
        as glibc hands such memory back to the OS when it is freed."""
        k = c.shape[1]
        first = np.arange(0, k, _WINDOW)
        runs = np.diff(np.append(first, k)).astype(np.intp)
        window = np.repeat(np.arange(first.size), runs)  # each sample's window
        # per coordinate: (k, S) arrays, not (3, k, S) ones
        stray = np.sqrt(sum((c[r] - c[r].take(first[window], axis=0)) ** 2 for r in range(3)))
        reach = np.maximum.reduceat(stray, first, axis=0) + _SLACK  # (W, S)
        i, j = self._pt_i, self._pt_j
        c0 = c[:, first]
        lb = (_sphere_gap(c0.take(i, axis=-1), c0.take(j, axis=-1), self._pt_rho)
              - reach.take(i, axis=1) - reach.take(j, axis=1))
        rows = np.full((first.size, self.point.size), np.inf)
        rows[:, self._pt_rows] = lb
        out = rows.take(window, axis=0)
        ww, pp = np.nonzero(lb < bar)
        if ww.size > _EVERY_SAMPLE * lb.size:
            out[:, self._pt_rows] = _sphere_gap((x.take(i, axis=-1) for x in c),
                                                (x.take(j, axis=-1) for x in c), self._pt_rho)
        elif ww.size:
            kk = (first[ww, None] + np.arange(_WINDOW)).ravel()
            pp = np.repeat(pp, _WINDOW)
            keep = kk < k
            kk, pp = kk[keep], pp[keep]
            out[kk, self._pt_rows[pp]] = _sphere_gap(c[:, kk, i[pp]], c[:, kk, j[pp]],
                                                     self._pt_rho[pp])
        return out

    def _centres(self, ext: np.ndarray) -> np.ndarray:
        """(3, k, S) every shape's bounding centre (world, m) for frames ``ext`` (k, F + 1, 4,
        4), the first the identity: the translation of :meth:`_cores`, per coordinate from
        (k, S) gathers (small arrays, not the (3, 4, k, S) of every core)."""
        lc = self.local[:, :3, 3]
        c = np.empty((3, ext.shape[0], self.frame.size))
        for r in range(3):
            row = ext[:, :, r]  # (k, F + 1, 4)
            c[r] = (row[:, :, 0].take(self.frame, axis=1) * lc[:, 0]
                    + row[:, :, 1].take(self.frame, axis=1) * lc[:, 1]
                    + row[:, :, 2].take(self.frame, axis=1) * lc[:, 2]
                    + row[:, :, 3].take(self.frame, axis=1))
        return c

    def _cores_at(self, ext: np.ndarray, kk: np.ndarray, s: np.ndarray) -> np.ndarray:
        """(3, 4, n) rows 0..2 of shapes ``s``' world ← core frames at configurations ``kk``
        (both (n,)), for frames ``ext`` as :meth:`_cores`: the few entries a path measures."""
        return np.matmul(ext[kk, self.frame[s], :3], self.local[s]).transpose(1, 2, 0)

_FEW = 4  # configurations: up to it, numpy's stacked product poses the cores (per matrix
# it costs more than the sums written out, per call less)
_SPHERES_FIRST = 4096  # entries (configurations x pairs): from there on, spheres go first
_WINDOW = 8  # samples of a path whose spheres' gap is bounded from the first's
_EVERY_SAMPLE = 0.3  # past this share of windows under the bar, every sample takes the gap
_SLACK = 1e-12  # m: added to how far a centre strays, for the rounding of the bound


def _sphere_gap(ci: Iterable[np.ndarray], cj: Iterable[np.ndarray], rho: np.ndarray
                ) -> np.ndarray:
    """The gap (m) of two bounding spheres of centres ``ci``, ``cj`` (their three coordinates:
    (3, ...) arrays, or one coordinate at a time so that no (3, ...) temporary is made) and
    radii summing to ``rho``."""
    return np.sqrt(sum((a - b) ** 2 for a, b in zip(ci, cj))) - rho


def _field(c: np.ndarray, C: np.ndarray, h: np.ndarray, minus: np.ndarray) -> np.ndarray:
    """The field of cores ``C`` (3, 4, ...) with half extents ``h`` (3, ...) at the points
    ``c`` (3, ...), less ``minus``: the bound of a pair (coordinates first)."""
    x = c - C[:, 3]
    loc = (C[:, :3] * x[:, None]).sum(axis=0)  # x in the core's axes: x^T R
    q = np.abs(loc) - h
    outside = np.maximum(q, 0.0)
    return np.sqrt((outside * outside).sum(axis=0)) + np.minimum(q.max(axis=0), 0.0) - minus


def _support(C: np.ndarray, n: np.ndarray, h: np.ndarray, minus: np.ndarray) -> np.ndarray:
    """The height over a plane through the origin of normal ``n`` (3, ...) of the lowest point
    of cores ``C`` (3, 4, ...) with half extents ``h`` (3, ...), less ``minus``: a half space
    pair's exact distance once the plane's offset is in ``minus``."""
    nt = (C * n[:, None]).sum(axis=0)  # n·axes, n·centre
    return nt[3] - (np.abs(nt[:3]) * h).sum(axis=0) - minus
