"""Closed-form IK of the families recognised by :mod:`.geometry`: every branch, raw joint vectors.

Each solver returns candidate joint vectors (angles not yet wrapped into the limits) plus plain
words for why branches were lost (out of reach, off the arm's plane, ...). The caller wraps them
into the limits, verifies every one with forward kinematics and picks the closest to the seed.
All maths happens in the shoulder frame S (see :mod:`.geometry`), planar parts as complex numbers.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from armctl.kinematics.ik.analytic.geometry import ArmGeometry
from armctl.kinematics.ik.analytic.subproblems import pk1, pk2, two_link, two_link_margin
from armctl.kinematics.spatial import rotation_about

__all__ = ["Candidates", "solve_family"]

class Candidates:
    """Joint vectors found by a closed form, and the reasons branches were dropped."""

    def __init__(self, dof: int):
        self.dof = dof
        self.rows: list[np.ndarray] = []
        self.blocks: list[np.ndarray] = []
        self.why: list[str] = []

    def add(self, q: np.ndarray) -> None:
        self.rows.append(q)

    def add_rows(self, Q: np.ndarray) -> None:
        self.blocks.append(Q)

    def __len__(self) -> int:
        return len(self.rows) + sum(len(b) for b in self.blocks)

    def as_lists(self) -> list[list[float]]:
        """All candidates as plain lists (the fast path picks among a handful in Python)."""
        out = [list(map(float, r)) for r in self.rows]
        for b in self.blocks:
            out.extend(b.tolist())
        return out

    def matrix(self) -> np.ndarray:
        """All candidates as one (k, dof) array."""
        parts = list(self.blocks)
        if self.rows:
            parts.append(np.array(self.rows).reshape(-1, self.dof))
        return parts[0] if len(parts) == 1 else np.vstack(parts)

    def fail(self, reason: str) -> None:
        if reason not in self.why:
            self.why.append(reason)


def _yaw_options(x: float, y: float, lateral: float, seed_yaw: float, out: Candidates
                 ) -> list[float]:
    """Base yaw angles putting a point (x, y in S) on the arm's plane at offset ``lateral``."""
    r = math.hypot(x, y)
    if r < 1e-12:
        return [seed_yaw, seed_yaw + math.pi] if abs(lateral) < 1e-9 else []
    if abs(lateral) > r:
        out.fail(f"the target is {r:.4f} m from the base axis, closer than the arm's sideways "
                 f"offset of {abs(lateral):.4f} m")
        return []
    phi0 = math.atan2(y, x)
    d = math.asin(lateral / r)
    return [phi0 - d, phi0 - (math.pi - d)]


