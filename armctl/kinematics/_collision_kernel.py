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

from armctl.kinematics._collision_codes import EPS as _EPS
from armctl.kinematics._collision_codes import PLANE, ROUND, ROUND_BOX, ROUND_CYLINDER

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
def _ends(C, h, s, a, b):
    """a, b = the world ends of shape s's core segment (along its core z)."""
    for r in range(3):
        a[r] = C[s, r, 3] - h[s, 2] * C[s, r, 2]
        b[r] = C[s, r, 3] + h[s, 2] * C[s, r, 2]


@njit(cache=True)
def _in_core(C, s, p, out):
    """out = p (world) in shape s's core frame."""
    x, y, z = p[0] - C[s, 0, 3], p[1] - C[s, 1, 3], p[2] - C[s, 2, 3]
    for r in range(3):
        out[r] = C[s, 0, r] * x + C[s, 1, r] * y + C[s, 2, r] * z


@njit(cache=True)
def distances_below(frames, shapes, pairs, below, out, need):
    """Fill ``out`` (k, P): exact distances (m) of near pairs, bounds elsewhere; ``need``
    (k, P) True where a near pair is a box against a box or a cylinder (numpy measures it).

    ``frames`` (k, F, 4, 4); ``shapes`` (S, 18), per shape: its frame (an index into
    ``frames``; -1 for a fixed shape, whose core frame is the world's), its core frame's rows
    0..2 (12, local), the core's half extents (3), its radius and its bounding radius (see
    :func:`armctl.kinematics.collision_bounds.core_of`; a half space's core frame has z along
    its normal, through its plane); ``pairs`` (P, 6): the point side, the body side (a half
    space second), the two shapes in the order round, box, cylinder, the kind (:data:`PLANE`
    ...) and 1 where the bound is exact; ``below``: the bar (m, >= 0). Few arguments: numba
    checks each one's type on every call."""
    S = shapes.shape[0]
    C = np.empty((S, 3, 4))  # world ← core, rows 0..2
    h = shapes[:, 13:16]
    rad = shapes[:, 16]
    rho = shapes[:, 17]
    a0 = np.empty(3)
    a1 = np.empty(3)
    b0 = np.empty(3)
    b1 = np.empty(3)
    x = np.empty(3)
    dd = np.empty(3)
    scratch = np.empty(30)
    for c in range(frames.shape[0]):
        for s in range(S):
            f = int(shapes[s, 0])
            for r in range(3):
                for q in range(4):
                    v = shapes[s, 1 + 4 * r + q]
                    if f >= 0:
                        T = frames[c, f]
                        v = (T[r, 0] * shapes[s, 1 + q] + T[r, 1] * shapes[s, 5 + q]
                             + T[r, 2] * shapes[s, 9 + q])
                        if q == 3:
                            v += T[r, 3]
                    C[s, r, q] = v
        for p in range(pairs.shape[0]):
            i = int(pairs[p, 0])
            j = int(pairs[p, 1])
            kd = int(pairs[p, 4])
            need[c, p] = False
            if kd == PLANE:
                # the plane's normal is its core z, through the core centre: the height of
                # the core's centre less its spread along the normal
                nc = 0.0
                for r in range(3):
                    nc += (C[i, r, 3] - C[j, r, 3]) * C[j, r, 2]
                spread = 0.0
                for q in range(3):
                    na = C[i, 0, q] * C[j, 0, 2] + C[i, 1, q] * C[j, 1, 2] + C[i, 2, q] * C[j, 2, 2]
                    spread += h[i, q] * abs(na)
                out[c, p] = nc - spread - rad[i]
                continue
            for r in range(3):
                x[r] = C[i, r, 3]
            _in_core(C, j, x, dd)
            lb = _point_box(dd[0], dd[1], dd[2], h[j]) - rad[j] - rho[i]
            out[c, p] = lb
            if lb >= below or pairs[p, 5] > 0.0:
                continue
            ei = int(pairs[p, 2])
            ej = int(pairs[p, 3])
            if kd == ROUND:
                _ends(C, h, ei, a0, a1)
                _ends(C, h, ej, b0, b1)
                out[c, p] = _segment_segment(a0, a1, b0, b1) - rad[ei] - rad[ej]
            elif kd in (ROUND_BOX, ROUND_CYLINDER):
                _ends(C, h, ei, a0, a1)
                _in_core(C, ej, a0, b0)
                _in_core(C, ej, a1, b1)
                for r in range(3):
                    dd[r] = b1[r] - b0[r]
                if kd == ROUND_BOX:
                    out[c, p] = _segment_box(b0, dd, h[ej], scratch) - rad[ei]
                else:
                    out[c, p] = _segment_cylinder(b0, dd, h[ej, 0], h[ej, 2]) - rad[ei]
            else:
                need[c, p] = True
