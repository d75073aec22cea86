"""Optional compiled kernels (numba): the LM loop and the hot closed forms.

The LM loop (forward kinematics, the geometric Jacobian, the task residual, the damped normal
equations with a small Cholesky solve, the adaptive damping, all restarts in one call) is
written once, in :mod:`._lm_core`, as scalar code that CPython runs on lists and numba
compiles (:mod:`armctl.kinematics._scalar`): :func:`lm_multi` gives the same answer to the
last bit in either engine, so a process that loads the kernels never changes its answers.
Compiled it is some 20-50 times faster (no interpreter in the loop).

``closed_form_yaw_planar`` / ``closed_form_spherical`` / ``closed_form_ur`` compile the closed
forms' success path (see ``_cf_kernel``; the numpy code is their reference, and a test holds
both to the same branch within 1e-9); a miss falls back to the numpy code, which also writes
the failure messages.

They run once :mod:`armctl.kinematics.kernels` has loaded them (in the background, never
in a caller's way: see there); until then, without numba (``pip install 'armctl-servos[fast]'``) or
with ``ARMCTL_IK_NUMBA=0``, CPython runs the LM and numpy the closed forms.
``AVAILABLE`` is read at each solve: True once the kernels are loaded.
"""

from __future__ import annotations

import numpy as np

from armctl.kinematics import kernels
from armctl.kinematics.ik import _lm_core

__all__ = ["lm_multi"]  # and AVAILABLE (module __getattr__)

KIND = {"pose": 0, "position": 1, "position+axis": 2, "position+pitch": 3}
_I3 = np.eye(3)
_Z3 = np.zeros(3)


def __getattr__(name: str):
    if name == "AVAILABLE":  # read at each solve: the kernels may have become ready since
        return kernels.ready()
    raise AttributeError(name)


def lm_multi(model, task, starts: np.ndarray, prm, compiled: bool = True) -> tuple:
    """Run LM (:mod:`._lm_core`) from each row of ``starts`` until one meets the tolerances.

    Compiled when the kernels are loaded and ``compiled`` is True, else in CPython: the very
    same answer either way (see :mod:`armctl.kinematics._scalar`). Returns (q, pe, oe, total
    iterations, index of the last start used, success). The kernel takes every array
    C-contiguous float64 (F and R flat): the one signature it is compiled for.
    """
    kernel = kernels.get("lm_multi") if compiled else None
    R = task.R if task.R is not None else _I3
    tool = task.tool_axis if task.tool_axis is not None else _Z3
    axis = task.axis if task.axis is not None else _Z3
    pitch, kind = float(task.pitch or 0.0), KIND[task.kind]
    col = np.ones(model.dof) if prm.col is None else prm.col  # x·1.0 is x: the plain step
    beta = 1.0 if prm.beta is None else float(prm.beta)
    scale, tol_p, tol_o, iters = float(prm.scale), float(prm.tol_p), float(prm.tol_o), \
        int(prm.max_iter)
    if kernel is not None:
        c = np.ascontiguousarray
        return kernel(model.F.reshape(-1), model.revolute, model.lower, model.upper,
                      c(prm.w, dtype=float), kind, c(task.p, dtype=float),
                      c(R, dtype=float).reshape(9), c(tool, dtype=float),
                      c(axis, dtype=float), c(task.up, dtype=float),
                      c(task.base_point, dtype=float), pitch, scale, tol_p, tol_o, iters,
                      c(starts, dtype=float), c(col, dtype=float), beta)
    f = np.asarray
    q, pe, oe, total, k, ok = _lm_core.lm_multi(
        model.F_flat, model.rev_l, model.lower_l, model.upper_l, f(prm.w, float).tolist(),
        kind, f(task.p, float).tolist(), f(R, float).ravel().tolist(), f(tool, float).tolist(),
        f(axis, float).tolist(), f(task.up, float).tolist(), f(task.base_point, float).tolist(),
        pitch, scale, tol_p, tol_o, iters, f(starts, float).tolist(), f(col, float).tolist(),
        beta)
    return np.array(q), pe, oe, total, k, ok


