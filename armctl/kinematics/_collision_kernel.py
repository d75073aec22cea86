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

from armctl.kinematics._chain_kernel import frames as chain_frames
from armctl.kinematics._collision_codes import EPS as _EPS
from armctl.kinematics._collision_codes import OTHER, PLANE, ROUND, ROUND_BOX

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


@njit(cache=True)
def _ends(C, shapes, s, a, b):
    """a, b = the world ends of shape s's core segment (along its core z)."""
    for r in range(3):
        a[r] = C[s, r, 3] - shapes[s, 15] * C[s, r, 2]
        b[r] = C[s, r, 3] + shapes[s, 15] * C[s, r, 2]


@njit(cache=True)
def _in_core(C, s, p, out):
    """out = p (world) in shape s's core frame."""
    x, y, z = p[0] - C[s, 0, 3], p[1] - C[s, 1, 3], p[2] - C[s, 2, 3]
    for r in range(3):
        out[r] = C[s, 0, r] * x + C[s, 1, r] * y + C[s, 2, r] * z


@njit(cache=True)
def _pose_core(frames, c, shapes, s, C):
    """C[s] = world ← shape s's core at configuration c (rows 0..2)."""
    f = int(shapes[s, 0])
    for r in range(3):
        for q in range(4):
            v = shapes[s, 1 + 4 * r + q]
            if f >= 0:
                v = (frames[c, f, r, 0] * shapes[s, 1 + q] + frames[c, f, r, 1] * shapes[s, 5 + q]
                     + frames[c, f, r, 2] * shapes[s, 9 + q])
                if q == 3:
                    v += frames[c, f, r, 3]
            C[s, r, q] = v


@njit(cache=True)
def _posed_point(frames, c, f, table, g, k, out):
    """out = the point table[g, k:k + 3] carried by frame f (-1: already in the world)."""
    for r in range(3):
        v = table[g, k + r]
        if f >= 0:
            v = (frames[c, f, r, 0] * table[g, k] + frames[c, f, r, 1] * table[g, k + 1]
                 + frames[c, f, r, 2] * table[g, k + 2] + frames[c, f, r, 3])
        out[r] = v


@njit(cache=True)
def _exact(C, shapes, pairs, p, scratch):
    """The exact distance (m) of the near pair p of a round shape (posed in C)."""
    kd = int(pairs[p, 4])
    ei = int(pairs[p, 2])
    ej = int(pairs[p, 3])
    a0 = np.empty(3)
    a1 = np.empty(3)
    b0 = np.empty(3)
    b1 = np.empty(3)
    _ends(C, shapes, ei, a0, a1)
    if kd == ROUND:
        _ends(C, shapes, ej, b0, b1)
        return _segment_segment(a0, a1, b0, b1) - shapes[ei, 16] - shapes[ej, 16]
    _in_core(C, ej, a0, b0)
    _in_core(C, ej, a1, b1)
    for r in range(3):
        a0[r] = b1[r] - b0[r]
    if kd == ROUND_BOX:
        return _segment_box(b0, a0, shapes[ej, 13:16], scratch) - shapes[ei, 16]
    return _segment_cylinder(b0, a0, shapes[ej, 13], shapes[ej, 15]) - shapes[ei, 16]


