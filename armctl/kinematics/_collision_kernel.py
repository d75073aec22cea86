"""The compiled (numba) engine of :meth:`CollisionModel.distances
<armctl.kinematics.geometry.CollisionModel.distances>` under a bar: every pair's bound (the
prefilter of :mod:`armctl.kinematics.collision_bounds`) and the exact distance of every near pair
of a round shape (capsule or sphere against a capsule, a sphere, a box or a cylinder; any shape
against a half space), in one loop with no temporaries. Near pairs of a box against a box or a
cylinder are flagged for the numpy kernels. Imported only by :mod:`armctl.kinematics.kernels`
(when numba is installed).

The formulas are those of :mod:`armctl.kinematics.geometry` and
:mod:`armctl.kinematics.collision_bounds` (the cores' fields; the clamped normal equations of
:func:`~armctl.kinematics.geometry.segment_segment`; the candidate parameters of
:func:`~armctl.kinematics.geometry.segment_box`; the narrowing search of
:func:`~armctl.kinematics.geometry.segment_cylinder`), written per pair.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from armctl.kinematics._chain_kernel import _first, _move, _times_next
from armctl.kinematics._collision_codes import EPS as _EPS
from armctl.kinematics._collision_codes import (
    GROUP_COLUMNS,
    OTHER,
    PAIR_COLUMNS,
    PLANE,
    ROUND,
    ROUND_BOX,
    SHAPE_COLUMNS,
)

_GRID = 17  # as geometry.segment_cylinder
_ROUNDS = 9


@njit(cache=True)
def _clip01(x):
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@njit(cache=True)
def _segment_segment(p0, p1, q0, q1):
    """Distance (m) between the segments p0–p1 and q0–q1 (3-vectors)."""
    d1x, d1y, d1z = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    d2x, d2y, d2z = q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]
    rx, ry, rz = p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    a_ok = a > _EPS
    e_ok = e > _EPS
    a_s = a if a_ok else 1.0
    e_s = e if e_ok else 1.0
    denom = a * e - b * b
    par = denom <= _EPS * max(a * e, _EPS)
    s = 0.0 if par else _clip01((b * f - c * e) / denom)
    t = (b * s + f) / e_s
    if t < 0.0:
        s = _clip01(-c / a_s)
    elif t > 1.0:
        s = _clip01((b - c) / a_s)
    t = _clip01(t)
    if not a_ok:
        s = 0.0
        t = _clip01(f / e_s)
    if not e_ok:
        t = 0.0
        if a_ok:
            s = _clip01(-c / a_s)
    dx = rx + d1x * s - d2x * t
    dy = ry + d1y * s - d2y * t
    dz = rz + d1z * s - d2z * t
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def _point_box(x, y, z, h):
    """Signed distance (m) of the point (x, y, z) (box frame) to a box of half extents h."""
    qx, qy, qz = abs(x) - h[0], abs(y) - h[1], abs(z) - h[2]
    ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
    return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)


@njit(cache=True)
def _segment_box(p0, d, h, t):
    """Signed distance (m) of the segment p0 + s d, s in [0, 1] (box frame) to a box of half
    extents h: the least field over the candidates of geometry._box_candidates (``t``: a
    scratch array of 30)."""
    n = 0
    t[0] = 0.0
    t[1] = 1.0
    n = 2
    ds = np.empty(3)
    for k in range(3):
        ds[k] = d[k] if abs(d[k]) > _EPS else _EPS
        t[n] = _clip01((h[k] - p0[k]) / ds[k])
        t[n + 1] = _clip01((-h[k] - p0[k]) / ds[k])
        n += 2
    # the 8 breakpoints in order (insertion sort)
    for a in range(1, 8):
        v = t[a]
        b = a - 1
        while b >= 0 and t[b] > v:
            t[b + 1] = t[b]
            b -= 1
        t[b + 1] = v
    # each piece's quadratic minimum (outside)
    for a in range(7):
        lo, hi = t[a], t[a + 1]
        mid = 0.5 * (lo + hi)
        num = 0.0
        den = 0.0
        for k in range(3):
            pm = p0[k] + mid * d[k]
            if abs(pm) > h[k]:
                sg = 1.0 if pm > 0.0 else -1.0
                sd = sg * d[k]
                num += (sg * p0[k] - h[k]) * sd
                den += sd * sd
        tq = -num / (den if den > _EPS else 1.0)
        t[8 + a] = lo if tq < lo else (hi if tq > hi else tq)
    # inside: where a coordinate crosses zero, and where two of the planes +-x_k - h_k meet
    n = 15
    for k in range(3):
        t[n] = _clip01(-p0[k] / ds[k])
        n += 1
    for j in range(3):
        for k in range(j + 1, 3):
            for sj in (1.0, -1.0):
                for sk in (1.0, -1.0):
                    den2 = sk * d[k] - sj * d[j]
                    if abs(den2) > _EPS:
                        t[n] = _clip01((h[k] - h[j] - sk * p0[k] + sj * p0[j]) / den2)
                    else:
                        t[n] = 0.0
                    n += 1
    best = np.inf
    for a in range(n):
        s = t[a]
        best = min(best, _point_box(p0[0] + s * d[0], p0[1] + s * d[1], p0[2] + s * d[2], h))
    return best


@njit(cache=True)
def _point_cylinder(x, y, z, r, hl):
    dr = math.hypot(x, y) - r
    dz = abs(z) - hl
    return math.hypot(max(dr, 0.0), max(dz, 0.0)) + min(max(dr, dz), 0.0)


@njit(cache=True)
def _segment_cylinder(p0, d, r, hl):
    """Signed distance (m) of the segment p0 + s d (cylinder frame) to a solid cylinder: the
    narrowing search of geometry.segment_cylinder (the same grid and rounds)."""
    lo = 0.0
    width = 1.0
    best = np.inf
    for _ in range(_ROUNDS):
        fmin = np.inf
        gmin = 0
        for g in range(_GRID):
            s = lo + width * (g / (_GRID - 1))
            f = _point_cylinder(p0[0] + s * d[0], p0[1] + s * d[1], p0[2] + s * d[2], r, hl)
            if f < fmin:
                fmin = f
                gmin = g
        best = min(best, fmin)
        tk = lo + width * (gmin / (_GRID - 1))
        step = width / (_GRID - 1)
        lo = _clip01(tk - step)
        width = min(tk + step, 1.0) - lo
    return best


# The work array of one call (one allocation): per shape its bounding centre (3, world), its
# core frame's rows 0..2 (12, world: posed only when a pair needs them) and whether it is
# posed; a gap per shape (of one group's second body); then scratch for the exact kernels
# (30 + 12) and the chain's product (32).
_CORE = 3  # x S: where the cores start
_POSED = 15  # x S: the posed flags
_GAPS = 16  # x S: the shapes' gaps to the other body of a group
_SCRATCH = 17  # x S: the scratch


@njit(cache=True)
def _work(t):
    return np.empty(_SCRATCH * int(t[0]) + 74)


@njit(cache=True)
def _pose(t, frames, c, s, w):
    """Shape s's core frame (world, rows 0..2) into the work array, once per configuration."""
    S = int(t[0])
    if w[_POSED * S + s] != 0.0:
        return
    w[_POSED * S + s] = 1.0
    b = int(t[3]) + SHAPE_COLUMNS * s
    o = _CORE * S + 12 * s
    f = int(t[b])
    for r in range(3):
        for q in range(4):
            v = t[b + 1 + 4 * r + q]
            if f >= 0:
                v = (frames[c, f, r, 0] * t[b + 1 + q] + frames[c, f, r, 1] * t[b + 5 + q]
                     + frames[c, f, r, 2] * t[b + 9 + q])
                if q == 3:
                    v += frames[c, f, r, 3]
            w[o + 4 * r + q] = v


