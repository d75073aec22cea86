"""The collision screen: whether one configuration keeps every checked pair at least a bar
apart, proved in a few numpy calls before any pair is measured (pure numpy, no policy).

numpy costs about a microsecond per call whatever the array's size, so measuring hundreds of
pairs by kind, or even bounding each of them, costs tens of calls. The screen instead poses
every point it needs (each shape's bounding centre, and the corners of the shapes that face a
half space) in one product over the chain's internal frames (world ← joint frame with z the
axis, the identity first: :meth:`~armctl.kinematics.model.ChainModel.internal_frames`), with
each shape's local numbers moved once into those frames, and then answers every pair in one
vectorised test of three kinds:

* two shapes that move with each other or apart: their bounding spheres' gap
  (centre distance minus both radii, :func:`~armctl.kinematics.collision_bounds.core_of`);
* a shape against a box or a cylinder that never moves in the world (the base's own shapes,
  the scene's obstacles): the box's field (for a cylinder its bounding box's) at the shape's
  bounding centre, less the shape's bounding radius: tight where a long box's sphere is not;
* a shape against a half space: the height of its core's lowest corner, less its radius
  (exact: a sphere's centre, a capsule's two ends, a box's eight corners).

A capsule's bounding sphere is loose along its length, so the pairs with a capsule that this
does not prove (at most :data:`LOOK_AGAIN`) get a second look, each capsule seen as up to
:data:`BEADS` smaller spheres along it (:func:`_beads`), against the other shape's (or the
still box's field).

Each is a lower bound of the pair's distance. When every bound is at least the bar (plus
:data:`SLACK` for rounding) the configuration is clear and nothing is measured; otherwise the
answer is "not proved" and the caller measures the pairs
(:meth:`~armctl.kinematics.geometry.CollisionModel.distances`). A NaN joint is never proved
clear.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from armctl.kinematics.spatial import inv_pose

if TYPE_CHECKING:  # pragma: no cover
    from armctl.kinematics.collision_bounds import PairBounds

__all__ = ["BEADS", "BEAD_LOSS", "LOOK_AGAIN", "SLACK", "ClearScreen"]

BEADS = 8  # the most spheres a capsule is seen as, at the second look ...
BEAD_LOSS = 0.0025  # m: ... each at most this much (or a BEADS-th of its half length) bigger
LOOK_AGAIN = 12  # pairs at most: more not proved at first, and the configuration is measured
# (near contact many pairs are, and beads for all of them would cost more than they save)
SLACK = 1e-9  # m: added to the bar, for the rounding of frames posed another way than the
# pairs' own (the internal frames, the shapes' numbers moved into them)


class ClearScreen:
    """The screen of the pairs of ``bounds`` (their shapes' cores and sides, see
    :class:`~armctl.kinematics.collision_bounds.PairBounds`) for a chain of ``dof`` joints whose
    first public frame is ``base`` (4x4) and whose joint frames are the internal ones times
    ``align`` (dof, 4, 4) (:class:`~armctl.kinematics.model.ChainModel`); ``solid`` (S,) marks
    the boxes and cylinders (their cores are their boxes, or bounding boxes)."""

    def __init__(self, bounds: PairBounds, solid: np.ndarray, base: np.ndarray,
                 align: np.ndarray) -> None:
        S = bounds.frame.size
        dof = len(align)
        public = bounds.frame - 1  # -1: fixed (world)
        frame = np.where(public > 0, public, 0)  # fixed and base shapes: the identity
        # each core in its internal frame: the base's in the world, a joint's turned by align
        move = np.tile(np.eye(4), (S, 1, 1))
        move[public == 0] = base
        joint = (public >= 1) & (public <= dof)
        move[joint] = np.asarray(align, float)[public[joint] - 1]
        core = move @ bounds.local
        # the points (homogeneous, internal frame, one column each): every shape's centre and
        # a zero, the corners of the shapes against a half space, the ends of capsules
        cols: list[np.ndarray] = [core[:, :, 3], np.zeros((1, 4))]
        col_frame: list[np.ndarray] = [frame, np.zeros(1, int)]

        def add_points(k: int, local: np.ndarray) -> int:
            """Columns for shape ``k``'s core points ``local`` (m, 4): the first's index."""
            first = sum(len(c) for c in cols)
            cols.append((core[k] @ local.T).T)
            col_frame.append(np.full(len(local), frame[k]))
            return first

        # the buffer's rows: the world (4), each still solid's axes (3), each plane's height (1)
        still = np.flatnonzero(solid & (frame == 0))  # boxes and cylinders fixed in the world
        row_of_solid = {int(k): 4 + 3 * n for n, k in enumerate(still)}
        rows = [inv_pose(core[k])[:3] for k in still]
        row_of_plane: dict[int, int] = {}
        h_at: list[tuple[int, int]] = []  # (row, column) of every corner's height
        h_minus: list[float] = []
        for p in np.flatnonzero(bounds.plane):
            k, pl = int(bounds.point[p]), int(bounds.body[p])
            if pl not in row_of_plane:
                row_of_plane[pl] = 4 + 3 * len(still) + len(row_of_plane)
                T = bounds.local[pl]  # z along the normal, through the plane
                rows.append(np.r_[T[:3, 2], -float(T[:3, 2] @ T[:3, 3])][None])
            corners = _corners(bounds.h[k])
            first = add_points(k, corners)
            h_at += [(row_of_plane[pl], first + n) for n in range(len(corners))]
            h_minus += [float(bounds.r[k])] * len(corners)
        # the pairs without a half space, each a (row, column) of its two ends (per coordinate
        # from there), what the difference may be (H) and the radii; and, for a second look at
        # those with a capsule, the beads of both shapes (:func:`_beads`)
        ends: list[tuple[tuple[int, int], tuple[int, int]]] = []
        H, rad = [], []
        twice: list[tuple[int, int, int]] = []  # (entry, shape, shape or still solid)
        capsule = (bounds.h[:, 2] > 0.0) & ~solid
        for p in np.flatnonzero(~bounds.plane):
            a, b = int(bounds.point[p]), int(bounds.body[p])
            if a in row_of_solid and b not in row_of_solid:
                a, b = b, a
            if b in row_of_solid:  # the shape's centre in the box's axes, against the zero
                ends.append(((row_of_solid[b], a), (0, S)))
                H.append(bounds.h[b])
                rad.append(bounds.rho[a] + bounds.r[b])
                if capsule[a]:
                    twice.append((len(rad) - 1, a, b))
                continue
            ends.append(((0, a), (0, b)))  # two bounding spheres
            H.append(np.zeros(3))
            rad.append(bounds.rho[a] + bounds.rho[b])
            if capsule[a] or capsule[b]:
                twice.append((len(rad) - 1, a, b))
        beads: dict[int, tuple[list[int], list[float]]] = {}  # shape: its beads' columns, radii
        for k in dict.fromkeys(k for _, a, b in twice for k in (a, b)):
            if k in row_of_solid:  # the box itself, in its axes
                beads[k] = [S], [float(bounds.r[k])]
            elif capsule[k]:
                z, radii = _beads(float(bounds.h[k, 2]), float(bounds.r[k]))
                first = add_points(k, np.c_[np.zeros((len(z), 2)), z, np.ones(len(z))])
                beads[k] = list(range(first, first + len(z))), radii.tolist()
            else:  # a sphere, or a box on a link: its bounding sphere
                beads[k] = [k], [float(bounds.rho[k])]
        L = np.concatenate(cols).T  # (4, N)
        N = L.shape[1]
        self._L = np.ascontiguousarray(L)
        f = np.concatenate(col_frame)
        self._gather = (4 * f[None, :] + np.arange(4)[:, None]) * N + np.arange(N)  # (4, N)
        self._M = np.concatenate(rows) if rows else np.zeros((0, 4))
        self._buf_rows = 4 + len(self._M)
        xyz = np.arange(3)[:, None]

        def flat(at: list[tuple[int, int]]) -> np.ndarray:
            """(3, n) flat buffer indices of the three coordinates at each (row, column)."""
            r, c = np.array(at, dtype=np.intp).reshape(-1, 2).T
            return (r[None] + xyz) * N + c[None]

        self._one, self._other = flat([e[0] for e in ends]), flat([e[1] for e in ends])
        self._H = np.array(H, float).reshape(-1, 3).T.copy()  # (3, E)
        self._rad = np.array(rad, float)  # (E,)
        hr, hc = np.array(h_at, dtype=np.intp).reshape(-1, 2).T
        self._heights = hr * N + hc
        self._h_minus = np.array(h_minus, float)
        # the second look: per entry its row in the bead arrays (-1: none); per row every bead
        # of one shape against every bead of the other, repeated up to the longest row
        self._twice_of = np.full(len(rad), -1, dtype=np.intp)
        self._twice_of[[e for e, _, _ in twice]] = np.arange(len(twice))
        width = max((len(beads[a][0]) * len(beads[b][0]) for _, a, b in twice), default=1)
        n = len(twice)
        pair_cols = np.zeros((n, 2, width), dtype=np.intp)  # per row: the beads' columns
        self._bead_rad = np.zeros((n, width))
        row0 = np.zeros(n, dtype=np.intp)  # the beads of the first in the still box's axes
        self._bead_H = np.zeros((n, 3, 1))
        for r, (_, a, b) in enumerate(twice):
            (ca, ra), (cb, rb) = beads[a], beads[b]
            m = len(ca) * len(cb)
            pair_cols[r, 0, :m], pair_cols[r, 1, :m] = np.repeat(ca, len(cb)), np.tile(cb, len(ca))
            self._bead_rad[r, :m] = np.add.outer(ra, rb).ravel()
            pair_cols[r, :, m:] = pair_cols[r, :, :1]  # the first pair again, up to the longest row
            self._bead_rad[r, m:] = self._bead_rad[r, 0]
            if b in row_of_solid:
                row0[r] = row_of_solid[b]
                self._bead_H[r, :, 0] = bounds.h[b]
        # row first (n, 2, 3, width): the rows a look takes then lie whole in memory
        rows0 = np.stack([row0, np.zeros(n, dtype=np.intp)], axis=1)  # (n, 2)
        self._beads = ((rows0[:, :, None, None] + np.arange(3)[None, None, :, None]) * N
                       + pair_cols[:, :, None, :])
        self._bars: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None

    def _thresholds(self, bar: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """For ``bar`` (m): per pair the least squared gap of its spheres or box field that
        proves it, per plane corner the least height, per pair of beads their least squared
        gap (m^2, m, m^2), after ``bar`` itself. Made once per bar (a guard asks for one)."""
        bars = self._bars
        if bars is None or bars[0] != bar:
            b = bar + SLACK
            bars = (bar, (b + self._rad) ** 2, b + self._h_minus, (b + self._bead_rad) ** 2)
            self._bars = bars  # one tuple, swapped whole: a reader never sees half of it
        return bars

    def clear(self, frames: np.ndarray, bar: float) -> bool:
        """True when every pair is proved at least ``bar`` (m, >= 0) apart at the internal
        frames ``frames`` (dof + 2, 4, 4); False when some pair may be nearer (then measure).

        Elementwise ufuncs, index arrays and ``count_nonzero`` only: numpy's reductions
        (``sum``, ``all``, ``einsum``) cost two or three times as much per call, and the calls
        are the cost here."""
        _, gap2, height, bead2 = self._thresholds(bar)
        buf = np.empty((self._buf_rows, self._L.shape[1]))
        np.dot(frames.reshape(-1, 4), self._L).take(self._gather, out=buf[:4])
        if len(self._M):
            np.dot(self._M, buf[:4], out=buf[4:])
        flat = buf.reshape(-1)
        # counted where proved (>=): a NaN never is
        if np.count_nonzero(flat[self._heights] >= height) < height.size:
            return False
        d = flat[self._one] - flat[self._other]
        np.abs(d, out=d)
        d -= self._H
        np.maximum(d, 0.0, out=d)
        d *= d
        ok = d[0] + d[1] + d[2] >= gap2
        if np.count_nonzero(ok) == ok.size:
            return True
        near = ~ok
        # a second look at the pairs not proved: each must have a capsule (else it may be near)
        rows = self._twice_of[near]
        if rows.size > LOOK_AGAIN or np.count_nonzero(rows < 0):
            return False
        ends = flat[self._beads[rows]]
        d = np.abs(ends[:, 0] - ends[:, 1])
        d -= self._bead_H[rows]
        np.maximum(d, 0.0, out=d)
        d *= d
        ok = d[:, 0] + d[:, 1] + d[:, 2] >= bead2[rows]
        return np.count_nonzero(ok) == ok.size


def _beads(half: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """A capsule of half length ``half`` and ``radius`` (m) as up to :data:`BEADS` spheres:
    their centres along its core's z and their radii, each the sphere about the middle of an
    equal piece of the segment, its radius the piece's half length plus the capsule's (so that
    it holds that piece's whole capsule): a sphere is at most :data:`BEAD_LOSS` (or a
    :data:`BEADS`-th of the half length) larger than the capsule it covers."""
    n = int(min(max(math.ceil(half / BEAD_LOSS), 1), BEADS))
    z = -half + (2.0 * np.arange(n) + 1.0) * half / n
    return z, np.full(n, half / n + radius)


def _corners(h: np.ndarray) -> np.ndarray:
    """(m, 4) the distinct corners (homogeneous) of a core box of half extents ``h`` (3,): one
    point for a sphere, two ends for a capsule, eight for a box."""
    signs = [(-1.0, 1.0) if v > 0.0 else (1.0,) for v in h]
    return np.array([(x * h[0], y * h[1], z * h[2], 1.0)
                     for x in signs[0] for y in signs[1] for z in signs[2]])
