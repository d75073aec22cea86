"""The closed forms' common path, written once for two engines (see
:mod:`armctl.kinematics._scalar`): CPython runs it on lists (``fast.closed_form_*`` without
the kernels), numba compiles it (:mod:`armctl.kinematics.ik._cf_kernel`). Both give the same
answer to the last bit, so loading the kernels never changes a closed-form solution.

Families (the shoulder frame S and the planar angles are those of
:mod:`armctl.kinematics.ik.analytic`): yaw + 3 pitch joints (+ optional roll) for the tasks
pose / position+pitch / position at the given or the seed's wrist roll
(:func:`solve_yaw_planar`); yaw + 2 pitch + a spherical wrist with perpendicular axes
(:func:`solve_spherical`); the UR family (:func:`solve_ur`). Each finishes with the same
choice (:func:`pick`): wrap every branch into the limits nearest the seed, sort by weighted
distance, verify each with the chain's fk and the LM's task residual, return the first that
meets the tolerances. Anything else (no branch holds, a tool nearly along the yaw axis, a
roll grid is needed, near-family polishing) returns ``found = False``; the numpy code of
:mod:`.analytic` then runs, with its messages, built from the pieces here (:func:`two_link`,
:func:`yaws`, :func:`pitch_psis`, :func:`least_motion_psi`, :func:`pk1`, :func:`fit`,
:func:`spherical_cands`, :func:`ur_cands`, ...).

Frames and units: S is the shoulder frame (world ← S in ``G[0:16]``); positions in m,
angles in rad; the joint values are the chain's (rad for revolute joints).

Layout: every vector flat (a 3x3 rotation row-major in 9), the joint rows ``Jp`` one flat
vector lower, upper, weights, seed (4 n). Units: m, rad.
"""

from __future__ import annotations

import math

from armctl.kinematics._chain_core import fk_jac_into
from armctl.kinematics._scalar import zeros, zeros2
from armctl.kinematics.ik._lm_core import residual
from armctl.kinematics.spatial import exp3_into

__all__ = ["fit", "fit_sort", "least_motion_psi", "pick", "pitch_psis", "pk1", "pose_frame",
           "pose_roll_pitch", "roll_setup", "search_psi", "solve_spherical", "solve_ur",
           "solve_yaw_planar", "spherical_arm", "spherical_cands", "two_link", "two_link_margin",
           "ur_cands", "wrap", "yaw_cost", "yaws"]

TWO_PI = 2.0 * math.pi
INF = math.inf
MAX_CANDS = 16


def wrap(a):
    """Angle wrapped into (-π, π]."""
    return a - TWO_PI * math.floor((a + math.pi) / TWO_PI)


def two_link_margin(r, L1, L2):
    """How far (m) a point at distance r lies outside the annulus of links L1, L2 (<= 0: in)."""
    return max(r - (L1 + L2), abs(L1 - L2) - r)


def two_link(Dx, Dz, l1x, l1z, l2x, l2z, slack, out):
    """Both elbow solutions (ψa, ψb) of D = e^{iψa}(l1 + e^{iψb} l2) into out (4: ψa, ψb,
    ψa, ψb); returns their count (0 when D lies more than ``slack`` m outside the annulus)."""
    L1 = math.sqrt(l1x * l1x + l1z * l1z)
    L2 = math.sqrt(l2x * l2x + l2z * l2z)
    off = math.atan2(l2z, l2x) - math.atan2(l1z, l1x)
    return two_link_at(Dx, Dz, l1x, l1z, l2x, l2z, L1, L2, off, slack, out)


def two_link_at(Dx, Dz, l1x, l1z, l2x, l2z, L1, L2, off, slack, out):
    """:func:`two_link` with the links' lengths and relative angle given (a search over
    many points D hoists them)."""
    g = elbow_angle(Dx, Dz, L1, L2, slack)
    if g < 0.0:
        return 0
    argD = math.atan2(Dz, Dx)
    for k in range(2):
        pb = (g if k == 0 else -g) - off
        out[2 * k] = shoulder_angle(argD, pb, l1x, l1z, l2x, l2z)
        out[2 * k + 1] = pb
    return 2


def elbow_angle(Dx, Dz, L1, L2, slack):
    """The inner angle g >= 0 between the links that puts their end at distance |D| (the
    elbows are ψb = ±g - off); -1 when D lies more than ``slack`` m outside the annulus."""
    denom = 2.0 * L1 * L2
    if denom < 1e-15:
        return -1.0
    r2 = Dx * Dx + Dz * Dz
    c = (r2 - L1 * L1 - L2 * L2) / denom
    if c > 1.0 or c < -1.0:
        if two_link_margin(math.sqrt(r2), L1, L2) > slack:
            return -1.0
        c = 1.0 if c > 0 else -1.0
    return math.acos(c)