@njit(cache=True)
def _ends(t, w, s, a, b):
    """a, b = the world ends of shape s's core segment (along its core z)."""
    S = int(t[0])
    o = _CORE * S + 12 * s
    hz = t[int(t[3]) + SHAPE_COLUMNS * s + 15]
    for r in range(3):
        a[r] = w[o + 4 * r + 3] - hz * w[o + 4 * r + 2]
        b[r] = w[o + 4 * r + 3] + hz * w[o + 4 * r + 2]


@njit(cache=True)
def _in_core(t, w, s, p, out):
    """out = p (world) in shape s's core frame."""
    o = _CORE * int(t[0]) + 12 * s
    x, y, z = p[0] - w[o + 3], p[1] - w[o + 7], p[2] - w[o + 11]
    for r in range(3):
        out[r] = w[o + r] * x + w[o + 4 + r] * y + w[o + 8 + r] * z


@njit(cache=True)
def _exact(t, w, pb):
    """The exact distance (m) of the near pair of a round shape at t[pb] (its two cores
    posed)."""
    S = int(t[0])
    osh = int(t[3])
    kd = int(t[pb + 4])
    ei = int(t[pb + 2])
    ej = int(t[pb + 3])
    sc = _SCRATCH * S
    scratch = w[sc:sc + 30]
    a0 = w[sc + 30:sc + 33]
    a1 = w[sc + 33:sc + 36]
    b0 = w[sc + 36:sc + 39]
    b1 = w[sc + 39:sc + 42]
    ri = t[osh + SHAPE_COLUMNS * ei + 16]
    bj = osh + SHAPE_COLUMNS * ej
    _ends(t, w, ei, a0, a1)
    if kd == ROUND:
        _ends(t, w, ej, b0, b1)
        return _segment_segment(a0, a1, b0, b1) - ri - t[bj + 16]
    _in_core(t, w, ej, a0, b0)
    _in_core(t, w, ej, a1, b1)
    for r in range(3):
        a0[r] = b1[r] - b0[r]
    if kd == ROUND_BOX:
        return _segment_box(b0, a0, t[bj + 13:bj + 16], scratch) - ri
    return _segment_cylinder(b0, a0, t[bj + 13], t[bj + 15]) - ri


