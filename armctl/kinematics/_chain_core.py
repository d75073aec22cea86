"""The chain's fk + world Jacobian as scalar code: one source for CPython and numba (see
:mod:`armctl.kinematics._scalar`). :mod:`armctl.kinematics._chain_kernel` compiles it; the
numeric IK runs it in either engine.

``F``: the n+1 constants of the local product form (rows 0..2 of each are read), ``rev`` the
joint types (True revolute), ``q`` the joint values (rad, m); frames are world frames (m).
"""

from __future__ import annotations

import math

__all__ = ["fk_jac_into"]


def _times_next(F, i, P, A):
    """A = P · F[i] for rigid transforms (rows 0..2 of F[i] read; A's bottom row set)."""
    Fi = F[i]
    F0, F1, F2 = Fi[0], Fi[1], Fi[2]
    for r in range(3):  # the columns written out: CPython runs this loop every call
        Pr = P[r]
        Ar = A[r]
        p0, p1, p2 = Pr[0], Pr[1], Pr[2]
        Ar[0] = p0 * F0[0] + p1 * F1[0] + p2 * F2[0]
        Ar[1] = p0 * F0[1] + p1 * F1[1] + p2 * F2[1]
        Ar[2] = p0 * F0[2] + p1 * F1[2] + p2 * F2[2]
        Ar[3] = p0 * F0[3] + p1 * F1[3] + p2 * F2[3] + Pr[3]
    A3 = A[3]
    A3[0] = 0.0
    A3[1] = 0.0
    A3[2] = 0.0
    A3[3] = 1.0


def _first(F, A):
    """A = F[0] as a rigid transform (rows 0..2 read; A's bottom row set)."""
    F0 = F[0]
    for r in range(3):
        Fr = F0[r]
        Ar = A[r]
        for c in range(4):
            Ar[c] = Fr[c]
    A3 = A[3]
    A3[0] = 0.0
    A3[1] = 0.0
    A3[2] = 0.0
    A3[3] = 1.0


def _move(A, revolute, value):
    """A = A · Rz(value) (revolute) or A · Tz(value) (prismatic), in place."""
    if revolute:
        cq = math.cos(value)
        sq = math.sin(value)
        for r in range(3):
            Ar = A[r]
            x = Ar[0]
            y = Ar[1]
            Ar[0] = x * cq + y * sq
            Ar[1] = y * cq - x * sq
    else:
        for r in range(3):
            Ar = A[r]
            Ar[3] += Ar[2] * value


def fk_jac_into(F, rev, q, Ts, T, J):
    """Internal joint frames into Ts (n, 4, 4), world ← TCP into T, the world Jacobian (rows
    v then ω) into J (6, n)."""
    n = len(q)
    for i in range(n):
        if i == 0:
            _first(F, Ts[0])
        else:
            _times_next(F, i, Ts[i - 1], Ts[i])
        _move(Ts[i], rev[i], q[i])
    _times_next(F, n, Ts[n - 1], T)
    T0, T1, T2 = T[0], T[1], T[2]
    J0, J1, J2, J3, J4, J5 = J[0], J[1], J[2], J[3], J[4], J[5]
    for i in range(n):
        Ti = Ts[i]
        R0, R1, R2 = Ti[0], Ti[1], Ti[2]
        zx, zy, zz = R0[2], R1[2], R2[2]
        if rev[i]:
            dx = T0[3] - R0[3]
            dy = T1[3] - R1[3]
            dz = T2[3] - R2[3]
            J0[i] = zy * dz - zz * dy
            J1[i] = zz * dx - zx * dz
            J2[i] = zx * dy - zy * dx
            J3[i] = zx
            J4[i] = zy
            J5[i] = zz
        else:
            J0[i] = zx
            J1[i] = zy
            J2[i] = zz
            J3[i] = 0.0
            J4[i] = 0.0
            J5[i] = 0.0