def _to_arm(p: np.ndarray, yaw: float) -> np.ndarray:
    """A point of S expressed in the arm frame Rz(yaw) (the frame that turns with the base)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * p[0] + s * p[1], -s * p[0] + c * p[1], p[2]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class _Planar:
    """The pitch joints as a planar chain in the arm frame (complex x + i z coordinates)."""

    def __init__(self, geo: ArmGeometry):
        self.geo = geo
        C = geo.pivots
        self.C0 = C[0]
        self.l1 = C[1] - C[0]
        self.signs = geo.signs.tolist()
        # near-family geometry: accept points a hair outside the ideal annulus (then polished)
        self.slack = 1e-9 if geo.exact else 1e-4

    def assign(self, q: list, psis: list[float]) -> None:
        """Pitch joint angles from planar angles: q = -sign · ψ (axis = sign · y_S)."""
        for j, s, psi in zip(self.geo.pitch, self.signs, psis):
            q[j] = -s * psi

    def solve(self, target: complex, l2: complex, out: Candidates, what: str
              ) -> list[tuple[float, float]]:
        D = target - self.C0
        sols = two_link(D, self.l1, l2, self.slack)
        if not sols:
            m = two_link_margin(D, self.l1, l2)
            inner = abs(D) < abs(abs(self.l1) - abs(l2))
            out.fail(f"the {what} is {m:.4f} m " + ("too close to the shoulder (inside the "
                     "arm's dead zone)" if inner else "beyond the arm's reach"))
        return sols


# ---------------------------------------------------------------------------- yaw + planar
def _roll_setup(geo: ArmGeometry, q5: float, tool_axis: np.ndarray | None):
    """TCP point and approach vector with the roll joint at q5 and the pitch joints at 0."""
    if geo.wrist:
        u, c = geo.wrist_axes[0], geo.wrist_points[0]
        Rr = rotation_about(u, q5)
        t = c + Rr @ (geo.tip_p - c)
        v = Rr @ geo.tip_R @ tool_axis if tool_axis is not None else None
    else:
        t = geo.tip_p
        v = geo.tip_R @ tool_axis if tool_axis is not None else None
    return t, v


def _yaw_planar_pitch(pitch, up_sign, X, t, v):
    """Tool planar angles Ψ that give approach ``pitch`` (see tasks.pitch_of), arm frame.

    The approach is a = (ρ cos α, v_y, ρ sin α) with α = Ψ + arg(v): its vertical component
    fixes sin α, its facing (away from / towards the base) picks among the two α.
    """
    vc = complex(v[0], v[2])
    rho, beta = abs(vc), cmath.phase(vc)
    if rho < 1e-9:
        return []
    s = -up_sign * math.sin(pitch) / rho
    if abs(s) > 1.0 + 1e-12:
        return []
    a1 = math.asin(max(-1.0, min(1.0, s)))
    cphi = math.cos(pitch)
    out = []
    for alpha in (a1, math.pi - a1):
        facing = X[0] * rho * math.cos(alpha) + t[1] * v[1]  # a_h · (TCP's horizontal offset)
        if abs(cphi) < 1e-12 or facing * cphi > 0:
            out.append(alpha - beta)
    return out


def _solve_yaw_planar(geo, task, seed, out: Candidates) -> None:
    p, R = task.local_p, task.local_R
    pl = _Planar(geo)
    k = len(geo.pitch)
    roll_j = geo.wrist[0] if geo.wrist else None
    yaw_seed = seed[0] if geo.has_yaw else 0.0

    seed_l = seed.tolist()

    def emit(q1, q5, psis):
        q = seed_l.copy()  # plain lists: cheaper than numpy for a handful of floats
        if geo.has_yaw:
            q[0] = q1
        if roll_j is not None:
            q[roll_j] = q5
        pl.assign(q, psis)
        out.add(q)

    def planar_for_psi(X, t, Psi, q1, q5):
        w0 = complex(t[0], t[2]) - geo.pivots[-1]
        W = complex(X[0], X[2]) - cmath.exp(1j * Psi) * w0
        for a, b in pl.solve(W, geo.pivots[2] - geo.pivots[1], out, "wrist"):
            emit(q1, q5, [a, b, Psi - a - b])

    def yaws(t):
        if not geo.has_yaw:
            if abs(p[1] - t[1]) > 1e-9:
                out.fail(f"the target is {abs(p[1] - t[1]):.4f} m off the plane of this planar arm")
                return []
            return [0.0]
        return _yaw_options(p[0], p[1], t[1], yaw_seed, out)

    if task.kind == "pose" and k == 3:
        beta5 = 0.0
        if roll_j is not None:
            u = geo.wrist_axes[0]
            beta5 = math.atan2(-u[2], u[0])
        M0 = R @ geo.tip_R.T @ _ry(beta5)
        cp = math.hypot(M0[1, 0], M0[0, 0])
        q1s = []
        if cp > 1e-9 or not geo.has_yaw:
            y0 = math.atan2(M0[1, 0], M0[0, 0]) if geo.has_yaw else 0.0
            q1s = [y0, y0 + math.pi] if geo.has_yaw else [0.0]
        if geo.has_yaw and cp < 1e-3:
            # tool (nearly) along the yaw axis: yaw and roll are (nearly) coupled and the
            # orientation pins the yaw badly; the position pins it well: offer those too
            q1s += yaws(_roll_setup(geo, seed[roll_j] if roll_j is not None else 0.0, None)[0])
        for q1 in q1s:
            Mq = _rz(-q1) @ M0
            q5 = math.atan2(-Mq[1, 2], Mq[1, 1])
            pitch = math.atan2(-Mq[2, 0], Mq[0, 0])
            if roll_j is None:
                q5 = 0.0
            t, _ = _roll_setup(geo, q5, None)
            X = _to_arm(p, q1)
            planar_for_psi(X, t, -(pitch - beta5), q1, q5)
        return

    rolls = [0.0]
    if roll_j is not None:
        # the roll joint is free unless given: the seed's roll first (least motion), then
        # the caller's fallback grid (tasks.Task.roll_grid) when that one found nothing
        rolls = ([task.roll] if task.roll is not None
                 else [float(seed[roll_j]), *task.roll_grid])
    for q5 in rolls:
        _yaw_planar_free(geo, task, seed, q5, out, yaws, emit, planar_for_psi, pl, p, k)


def _yaw_planar_free(geo, task, seed, q5, out, yaws, emit, planar_for_psi, pl, p, k) -> None:
    """Position / position+pitch (and 3-DOF) tasks of the yaw-planar family at roll q5."""
    t, v = _roll_setup(geo, q5, task.tool_axis)
    if k == 2 or task.kind == "pose":  # a 3-DOF position arm: the position fixes everything
        for q1 in yaws(t):
            X = _to_arm(p, q1)
            l2 = complex(t[0], t[2]) - geo.pivots[1]
            for a, b in pl.solve(complex(X[0], X[2]), l2, out, "target"):
                emit(q1, q5, [a, b])
        return
    if task.kind == "position+pitch":
        for q1 in yaws(t):
            X = _to_arm(p, q1)
            psis = _yaw_planar_pitch(task.pitch, task.local_up_sign, X, t, v)
            if not psis:
                out.fail("that approach pitch cannot be expressed with this tool")
            for Psi in psis:
                planar_for_psi(X, t, Psi, q1, q5)
        return
    # position only: the tool's planar angle Ψ is free; search it for the least motion
    q1s = yaws(t)
    if not q1s:
        return
    Xs = [_to_arm(p, q1) for q1 in q1s]
    best = _search_psi(geo, task, seed, q1s, Xs, t, out)
    if best is not None:
        i, Psi = best
        planar_for_psi(Xs[i], t, Psi, q1s[i], q5)


def _search_psi(geo, task, seed, q1s, Xs, t, out: Candidates) -> tuple[int, float] | None:
    """(yaw branch, tool planar angle Ψ) whose solution moves least from the seed.

    A 73-point grid (5°) over every Ψ for all yaw and elbow branches at once, refined by a
    parabola through the best point and its neighbours; the distance is weighted like the final
    choice. A 721-point grid looks for narrow windows when the coarse one finds none.
    """
    C = geo.pivots
    signs = geo.signs
    l1, l2 = C[1] - C[0], C[2] - C[1]
    L1, L2 = abs(l1), abs(l2)
    off = cmath.phase(l2) - cmath.phase(l1)
    w0 = complex(t[0], t[2]) - C[-1]
    j = geo.pitch
    lo, hi, w = task.lower[j][:, None], task.upper[j][:, None], task.weights
    sq = seed[j][:, None]
    Psi_seed = float((-signs * seed[j]).sum())
    Xc = np.array([complex(X[0], X[2]) for X in Xs])[:, None]  # (branches, 1)
    yaw_cost = np.zeros((len(q1s), 1))
    if geo.has_yaw:  # the yaw's own motion and limits count too (inf: that branch is out)
        for i, q1 in enumerate(q1s):
            d = math.remainder(q1 - seed[0], 2 * math.pi)
            v = seed[0] + d
            if v > task.upper[0] + 1e-9:
                v -= 2 * math.pi
            elif v < task.lower[0] - 1e-9:
                v += 2 * math.pi
            inside = task.lower[0] - 1e-9 <= v <= task.upper[0] + 1e-9
            yaw_cost[i, 0] = w[0] * (v - seed[0]) ** 2 if inside else np.inf
    wj = w[j][:, None]

    def evaluate(Psi: np.ndarray):
        D = (Xc - C[0]) - np.exp(1j * Psi)[None, :] * w0  # (branches, grid)
        c = (D.real ** 2 + D.imag ** 2 - (L1 * L1 + L2 * L2)) / (2 * L1 * L2)
        ok = np.abs(c) <= 1.0
        g = np.arccos(np.clip(c, -1.0, 1.0))
        b = np.stack([g, -g]) - off  # (2 elbows, branches, grid)
        a = np.angle(D)[None] - np.angle(l1 + np.exp(1j * b) * l2)
        psis = np.stack([a, b, Psi - a - b])  # (3 joints, 2, branches, grid)
        qs = -signs[:, None, None, None] * psis
        d = np.remainder(qs - sq[:, :, None, None] + math.pi, 2 * math.pi) - math.pi
        qq = sq[:, :, None, None] + d
        inside = ok[None] & np.all((qq >= lo[:, :, None, None] - 1e-9)
                                   & (qq <= hi[:, :, None, None] + 1e-9), axis=0)
        cost = (wj[:, :, None, None] * d * d).sum(0) + yaw_cost[None]
        cost = np.where(inside, cost, np.inf)
        k = int(np.argmin(cost))
        e, br, gi = np.unravel_index(k, cost.shape)
        return cost[e, br], int(br), int(gi), bool(ok.any())

    grid = Psi_seed + np.linspace(-math.pi, math.pi, 73)  # 5° steps, every branch at once
    cost, br, gi, any_ok = evaluate(grid)
    if not np.isfinite(cost[gi]) and any_ok:
        # reachable, but not inside the limits on this grid: look for a narrow window
        grid = Psi_seed + np.linspace(-math.pi, math.pi, 721)
        cost, br, gi, any_ok = evaluate(grid)
    if not np.isfinite(cost[gi]):
        out.fail("the target is beyond the arm's reach at every tool angle" if not any_ok else
                 "the target is reachable only with joints outside their limits")
        return None
    psi = float(grid[gi])
    # parabola through the best grid point and its neighbours: sub-grid least motion
    if 0 < gi < len(grid) - 1 and np.isfinite(cost[gi - 1:gi + 2]).all():
        y0, y1, y2 = cost[gi - 1], cost[gi], cost[gi + 1]
        den = y0 - 2 * y1 + y2
        if den > 0:
            psi += 0.5 * (y0 - y2) / den * float(grid[1] - grid[0])
    return br, psi


# ---------------------------------------------------------------------------- spherical wrist
def _solve_spherical(geo, task, seed, out: Candidates) -> None:
    p, R = task.local_p, task.local_R
    c = geo.centre
    Rg = R @ geo.tip_R.T
    Wc = p - Rg @ (geo.tip_p - c)
    l1 = geo.pivots[1] - geo.pivots[0]
    l2 = complex(c[0], c[2]) - geo.pivots[1]
    # (yaw, ψ2, ψ3) of every arm branch that reaches the wrist centre
    arm: list[tuple[float, float, float]] = []
    for q1 in _yaw_options(float(Wc[0]), float(Wc[1]), float(c[1]), float(seed[0]), out):
        cq, sq = math.cos(q1), math.sin(q1)
        D = complex(cq * Wc[0] + sq * Wc[1], Wc[2]) - geo.pivots[0]
        sols = two_link(D, l1, l2, 1e-9 if geo.exact else 1e-4)
        if not sols:
            out.fail(f"the wrist centre is {two_link_margin(D, l1, l2):.4f} m beyond the arm's "
                     "reach")
        arm.extend((q1, a, b) for a, b in sols)
    if not arm:
        return
    A = np.array(arm)
    yaws, a, b = A[:, 0], A[:, 1], A[:, 2]
    if geo.zyz is None:
        _spherical_general(geo, Rg, A, seed, out)
        return
    W0, Ryd, delta = geo.zyz
    # K = Ry(ψ2 + ψ3) Rz(-q1): undoes the arm's rotation (all branches at once)
    c1, s1 = np.cos(yaws), np.sin(yaws)
    cp, sp = np.cos(a + b), np.sin(a + b)
    K = np.zeros((len(A), 3, 3))
    K[:, 0, 0], K[:, 0, 1], K[:, 0, 2] = cp * c1, cp * s1, sp
    K[:, 1, 0], K[:, 1, 1] = -s1, c1
    K[:, 2, 0], K[:, 2, 1], K[:, 2, 2] = -sp * c1, -sp * s1, cp
    M = W0.T @ K @ (Rg @ W0 @ Ryd)  # = Rz(q4) Ry(q5 + δ) Rz(q6) per branch
    sb = np.hypot(M[:, 0, 2], M[:, 1, 2])
    beta = np.arctan2(sb, M[:, 2, 2])
    alpha = np.arctan2(M[:, 1, 2], M[:, 0, 2])
    gamma = np.arctan2(M[:, 2, 1], -M[:, 2, 0])
    sing = sb < 1e-9
    if sing.any():  # q5 at its singularity: only q4 + q6 (or q4 - q6) is fixed; keep q4
        a4 = float(seed[3])
        up = M[:, 2, 2] > 0
        alpha = np.where(sing, a4, alpha)
        gamma = np.where(sing & up, np.arctan2(M[:, 1, 0], M[:, 0, 0]) - a4, gamma)
        gamma = np.where(sing & ~up, a4 - np.arctan2(-M[:, 0, 1], -M[:, 0, 0]), gamma)
    s2, s3 = geo.signs
    Q = np.empty((2 * len(A), 6))
    for k, (al, be, ga) in enumerate(((alpha, beta, gamma),
                                      (alpha + math.pi, -beta, gamma + math.pi))):
        rows = slice(k * len(A), (k + 1) * len(A))
        Q[rows, 0] = yaws
        Q[rows, 1] = -s2 * a
        Q[rows, 2] = -s3 * b
        Q[rows, 3] = al
        Q[rows, 4] = be - delta
        Q[rows, 5] = ga
    out.add_rows(Q)


def _spherical_general(geo, Rg, A, seed, out: Candidates) -> None:
    """Wrist axes not mutually perpendicular: Paden–Kahan subproblems 2 and 1 per branch."""
    u4, u5, u6 = (tuple(map(float, u)) for u in geo.wrist_axes)
    x6 = tuple(map(float, _perp(geo.wrist_axes[2])))
    j4, j5, j6 = geo.wrist
    s2, s3 = geo.signs
    for q1, a, b in A:
        Rw = _ry(a + b) @ _rz(-q1) @ Rg  # Ry(σ)ᵀ with σ = -(ψ2 + ψ3)
        sols = pk2(u4, u5, u6, tuple((Rw @ geo.wrist_axes[2]).tolist()), (seed[j4], seed[j5]))
        if not sols:
            out.fail("the wrist cannot reach that orientation")
        for t4, t5 in sols:
            M = (rotation_about(u4, t4) @ rotation_about(u5, t5)).T @ Rw
            t6 = pk1(u6, x6, (M @ x6).tolist(), seed[j6])
            out.add(np.array([q1, -s2 * a, -s3 * b, t4, t5, t6]))


def _zyz(M: list, alpha_seed: float) -> list[tuple[float, float, float]]:
    """Both (α, β, γ) with Rz(α) Ry(β) Rz(γ) = M; one (α = seed) at the singularity sin β = 0."""
    s = math.hypot(M[0][2], M[1][2])
    if s < 1e-9:
        a = alpha_seed
        if M[2][2] > 0:
            return [(a, 0.0, math.atan2(M[1][0], M[0][0]) - a)]
        return [(a, math.pi, a - math.atan2(-M[0][1], -M[0][0]))]
    b = math.atan2(s, M[2][2])
    a = math.atan2(M[1][2], M[0][2])
    g = math.atan2(M[2][1], -M[2][0])
    return [(a, b, g), (a + math.pi, -b, g + math.pi)]


def _perp(u: np.ndarray) -> np.ndarray:
    h = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = h - u * float(h @ u)
    return x / np.linalg.norm(x)


# ---------------------------------------------------------------------------- UR family
def _dot3(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _solve_ur(geo, task, seed, out: Candidates) -> None:
    p, R = task.local_p, task.local_R
    pl = _Planar(geo)
    c = geo.centre
    Rg = R @ geo.tip_R.T
    P56 = (p - Rg @ (geo.tip_p - c)).tolist()
    g0, g1, _ = Rg.tolist()
    u5, u6 = (tuple(map(float, u)) for u in geo.wrist_axes)
    j5, j6 = geo.wrist
    A = u6[1]
    B = u5[2] * u6[0] - u5[0] * u6[2]  # (u5 × u6)_y
    rho = math.hypot(A, B)
    base = math.atan2(B, A)
    l2 = geo.pivots[2] - geo.pivots[1]
    rel = complex(c[0], c[2]) - geo.pivots[2]
    seed_l = seed.tolist()
    for q1 in _yaw_options(P56[0], P56[1], float(c[1]), seed_l[0], out):
        cq, sq = math.cos(q1), math.sin(q1)
        # rows of Rarm = Rz(-q1) Rg
        r0 = (cq * g0[0] + sq * g1[0], cq * g0[1] + sq * g1[1], cq * g0[2] + sq * g1[2])
        r1 = (cq * g1[0] - sq * g0[0], cq * g1[1] - sq * g0[1], cq * g1[2] - sq * g0[2])
        z6y = _dot3(r1, u6)
        if abs(z6y) > rho + 1e-12:
            out.fail("the wrist cannot reach that orientation")
            continue
        d = math.acos(max(-1.0, min(1.0, z6y / rho)))
        Xc = complex(cq * P56[0] + sq * P56[1], P56[2])
        for q5 in (base + d, base - d):
            R5 = rotation_about(u5, q5).tolist()
            q6 = pk1(u6, r1, R5[1], seed_l[j6])
            R6 = rotation_about(u6, q6).tolist()
            cols6 = tuple(zip(*R6))
            # M = Rarm (R5 R6)ᵀ = Ry(θ): θ from M[0, 2] and M[0, 0]
            w0 = tuple(_dot3(R5[0], col) for col in cols6)  # row 0 of R5 R6
            w2 = tuple(_dot3(R5[2], col) for col in cols6)  # row 2 of R5 R6
            Psi = -math.atan2(_dot3(r0, w2), _dot3(r0, w0))
            C4 = Xc - cmath.exp(1j * Psi) * rel
            for a, b in pl.solve(C4, l2, out, "wrist"):
                q = seed_l.copy()
                q[0], q[j5], q[j6] = q1, q5, q6
                pl.assign(q, [a, b, Psi - a - b])
                out.add(q)


_SOLVERS = {
    "planar": _solve_yaw_planar,
    "yaw_planar": _solve_yaw_planar,
    "spherical": _solve_spherical,
    "ur": _solve_ur,
}


def solve_family(geo: ArmGeometry, task, seed: np.ndarray) -> Candidates:
    """Every closed-form branch for ``task`` (a resolved :class:`~..tasks.Task`)."""
    out = Candidates(len(seed))
    _SOLVERS[geo.family](geo, task, np.asarray(seed, float), out)
    return out