@njit(cache=True)
def distances_below(frames, shapes, pairs, groups, below, out, need):
    """Fill ``out`` (k, P): exact distances (m) of near pairs, bounds elsewhere; ``need``
    (k, P) True where a near pair is a box against a box or a cylinder (numpy measures it).
    Returns how many entries are under ``below`` and how many of them numpy must measure.

    ``frames`` (k, F, 4, 4); ``shapes`` (S, 18), per shape: its frame (an index into
    ``frames``; -1 for a fixed shape, whose core frame is the world's), its core frame's rows
    0..2 (12, local), the core's half extents (3), its radius and its bounding radius (see
    :func:`armctl.kinematics.collision_bounds.core_of`; a half space's core frame has z along
    its normal, through its plane); ``pairs`` (P, 7): the point side, the body side (a half
    space second), the two shapes in the order round, box, cylinder, the kind (:data:`PLANE`
    ...), 1 where the bound is exact, and (a column of its own) the pairs' indices grouped by
    their bodies; ``groups`` (G, 13): per pair of bodies their bounding spheres (frame, local
    centre, radius; a half space: -1, its normal and offset), 1 when the second is a half
    space, and its range of that column (see
    :meth:`armctl.kinematics.collision_bounds.PairBounds._body_pairs`). A pair of bodies
    whose spheres are ``below`` apart gives every pair of theirs that gap (a lower bound);
    ``below``: the bar (m, >= 0). Few arguments: numba checks each one's type on every call."""
    S = shapes.shape[0]
    C = np.empty((S, 3, 4))  # world ← core, rows 0..2
    ca = np.empty(3)
    cb = np.empty(3)
    scratch = np.empty(30)
    near = 0
    needs = 0
    for c in range(frames.shape[0]):
        for s in range(S):
            _pose_core(frames, c, shapes, s, C)
        for g in range(groups.shape[0]):
            _posed_point(frames, c, int(groups[g, 0]), groups, g, 1, ca)
            if groups[g, 10] > 0.0:
                lb = (ca[0] * groups[g, 6] + ca[1] * groups[g, 7] + ca[2] * groups[g, 8]
                      - groups[g, 9] - groups[g, 4])
            else:
                _posed_point(frames, c, int(groups[g, 5]), groups, g, 6, cb)
                gx, gy, gz = ca[0] - cb[0], ca[1] - cb[1], ca[2] - cb[2]
                lb = math.sqrt(gx * gx + gy * gy + gz * gz) - groups[g, 4] - groups[g, 9]
            for pos in range(int(groups[g, 11]), int(groups[g, 12])):
                p = int(pairs[pos, 6])
                need[c, p] = False
                if lb >= below:
                    out[c, p] = lb
                    continue
                i = int(pairs[p, 0])
                j = int(pairs[p, 1])
                kd = int(pairs[p, 4])
                if kd == PLANE:
                    # the plane's normal is its core z, through its core centre: the height
                    # of the shape's core centre less the core's spread along the normal
                    d = -shapes[i, 16]
                    for r in range(3):
                        d += (C[i, r, 3] - C[j, r, 3]) * C[j, r, 2]
                        na = (C[i, 0, r] * C[j, 0, 2] + C[i, 1, r] * C[j, 1, 2]
                              + C[i, 2, r] * C[j, 2, 2])
                        d -= shapes[i, 13 + r] * abs(na)
                else:
                    # the bounding spheres first (the cheaper bound), then the body side's
                    # field at the point side's centre, less that centre's bounding radius
                    x = C[i, 0, 3] - C[j, 0, 3]
                    y = C[i, 1, 3] - C[j, 1, 3]
                    z = C[i, 2, 3] - C[j, 2, 3]
                    d = math.sqrt(x * x + y * y + z * z) - shapes[i, 17] - shapes[j, 17]
                    if d < below:
                        q2 = 0.0
                        inside = -np.inf
                        for r in range(3):
                            qr = (abs(C[j, 0, r] * x + C[j, 1, r] * y + C[j, 2, r] * z)
                                  - shapes[j, 13 + r])
                            inside = max(inside, qr)
                            if qr > 0.0:
                                q2 += qr * qr
                        d = math.sqrt(q2) + min(inside, 0.0) - shapes[j, 16] - shapes[i, 17]
                        if d < below and pairs[p, 5] == 0.0:
                            if kd == OTHER:
                                need[c, p] = True
                                needs += 1
                            else:
                                d = _exact(C, shapes, pairs, p, scratch)
                out[c, p] = d
                if d < below:
                    near += 1
    return near, needs


@njit(cache=True)
def distances_below_at(packed, align, Q, shapes, pairs, groups, below, frames, out, need):
    """:func:`distances_below` at the joint vectors ``Q`` (k, dof) of a chain (its ``packed``
    numbers and ``align``, as :func:`armctl.kinematics._chain_kernel.frames`): the frames are
    written into ``frames`` (k, dof + 2, 4, 4) on the way (for the pairs numpy measures)."""
    for c in range(Q.shape[0]):
        frames[c] = chain_frames(packed, align, Q[c])
    return distances_below(frames, shapes, pairs, groups, below, out, need)