def _geo_pack(geo, attr: str, build) -> np.ndarray:
    """The family geometry packed into one float vector, built once and kept on ``geo``."""
    G = getattr(geo, attr, None)
    if G is None:
        G = np.concatenate(build()).astype(float)
        setattr(geo, attr, G)
    return G


def _joint_pack(model, prm, seed: np.ndarray) -> np.ndarray:
    """Rows: lower limits, upper limits, joint weights, seed (rad / m)."""
    Jp = np.empty((4, model.dof))
    Jp[0], Jp[1], Jp[2], Jp[3] = model.lower, model.upper, prm.w, seed
    return Jp


def _pose_pack(task, prm) -> np.ndarray:
    """Target position, rotation (row-major) and the two tolerances, for the pose kernels."""
    Tp = np.empty(14)
    Tp[0:3] = task.p
    Tp[3:12] = task.R.ravel()
    Tp[12], Tp[13] = prm.tol_p, prm.tol_o
    return Tp


def closed_form_yaw_planar(model, geo, task, seed: np.ndarray, prm) -> tuple:
    """The compiled yaw-planar closed form (see ``_cf_kernel``): (q, pe, oe, found)."""
    def build():
        roll_j = geo.wrist[0] if geo.wrist else -1
        u5 = geo.wrist_axes[0] if geo.wrist else np.zeros(3)
        c5 = geo.wrist_points[0] if geo.wrist else np.zeros(3)
        return [geo.S.ravel(), [c.real for c in geo.pivots], [c.imag for c in geo.pivots],
                np.asarray(geo.signs, float), [roll_j], u5, c5, geo.tip_p, geo.tip_R.ravel(),
                [1.0 if geo.exact else 0.0], model.approach, model.up, model.points0[0],
                [geo.up_sign(model.up)]]

    G = _geo_pack(geo, "_cf_pack", build)
    Tp = np.empty(16)
    Tp[0:3] = task.p
    Tp[3:12] = (task.R if task.R is not None else np.eye(3)).ravel()
    Tp[12] = task.pitch or 0.0
    Tp[13] = np.nan if task.roll is None else task.roll
    Tp[14], Tp[15] = prm.tol_p, prm.tol_o
    return kernels.get("closed_form_yaw_planar")(G, model.F, model.revolute,
                                                 _joint_pack(model, prm, seed), Tp,
                                                 KIND[task.kind])


def closed_form_spherical(model, geo, task, seed: np.ndarray, prm) -> tuple:
    """The compiled spherical-wrist closed form (perpendicular wrist axes): (q, pe, oe, found)."""
    def build():
        W0, Ryd, delta = geo.zyz
        c0, c1 = geo.pivots[0], geo.pivots[1]
        return [geo.S.ravel(), [c0.real, c0.imag, c1.real, c1.imag],
                np.asarray(geo.signs, float), geo.centre, geo.tip_p, geo.tip_R.ravel(),
                W0.ravel(), Ryd.ravel(), [delta, 1.0 if geo.exact else 0.0]]

    G = _geo_pack(geo, "_sph_pack", build)
    return kernels.get("closed_form_spherical")(G, model.F, model.revolute,
                                                _joint_pack(model, prm, seed),
                                                _pose_pack(task, prm))


def closed_form_ur(model, geo, task, seed: np.ndarray, prm) -> tuple:
    """The compiled UR-family closed form: (q, pe, oe, found)."""
    def build():
        C = geo.pivots
        return [geo.S.ravel(), [C[0].real, C[0].imag, C[1].real, C[1].imag, C[2].real, C[2].imag],
                np.asarray(geo.signs, float), geo.centre, geo.tip_p, geo.tip_R.ravel(),
                geo.wrist_axes[0], geo.wrist_axes[1], [1.0 if geo.exact else 0.0]]

    G = _geo_pack(geo, "_ur_pack", build)
    return kernels.get("closed_form_ur")(G, model.F, model.revolute,
                                         _joint_pack(model, prm, seed), _pose_pack(task, prm))
