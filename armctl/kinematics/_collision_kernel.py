"""The compiled (numba) engine of :meth:`CollisionModel.distances
<armctl.kinematics.geometry.CollisionModel.distances>` under a bar: every pair's bound, and the
exact distance of the near pairs of round shapes (capsule or sphere against capsule, sphere or a
half space), in one loop with no temporaries. Near pairs of other kinds (a box, a cylinder) are
flagged for the numpy kernels, so both paths give one verdict. Imported only by
:mod:`armctl.kinematics.kernels` (when numba is installed).

The formulas are those of :mod:`armctl.kinematics.geometry` (bounding spheres; the clamped normal
equations of :func:`~armctl.kinematics.geometry.segment_segment`), written per pair.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from armctl.kinematics._collision_codes import EPS as _EPS
from armctl.kinematics._collision_codes import OTHER_PLANE, ROUND, ROUND_PLANE


@njit(cache=True)
def _clip01(x):
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@njit(cache=True)
def _segment_segment(A, B, i, j):
    """Distance (m) between the segments A[i]–B[i] and A[j]–B[j] (rows of (S, 3) arrays)."""
    d1x, d1y, d1z = B[i, 0] - A[i, 0], B[i, 1] - A[i, 1], B[i, 2] - A[i, 2]
    d2x, d2y, d2z = B[j, 0] - A[j, 0], B[j, 1] - A[j, 1], B[j, 2] - A[j, 2]
    rx, ry, rz = A[i, 0] - A[j, 0], A[i, 1] - A[j, 1], A[i, 2] - A[j, 2]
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
def _pose(T, L, s, W):
    """W[s] = T · L[s] (a rigid transform's rows 0..2 applied to a point)."""
    for r in range(3):
        W[s, r] = T[r, 0] * L[s, 0] + T[r, 1] * L[s, 1] + T[r, 2] * L[s, 2] + T[r, 3]


@njit(cache=True)
def distances_below(frames, shapes, pairs, below, out, need):
    """Fill ``out`` (k, P): exact distances (m) of near round pairs, bounds elsewhere; ``need``
    (k, P) True where a near pair is not round (numpy measures it).

    ``frames`` (k, F, 4, 4); ``shapes`` (S, 16), per shape: its frame (an index into
    ``frames``; -1 for a fixed shape, whose numbers are the world's), the segment ends a, b
    (local; a sphere's twice its centre), the radius, the bounding sphere's centre and radius,
    a half space's world normal and offset;
    ``pairs`` (P, 3): i, j, kind (:data:`ROUND`...); ``below``: the bar (m, >= 0). Few
    arguments: numba checks each one's type on every call."""
    frame = shapes[:, 0]
    loc_a = shapes[:, 1:4]
    loc_b = shapes[:, 4:7]
    radius = shapes[:, 7]
    centre = shapes[:, 8:11]
    bound = shapes[:, 11]
    normal = shapes[:, 12:15]
    offset = shapes[:, 15]
    pi = pairs[:, 0]
    pj = pairs[:, 1]
    kind = pairs[:, 2]
    S = frame.shape[0]
    wa = np.empty((S, 3))
    wb = np.empty((S, 3))
    wc = np.empty((S, 3))
    for c in range(frames.shape[0]):
        for s in range(S):
            f = int(frame[s])
            if f < 0:
                wa[s] = loc_a[s]
                wb[s] = loc_b[s]
                wc[s] = centre[s]
                continue
            T = frames[c, f]
            _pose(T, loc_a, s, wa)
            _pose(T, loc_b, s, wb)
            _pose(T, centre, s, wc)
        for p in range(pi.shape[0]):
            i = int(pi[p])
            j = int(pj[p])
            kd = int(kind[p])
            need[c, p] = False
            if kd in (ROUND_PLANE, OTHER_PLANE):
                lb = (wc[i, 0] * normal[j, 0] + wc[i, 1] * normal[j, 1]
                      + wc[i, 2] * normal[j, 2] - offset[j] - bound[i])
            else:
                gx, gy, gz = wc[i, 0] - wc[j, 0], wc[i, 1] - wc[j, 1], wc[i, 2] - wc[j, 2]
                lb = math.sqrt(gx * gx + gy * gy + gz * gz) - bound[i] - bound[j]
            out[c, p] = lb
            if lb >= below:
                continue
            if kd == ROUND:
                out[c, p] = _segment_segment(wa, wb, i, j) - radius[i] - radius[j]
            elif kd == ROUND_PLANE:
                ha = wa[i, 0] * normal[j, 0] + wa[i, 1] * normal[j, 1] + wa[i, 2] * normal[j, 2]
                hb = wb[i, 0] * normal[j, 0] + wb[i, 1] * normal[j, 1] + wb[i, 2] * normal[j, 2]
                out[c, p] = min(ha, hb) - offset[j] - radius[i]
            else:
                need[c, p] = True
