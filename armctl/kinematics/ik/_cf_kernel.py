"""Compiled (numba) closed form of the yaw-planar family: the desktop arms' hot path.

The same maths as :func:`armctl.kinematics.ik.analytic.families._solve_yaw_planar` for the
common case — yaw + 3 pitch joints (+ optional roll), tasks pose / position+pitch / position at
the given or the seed's wrist roll — followed by the same choice: wrap every branch into the
limits nearest the seed, sort by weighted distance, verify each with forward kinematics, return
the first that meets the tolerances. Anything else (no branch holds, a roll grid is needed,
near-family polishing) returns ``found = False`` and the numpy path runs, with its messages.
Imported only when numba is installed (see :mod:`.fast`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from armctl.kinematics._chain_kernel import fk_jac_into as _fk_jac
from armctl.kinematics.ik._lm_kernel import _residual
from armctl.kinematics.spatial import exp3_into

TWO_PI = 2.0 * math.pi


_rodrigues = njit(cache=True)(exp3_into)  # spatial's Rodrigues, compiled


@njit(cache=True)
def _roll_setup(has_roll, u5, c5, tip_p, tip_R, tool, q5, t, v):
    """TCP point t and approach v with the roll joint at q5, pitch joints at 0 (S frame)."""
    Rr = np.eye(3)
    if has_roll:
        _rodrigues(u5, q5, Rr)
    for i in range(3):
        s = 0.0
        for k in range(3):
            s += Rr[i, k] * (tip_p[k] - c5[k])
        t[i] = (c5[i] + s) if has_roll else tip_p[i]
    for i in range(3):
        s = 0.0
        for k in range(3):
            a = 0.0
            for m in range(3):
                a += tip_R[k, m] * tool[m]
            s += Rr[i, k] * a
        v[i] = s


@njit(cache=True)
def _yaws(x, y, lateral, seed_yaw, out):
    """Base yaw options putting (x, y) on the arm plane at sideways offset ``lateral``."""
    r = math.hypot(x, y)
    if r < 1e-12:
        if abs(lateral) < 1e-9:
            out[0], out[1] = seed_yaw, seed_yaw + math.pi
            return 2
        return 0
    if abs(lateral) > r:
        return 0
    phi0 = math.atan2(y, x)
    d = math.asin(lateral / r)
    out[0], out[1] = phi0 - d, phi0 - (math.pi - d)
    return 2


@njit(cache=True)
def _two_link(Dx, Dz, l1x, l1z, l2x, l2z, slack, out):
    """Both elbow solutions (ψa, ψb) of D = e^{iψa}(l1 + e^{iψb} l2); returns their count."""
    L1 = math.hypot(l1x, l1z)
    L2 = math.hypot(l2x, l2z)
    r = math.hypot(Dx, Dz)
    c = (r * r - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    if c > 1.0 or c < -1.0:
        if max(r - (L1 + L2), abs(L1 - L2) - r) > slack:
            return 0
        c = 1.0 if c > 0 else -1.0
    g = math.acos(c)
    off = math.atan2(l2z, l2x) - math.atan2(l1z, l1x)
    argD = math.atan2(Dz, Dx)
    for k in range(2):
        gamma = g if k == 0 else -g
        pb = gamma - off
        cx = l1x + math.cos(pb) * l2x - math.sin(pb) * l2z
        cz = l1z + math.sin(pb) * l2x + math.cos(pb) * l2z
        out[k, 0] = argD - math.atan2(cz, cx)
        out[k, 1] = pb
    return 2


@njit(cache=True)
def _planar(Xx, Xz, tx, tz, Psi, Cx, Cz, slack, q1, q5, signs, seed, roll_j, cands, nc):
    """Append both elbow solutions for tool planar angle Ψ to ``cands``; returns the count."""
    w0x, w0z = tx - Cx[2], tz - Cz[2]
    cp, sp = math.cos(Psi), math.sin(Psi)
    Wx = Xx - (cp * w0x - sp * w0z)
    Wz = Xz - (sp * w0x + cp * w0z)
    sols = np.empty((2, 2))
    k = _two_link(Wx - Cx[0], Wz - Cz[0], Cx[1] - Cx[0], Cz[1] - Cz[0], Cx[2] - Cx[1],
                  Cz[2] - Cz[1], slack, sols)
    for i in range(k):
        a, b = sols[i, 0], sols[i, 1]
        for j in range(seed.shape[0]):
            cands[nc, j] = seed[j]
        cands[nc, 0] = q1
        cands[nc, 1] = -signs[0] * a
        cands[nc, 2] = -signs[1] * b
        cands[nc, 3] = -signs[2] * (Psi - a - b)
        if roll_j >= 0:
            cands[nc, roll_j] = q5
        nc += 1
    return nc


@njit(cache=True)
def _pitch_psis(pitch, up_sign, Xx, L, v, out):
    vx, vz = v[0], v[2]
    rho = math.hypot(vx, vz)
    if rho < 1e-9:
        return 0
    beta = math.atan2(vz, vx)
    s = -up_sign * math.sin(pitch) / rho
    if abs(s) > 1.0 + 1e-12:
        return 0
    a1 = math.asin(max(-1.0, min(1.0, s)))
    cphi = math.cos(pitch)
    n = 0
    for k in range(2):
        alpha = a1 if k == 0 else math.pi - a1
        facing = Xx * rho * math.cos(alpha) + L * v[1]
        if abs(cphi) < 1e-12 or facing * cphi > 0:
            out[n] = alpha - beta
            n += 1
    return n


@njit(cache=True)
def _search_psi(Xxs, ny, Xz, tx, tz, Cx, Cz, signs, seed, lower, upper, w, yaw_costs):
    """(yaw branch, tool planar angle Ψ) of least motion, as the numpy path's ``_search_psi``:
    one 73-point grid over every elbow and yaw branch at once, the first least cost in the
    order (elbow, branch, grid point) winning, refined by a parabola through that row's
    neighbours. (-1, 0) when nothing on the grid is inside the limits (the numpy path then
    searches a finer grid, with its messages)."""
    l1x, l1z = Cx[1] - Cx[0], Cz[1] - Cz[0]
    l2x, l2z = Cx[2] - Cx[1], Cz[2] - Cz[1]
    w0x, w0z = tx - Cx[2], tz - Cz[2]
    psi_seed = -(signs[0] * seed[1] + signs[1] * seed[2] + signs[2] * seed[3])
    N = 73
    step = TWO_PI / (N - 1)
    costs = np.full((2, ny, N), np.inf)
    sols = np.empty((2, 2))
    for br in range(ny):
        if not np.isfinite(yaw_costs[br]):
            continue
        for g in range(N):
            Psi = psi_seed - math.pi + g * step
            cp, sp = math.cos(Psi), math.sin(Psi)
            Dx = Xxs[br] - (cp * w0x - sp * w0z) - Cx[0]
            Dz = Xz - (sp * w0x + cp * w0z) - Cz[0]
            k = _two_link(Dx, Dz, l1x, l1z, l2x, l2z, 0.0, sols)
            for i in range(k):
                psis = (sols[i, 0], sols[i, 1], Psi - sols[i, 0] - sols[i, 1])
                cost = 0.0
                for j in range(3):
                    qj = -signs[j] * psis[j]
                    s = seed[j + 1]
                    d = (qj - s + math.pi) % TWO_PI - math.pi
                    v = s + d
                    if v < lower[j + 1] - 1e-9 or v > upper[j + 1] + 1e-9:
                        cost = np.inf
                        break
                    cost += w[j + 1] * d * d
                costs[i, br, g] = cost + yaw_costs[br]
    be, bb, gi = 0, 0, 0
    for e in range(2):
        for br in range(ny):
            for g in range(N):
                if costs[e, br, g] < costs[be, bb, gi]:
                    be, bb, gi = e, br, g
    if not np.isfinite(costs[be, bb, gi]):
        return -1, 0.0
    psi = psi_seed - math.pi + gi * step
    row = costs[be, bb]
    if 0 < gi < N - 1 and np.isfinite(row[gi - 1]) and np.isfinite(row[gi + 1]):
        y0, y1, y2 = row[gi - 1], row[gi], row[gi + 1]
        den = y0 - 2.0 * y1 + y2
        if den > 0:
            psi += 0.5 * (y0 - y2) / den * step
    return bb, psi


@njit(cache=True)
def solve_packed(G, F, rev, Jp, Tp, kind):
    """Packed arguments (a few arrays: numba checks each argument's type on every call).

    G: geometry (S 16, Cx 3, Cz 3, signs 3, roll_j, u5 3, c5 3, tip_p 3, tip_R 9, exact,
    approach 3, up 3, base 3, up_sign); Jp: rows lower, upper, w, seed; Tp: task (p 3, R 9,
    pitch, roll (nan: free), tol_p, tol_o).
    """
    S = G[0:16].reshape(4, 4)
    return solve(S, G[16:19], G[19:22], G[22:25], int(G[25]), G[26:29], G[29:32], G[32:35],
                 G[35:44].reshape(3, 3), G[44] > 0.5, kind, Tp[0:3], Tp[3:12].reshape(3, 3),
                 Tp[12], Tp[13], G[45:48], G[48:51], G[51:54], G[54], F, rev, Jp[0], Jp[1],
                 Jp[2], Jp[3], Tp[14], Tp[15])


@njit(cache=True)
def solve(S, Cx, Cz, signs, roll_j, u5, c5, tip_p, tip_R, exact, kind, p, R, pitch, roll,
          tool, up, base, up_sign, F, rev, lower, upper, w, seed, tol_p, tol_o):
    """(q, position error, orientation error, found) — see the module doc."""
    n = seed.shape[0]
    has_roll = roll_j >= 0
    slack = 1e-9 if exact else 1e-4
    ps, Rs = _to_s(S, p, R)
    cands = np.empty((16, n))
    nc = 0
    q1s = np.empty(4)
    t = np.empty(3)
    v = np.empty(3)
    if kind == 0:  # pose
        beta5 = 0.0
        if has_roll:
            beta5 = math.atan2(-u5[2], u5[0])
        cb, sb = math.cos(beta5), math.sin(beta5)
        Ry = np.array([[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
        M0 = Rs @ tip_R.T @ Ry
        cp = math.hypot(M0[1, 0], M0[0, 0])
        if cp < 1e-3:
            return seed.copy(), np.inf, np.inf, False  # near-vertical tool: numpy path
        y0 = math.atan2(M0[1, 0], M0[0, 0])
        for k in range(2):
            q1 = y0 + k * math.pi
            c1, s1 = math.cos(q1), math.sin(q1)
            # Mq = Rz(-q1) M0, rows 1 and 2, column 0 and entries used below
            m00 = c1 * M0[0, 0] + s1 * M0[1, 0]
            m11 = -s1 * M0[0, 1] + c1 * M0[1, 1]
            m12 = -s1 * M0[0, 2] + c1 * M0[1, 2]
            m20 = M0[2, 0]
            q5 = math.atan2(-m12, m11) if has_roll else 0.0
            pit = math.atan2(-m20, m00)
            _roll_setup(has_roll, u5, c5, tip_p, tip_R, tool, q5, t, v)
            Xx, Xz = c1 * ps[0] + s1 * ps[1], ps[2]
            nc = _planar(Xx, Xz, t[0], t[2], -(pit - beta5), Cx, Cz, slack, q1, q5, signs, seed,
                         roll_j, cands, nc)
    else:
        q5 = 0.0
        if has_roll:
            q5 = roll if not math.isnan(roll) else seed[roll_j]
        _roll_setup(has_roll, u5, c5, tip_p, tip_R, tool, q5, t, v)
        ny = _yaws(ps[0], ps[1], t[1], seed[0], q1s)
        psis = np.empty(2)
        Xxs = np.empty(ny)
        yaw_costs = np.empty(ny)
        for k in range(ny):
            q1 = q1s[k]
            c1, s1 = math.cos(q1), math.sin(q1)
            Xx, Xz = c1 * ps[0] + s1 * ps[1], ps[2]
            Xxs[k] = Xx
            if kind == 3:
                npsi = _pitch_psis(pitch, up_sign, Xx, t[1], v, psis)
                for i in range(npsi):
                    nc = _planar(Xx, Xz, t[0], t[2], psis[i], Cx, Cz, slack, q1, q5, signs,
                                 seed, roll_j, cands, nc)
            else:  # position: the yaw's own motion and limits count in the Ψ search
                d = (q1 - seed[0] + math.pi) % TWO_PI - math.pi
                vq = seed[0] + d
                if vq > upper[0] + 1e-9:
                    vq -= TWO_PI
                elif vq < lower[0] - 1e-9:
                    vq += TWO_PI
                inside = lower[0] - 1e-9 <= vq <= upper[0] + 1e-9
                yaw_costs[k] = w[0] * (vq - seed[0]) ** 2 if inside else np.inf
        if kind == 1 and ny > 0:
            br, Psi = _search_psi(Xxs, ny, ps[2], t[0], t[2], Cx, Cz, signs, seed, lower,
                                  upper, w, yaw_costs)
            if br < 0:
                return seed.copy(), np.inf, np.inf, False  # the numpy path's finer grid
            nc = _planar(Xxs[br], ps[2], t[0], t[2], Psi, Cx, Cz, slack, q1s[br], q5, signs,
                         seed, roll_j, cands, nc)
    return _pick(cands, nc, kind, p, R, pitch, tool, up, base, F, rev, lower, upper, w, seed,
                 tol_p, tol_o)


@njit(cache=True)
def _pick(cands, nc, kind, p, R, pitch, tool, up, base, F, rev, lower, upper, w, seed, tol_p,
          tol_o):
    """Wrap candidates into the limits nearest the seed, verify nearest-first with fk; the
    first that meets the tolerances wins: (q, pe, oe, found)."""
    n = seed.shape[0]
    costs = np.empty(nc)
    for c in range(nc):
        cost = 0.0
        for j in range(n):
            x = cands[c, j]
            if rev[j]:
                x = seed[j] + (x - seed[j] + math.pi) % TWO_PI - math.pi
                if x > upper[j] + 1e-9:
                    x -= TWO_PI
                elif x < lower[j] - 1e-9:
                    x += TWO_PI
            if x < lower[j] - 1e-9 or x > upper[j] + 1e-9:
                cost = np.inf
                break
            x = min(max(x, lower[j]), upper[j])
            cands[c, j] = x
            cost += w[j] * (x - seed[j]) ** 2
        costs[c] = cost
    order = np.argsort(costs[:nc])
    # the shared fk and residual's flat layout (see _chain_core)
    Ff = F.reshape(F.size)
    Rf = np.ascontiguousarray(R).reshape(9)
    Ts = np.empty(16 * n)
    T = np.zeros(16)
    J = np.empty(6 * n)
    e = np.empty(6)
    Jr = np.empty(6 * n)
    z3 = np.zeros(3)
    kk = 1 if kind == 1 else (0 if kind == 0 else 3)
    axis_t = _pitch_axis(pitch, p, up, base) if kind == 3 else z3
    for idx in range(nc):
        c = order[idx]
        if not np.isfinite(costs[c]):
            break
        q = cands[c].copy()
        _fk_jac(Ff, rev, q, Ts, T, J)
        _, pe, oe = _residual(kk, T, J, p, Rf, tool, axis_t, up, base, pitch, 1.0, e, Jr)
        if pe <= tol_p and oe <= tol_o:
            return q, pe, oe, True
    return seed.copy(), np.inf, np.inf, False


@njit(cache=True)
def _to_s(S, p, R):
    """A world position and rotation in the shoulder frame S."""
    ps = np.empty(3)
    Rs = np.empty((3, 3))
    for i in range(3):
        ps[i] = S[0, i] * (p[0] - S[0, 3]) + S[1, i] * (p[1] - S[1, 3]) + S[2, i] * (p[2] - S[2, 3])
        for j in range(3):
            Rs[i, j] = S[0, i] * R[0, j] + S[1, i] * R[1, j] + S[2, i] * R[2, j]
    return ps, Rs


@njit(cache=True)
def solve_spherical_packed(G, F, rev, Jp, Tp):
    """Pose IK of yaw + 2 pitch + spherical wrist with perpendicular wrist axes (ZYZ), packed.

    G: S 16, C0 (x, z), C1 (x, z), signs 2, centre 3, tip_p 3, tip_R 9, W0 9, Ry(δ) 9, δ,
    exact. Jp: lower, upper, w, seed. Tp: p 3, R 9, tol_p, tol_o. Up to 8 branches.
    """
    S = G[0:16].reshape(4, 4)
    c0x, c0z, c1x, c1z = G[16], G[17], G[18], G[19]
    s2, s3 = G[20], G[21]
    ctr = G[22:25]
    tip_p = G[25:28]
    tip_R = G[28:37].reshape(3, 3)
    W0 = G[37:46].reshape(3, 3)
    Ryd = G[46:55].reshape(3, 3)
    delta = G[55]
    slack = 1e-9 if G[56] > 0.5 else 1e-4
    lower, upper, w, seed = Jp[0], Jp[1], Jp[2], Jp[3]
    ps, Rs = _to_s(S, Tp[0:3], Tp[3:12].reshape(3, 3))
    Rg = Rs @ tip_R.T
    Wc = ps - Rg @ (tip_p - ctr)
    Gm = Rg @ W0 @ Ryd
    W0t = W0.T.copy()
    q1s = np.empty(2)
    ny = _yaws(Wc[0], Wc[1], ctr[1], seed[0], q1s)
    cands = np.empty((8, 6))
    nc = 0
    sols = np.empty((2, 2))
    K = np.zeros((3, 3))
    for k in range(ny):
        q1 = q1s[k]
        c1, s1 = math.cos(q1), math.sin(q1)
        Dx = c1 * Wc[0] + s1 * Wc[1] - c0x
        Dz = Wc[2] - c0z
        nb = _two_link(Dx, Dz, c1x - c0x, c1z - c0z, ctr[0] - c1x, ctr[2] - c1z, slack, sols)
        for i in range(nb):
            a, b = sols[i, 0], sols[i, 1]
            cp, sp = math.cos(a + b), math.sin(a + b)
            K[0, 0], K[0, 1], K[0, 2] = cp * c1, cp * s1, sp
            K[1, 0], K[1, 1], K[1, 2] = -s1, c1, 0.0
            K[2, 0], K[2, 1], K[2, 2] = -sp * c1, -sp * s1, cp
            M = W0t @ K @ Gm
            sb = math.hypot(M[0, 2], M[1, 2])
            if sb < 1e-9:  # wrist singularity: keep q4, one solution
                al = seed[3]
                be = 0.0 if M[2, 2] > 0 else math.pi
                if M[2, 2] > 0:
                    ga = math.atan2(M[1, 0], M[0, 0]) - al
                else:
                    ga = al - math.atan2(-M[0, 1], -M[0, 0])
                branches = 1
            else:
                al = math.atan2(M[1, 2], M[0, 2])
                be = math.atan2(sb, M[2, 2])
                ga = math.atan2(M[2, 1], -M[2, 0])
                branches = 2
            for f in range(branches):
                cands[nc, 0] = q1
                cands[nc, 1] = -s2 * a
                cands[nc, 2] = -s3 * b
                cands[nc, 3] = al + f * math.pi
                cands[nc, 4] = (be if f == 0 else -be) - delta
                cands[nc, 5] = ga + f * math.pi
                nc += 1
    z3 = np.zeros(3)
    return _pick(cands, nc, 0, Tp[0:3], Tp[3:12].reshape(3, 3), 0.0, z3, z3, z3, F, rev, lower,
                 upper, w, seed, Tp[12],
                 Tp[13])


@njit(cache=True)
def _pitch_axis(pitch, p, up, base):
    """cos(pitch)·(horizontal from the base axis to p) - sin(pitch)·up (as tasks.make_task)."""
    rx, ry, rz = p[0] - base[0], p[1] - base[1], p[2] - base[2]
    d = rx * up[0] + ry * up[1] + rz * up[2]
    hx, hy, hz = rx - up[0] * d, ry - up[1] * d, rz - up[2] * d
    nh = math.sqrt(hx * hx + hy * hy + hz * hz)
    out = np.empty(3)
    if nh < 1e-9:
        hx, hy, hz, nh = 1.0, 0.0, 0.0, 1.0
    cp, sp = math.cos(pitch), math.sin(pitch)
    out[0] = cp * hx / nh - sp * up[0]
    out[1] = cp * hy / nh - sp * up[1]
    out[2] = cp * hz / nh - sp * up[2]
    return out


@njit(cache=True)
def _pk1(w, p, q, default):
    """Paden–Kahan subproblem 1 (see analytic.subproblems.pk1)."""
    wp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2]
    wq = w[0] * q[0] + w[1] * q[1] + w[2] * q[2]
    px, py, pz = p[0] - w[0] * wp, p[1] - w[1] * wp, p[2] - w[2] * wp
    qx, qy, qz = q[0] - w[0] * wq, q[1] - w[1] * wq, q[2] - w[2] * wq
    if px * px + py * py + pz * pz < 1e-18 or qx * qx + qy * qy + qz * qz < 1e-18:
        return default
    cx, cy, cz = py * qz - pz * qy, pz * qx - px * qz, px * qy - py * qx
    return math.atan2(w[0] * cx + w[1] * cy + w[2] * cz, px * qx + py * qy + pz * qz)


@njit(cache=True)
def solve_ur_packed(G, F, rev, Jp, Tp):
    """Pose IK of the UR family (yaw + 3 parallel + wrist), packed; up to 8 branches.

    G: S 16, C0 (x, z), C1 (x, z), C2 (x, z), signs 3, centre 3, tip_p 3, tip_R 9, u5 3, u6 3,
    exact. Jp: lower, upper, w, seed. Tp: p 3, R 9, tol_p, tol_o.
    """
    S = G[0:16].reshape(4, 4)
    c0x, c0z, c1x, c1z, c2x, c2z = G[16], G[17], G[18], G[19], G[20], G[21]
    signs = G[22:25]
    ctr = G[25:28]
    tip_p = G[28:31]
    tip_R = G[31:40].reshape(3, 3)
    u5 = G[40:43]
    u6 = G[43:46]
    slack = 1e-9 if G[46] > 0.5 else 1e-4
    lower, upper, w, seed = Jp[0], Jp[1], Jp[2], Jp[3]
    ps, Rs = _to_s(S, Tp[0:3], Tp[3:12].reshape(3, 3))
    Rg = Rs @ tip_R.T
    P56 = ps - Rg @ (tip_p - ctr)
    A = u6[1]
    B = u5[2] * u6[0] - u5[0] * u6[2]
    rho = math.hypot(A, B)
    base = math.atan2(B, A)
    relx, relz = ctr[0] - c2x, ctr[2] - c2z
    q1s = np.empty(2)
    ny = _yaws(P56[0], P56[1], ctr[1], seed[0], q1s)
    cands = np.empty((8, 6))
    nc = 0
    sols = np.empty((2, 2))
    R5 = np.empty((3, 3))
    R6 = np.empty((3, 3))
    r0 = np.empty(3)
    r1 = np.empty(3)
    for k in range(ny):
        q1 = q1s[k]
        cq, sq = math.cos(q1), math.sin(q1)
        for j in range(3):
            r0[j] = cq * Rg[0, j] + sq * Rg[1, j]
            r1[j] = cq * Rg[1, j] - sq * Rg[0, j]
        z6y = r1[0] * u6[0] + r1[1] * u6[1] + r1[2] * u6[2]
        if abs(z6y) > rho + 1e-12:
            continue
        d = math.acos(max(-1.0, min(1.0, z6y / rho)))
        Xx, Xz = cq * P56[0] + sq * P56[1], P56[2]
        for f in range(2):
            q5 = base + d if f == 0 else base - d
            _rodrigues(u5, q5, R5)
            q6 = _pk1(u6, r1, R5[1], seed[5])
            _rodrigues(u6, q6, R6)
            W = R5 @ R6
            Psi = -math.atan2(r0[0] * W[2, 0] + r0[1] * W[2, 1] + r0[2] * W[2, 2],
                              r0[0] * W[0, 0] + r0[1] * W[0, 1] + r0[2] * W[0, 2])
            cp, sp = math.cos(Psi), math.sin(Psi)
            C4x = Xx - (cp * relx - sp * relz)
            C4z = Xz - (sp * relx + cp * relz)
            nb = _two_link(C4x - c0x, C4z - c0z, c1x - c0x, c1z - c0z, c2x - c1x, c2z - c1z,
                           slack, sols)
            for i in range(nb):
                a, b = sols[i, 0], sols[i, 1]
                cands[nc, 0] = q1
                cands[nc, 1] = -signs[0] * a
                cands[nc, 2] = -signs[1] * b
                cands[nc, 3] = -signs[2] * (Psi - a - b)
                cands[nc, 4] = q5
                cands[nc, 5] = q6
                nc += 1
    z3 = np.zeros(3)
    return _pick(cands, nc, 0, Tp[0:3], Tp[3:12].reshape(3, 3), 0.0, z3, z3, z3, F, rev, lower,
                 upper, w, seed, Tp[12],
                 Tp[13])
