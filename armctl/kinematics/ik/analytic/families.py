"""Closed-form IK of the families recognised by :mod:`.geometry`: every branch, raw joint vectors.

Each solver returns candidate joint vectors (angles not yet wrapped into the limits) plus plain
words for why branches were lost (out of reach, off the arm's plane, ...). The caller wraps them
into the limits, verifies every one with forward kinematics and picks the closest to the seed.
All maths happens in the shoulder frame S (see :mod:`.geometry`), planar parts as complex numbers.
"""

from __future__ import annotations

import math

import numpy as np

from armctl.kinematics.ik import _cf_core
from armctl.kinematics.ik.analytic.geometry import ArmGeometry
from armctl.kinematics.ik.analytic.packing import packed
from armctl.kinematics.ik.analytic.subproblems import pk1, pk2, two_link, two_link_margin
from armctl.kinematics.ik.model import KinModel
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

    def nearest_inside(self, seed: list[float], model: KinModel, w: list[float]
                       ) -> list[list[float]]:
        """The candidates wrapped into the limits (2πk nearest the seed), sorted by weighted
        distance, the rows outside dropped: the closed forms' own choice
        (:func:`.._cf_core.fit_sort`; Python's sort is stable too, and takes a roll grid's
        hundreds of rows in n log n)."""
        rows = self.as_lists()
        n, k = len(seed), len(rows)
        flat = [v for row in rows for v in row]
        costs = [0.0] * k
        inside = _cf_core.fit(flat, k, model.rev_l, model.lower_l, model.upper_l, w, seed, costs)
        order = sorted(range(k), key=costs.__getitem__)[:inside]
        return [flat[n * c:n * c + n] for c in order]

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
    q1s = [0.0, 0.0]
    k = _cf_core.yaws(x, y, lateral, seed_yaw, q1s)
    r = math.hypot(x, y)
    if not k and r >= 1e-12:
        out.fail(f"the target is {r:.4f} m from the base axis, closer than the arm's sideways "
                 f"offset of {abs(lateral):.4f} m")
    return q1s[:k]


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
            out.fail(_reach_words(what, D, self.l1, l2))
        return sols


# ---------------------------------------------------------------------------- yaw + planar
def _roll_setup(geo: ArmGeometry, q5: float, tool_axis: np.ndarray | None):
    """TCP point and approach vector (None without a tool axis) with the roll joint at q5 and
    the pitch joints at 0 (:func:`.._cf_core.roll_setup`)."""
    has_roll = bool(geo.wrist)
    u = geo.wrist_axes[0].tolist() if has_roll else [0.0] * 3
    c = geo.wrist_points[0].tolist() if has_roll else [0.0] * 3
    tool = [0.0] * 3 if tool_axis is None else np.asarray(tool_axis, float).tolist()
    t, v = [0.0] * 3, [0.0] * 3
    _cf_core.roll_setup(has_roll, u, c, geo.tip_p.tolist(), geo.tip_R.ravel().tolist(), tool,
                        float(q5), t, v)
    return t, (None if tool_axis is None else v)


