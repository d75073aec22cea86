"""The numba kernel behind :mod:`armctl.kinematics.ik.fast` (imported only when numba is there).

Same algorithm as ``numeric.attempt_lm``: the chain kernel's fk + world Jacobian, task residual
(the rotation log is spatial's ``log3_into``, compiled), damped normal equations over the joints
not blocked by a limit (Cholesky), adaptive damping.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from armctl.kinematics._chain_kernel import fk_jac_into as _fk_jac
from armctl.kinematics.spatial import log3_into

_log3 = njit(cache=True)(log3_into)


@njit(cache=True)
def _residual(kind, T, J, p_t, R_t, tool, axis_t, up, base, pitch, scale, e, Jr
              ):
    """Fill e, Jr (rows: 3 position, then 3 orientation unless kind is position).
    Returns (number of rows, position error, orientation error)."""
    n = J.shape[1]
    dx = p_t[0] - T[0, 3]
    dy = p_t[1] - T[1, 3]
    dz = p_t[2] - T[2, 3]
    e[0], e[1], e[2] = dx, dy, dz
    pe = math.sqrt(dx * dx + dy * dy + dz * dz)
    for r in range(3):
        for c in range(n):
            Jr[r, c] = J[r, c]
    if kind == 1:
        return 3, pe, 0.0
    if kind == 0:
        # log(R_t Rᵀ), by spatial's own scalar code
        Rd = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                Rd[r, c] = R_t[r, 0] * T[c, 0] + R_t[r, 1] * T[c, 1] + R_t[r, 2] * T[c, 2]
        ang = _log3(Rd, e[3:6])  # the rotation vector, straight into the residual
        wx, wy, wz = e[3], e[4], e[5]
        e[3], e[4], e[5] = scale * wx, scale * wy, scale * wz
        for r in range(3, 6):
            for c in range(n):
                Jr[r, c] = scale * J[r, c]
        return 6, pe, ang
    # axis-type tasks: the tool axis a = R · tool
    ax = T[0, 0] * tool[0] + T[0, 1] * tool[1] + T[0, 2] * tool[2]
    ay = T[1, 0] * tool[0] + T[1, 1] * tool[1] + T[1, 2] * tool[2]
    az = T[2, 0] * tool[0] + T[2, 1] * tool[1] + T[2, 2] * tool[2]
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
        rx, ry, rz = T[0, 3] - base[0], T[1, 3] - base[1], T[2, 3] - base[2]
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
        w0, w1, w2 = J[3, c], J[4, c], J[5, c]
        Jr[3, c] = scale * (az * w1 - ay * w2)
        Jr[4, c] = scale * (ax * w2 - az * w0)
        Jr[5, c] = scale * (ay * w0 - ax * w1)
    return 6, pe, oe

@njit(cache=True)
def _step(Jr, e, m, lam, w, blocked, dq):
    """dq = argmin |e - Jr dq|² + lam Σ w dq² over the unblocked joints (Cholesky)."""
    n = Jr.shape[1]
    A = np.zeros((n, n))
    b = np.zeros(n)
    for i in range(n):
        if blocked[i]:
            A[i, i] = 1.0
            continue
        for j in range(i + 1):
            if blocked[j]:
                continue
            s = 0.0
            for r in range(m):
                s += Jr[r, i] * Jr[r, j]
            A[i, j] = s
        A[i, i] += lam * w[i]
        s = 0.0
        for r in range(m):
            s += Jr[r, i] * e[r]
        b[i] = s
    # Cholesky A = L Lᵀ in place (lower triangle)
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        d = math.sqrt(max(s, 1e-300))
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * dq[k]
        dq[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = dq[i]
        for k in range(i + 1, n):
            s -= A[k, i] * dq[k]
        dq[i] = s / A[i, i]
    for i in range(n):
        if blocked[i]:
            dq[i] = 0.0

@njit(cache=True)
def lm_multi(F, rev, lower, upper, w, kind, p_t, R_t, tool, axis_t, up, base, pitch,
              scale, tol_p, tol_o, max_iter, starts):
    n = starts.shape[1]
    Ts = np.empty((n, 4, 4))
    T = np.zeros((4, 4))
    T[3, 3] = 1.0
    Tn = T.copy()
    J = np.empty((6, n))
    Jn = np.empty((6, n))
    e = np.empty(6)
    en = np.empty(6)
    Jr = np.empty((6, n))
    Jrn = np.empty((6, n))
    dq = np.empty(n)
    blocked = np.zeros(n, dtype=np.bool_)
    best_q = starts[0].copy()
    best_pe, best_oe, best_score = 1e300, 1e300, 1e300
    total = 0
    for k in range(starts.shape[0]):
        q = starts[k].copy()
        _fk_jac(F, rev, q, Ts, T, J)
        m, pe, oe = _residual(kind, T, J, p_t, R_t, tool, axis_t, up, base, pitch, scale,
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
                for c in range(n):
                    fro += Jr[r, c] * Jr[r, c]
            lam = mu * (fro / n + 1e-12) + 1e-3 * E
            for i in range(n):
                blocked[i] = False
            _step(Jr, e, m, lam, w, blocked, dq)
            again = False
            for i in range(n):
                if (q[i] >= upper[i] - 1e-12 and dq[i] > 0) or \
                        (q[i] <= lower[i] + 1e-12 and dq[i] < 0):
                    blocked[i] = True
                    again = True
            if again:
                _step(Jr, e, m, lam, w, blocked, dq)
            qn = q + dq
            moved = 0.0
            for i in range(n):
                qn[i] = min(max(qn[i], lower[i]), upper[i])
                moved = max(moved, abs(qn[i] - q[i]))
            _fk_jac(F, rev, qn, Ts, Tn, Jn)
            m2, pen, oen = _residual(kind, Tn, Jn, p_t, R_t, tool, axis_t, up, base, pitch,
                                     scale, en, Jrn)
            En = 0.0
            for r in range(m2):
                En += en[r] * en[r]
            if En < E:
                q = qn
                T[:, :] = Tn
                e[:] = en
                Jr[:, :] = Jrn
                E, pe, oe = En, pen, oen
                mu = max(mu * 0.2, 1e-9)
            else:
                mu *= 8.0
                if mu > 1e6 or moved < 1e-14:
                    break
        total += it
        score = pe + scale * oe
        if pe <= tol_p and oe <= tol_o:
            return q, pe, oe, total, k, True
        if score < best_score:
            best_score, best_pe, best_oe = score, pe, oe
            best_q = q.copy()
    return best_q, best_pe, best_oe, total, starts.shape[0] - 1, False