def shoulder_angle(argD, pb, l1x, l1z, l2x, l2z):
    """ψa of the elbow ψb: the first link's angle that turns l1 + e^{iψb} l2 onto D."""
    cb, sb = math.cos(pb), math.sin(pb)
    return argD - math.atan2(l1z + sb * l2x + cb * l2z, l1x + cb * l2x - sb * l2z)


def yaws(x, y, lateral, seed_yaw, out):
    """Base yaw options (into out, 2) putting the S point (x, y) on the arm plane at sideways
    offset ``lateral``; returns their count (0: the point is closer to the axis than that)."""
    r = math.sqrt(x * x + y * y)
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


def pitch_psis(pitch, up_sign, Xx, L, v, out):
    """Tool planar angles Ψ (into out, 2) giving approach ``pitch`` (see tasks.pitch_of) in the
    arm frame; X: target x in the arm frame, L: the TCP's sideways offset, v: the approach at
    zero pitch angles. The approach is (ρ cos α, v_y, ρ sin α) with α = Ψ + arg(v): its
    vertical part fixes sin α, its facing (away from / towards the base) picks among the two."""
    vx, vz = v[0], v[2]
    rho = math.sqrt(vx * vx + vz * vz)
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
        facing = Xx * rho * math.cos(alpha) + L * v[1]  # a_h · (TCP's horizontal offset)
        if abs(cphi) < 1e-12 or facing * cphi > 0:
            out[n] = alpha - beta
            n += 1
    return n


def roll_setup(has_roll, u5, c5, tip_p, tip_R, tool, q5, t, v):
    """TCP point t and approach v (tip_R · tool) with the roll joint at q5 and the pitch
    joints at 0 (S frame); tip_R flat (9)."""
    Rr = zeros2(3, 3)
    if has_roll:
        exp3_into(u5, q5, Rr)
    else:
        for i in range(3):
            Rr[i][i] = 1.0
    for i in range(3):
        Ri = Rr[i]
        s = 0.0
        for k in range(3):
            s += Ri[k] * (tip_p[k] - c5[k])
        t[i] = (c5[i] + s) if has_roll else tip_p[i]
    for i in range(3):
        Ri = Rr[i]
        s = 0.0
        for k in range(3):
            s += Ri[k] * (tip_R[3 * k] * tool[0] + tip_R[3 * k + 1] * tool[1]
                          + tip_R[3 * k + 2] * tool[2])
        v[i] = s


def pose_frame(Rs, tip_R, beta5, M0):
    """M0 = Rs · tip_Rᵀ · Ry(β5) (all flat 9): the pose task's target orientation with the TCP's
    zero-angle rotation and the roll axis's tilt β5 taken out."""
    cb, sb = math.cos(beta5), math.sin(beta5)
    for i in range(3):
        a = zeros(3)
        for j in range(3):
            a[j] = (Rs[3 * i] * tip_R[3 * j] + Rs[3 * i + 1] * tip_R[3 * j + 1]
                    + Rs[3 * i + 2] * tip_R[3 * j + 2])
        M0[3 * i] = a[0] * cb - a[2] * sb
        M0[3 * i + 1] = a[1]
        M0[3 * i + 2] = a[0] * sb + a[2] * cb


def pose_roll_pitch(M0, q1):
    """(roll q5, pitch of the tool in the arm plane) of Rz(-q1) · M0 = Ry(pitch) Rx(q5)."""
    c1, s1 = math.cos(q1), math.sin(q1)
    m00 = c1 * M0[0] + s1 * M0[3]
    m11 = -s1 * M0[1] + c1 * M0[4]
    m12 = -s1 * M0[2] + c1 * M0[5]
    return math.atan2(-m12, m11), math.atan2(-M0[6], m00)


def wrist_point(Xx: float, Xz: float, tx: float, tz: float, Psi: float, cx: float,
                cz: float) -> tuple[float, float]:
    """The last pitch pivot W (x, z in the arm plane, m) when the tool point reaches X at
    tool planar angle Ψ (rad): X less the tool's offset t - C (at Ψ = 0) turned by Ψ.
    (:func:`search_psi` inlines it: its grid loop runs it a thousand times.)"""
    w0x, w0z = tx - cx, tz - cz
    cp, sp = math.cos(Psi), math.sin(Psi)
    return Xx - (cp * w0x - sp * w0z), Xz - (sp * w0x + cp * w0z)


