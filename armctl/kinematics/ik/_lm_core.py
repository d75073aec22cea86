"""Levenberg–Marquardt with restarts, written once for two engines (see
:mod:`armctl.kinematics._scalar`): CPython runs it on lists (``fast.lm_multi`` without the
kernels), numba compiles it (:mod:`armctl.kinematics.ik._lm_kernel`). Both give the same
answer to the last bit, so loading the kernels never changes a solution.

One attempt: the chain's fk + world Jacobian, the task residual (the rotation log is
spatial's ``log3_into``), the damped normal equations over the joints not blocked by a
limit (Cholesky), adaptive damping (a step taken only when the error drops). Task kinds:
0 pose, 1 position, 2 position+axis, 3 position+pitch. Units: m, rad; world frame.
"""

from __future__ import annotations

import math

from armctl.kinematics._chain_core import fk_jac_into
from armctl.kinematics._scalar import zeros, zeros2, zeros3
from armctl.kinematics.spatial import log3_into

__all__ = ["lm_multi", "residual"]


def residual(kind, T, J, p_t, R_t, tool, axis_t, up, base, pitch, scale, e, Jr):
    """Fill e, Jr (rows: 3 position, then 3 orientation unless kind is position).
    Returns (number of rows, position error, orientation error)."""
    n = len(J[0])
    T0, T1, T2 = T[0], T[1], T[2]
    dx = p_t[0] - T0[3]
    dy = p_t[1] - T1[3]
    dz = p_t[2] - T2[3]
    e[0], e[1], e[2] = dx, dy, dz
    pe = math.sqrt(dx * dx + dy * dy + dz * dz)
    for r in range(3):
        Jrr = Jr[r]
        Jrow = J[r]
        for c in range(n):
            Jrr[c] = Jrow[c]
    if kind == 1:
        return 3, pe, 0.0
    if kind == 0:
        # log(R_t Rᵀ), by spatial's own scalar code
        Rd = zeros2(3, 3)
        for r in range(3):
            Rt = R_t[r]
            Rdr = Rd[r]
            for c in range(3):
                Tc = T[c]
                Rdr[c] = Rt[0] * Tc[0] + Rt[1] * Tc[1] + Rt[2] * Tc[2]
        w = zeros(3)
        ang = log3_into(Rd, w)
        e[3], e[4], e[5] = scale * w[0], scale * w[1], scale * w[2]
        for r in range(3, 6):
            Jrr = Jr[r]
            Jrow = J[r]
            for c in range(n):
                Jrr[c] = scale * Jrow[c]
        return 6, pe, ang
    # axis-type tasks: the tool axis a = R · tool
    ax = T0[0] * tool[0] + T0[1] * tool[1] + T0[2] * tool[2]
    ay = T1[0] * tool[0] + T1[1] * tool[1] + T1[2] * tool[2]
    az = T2[0] * tool[0] + T2[1] * tool[1] + T2[2] * tool[2]
    if kind == 2:
        tx, ty, tz = axis_t[0], axis_t[1], axis_t[2]
        cx = ay * tz - az * ty
        cy = az * tx - ax * tz
        cz = ax * ty - ay * tx
        oe = math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * tx + ay * ty + az * tz)
    else:
        # pitch: nearest direction with the wanted pitch at the approach's own azimuth
        y = -(ax * up[0] + ay * up[1] + az * up[2])
        hx, hy, hz = ax + up[0] * y, ay + up[1] * y, az + up[2] * y
        nh = math.sqrt(hx * hx + hy * hy + hz * hz)
        rx, ry, rz = T0[3] - base[0], T1[3] - base[1], T2[3] - base[2]
        xh = nh if hx * rx + hy * ry + hz * rz >= 0.0 else -nh
        d = math.atan2(y, xh) - pitch
        oe = abs(d - 2.0 * math.pi * math.floor((d + math.pi) / (2.0 * math.pi)))
        cp, sp = math.cos(pitch), math.sin(pitch)
        if nh > 1e-9:
            sgn = 1.0 if (hx * axis_t[0] + hy * axis_t[1] + hz * axis_t[2]) * cp >= 0 \
                else -1.0
            sgn *= 1.0 if cp >= 0 else -1.0
            ux, uy, uz = sgn * hx / nh, sgn * hy / nh, sgn * hz / nh
        else:
            gx, gy, gz = axis_t[0] + up[0] * sp, axis_t[1] + up[1] * sp, axis_t[2] + up[2] * sp
            ng = math.sqrt(gx * gx + gy * gy + gz * gz) + 1e-300
            ux, uy, uz = gx / ng, gy / ng, gz / ng
        tx = abs(cp) * ux - sp * up[0]
        ty = abs(cp) * uy - sp * up[1]
        tz = abs(cp) * uz - sp * up[2]
    e[3], e[4], e[5] = scale * (tx - ax), scale * (ty - ay), scale * (tz - az)
    W0, W1, W2 = J[3], J[4], J[5]
    R3, R4, R5 = Jr[3], Jr[4], Jr[5]
    for c in range(n):
        w0, w1, w2 = W0[c], W1[c], W2[c]
        R3[c] = scale * (az * w1 - ay * w2)
        R4[c] = scale * (ax * w2 - az * w0)
        R5[c] = scale * (ay * w0 - ax * w1)
    return 6, pe, oe