@njit(cache=True)
def _check(t, frames, c, below, out, need, write, w):
    """Configuration c: with ``write``, every pair's value into ``out[c]`` (exact under
    ``below``, a lower bound >= it elsewhere) and ``need[c]`` (True where numpy must measure a
    near box pair), returning how many values are under ``below`` and how many of them numpy
    must measure; without, it writes nothing and returns at the first such pair."""
    S = int(t[0])
    osh = int(t[3])
    opa = int(t[4])
    ogr = int(t[5])
    core = _CORE * S
    # every shape's bounding centre (its core frame's origin), and no core posed yet
    for s in range(S):
        b = osh + SHAPE_COLUMNS * s
        f = int(t[b])
        for r in range(3):
            v = t[b + 4 + 4 * r]
            if f >= 0:
                v = (frames[c, f, r, 0] * t[b + 4] + frames[c, f, r, 1] * t[b + 8]
                     + frames[c, f, r, 2] * t[b + 12] + frames[c, f, r, 3])
            w[3 * s + r] = v
        w[_POSED * S + s] = 0.0
    near = 0
    needs = 0
    gaps = _GAPS * S
    for g in range(int(t[2])):
        gb = ogr + GROUP_COLUMNS * g
        start = int(t[gb + 11])
        plane = t[gb + 10] > 0.0
        # the two bodies' bounding spheres (or the first's against a half space)
        ax, ay, az = _point(frames, c, t, gb)
        bx, by, bz = _point(frames, c, t, gb + 5)
        if plane:
            lb = ax * bx + ay * by + az * bz - t[gb + 9] - t[gb + 4]
        else:
            gx, gy, gz = ax - bx, ay - by, az - bz
            lb = math.sqrt(gx * gx + gy * gy + gz * gz) - t[gb + 4] - t[gb + 9]
        if lb >= below:
            if write:
                for pos in range(start, int(t[gb + 12])):
                    p = int(t[opa + PAIR_COLUMNS * pos + 6])
                    out[c, p] = lb
                    need[c, p] = False
            continue
        # then each shape's bounding sphere against the other body's: a bound of its row (the
        # first body's shapes) or column (the second's; nothing to add against a half space)
        a0 = int(t[gb + 13])
        b0 = int(t[gb + 15])
        nb = int(t[gb + 16])
        for k in range(nb):
            s = b0 + k
            v = -np.inf
            if not plane:
                x, y, z = w[3 * s] - ax, w[3 * s + 1] - ay, w[3 * s + 2] - az
                v = math.sqrt(x * x + y * y + z * z) - t[osh + SHAPE_COLUMNS * s + 17] - t[gb + 4]
            w[gaps + k] = v
        for row in range(int(t[gb + 14])):
            s = a0 + row
            x, y, z = w[3 * s], w[3 * s + 1], w[3 * s + 2]
            if plane:
                va = x * bx + y * by + z * bz - t[gb + 9]
            else:
                x, y, z = x - bx, y - by, z - bz
                va = math.sqrt(x * x + y * y + z * z) - t[gb + 9]
            va -= t[osh + SHAPE_COLUMNS * s + 17]
            for col in range(nb):
                pb = opa + PAIR_COLUMNS * (start + row * nb + col)
                p = int(t[pb + 6])
                lb = max(va, w[gaps + col])
                if lb >= below:
                    if write:
                        out[c, p] = lb
                        need[c, p] = False
                    continue
                i = int(t[pb])
                j = int(t[pb + 1])
                kd = int(t[pb + 4])
                bi = osh + SHAPE_COLUMNS * i
                bj = osh + SHAPE_COLUMNS * j
                flag = False
                if kd == PLANE:
                    # the plane's normal is its core z, through its core centre: the height of
                    # the shape's core centre less the core's spread along the normal
                    _pose(t, frames, c, i, w)
                    _pose(t, frames, c, j, w)
                    ci = core + 12 * i
                    cj = core + 12 * j
                    d = -t[bi + 16]
                    for r in range(3):
                        d += (w[ci + 4 * r + 3] - w[cj + 4 * r + 3]) * w[cj + 4 * r + 2]
                        na = (w[ci + r] * w[cj + 2] + w[ci + 4 + r] * w[cj + 6]
                              + w[ci + 8 + r] * w[cj + 10])
                        d -= t[bi + 13 + r] * abs(na)
                else:
                    # the bounding spheres first (the cheaper bound), then the body side's field
                    # at the point side's centre, less that centre's bounding radius
                    x = w[3 * i] - w[3 * j]
                    y = w[3 * i + 1] - w[3 * j + 1]
                    z = w[3 * i + 2] - w[3 * j + 2]
                    d = math.sqrt(x * x + y * y + z * z) - t[bi + 17] - t[bj + 17]
                    if d < below:
                        _pose(t, frames, c, j, w)
                        cj = core + 12 * j
                        q2 = 0.0
                        inside = -np.inf
                        for r in range(3):
                            qr = (abs(w[cj + r] * x + w[cj + 4 + r] * y + w[cj + 8 + r] * z)
                                  - t[bj + 13 + r])
                            inside = max(inside, qr)
                            if qr > 0.0:
                                q2 += qr * qr
                        d = math.sqrt(q2) + min(inside, 0.0) - t[bj + 16] - t[bi + 17]
                        if d < below and t[pb + 5] == 0.0:
                            if kd == OTHER:
                                flag = True
                            else:
                                _pose(t, frames, c, i, w)
                                d = _exact(t, w, pb)
                if write:
                    out[c, p] = d
                    need[c, p] = flag
                if flag:
                    needs += 1
                if d < below:
                    near += 1
                    if not write:
                        return near, needs
    return near, needs