def planar(Xx, Xz, tx, tz, Psi, Cx, Cz, slack, q1, q5, signs, seed, roll_j, cands, nc):
    """Append both elbow solutions for tool planar angle Ψ to ``cands`` (flat, n a row; the
    pitch joints are 1..3); returns the new count."""
    n = len(seed)
    Wx, Wz = wrist_point(Xx, Xz, tx, tz, Psi, Cx[2], Cz[2])
    sols = zeros(4)
    k = two_link(Wx - Cx[0], Wz - Cz[0], Cx[1] - Cx[0], Cz[1] - Cz[0], Cx[2] - Cx[1],
                 Cz[2] - Cz[1], slack, sols)
    for i in range(k):
        a, b = sols[2 * i], sols[2 * i + 1]
        o = nc * n
        for j in range(n):
            cands[o + j] = seed[j]
        cands[o] = q1
        cands[o + 1] = -signs[0] * a
        cands[o + 2] = -signs[1] * b
        cands[o + 3] = -signs[2] * (Psi - a - b)
        if roll_j >= 0:
            cands[o + roll_j] = q5
        nc += 1
    return nc


def search_psi(N, Xxs, ny, Xz, tx, tz, Cx, Cz, signs, sq, lo, hi, wj, yaw_costs, res):
    """The (yaw branch, tool planar angle Ψ) whose solution moves least from the seed.

    One N-point grid over every Ψ (centred on the seed's) for every elbow and yaw branch at
    once, the first least cost in the order (elbow, branch, grid point) winning, refined by a
    parabola through that row's neighbours. ``sq``, ``lo``, ``hi``, ``wj``: seed, limits and
    weights of the three pitch joints; ``yaw_costs``: each yaw branch's own weighted motion
    (inf: that branch is out). Into res (3): branch (-1: nothing inside the limits on this
    grid), Ψ, and 1.0 when any grid point was within reach at all.
    """
    l1x, l1z = Cx[1] - Cx[0], Cz[1] - Cz[0]
    l2x, l2z = Cx[2] - Cx[1], Cz[2] - Cz[1]
    L1 = math.sqrt(l1x * l1x + l1z * l1z)
    L2 = math.sqrt(l2x * l2x + l2z * l2z)
    off = math.atan2(l2z, l2x) - math.atan2(l1z, l1x)
    w0x, w0z = tx - Cx[2], tz - Cz[2]
    s0, s1, s2 = signs[0], signs[1], signs[2]
    q0, q1, q2 = sq[0], sq[1], sq[2]
    lo0, lo1, lo2 = lo[0] - 1e-9, lo[1] - 1e-9, lo[2] - 1e-9
    hi0, hi1, hi2 = hi[0] + 1e-9, hi[1] + 1e-9, hi[2] + 1e-9
    psi_seed = -(s0 * q0 + s1 * q1 + s2 * q2)
    step = TWO_PI / (N - 1)
    M = ny * N  # costs: flat (elbow, branch, grid point)
    costs = zeros(2 * M)
    for i in range(2 * M):
        costs[i] = INF
    reach = 0.0
    least = INF
    for k in range(ny):
        # the cheaper yaw first: a branch whose yaw motion alone costs more than the least
        # found cannot win (nor tie), so it is not searched
        br = 1 - k if ny == 2 and yaw_costs[1] < yaw_costs[0] else k
        if not math.isfinite(yaw_costs[br]) or yaw_costs[br] > least:
            continue
        for g in range(N):
            Psi = psi_seed - math.pi + g * step
            cp, sp = math.cos(Psi), math.sin(Psi)
            # wrist_point, inlined (w0 hoisted): this loop is the search's whole cost
            Dx = Xxs[br] - (cp * w0x - sp * w0z) - Cx[0]
            Dz = Xz - (sp * w0x + cp * w0z) - Cz[0]
            eg = elbow_angle(Dx, Dz, L1, L2, 0.0)
            if eg < 0.0:
                continue
            reach = 1.0
            argD = math.atan2(Dz, Dx)
            for i in range(2):
                # each pitch joint's motion from the seed, wrapped nearest; out of the limits:
                # that elbow is out (the elbow first: it needs no shoulder angle)
                b = (eg if i == 0 else -eg) - off
                d1 = (-s1 * b - q1 + math.pi) % TWO_PI - math.pi
                if q1 + d1 < lo1 or q1 + d1 > hi1:
                    continue
                a = shoulder_angle(argD, b, l1x, l1z, l2x, l2z)
                d0 = (-s0 * a - q0 + math.pi) % TWO_PI - math.pi
                if q0 + d0 < lo0 or q0 + d0 > hi0:
                    continue
                d2 = (-s2 * (Psi - a - b) - q2 + math.pi) % TWO_PI - math.pi
                if q2 + d2 < lo2 or q2 + d2 > hi2:
                    continue
                cost = yaw_costs[br] + wj[0] * d0 * d0 + wj[1] * d1 * d1 + wj[2] * d2 * d2
                costs[i * M + br * N + g] = cost
                least = min(least, cost)
    best = 0
    for i in range(1, 2 * M):
        if costs[i] < costs[best]:
            best = i
    res[2] = reach
    if not math.isfinite(costs[best]):
        res[0], res[1] = -1.0, 0.0
        return
    gi = best % N
    psi = psi_seed - math.pi + gi * step
    if 0 < gi < N - 1 and math.isfinite(costs[best - 1]) and math.isfinite(costs[best + 1]):
        y0, y1, y2 = costs[best - 1], costs[best], costs[best + 1]
        den = y0 - 2.0 * y1 + y2
        if den > 0:
            psi += 0.5 * (y0 - y2) / den * step
    res[0], res[1] = float((best % M) // N), psi


def least_motion_psi(Xxs, ny, Xz, tx, tz, Cx, Cz, signs, sq, lo, hi, wj, yaw_costs, res):
    """:func:`search_psi` on a 73-point grid (5°), then, when that one finds the target
    reachable but nothing inside the limits, on a 721-point grid (a narrow window)."""
    search_psi(73, Xxs, ny, Xz, tx, tz, Cx, Cz, signs, sq, lo, hi, wj, yaw_costs, res)
    if res[0] < 0.0 and res[2] > 0.0:
        search_psi(721, Xxs, ny, Xz, tx, tz, Cx, Cz, signs, sq, lo, hi, wj, yaw_costs, res)


def wrap_near(x: float, s: float, lower: float, upper: float) -> float:
    """The angle x (rad) turned by 2πk to the value nearest s, or one turn the other way
    where the nearest lies outside [lower, upper] (1e-9 slack) and that one inside; the
    nearest is kept when neither is (the value a failure message names)."""
    x = s + (x - s + math.pi) % TWO_PI - math.pi
    if x > upper + 1e-9:
        t = x - TWO_PI
        if lower - 1e-9 <= t <= upper + 1e-9:
            return t
    elif x < lower - 1e-9:
        t = x + TWO_PI
        if lower - 1e-9 <= t <= upper + 1e-9:
            return t
    return x


def yaw_cost(q1, s, lower, upper, w):
    """The yaw's own weighted motion from the seed's s to q1 (wrapped nearest, inside the
    limits; inf: no turn brings it inside)."""
    x = wrap_near(q1, s, lower, upper)
    if x < lower - 1e-9 or x > upper + 1e-9:
        return INF
    return w * (x - s) * (x - s)


def to_s(S, p, R, ps, Rs):
    """A world position p (3) and rotation R (9) into the shoulder frame S (16): ps, Rs."""
    for i in range(3):
        ps[i] = (S[i] * (p[0] - S[3]) + S[4 + i] * (p[1] - S[7])
                 + S[8 + i] * (p[2] - S[11]))
        for j in range(3):
            Rs[3 * i + j] = S[i] * R[j] + S[4 + i] * R[3 + j] + S[8 + i] * R[6 + j]


def fit(cands, nc, rev, lower, upper, w, seed, costs):
    """Wrap each candidate row (flat, n a row) into the limits nearest the seed in place, its
    weighted squared distance into costs (inf: a joint outside its limits); returns how many
    are inside."""
    n = len(seed)
    inside = 0
    for c in range(nc):
        o = c * n
        cost = 0.0
        for j in range(n):
            x = cands[o + j]
            s = seed[j]
            lo, hi = lower[j], upper[j]
            if rev[j]:
                x = wrap_near(x, s, lo, hi)
            if x < lo - 1e-9 or x > hi + 1e-9:
                cost = INF
                break
            if x < lo:
                x = lo
            elif x > hi:
                x = hi
            cands[o + j] = x
            cost += w[j] * (x - s) * (x - s)
        costs[c] = cost
        if cost < INF:
            inside += 1
    return inside


def fit_sort(cands, nc, rev, lower, upper, w, seed, costs, order):
    """:func:`fit`, and the row indices sorted by cost into order (a stable sort: ties keep
    their order); returns how many are inside."""
    inside = fit(cands, nc, rev, lower, upper, w, seed, costs)
    for c in range(nc):  # insertion sort: a handful of rows
        cost = costs[c]
        k = c
        while k > 0 and costs[int(order[k - 1])] > cost:
            order[k] = order[k - 1]
            k -= 1
        order[k] = c
    return inside


def pitch_axis(pitch, p, up, base, out):
    """cos(pitch)·(horizontal from the base axis to p) - sin(pitch)·up (as tasks.make_task)."""
    rx, ry, rz = p[0] - base[0], p[1] - base[1], p[2] - base[2]
    d = rx * up[0] + ry * up[1] + rz * up[2]
    hx, hy, hz = rx - up[0] * d, ry - up[1] * d, rz - up[2] * d
    nh = math.sqrt(hx * hx + hy * hy + hz * hz)
    if nh < 1e-9:
        hx, hy, hz, nh = 1.0, 0.0, 0.0, 1.0
    cp, sp = math.cos(pitch), math.sin(pitch)
    out[0] = cp * hx / nh - sp * up[0]
    out[1] = cp * hy / nh - sp * up[1]
    out[2] = cp * hz / nh - sp * up[2]


def pick(cands, nc, kind, p, R, pitch, tool, up, base, F, rev, Jp, tol_p, tol_o):
    """Wrap candidates into the limits nearest the seed (:func:`fit_sort`), verify them
    nearest-first with fk; the first that meets the tolerances wins: (q, pe, oe, found).
    kind: 0 pose, 1 position, 3 position+pitch (the LM residual's kinds)."""
    n = len(rev)
    lower, upper, w, seed = Jp[0:n], Jp[n:2 * n], Jp[2 * n:3 * n], Jp[3 * n:4 * n]
    costs = zeros(nc)
    order = zeros(nc)
    fit_sort(cands, nc, rev, lower, upper, w, seed, costs, order)
    Ts = zeros(16 * n)
    T = zeros(16)
    J = zeros(6 * n)
    e = zeros(6)
    Jr = zeros(6 * n)
    axis_t = zeros(3)
    if kind == 3:
        pitch_axis(pitch, p, up, base, axis_t)
    q = zeros(n)
    for idx in range(nc):
        c = int(order[idx])
        if not math.isfinite(costs[c]):
            break
        for j in range(n):
            q[j] = cands[c * n + j]
        fk_jac_into(F, rev, q, Ts, T, J)
        _, pe, oe = residual(kind, T, J, p, R, tool, axis_t, up, base, pitch, 1.0, e, Jr)
        if pe <= tol_p and oe <= tol_o:
            return q, pe, oe, True
    for j in range(n):
        q[j] = seed[j]
    return q, INF, INF, False


def solve_yaw_planar(G, F, rev, Jp, Tp, kind):
    """Yaw + 3 pitch (+ roll) closed form: (q, pe, oe, found); kind as :func:`pick`.

    G: geometry (S 16, Cx 3, Cz 3, signs 3, roll_j, u5 3, c5 3, tip_p 3, tip_R 9, exact,
    approach 3, up 3, base 3, up_sign); Jp: lower, upper, w, seed (n each); Tp: task (p 3,
    R 9, pitch, roll (nan: free), tol_p, tol_o).
    """
    n = len(rev)
    lower, upper, w, seed = Jp[0:n], Jp[n:2 * n], Jp[2 * n:3 * n], Jp[3 * n:4 * n]
    S, Cx, Cz, signs = G[0:16], G[16:19], G[19:22], G[22:25]
    roll_j = int(G[25])
    u5, c5, tip_p, tip_R = G[26:29], G[29:32], G[32:35], G[35:44]
    tool, up, base, up_sign = G[45:48], G[48:51], G[51:54], G[54]
    p, R, pitch, roll = Tp[0:3], Tp[3:12], Tp[12], Tp[13]
    has_roll = roll_j >= 0
    slack = 1e-9 if G[44] > 0.5 else 1e-4
    ps = zeros(3)
    Rs = zeros(9)
    to_s(S, p, R, ps, Rs)
    cands = zeros(MAX_CANDS * n)
    nc = 0
    t = zeros(3)
    v = zeros(3)
    if kind == 0:  # pose
        beta5 = math.atan2(-u5[2], u5[0]) if has_roll else 0.0
        M0 = zeros(9)
        pose_frame(Rs, tip_R, beta5, M0)
        if math.sqrt(M0[3] * M0[3] + M0[0] * M0[0]) < 1e-3:  # tool ~ along the yaw axis
            return pick(cands, 0, kind, p, R, pitch, tool, up, base, F, rev, Jp, -1.0, -1.0)
        y0 = math.atan2(M0[3], M0[0])
        for k in range(2):
            q1 = y0 + k * math.pi
            q5, pit = pose_roll_pitch(M0, q1)
            if not has_roll:
                q5 = 0.0
            roll_setup(has_roll, u5, c5, tip_p, tip_R, tool, q5, t, v)
            Xx = math.cos(q1) * ps[0] + math.sin(q1) * ps[1]
            nc = planar(Xx, ps[2], t[0], t[2], -(pit - beta5), Cx, Cz, slack, q1, q5, signs,
                        seed, roll_j, cands, nc)
        return pick(cands, nc, kind, p, R, pitch, tool, up, base, F, rev, Jp, Tp[14], Tp[15])
    q5 = 0.0
    if has_roll:
        q5 = roll if not math.isnan(roll) else seed[roll_j]
    roll_setup(has_roll, u5, c5, tip_p, tip_R, tool, q5, t, v)
    q1s = zeros(2)
    ny = yaws(ps[0], ps[1], t[1], seed[0], q1s)
    Xxs = zeros(2)
    for k in range(ny):
        Xxs[k] = math.cos(q1s[k]) * ps[0] + math.sin(q1s[k]) * ps[1]
    if kind == 3:
        psis = zeros(2)
        for k in range(ny):
            npsi = pitch_psis(pitch, up_sign, Xxs[k], t[1], v, psis)
            for i in range(npsi):
                nc = planar(Xxs[k], ps[2], t[0], t[2], psis[i], Cx, Cz, slack, q1s[k], q5,
                            signs, seed, roll_j, cands, nc)
    elif ny > 0:  # position: the tool angle Ψ is free; the least motion picks it
        ycost = zeros(2)
        for k in range(ny):
            ycost[k] = yaw_cost(q1s[k], seed[0], lower[0], upper[0], w[0])
        res = zeros(3)
        least_motion_psi(Xxs, ny, ps[2], t[0], t[2], Cx, Cz, signs, seed[1:4], lower[1:4],
                         upper[1:4], w[1:4], ycost, res)
        if res[0] >= 0.0:
            br = int(res[0])
            nc = planar(Xxs[br], ps[2], t[0], t[2], res[1], Cx, Cz, slack, q1s[br], q5, signs,
                        seed, roll_j, cands, nc)
    return pick(cands, nc, kind, p, R, pitch, tool, up, base, F, rev, Jp, Tp[14], Tp[15])


def _mul3(A, B, out, at, bt):
    """out = op(A) · op(B) for flat 3x3 (op: transposed when ``at`` / ``bt``)."""
    for i in range(3):
        if at:
            a0, a1, a2 = A[i], A[3 + i], A[6 + i]
        else:
            a0, a1, a2 = A[3 * i], A[3 * i + 1], A[3 * i + 2]
        for j in range(3):
            if bt:
                out[3 * i + j] = a0 * B[3 * j] + a1 * B[3 * j + 1] + a2 * B[3 * j + 2]
            else:
                out[3 * i + j] = a0 * B[j] + a1 * B[3 + j] + a2 * B[6 + j]


def _wrist_centre(ps, Rs, tip_p, tip_R, ctr, Rg, Wc):
    """Rg = Rs · tip_Rᵀ, and the wrist centre Wc = ps - Rg (tip_p - ctr) (S frame)."""
    _mul3(Rs, tip_R, Rg, False, True)
    for i in range(3):
        s = 0.0
        for k in range(3):
            s += Rg[3 * i + k] * (tip_p[k] - ctr[k])
        Wc[i] = ps[i] - s


def spherical_arm(G, ps, Rs, seed0, Rg, Wc, arm, why):
    """The arm branches of the spherical-wrist family: Rg = Rs · tip_Rᵀ and the wrist centre
    Wc (S frame), and (q1, ψ2, ψ3) per branch into arm (flat, up to 4 branches); returns
    their count. why: yaw options found, arm branches missed, the last missed wrist centre
    (x, z) relative to the first pitch pivot (G: as :func:`solve_spherical`)."""
    c0x, c0z, c1x, c1z = G[16], G[17], G[18], G[19]
    ctr = G[22:25]
    slack = 1e-9 if G[56] > 0.5 else 1e-4
    _wrist_centre(ps, Rs, G[25:28], G[28:37], ctr, Rg, Wc)
    q1s = zeros(2)
    ny = yaws(Wc[0], Wc[1], ctr[1], seed0, q1s)
    why[0] = ny
    sols = zeros(4)
    na = 0
    for k in range(ny):
        q1 = q1s[k]
        Dx = math.cos(q1) * Wc[0] + math.sin(q1) * Wc[1] - c0x
        Dz = Wc[2] - c0z
        nb = two_link(Dx, Dz, c1x - c0x, c1z - c0z, ctr[0] - c1x, ctr[2] - c1z, slack, sols)
        if nb == 0:
            why[1] += 1.0
            why[2], why[3] = Dx, Dz
        for i in range(nb):
            arm[3 * na], arm[3 * na + 1], arm[3 * na + 2] = q1, sols[2 * i], sols[2 * i + 1]
            na += 1
    return na


def spherical_cands(G, ps, Rs, seed, cands, Wc, why):
    """Every branch of the spherical-wrist pose IK (perpendicular wrist axes, ZYZ) into cands
    (flat, 6 a row, up to 8 rows); returns their count. Wc, why: as :func:`spherical_arm`."""
    n = len(seed)
    s2, s3 = G[20], G[21]
    W0, Ryd, delta = G[37:46], G[46:55], G[55]
    Rg = zeros(9)
    arm = zeros(12)
    na = spherical_arm(G, ps, Rs, seed[0], Rg, Wc, arm, why)
    A = zeros(9)
    Gm = zeros(9)
    _mul3(Rg, W0, A, False, False)
    _mul3(A, Ryd, Gm, False, False)
    K = zeros(9)
    M = zeros(9)
    nc = 0
    for k in range(na):
        q1, a, b = arm[3 * k], arm[3 * k + 1], arm[3 * k + 2]
        c1, s1 = math.cos(q1), math.sin(q1)
        cp, sp = math.cos(a + b), math.sin(a + b)
        # K = Ry(ψ2 + ψ3) Rz(-q1): undoes the arm's rotation
        K[0], K[1], K[2] = cp * c1, cp * s1, sp
        K[3], K[4], K[5] = -s1, c1, 0.0
        K[6], K[7], K[8] = -sp * c1, -sp * s1, cp
        _mul3(W0, K, A, True, False)
        _mul3(A, Gm, M, False, False)  # = Rz(q4) Ry(q5 + δ) Rz(q6)
        sb = math.sqrt(M[2] * M[2] + M[5] * M[5])
        if sb < 1e-9:  # wrist singularity: only q4 ± q6 is fixed; keep q4
            al = seed[3]
            be = 0.0 if M[8] > 0 else math.pi
            if M[8] > 0:
                ga = math.atan2(M[3], M[0]) - al
            else:
                ga = al - math.atan2(-M[1], -M[0])
        else:
            al = math.atan2(M[5], M[2])
            be = math.atan2(sb, M[8])
            ga = math.atan2(M[7], -M[6])
        for f in range(2):  # (α, β, γ) and (α + π, -β, γ + π): the same wrist rotation
            o = nc * n
            cands[o] = q1
            cands[o + 1] = -s2 * a
            cands[o + 2] = -s3 * b
            cands[o + 3] = al + f * math.pi
            cands[o + 4] = (be if f == 0 else -be) - delta
            cands[o + 5] = ga + f * math.pi
            nc += 1
    return nc


def pk1(w, p, q, default):
    """Paden–Kahan subproblem 1: the angle θ with ``rotation_about(w, θ) p ≈ q`` (least
    squares); ``default`` when p (or q) is parallel to w (every θ fits: the caller passes the
    seed's value, so a singular wrist keeps its angle)."""
    wp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2]
    wq = w[0] * q[0] + w[1] * q[1] + w[2] * q[2]
    px, py, pz = p[0] - w[0] * wp, p[1] - w[1] * wp, p[2] - w[2] * wp
    qx, qy, qz = q[0] - w[0] * wq, q[1] - w[1] * wq, q[2] - w[2] * wq
    if px * px + py * py + pz * pz < 1e-18 or qx * qx + qy * qy + qz * qz < 1e-18:
        return default
    cx, cy, cz = py * qz - pz * qy, pz * qx - px * qz, px * qy - py * qx
    return math.atan2(w[0] * cx + w[1] * cy + w[2] * cz, px * qx + py * qy + pz * qz)