def _yaw_planar_pitch(pitch, up_sign, X, t, v):
    """Tool planar angles Ψ that give approach ``pitch`` (see tasks.pitch_of), arm frame
    (:func:`.._cf_core.pitch_psis`)."""
    psis = [0.0, 0.0]
    return psis[:_cf_core.pitch_psis(float(pitch), up_sign, float(X[0]), float(t[1]), v, psis)]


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
        C = geo.pivots[-1]
        W = complex(*_cf_core.wrist_point(X[0], X[2], t[0], t[2], Psi, C.real, C.imag))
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
        M0 = [0.0] * 9  # row-major
        _cf_core.pose_frame(R.ravel().tolist(), geo.tip_R.ravel().tolist(), beta5, M0)
        cp = math.hypot(M0[3], M0[0])
        q1s = []
        if cp > 1e-9 or not geo.has_yaw:
            y0 = math.atan2(M0[3], M0[0]) if geo.has_yaw else 0.0
            q1s = [y0, y0 + math.pi] if geo.has_yaw else [0.0]
        if geo.has_yaw and cp < 1e-3:
            # tool (nearly) along the yaw axis: yaw and roll are (nearly) coupled and the
            # orientation pins the yaw badly; the position pins it well: offer those too
            q1s += yaws(_roll_setup(geo, seed[roll_j] if roll_j is not None else 0.0, None)[0])
        for q1 in q1s:
            q5, pitch = _cf_core.pose_roll_pitch(M0, q1)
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

    The core's search (:func:`.._cf_core.least_motion_psi`): a 73-point grid (5°) over every
    Ψ for all yaw and elbow branches at once, refined by a parabola; the distance is weighted
    like the final choice. A 721-point grid looks for narrow windows when the coarse one finds
    none.
    """
    C = geo.pivots
    j = geo.pitch
    w = task.weights
    # the yaw's own motion and limits count too (inf: that branch is out)
    yaw_costs = [_cf_core.yaw_cost(q1, float(seed[0]), float(task.lower[0]),
                                   float(task.upper[0]), float(w[0])) if geo.has_yaw else 0.0
                 for q1 in q1s]
    args = ([float(X[0]) for X in Xs], len(q1s), float(Xs[0][2]), float(t[0]), float(t[2]),
            [c.real for c in C], [c.imag for c in C], geo.signs.tolist(), seed[j].tolist(),
            task.lower[j].tolist(), task.upper[j].tolist(), w[j].tolist(), yaw_costs)
    res = [0.0] * 3
    _cf_core.least_motion_psi(*args, res)
    if res[0] < 0.0:
        out.fail("the target is beyond the arm's reach at every tool angle" if not res[2] else
                 "the target is reachable only with joints outside their limits")
        return None
    return int(res[0]), res[1]


# ---------------------------------------------------------------------------- spherical wrist
def _local_lists(task) -> tuple[list[float], list[float]]:
    """The task's S-frame position (3) and rotation (9, row-major) as lists, for the core."""
    return task.local_p.tolist(), task.local_R.ravel().tolist()


def _reach_words(what: str, D: complex, l1: complex, l2: complex) -> str:
    """Why the two links cannot reach the point D (relative to the first pivot)."""
    inner = abs(D) < abs(abs(l1) - abs(l2))
    return (f"the {what} is {two_link_margin(D, l1, l2):.4f} m " + (
        "too close to the shoulder (inside the arm's dead zone)" if inner
        else "beyond the arm's reach"))


def _yaw_words(x: float, y: float, lateral: float, out: Candidates) -> None:
    """The words for no yaw option (see :func:`_yaw_options`)."""
    _yaw_options(x, y, lateral, 0.0, out)


def _solve_spherical(geo, task, seed, out: Candidates) -> None:
    ps, Rs = _local_lists(task)
    G = packed(geo)[1]
    seed_l = seed.tolist()
    Wc, why = [0.0] * 3, [0.0] * 4
    c = geo.centre
    l1 = geo.pivots[1] - geo.pivots[0]
    l2 = complex(c[0], c[2]) - geo.pivots[1]
    if geo.zyz is not None:  # the core's closed form, every branch
        n = len(seed_l)
        cands = [0.0] * (8 * n)
        nc = _cf_core.spherical_cands(G, ps, Rs, seed_l, cands, Wc, why)
        if nc:
            out.add_rows(np.array(cands[:nc * n]).reshape(nc, n))
    else:  # the arm from the core, the wrist by Paden–Kahan below
        Rg = [0.0] * 9
        arm = [0.0] * 12
        na = _cf_core.spherical_arm(G, ps, Rs, seed_l[0], Rg, Wc, arm, why)
        _spherical_general(geo, np.array(Rg).reshape(3, 3), np.array(arm[:3 * na]).reshape(na, 3),
                           seed, out)
    if not why[0]:
        _yaw_words(Wc[0], Wc[1], float(c[1]), out)
    if why[1]:
        out.fail(_reach_words("wrist centre", complex(why[2], why[3]), l1, l2))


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


def _perp(u: np.ndarray) -> np.ndarray:
    h = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = h - u * float(h @ u)
    return x / np.linalg.norm(x)


# ---------------------------------------------------------------------------- UR family
def _solve_ur(geo, task, seed, out: Candidates) -> None:
    ps, Rs = _local_lists(task)
    n = len(seed)
    cands = [0.0] * (8 * n)
    P56, why = [0.0] * 3, [0.0] * 5
    nc = _cf_core.ur_cands(packed(geo)[1], ps, Rs, seed.tolist(), cands, P56, why)
    if nc:
        out.add_rows(np.array(cands[:nc * n]).reshape(nc, n))
    if not why[0]:
        _yaw_words(P56[0], P56[1], float(geo.centre[1]), out)
    if why[1]:
        out.fail("the wrist cannot reach that orientation")
    if why[2]:
        C = geo.pivots
        out.fail(_reach_words("wrist", complex(why[3], why[4]), C[1] - C[0], C[2] - C[1]))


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
