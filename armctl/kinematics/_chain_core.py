"""The chain's fk + world Jacobian as scalar code: one source for CPython and numba (see
:mod:`armctl.kinematics._scalar`). :mod:`armctl.kinematics._chain_kernel` compiles it; the
numeric IK runs it in either engine.

Flat row-major storage (one subscript per element in CPython, no array views once compiled):
a 4x4 transform is 16 numbers, block ``b`` of a stack starts at ``16 * b``, element (r, c) is
``4 * r + c`` inside it; the Jacobian (6, n) has element (r, i) at ``r * n + i``. ``F``: the
n+1 constants of the local product form (rows 0..2 of each are read), ``rev`` the joint types
(True revolute), ``q`` the joint values (rad, m); frames are world frames (m).
"""

from __future__ import annotations

import math

__all__ = ["fk_jac_into"]


def _times_next(F, i, P, p, A, a):
    """Block ``a`` of A = block ``p`` of P · F[i], for rigid transforms (rows 0..2 of F[i]
    read; A's bottom row set)."""
    f = 16 * i
    for r in range(3):
        o = p + 4 * r
        p0, p1, p2, p3 = P[o], P[o + 1], P[o + 2], P[o + 3]
        t = a + 4 * r
        A[t] = p0 * F[f] + p1 * F[f + 4] + p2 * F[f + 8]
        A[t + 1] = p0 * F[f + 1] + p1 * F[f + 5] + p2 * F[f + 9]
        A[t + 2] = p0 * F[f + 2] + p1 * F[f + 6] + p2 * F[f + 10]
        A[t + 3] = p0 * F[f + 3] + p1 * F[f + 7] + p2 * F[f + 11] + p3
    A[a + 12] = 0.0
    A[a + 13] = 0.0
    A[a + 14] = 0.0
    A[a + 15] = 1.0


def _first(F, A, a):
    """Block ``a`` of A = F[0] as a rigid transform (rows 0..2 read; A's bottom row set)."""
    for k in range(12):
        A[a + k] = F[k]
    A[a + 12] = 0.0
    A[a + 13] = 0.0
    A[a + 14] = 0.0
    A[a + 15] = 1.0


def _move(A, a, revolute, value):
    """Block ``a`` of A = itself · Rz(value) (revolute) or · Tz(value) (prismatic)."""
    if revolute:
        cq = math.cos(value)
        sq = math.sin(value)
        for r in range(3):
            o = a + 4 * r
            x = A[o]
            y = A[o + 1]
            A[o] = x * cq + y * sq
            A[o + 1] = y * cq - x * sq
    else:
        for r in range(3):
            o = a + 4 * r
            A[o + 3] += A[o + 2] * value


def fk_jac_into(F, rev, q, Ts, T, J):
    """Internal joint frames into Ts (16 n), world ← TCP into T (16), the world Jacobian (rows
    v then ω) into J (6 n)."""
    n = len(q)
    for i in range(n):
        if i == 0:
            _first(F, Ts, 0)
        else:
            _times_next(F, i, Ts, 16 * (i - 1), Ts, 16 * i)
        _move(Ts, 16 * i, rev[i], q[i])
    _times_next(F, n, Ts, 16 * (n - 1), T, 0)
    px, py, pz = T[3], T[7], T[11]
    for i in range(n):
        o = 16 * i
        zx, zy, zz = Ts[o + 2], Ts[o + 6], Ts[o + 10]
        if rev[i]:
            dx = px - Ts[o + 3]
            dy = py - Ts[o + 7]
            dz = pz - Ts[o + 11]
            J[i] = zy * dz - zz * dy
            J[n + i] = zz * dx - zx * dz
            J[2 * n + i] = zx * dy - zy * dx
            J[3 * n + i] = zx
            J[4 * n + i] = zy
            J[5 * n + i] = zz
        else:
            J[i] = zx
            J[n + i] = zy
            J[2 * n + i] = zz
            J[3 * n + i] = 0.0
            J[4 * n + i] = 0.0
            J[5 * n + i] = 0.0