def ur_cands(G, ps, Rs, seed, cands, P56, why):
    """Every branch of the UR family's pose IK into cands (flat, 6 a row, up to 8 rows);
    returns their count. P56: the 5-6 axis crossing (S frame); why: yaw options found, yaw
    branches whose wrist cannot reach the orientation, arm branches missed, the last missed
    wrist point (x, z) relative to the first pitch pivot (G: as :func:`solve_ur`)."""
    n = len(seed)
    c0x, c0z, c1x, c1z, c2x, c2z = G[16], G[17], G[18], G[19], G[20], G[21]
    signs, ctr, u5, u6 = G[22:25], G[25:28], G[40:43], G[43:46]
    slack = 1e-9 if G[46] > 0.5 else 1e-4
    Rg = zeros(9)
    _wrist_centre(ps, Rs, G[28:31], G[31:40], ctr, Rg, P56)
    A = u6[1]
    B = u5[2] * u6[0] - u5[0] * u6[2]  # (u5 × u6)_y
    rho = math.sqrt(A * A + B * B)
    base = math.atan2(B, A)
    relx, relz = ctr[0] - c2x, ctr[2] - c2z
    q1s = zeros(2)
    ny = yaws(P56[0], P56[1], ctr[1], seed[0], q1s)
    why[0] = ny
    nc = 0
    sols = zeros(4)
    R5 = zeros2(3, 3)
    R6 = zeros2(3, 3)
    r0 = zeros(3)
    r1 = zeros(3)
    for k in range(ny):
        q1 = q1s[k]
        cq, sq = math.cos(q1), math.sin(q1)
        for j in range(3):  # rows of Rz(-q1) Rg
            r0[j] = cq * Rg[j] + sq * Rg[3 + j]
            r1[j] = cq * Rg[3 + j] - sq * Rg[j]
        z6y = r1[0] * u6[0] + r1[1] * u6[1] + r1[2] * u6[2]
        if abs(z6y) > rho + 1e-12:
            why[1] += 1.0
            continue
        d = math.acos(max(-1.0, min(1.0, z6y / rho)))
        Xx, Xz = cq * P56[0] + sq * P56[1], P56[2]
        for f in range(2):
            q5 = base + d if f == 0 else base - d
            exp3_into(u5, q5, R5)
            q6 = pk1(u6, r1, R5[1], seed[5])
            exp3_into(u6, q6, R6)
            # rows 0 and 2 of R5 R6; Rz(-q1) Rg (R5 R6)ᵀ = Ry(θ), θ = -Ψ
            x0 = 0.0
            x2 = 0.0
            for j in range(3):
                w0 = R5[0][0] * R6[0][j] + R5[0][1] * R6[1][j] + R5[0][2] * R6[2][j]
                w2 = R5[2][0] * R6[0][j] + R5[2][1] * R6[1][j] + R5[2][2] * R6[2][j]
                x0 += r0[j] * w0
                x2 += r0[j] * w2
            Psi = -math.atan2(x2, x0)
            cp, sp = math.cos(Psi), math.sin(Psi)
            Dx = Xx - (cp * relx - sp * relz) - c0x
            Dz = Xz - (sp * relx + cp * relz) - c0z
            nb = two_link(Dx, Dz, c1x - c0x, c1z - c0z, c2x - c1x, c2z - c1z, slack, sols)
            if nb == 0:
                why[2] += 1.0
                why[3], why[4] = Dx, Dz
            for i in range(nb):
                a, b = sols[2 * i], sols[2 * i + 1]
                o = nc * n
                cands[o] = q1
                cands[o + 1] = -signs[0] * a
                cands[o + 2] = -signs[1] * b
                cands[o + 3] = -signs[2] * (Psi - a - b)
                cands[o + 4] = q5
                cands[o + 5] = q6
                nc += 1
    return nc


