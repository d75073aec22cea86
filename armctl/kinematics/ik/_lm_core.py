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
from armctl.kinematics._scalar import zeros, zeros2
from armctl.kinematics.spatial import log3_into

__all__ = ["lm_multi", "residual"]


def residual(kind, T, J, p_t, R_t, tool, axis_t, up, base, pitch, scale, e, Jr):
    """Fill e (6) and Jr (6 n, flat like J: see ``_chain_core``; rows: 3 position, then 3
    orientation unless kind is position) from the TCP pose T (16) and the world Jacobian J;
    ``R_t`` is the target rotation, row-major (9). Returns (rows, position error, orientation
    error)."""
    n = len(J) // 6
    dx = p_t[0] - T[3]
    dy = p_t[1] - T[7]
    dz = p_t[2] - T[11]
    e[0], e[1], e[2] = dx, dy, dz
    pe = math.sqrt(dx * dx + dy * dy + dz * dz)
    for k in range(3 * n):
        Jr[k] = J[k]
    if kind == 1:
        return 3, pe, 0.0
    if kind == 0:
        # log(R_t Rᵀ), by spatial's own scalar code
        Rd = zeros2(3, 3)
        for r in range(3):
            Rdr = Rd[r]
            for c in range(3):
                Rdr[c] = (R_t[3 * r] * T[4 * c] + R_t[3 * r + 1] * T[4 * c + 1]
                          + R_t[3 * r + 2] * T[4 * c + 2])
        w = zeros(3)
        ang = log3_into(Rd, w)
        e[3], e[4], e[5] = scale * w[0], scale * w[1], scale * w[2]
        for k in range(3 * n, 6 * n):
            Jr[k] = scale * J[k]
        return 6, pe, ang
    # axis-type tasks: the tool axis a = R · tool
    ax = T[0] * tool[0] + T[1] * tool[1] + T[2] * tool[2]
    ay = T[4] * tool[0] + T[5] * tool[1] + T[6] * tool[2]
    az = T[8] * tool[0] + T[9] * tool[1] + T[10] * tool[2]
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
        rx, ry, rz = T[3] - base[0], T[7] - base[1], T[11] - base[2]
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
    for c in range(n):
        w0, w1, w2 = J[3 * n + c], J[4 * n + c], J[5 * n + c]
        Jr[3 * n + c] = scale * (az * w1 - ay * w2)
        Jr[4 * n + c] = scale * (ax * w2 - az * w0)
        Jr[5 * n + c] = scale * (ay * w0 - ax * w1)
    return 6, pe, oe


def _step(Js, e, m, lam, w, col, blocked, dq):
    """dq = col · argmin_x |e - Js x|² + lam Σ w x² over the joints not ``blocked`` (1.0:
    blocked), by Cholesky of the normal equations; ``Js`` (flat, 6 n) is the residual's
    Jacobian with its columns scaled by ``col`` (all ones: the plain step)."""
    n = len(dq)
    A = zeros(n * n)  # row-major, the lower triangle used
    b = zeros(n)
    for r in range(m):  # row by row: each sum still runs over r in order, from 0.0
        o = r * n
        er = e[r]
        for i in range(n):
            if blocked[i] != 0.0:
                continue
            a = Js[o + i]
            ai = i * n
            for j in range(i + 1):
                if blocked[j] == 0.0:
                    A[ai + j] += a * Js[o + j]
            b[i] += a * er
    for i in range(n):
        if blocked[i] != 0.0:
            A[i * n + i] = 1.0
        else:
            A[i * n + i] += lam * w[i]
    # Cholesky A = L Lᵀ in place (lower triangle)
    for j in range(n):
        jj = j * n
        s = A[jj + j]
        for k in range(j):
            s -= A[jj + k] * A[jj + k]
        d = math.sqrt(max(s, 1e-300))
        A[jj + j] = d
        for i in range(j + 1, n):
            ii = i * n
            s = A[ii + j]
            for k in range(j):
                s -= A[ii + k] * A[jj + k]
            A[ii + j] = s / d
    for i in range(n):
        ii = i * n
        s = b[i]
        for k in range(i):
            s -= A[ii + k] * dq[k]
        dq[i] = s / A[ii + i]
    for i in range(n - 1, -1, -1):
        s = dq[i]
        for k in range(i + 1, n):
            s -= A[k * n + i] * dq[k]
        dq[i] = s / A[i * n + i]
    for i in range(n):
        dq[i] = 0.0 if blocked[i] != 0.0 else dq[i] * col[i]


def lm_multi(F, rev, lower, upper, w, kind, p_t, R_t, tool, axis_t, up, base, pitch,
             scale, tol_p, tol_o, max_iter, starts, col, beta):
    """LM from each row of ``starts`` until one meets both tolerances (or the rows run out).

    ``col``: Jacobian column scales (the step is solved in x = dq / col; all ones: none);
    ``beta``: the fraction of each step taken (1.0: the adaptive rule alone). ``F`` and
    ``R_t`` flat (see ``_chain_core``), ``starts`` one joint vector per row.

    Returns (q, position error m, orientation error rad, total iterations, index of the
    last start used, success); a failure returns the attempt with the least
    ``pe + scale·oe``.
    """
    n = len(starts[0])
    Ts = zeros(16 * n)
    T = zeros(16)
    Tn = zeros(16)
    J = zeros(6 * n)
    Jn = zeros(6 * n)
    e = zeros(6)
    en = zeros(6)
    Jr = zeros(6 * n)
    Jrn = zeros(6 * n)
    Js = zeros(6 * n)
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
                o = r * n
                for c in range(n):
                    x = Jr[o + c] * col[c]  # solved in x = dq / col
                    Js[o + c] = x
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