def _step(Js, e, m, lam, w, col, blocked, dq):
    """dq = col · argmin_x |e - Js x|² + lam Σ w x² over the joints not ``blocked`` (1.0:
    blocked), by Cholesky of the normal equations; ``Js`` is the residual's Jacobian with its
    columns scaled by ``col`` (all ones: the plain step)."""
    n = len(dq)
    A = zeros2(n, n)
    b = zeros(n)
    for r in range(m):  # row by row: each sum still runs over r in order, from 0.0
        Jsr = Js[r]
        er = e[r]
        for i in range(n):
            if blocked[i] != 0.0:
                continue
            a = Jsr[i]
            Ai = A[i]
            for j in range(i + 1):
                if blocked[j] == 0.0:
                    Ai[j] += a * Jsr[j]
            b[i] += a * er
    for i in range(n):
        if blocked[i] != 0.0:
            A[i][i] = 1.0
        else:
            A[i][i] += lam * w[i]
    # Cholesky A = L Lᵀ in place (lower triangle)
    for j in range(n):
        Aj = A[j]
        s = Aj[j]
        for k in range(j):
            s -= Aj[k] * Aj[k]
        d = math.sqrt(max(s, 1e-300))
        Aj[j] = d
        for i in range(j + 1, n):
            Ai = A[i]
            s = Ai[j]
            for k in range(j):
                s -= Ai[k] * Aj[k]
            Ai[j] = s / d
    for i in range(n):
        Ai = A[i]
        s = b[i]
        for k in range(i):
            s -= Ai[k] * dq[k]
        dq[i] = s / Ai[i]
    for i in range(n - 1, -1, -1):
        s = dq[i]
        for k in range(i + 1, n):
            s -= A[k][i] * dq[k]
        dq[i] = s / A[i][i]
    for i in range(n):
        dq[i] = 0.0 if blocked[i] != 0.0 else dq[i] * col[i]


def lm_multi(F, rev, lower, upper, w, kind, p_t, R_t, tool, axis_t, up, base, pitch,
             scale, tol_p, tol_o, max_iter, starts, col, beta):
    """LM from each row of ``starts`` until one meets both tolerances (or the rows run out).

    ``col``: Jacobian column scales (the step is solved in x = dq / col; all ones: none);
    ``beta``: the fraction of each step taken (1.0: the adaptive rule alone).

    Returns (q, position error m, orientation error rad, total iterations, index of the
    last start used, success); a failure returns the attempt with the least
    ``pe + scale·oe``.
    """
    n = len(starts[0])
    Ts = zeros3(n, 4, 4)
    T = zeros2(4, 4)
    Tn = zeros2(4, 4)
    J = zeros2(6, n)
    Jn = zeros2(6, n)
    e = zeros(6)
    en = zeros(6)
    Jr = zeros2(6, n)
    Jrn = zeros2(6, n)
    Js = zeros2(6, n)
    dq = zeros(n)
    q = zeros(n)
    qn = zeros(n)
    blocked = zeros(n)
    best_q = zeros(n)
    for i in range(n):
        best_q[i] = starts[0][i]
    best_pe, best_oe, best_score = 1e300, 1e300, 1e300
    total = 0
    for k in range(len(starts)):
        row = starts[k]
        for i in range(n):
            q[i] = row[i]
        fk_jac_into(F, rev, q, Ts, T, J)
        m, pe, oe = residual(kind, T, J, p_t, R_t, tool, axis_t, up, base, pitch, scale,
                             e, Jr)
        E = 0.0
        for r in range(m):
            E += e[r] * e[r]
        mu = 1e-3
        it = 0
        while it < max_iter:
            if pe <= tol_p and oe <= tol_o:
                break
            it += 1
            fro = 0.0
            for r in range(m):
                Jrr = Jr[r]
                Jsr = Js[r]
                for c in range(n):
                    x = Jrr[c] * col[c]  # solved in x = dq / col
                    Jsr[c] = x
                    fro += x * x
            lam = mu * (fro / n + 1e-12) + 1e-3 * E
            for i in range(n):
                blocked[i] = 0.0
            _step(Js, e, m, lam, w, col, blocked, dq)
            again = False
            for i in range(n):
                if (q[i] >= upper[i] - 1e-12 and dq[i] > 0) or \
                        (q[i] <= lower[i] + 1e-12 and dq[i] < 0):
                    blocked[i] = 1.0
                    again = True
            if again:
                _step(Js, e, m, lam, w, col, blocked, dq)
            moved = 0.0
            for i in range(n):
                qn[i] = min(max(q[i] + beta * dq[i], lower[i]), upper[i])
                moved = max(moved, abs(qn[i] - q[i]))
            fk_jac_into(F, rev, qn, Ts, Tn, Jn)
            m2, pen, oen = residual(kind, Tn, Jn, p_t, R_t, tool, axis_t, up, base, pitch,
                                    scale, en, Jrn)
            En = 0.0
            for r in range(m2):
                En += en[r] * en[r]
            if En < E:  # take the step: the new state's buffers become the current ones
                q, qn = qn, q
                T, Tn = Tn, T
                e, en = en, e
                Jr, Jrn = Jrn, Jr
                E, pe, oe = En, pen, oen
                mu = max(mu * 0.2, 1e-9)
            else:
                mu *= 8.0
                if mu > 1e6 or moved < 1e-14:
                    break  # a local minimum (or a wall): a restart is the cure
        total += it
        score = pe + scale * oe
        if pe <= tol_p and oe <= tol_o:
            return q, pe, oe, total, k, True
        if score < best_score:
            best_score, best_pe, best_oe = score, pe, oe
            for i in range(n):
                best_q[i] = q[i]
    return best_q, best_pe, best_oe, total, len(starts) - 1, False