def _solve_wrist(ur, G, F, rev, Jp, Tp):
    """The 6-DOF pose closed forms: every branch (:func:`ur_cands` or :func:`spherical_cands`),
    then :func:`pick`."""
    n = len(rev)
    p, R = Tp[0:3], Tp[3:12]
    ps = zeros(3)
    Rs = zeros(9)
    to_s(G[0:16], p, R, ps, Rs)
    cands = zeros(8 * n)
    seed = Jp[3 * n:4 * n]
    if ur:
        nc = ur_cands(G, ps, Rs, seed, cands, zeros(3), zeros(5))
    else:
        nc = spherical_cands(G, ps, Rs, seed, cands, zeros(3), zeros(4))
    z3 = zeros(3)
    return pick(cands, nc, 0, p, R, 0.0, z3, z3, z3, F, rev, Jp, Tp[12], Tp[13])


def solve_spherical(G, F, rev, Jp, Tp):
    """Pose IK of yaw + 2 pitch + spherical wrist with perpendicular wrist axes (ZYZ); up to
    8 branches: (q, pe, oe, found).

    G: S 16, C0 (x, z), C1 (x, z), signs 2, centre 3, tip_p 3, tip_R 9, W0 9, Ry(δ) 9, δ,
    exact. Jp: lower, upper, w, seed. Tp: p 3, R 9, tol_p, tol_o.
    """
    return _solve_wrist(False, G, F, rev, Jp, Tp)


def solve_ur(G, F, rev, Jp, Tp):
    """Pose IK of the UR family (yaw + 3 parallel + wrist); up to 8 branches: (q, pe, oe,
    found).

    G: S 16, C0 (x, z), C1 (x, z), C2 (x, z), signs 3, centre 3, tip_p 3, tip_R 9, u5 3, u6 3,
    exact. Jp: lower, upper, w, seed. Tp: p 3, R 9, tol_p, tol_o.
    """
    return _solve_wrist(True, G, F, rev, Jp, Tp)
