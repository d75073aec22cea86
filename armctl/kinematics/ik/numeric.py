"""Iterative IK: Levenberg–Marquardt (default), SVD pseudo-inverse, Jacobian transpose, CCD.

Every method keeps q inside the joint limits *during* the iteration, not only at the end: a joint
that sits on a limit and whose step points outward is frozen for that step (its column leaves
the least-squares problem) and the step is solved again for the others; whatever remains is
projected onto the box. One call of an ``attempt_*`` function is a single start; restarts are
driven by :mod:`armctl.kinematics.ik.solve`.

Per-joint weights ``w`` (>0) price joint motion: the step minimises ``|e - J dq|² + λ Σ w_i dq_i²``
(LM), is the weighted minimum-norm step (pseudo-inverse), the weighted gradient (transpose), or
a relaxed joint update (CCD: joint i takes ``min(w) / w_i`` of its best move per sweep), so heavy
joints move less. The orientation rows are scaled by ``scale`` (metres per radian) before they
meet the position rows.

Column scales ``col`` (>0, one per joint) scale the Jacobian's columns, J·diag(col): the step is
solved in the scaled variables x = dq / col, so a joint with a larger scale counts as more
authoritative and takes more of the motion (in the Jacobian methods the price of moving joint i
becomes w_i / col_i²). The default (:func:`unit_scales`) makes metres and radians comparable.

The step size β (``beta``) scales each Jacobian method's full step, Δq = β·Δq_full; ``None`` is
the adaptive rule of each method (LM: damping adapted, a step accepted only when the error drops;
pseudo-inverse: step capped and halved until the error drops; transpose: the error-optimal
length). A fixed β < 1 converges more slowly but smoothly. ``max_step`` bounds each joint's
change per CCD update (rad, or m for prismatic joints).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armctl.kinematics.ik import fast
from armctl.kinematics.ik.model import KinModel
from armctl.kinematics.ik.tasks import Task, errors, needed, residual
from armctl.kinematics.spatial import rotation_about

__all__ = ["METHODS", "Attempt", "Params", "run_attempt", "unit_scales"]


@dataclass
class Params:
    """Settings of one numeric attempt (SI: m, rad; see the module doc)."""

    tol_p: float
    tol_o: float
    scale: float
    w: np.ndarray
    max_iter: int
    beta: float | None = None  # fixed step size in (0, 1]; None: each method's adaptive rule
    col: np.ndarray | None = None  # Jacobian column scales (None: all 1)
    max_step: float | None = None  # CCD: largest change of one joint per update


def unit_scales(model: KinModel, length: float) -> np.ndarray:
    """Column scales that make the chain's units comparable: 1 for a revolute joint (a radian
    moves the tool by about one lever arm), ``length`` (m, the arm's size) for a prismatic one,
    so one lever arm of stroke weighs like one radian. All ones on an all-revolute chain."""
    return np.where(model.prismatic, float(length), 1.0)


@dataclass
class Attempt:
    q: np.ndarray
    pe: float
    oe: float
    iterations: int

    def ok(self, prm: Params) -> bool:
        return self.pe <= prm.tol_p and self.oe <= prm.tol_o


def _blocked(model: KinModel, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Joints on (or within 1e-12 of) a limit whose step points further out."""
    return ((q >= model.upper - 1e-12) & (dq > 0)) | ((q <= model.lower + 1e-12) & (dq < 0))


def attempt_lm(model: KinModel, task: Task, q: np.ndarray, prm: Params) -> Attempt:
    """Levenberg–Marquardt with adaptive damping (step accepted only when the error drops):
    one start of the LM source shared by CPython and the compiled kernel (:mod:`._lm_core`,
    the same answer in both engines), with β and the column scales of ``prm``."""
    qa, pe, oe, its, _, _ = fast.lm_multi(model, task, np.asarray(q, float)[None, :], prm)
    return Attempt(qa, pe, oe, its)


def attempt_pinv(model: KinModel, task: Task, q: np.ndarray, prm: Params) -> Attempt:
    """Gauss–Newton through the SVD pseudo-inverse; singular values below 1e-4·σmax dropped
    (singularity-safe). Adaptive (β None): step length capped and halved until the error drops;
    fixed β: Δq = β·J⁺e (capped at 0.5 rad), taken whether or not the error drops."""
    T, J = model.fk_jacobian_world_vw(q)
    e, Jr = residual(task, T, J, prm.scale)
    E = float(e @ e)
    pe, oe = errors(task, T)
    sw = 1.0 / np.sqrt(prm.w)
    if prm.col is not None:
        sw = sw * prm.col
    it = 0
    while it < prm.max_iter and not (pe <= prm.tol_p and oe <= prm.tol_o):
        it += 1
        free = np.ones(model.dof, bool)
        for _ in range(2):
            Js = Jr * (sw * free)[None, :]
            U, S, Vt = np.linalg.svd(Js, full_matrices=False)
            keep = 1e-4 * S[0] < S
            dq = sw * (Vt[keep].T @ ((U[:, keep].T @ e) / S[keep]))
            blk = _blocked(model, q, dq)
            if not blk.any():
                break
            free &= ~blk
        n = float(np.abs(dq).max())
        if prm.beta is not None:
            dq *= prm.beta
            n *= prm.beta
        if n > 0.5:
            dq *= 0.5 / n
        if prm.beta is not None:  # fixed step: no line search
            q = model.clip(q + dq)
            T, J = model.fk_jacobian_world_vw(q)
            e, Jr = residual(task, T, J, prm.scale)
            E = float(e @ e)
            pe, oe = errors(task, T)
            continue
        for _ in range(6):
            qn = model.clip(q + dq)
            Tn, Jn = model.fk_jacobian_world_vw(qn)
            en, Jrn = residual(task, Tn, Jn, prm.scale)
            En = float(en @ en)
            if En < E:
                break
            dq *= 0.5
        else:
            break  # no descent along the Gauss–Newton direction: stuck
        q, T, e, Jr, E = qn, Tn, en, Jrn, En
        pe, oe = errors(task, T)
    return Attempt(q, pe, oe, it)


def attempt_jt(model: KinModel, task: Task, q: np.ndarray, prm: Params) -> Attempt:
    """Jacobian transpose, Δq = β·α·W⁻¹S²Jᵀe with the error-optimal length
    α = eᵀ(Jg) / |Jg|² for the direction g = W⁻¹S²Jᵀe (Buss); β = 1 when adaptive."""
    T, J = model.fk_jacobian_world_vw(q)
    e, Jr = residual(task, T, J, prm.scale)
    pe, oe = errors(task, T)
    winv = 1.0 / prm.w
    if prm.col is not None:
        winv = winv * prm.col * prm.col
    beta = 1.0 if prm.beta is None else prm.beta
    it = 0
    while it < prm.max_iter and not (pe <= prm.tol_p and oe <= prm.tol_o):
        it += 1
        g = winv * (Jr.T @ e)
        g[_blocked(model, q, g)] = 0.0
        Jg = Jr @ g
        d = float(Jg @ Jg)
        if d < 1e-30:
            break
        q = model.clip(q + (beta * float(e @ Jg) / d) * g)
        T, J = model.fk_jacobian_world_vw(q)
        e, Jr = residual(task, T, J, prm.scale)
        pe, oe = errors(task, T)
    return Attempt(q, pe, oe, it)


def attempt_ccd(model: KinModel, task: Task, q: np.ndarray, prm: Params) -> Attempt:
    """Cyclic coordinate descent: joint by joint, last to first, each set to the angle that best
    aligns the TCP position (and the constrained tool axes) with the target, clamped to its limits.

    For a revolute joint the objective Σ w_k (R(θ)v_k)·t_k is k1 + (k2 - k1) cos θ + k3 sin θ,
    so the best angle is atan2(k3, k2 - k1); inside the limits the best admissible one is that
    angle or the nearer limit (the objective is unimodal on the circle).

    Weights relax the update: joint i moves ``min(w) / w_i`` of the way to its best value inside
    the limits (any fraction of the way still improves a unimodal objective), so the lightest
    joints do the work and a heavy one follows slowly. ``max_step`` caps each update. A joint
    that cannot change the objective (a wrist roll on a position task) stays where it is.
    """
    q = q.copy()
    T = model.fk(q)
    pe, oe = errors(task, T)
    it = 0
    s2 = prm.scale * prm.scale
    relax = float(prm.w.min()) / prm.w
    cap = math.inf if prm.max_step is None else prm.max_step
    while it < prm.max_iter and not (pe <= prm.tol_p and oe <= prm.tol_o):
        it += 1
        frames = model.joint_frames(q)
        for i in range(model.dof - 1, -1, -1):
            a, o = frames[i, :3, 2], frames[i, :3, 3]
            p = T[:3, 3]
            if model.prismatic[i]:
                best = min(max(q[i] + float((task.p - p) @ a), model.lower[i]), model.upper[i])
                qi = q[i] + min(max(relax[i] * (best - q[i]), -cap), cap)
                T = T.copy()
                T[:3, 3] += a * (qi - q[i])
                q[i] = qi
                continue
            vs = [p - o]
            ts = [task.p - o]
            ws = [1.0]
            if task.kind == "pose":
                R_t = needed(task.R, task.kind, "rotation")
                for c in range(3):
                    vs.append(T[:3, c])
                    ts.append(R_t[:, c])
                    ws.append(s2)
            elif task.kind != "position":
                vs.append(T[:3, :3] @ needed(task.tool_axis, task.kind, "tool axis"))
                ts.append(needed(task.axis, task.kind, "axis"))
                ws.append(s2)
            k1 = k2 = k3 = 0.0
            for v, t, wk in zip(vs, ts, ws):
                k1 += wk * float(v @ a) * float(t @ a)
                k2 += wk * float(v @ t)
                k3 += wk * float(a @ np.cross(v, t))
            amp = math.hypot(k2 - k1, k3)
            if amp <= 1e-12 * (abs(k1) + abs(k2) + 1e-12):
                continue  # the joint does not change the objective (its axis holds p and t)
            th = math.atan2(k3, k2 - k1)
            lo, hi = model.lower[i] - q[i], model.upper[i] - q[i]
            if not lo <= th <= hi:
                cands = [x for x in (th - 2 * math.pi, th + 2 * math.pi) if lo <= x <= hi]
                if cands:
                    th = cands[0]
                else:
                    f_lo = (k2 - k1) * math.cos(lo) + k3 * math.sin(lo)
                    f_hi = (k2 - k1) * math.cos(hi) + k3 * math.sin(hi)
                    th = lo if f_lo >= f_hi else hi
            th = _relaxed(th, relax[i], cap, k2 - k1, k3)
            if th != 0.0:
                Rm = rotation_about(a, th)
                Tn = np.eye(4)
                Tn[:3, :3] = Rm @ T[:3, :3]
                Tn[:3, 3] = o + Rm @ (p - o)
                T = Tn
                q[i] += th
        q = model.clip(q)
        T = model.fk(q)
        pe, oe = errors(task, T)
    return Attempt(q, pe, oe, it)


def _relaxed(th: float, r: float, cap: float, kc: float, ks: float) -> float:
    """A fraction ``r`` of the best move ``th``, at most ``cap``; 0 when that partial move
    would lower the objective kc·cos + ks·sin (a move that goes the long way round, past the
    worst angle). Both keep the joint inside its limits (the limits enclose 0 and th)."""
    t = min(max(r * th, -cap), cap)
    if t != th and kc * math.cos(t) + ks * math.sin(t) < kc:
        return 0.0
    return t


METHODS = {
    "lm": attempt_lm,
    "pinv": attempt_pinv,
    "jt": attempt_jt,
    "ccd": attempt_ccd,
}

# per-attempt iteration budget and restarts when the caller does not say
DEFAULT_ITERATIONS = {"lm": 60, "pinv": 60, "jt": 1500, "ccd": 300}
DEFAULT_RESTARTS = {"lm": 60, "pinv": 40, "jt": 6, "ccd": 8}


def run_attempt(method: str, model: KinModel, task: Task, q0: np.ndarray, prm: Params) -> Attempt:
    return METHODS[method](model, task, np.asarray(q0, float).copy(), prm)