@njit(cache=True)
def _point(frames, c, t, k):
    """The point t[k + 1:k + 4] carried by frame t[k] (-1: already in the world)."""
    f = int(t[k])
    if f < 0:
        return t[k + 1], t[k + 2], t[k + 3]
    x, y, z = t[k + 1], t[k + 2], t[k + 3]
    return (frames[c, f, 0, 0] * x + frames[c, f, 0, 1] * y + frames[c, f, 0, 2] * z
            + frames[c, f, 0, 3],
            frames[c, f, 1, 0] * x + frames[c, f, 1, 1] * y + frames[c, f, 1, 2] * z
            + frames[c, f, 1, 3],
            frames[c, f, 2, 0] * x + frames[c, f, 2, 1] * y + frames[c, f, 2, 2] * z
            + frames[c, f, 2, 3])


@njit(cache=True)
def _frames_at(t, q, frames, c, w):
    """frames[c] = the chain's frames at the joint vector q (as
    :func:`armctl.kinematics._chain_kernel.frames`: base, each joint's frame after its motion
    in its own orientation, TCP), from the chain block of the table."""
    och = int(t[6])
    if och < 0 or q.shape[0] != int(t[och]):
        raise ValueError("no chain in the table, or a wrong number of joint values")
    n = int(t[och])
    Fp = t[och + 1:och + 1 + 16 * (n + 2)]
    al = och + 1 + 16 * (n + 2)
    o = _SCRATCH * int(t[0]) + 42
    T = w[o:o + 16]
    A = w[o + 16:o + 32]
    _first(Fp, T, 0)
    for i in range(n):
        _move(T, 0, Fp[16 * i + 12] != 0.0, q[i])
        a = al + 9 * i
        for r in range(3):
            for k in range(3):
                frames[c, i + 1, r, k] = (T[4 * r] * t[a + k] + T[4 * r + 1] * t[a + 3 + k]
                                          + T[4 * r + 2] * t[a + 6 + k])
            frames[c, i + 1, r, 3] = T[4 * r + 3]
        for k in range(4):
            frames[c, i + 1, 3, k] = T[12 + k]
        _times_next(Fp, i + 1, T, 0, A, 0)
        T[:] = A
    for k in range(16):
        frames[c, 0, k // 4, k % 4] = Fp[16 * (n + 1) + k]
        frames[c, n + 1, k // 4, k % 4] = T[k]


@njit(cache=True)
def distances_below(t, frames, below, out, need):
    """Fill ``out`` (k, P): exact distances (m) of near pairs, bounds elsewhere; ``need``
    (k, P) True where a near pair is a box against a box or a cylinder (numpy measures it).
    Returns how many entries are under ``below`` and how many of them numpy must measure.

    ``t``: the model's table (:meth:`armctl.kinematics.collision_bounds.PairBounds.kernel_table`;
    the layout is in :mod:`armctl.kinematics._collision_codes`). Per shape: its frame (an index
    into ``frames``; -1 for a fixed shape, whose core frame is the world's), its core frame's
    rows 0..2 (12, local), the core's half extents (3), its radius and its bounding radius (see
    :func:`armctl.kinematics.collision_bounds.core_of`; a half space's core frame has z along
    its normal, through its plane). Per pair, in the groups' order: the point side, the body
    side (a half space second), the two shapes in the order round, box, cylinder, the kind
    (:data:`PLANE` ...), 1 where the bound is exact, and the pair's index (its column of
    ``out``). Per pair of bodies (a group): their bounding spheres (frame, local centre,
    radius; a half space: -1, its normal and offset), 1 when the second is a half space, its
    range of pair rows, and each body's first shape and number of shapes (see
    :meth:`armctl.kinematics.collision_bounds.PairBounds._body_pairs`).

    Bounds, cheapest first: a pair of bodies whose spheres are ``below`` apart gives every pair
    of theirs that gap; then one shape's sphere against the other body's bounds a row or a
    column of the group; then the two shapes' spheres, then the field (the bounds of
    :mod:`armctl.kinematics.collision_bounds`), then the exact distance. ``frames`` (k, F, 4,
    4); ``below``: the bar (m, < 0 counts as 0). Few
    arguments: numba checks each one's type on every call."""
    below = max(below, 0.0)
    w = _work(t)
    near = 0
    needs = 0
    for c in range(frames.shape[0]):
        a, b = _check(t, frames, c, below, out, need, True, w)
        near += a
        needs += b
    return near, needs


@njit(cache=True)
def distances_below_at(t, Q, below, frames, out, need):
    """:func:`distances_below` at the joint vectors ``Q`` (k, dof) of the chain in the table:
    the frames are written into ``frames`` (k, dof + 2, 4, 4) on the way (for the pairs numpy
    measures)."""
    below = max(below, 0.0)
    w = _work(t)
    near = 0
    needs = 0
    for c in range(Q.shape[0]):
        _frames_at(t, Q[c], frames, c, w)
        a, b = _check(t, frames, c, below, out, need, True, w)
        near += a
        needs += b
    return near, needs


@njit(cache=True)
def clear_at(t, q, below):
    """Whether every pair is at least ``below`` (m) apart at the joint vector ``q`` (dof,) of
    the chain in the table: :func:`distances_below_at` with no value under the bar (False too
    when a near pair is numpy's to measure). Writes nothing: it stops at the first near pair."""
    below = max(below, 0.0)
    if int(t[6]) < 0:
        raise ValueError("no chain in the table")
    w = _work(t)
    frames = np.empty((1, int(t[int(t[6])]) + 2, 4, 4))
    _frames_at(t, q, frames, 0, w)
    near, needs = _check(t, frames, 0, below, np.empty((0, 0)),
                         np.empty((0, 0), dtype=np.bool_), False, w)
    return near == 0 and needs == 0
