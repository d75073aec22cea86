"""Optional compiled kernels (numba): the LM loop and the closed forms' common path.

Both are written once, as scalar code that CPython runs on lists and numba compiles
(:mod:`armctl.kinematics._scalar`), and each function here runs it compiled when the kernels
are loaded, else in CPython: the same answer to the last bit either way, so a process that
loads the kernels never changes its answers.

* :func:`lm_multi`: the LM loop of :mod:`._lm_core` (forward kinematics, the geometric
  Jacobian, the task residual, the damped normal equations with a small Cholesky solve, the
  adaptive damping, all restarts in one call). Compiled it is some 20-50 times faster (no
  interpreter in the loop).
* ``closed_form_yaw_planar`` / ``closed_form_spherical`` / ``closed_form_ur``: the closed
  forms of :mod:`._cf_core` (every branch of the family, wrapped into the limits nearest the
  seed, verified nearest first). A miss (``found`` False) leaves the target to the numpy code
  of :mod:`.analytic`, which also writes the failure messages.

The kernels run once :mod:`armctl.kinematics.kernels` has loaded them (in the background,
never in a caller's way: see there); until then, without numba (``pip install
'armctl-servos[fast]'``) or with ``ARMCTL_IK_NUMBA=0``, CPython runs both.
``AVAILABLE`` is read at each solve: True once the kernels are loaded.
"""

from __future__ import annotations

import numpy as np

from armctl.kinematics import kernels
from armctl.kinematics.ik import _cf_core, _lm_core
from armctl.kinematics.ik.analytic.packing import packed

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


def _run(name: str, core, G: tuple, model, prm, seed: np.ndarray, Tp: np.ndarray,
         compiled: bool, *extra) -> tuple:
    """The core function ``core`` compiled (kernel ``name``) when the kernels are loaded and
    ``compiled`` is True, else in CPython on lists: the same (q, pe, oe, found) to the last
    bit."""
    kernel = kernels.get(name) if compiled else None
    if kernel is not None:
        Jp = np.concatenate((model.lower, model.upper, np.asarray(prm.w, float),
                             np.asarray(seed, float)))
        return kernel(G[0], model.F.reshape(-1), model.revolute, Jp, Tp, *extra)
    Jp_l = model.lower_l + model.upper_l + np.asarray(prm.w, float).tolist() \
        + np.asarray(seed, float).tolist()
    q, pe, oe, found = core(G[1], model.F_flat, model.rev_l, Jp_l, Tp.tolist(), *extra)
    return np.array(q), pe, oe, found


def _pose_pack(task, prm) -> np.ndarray:
    """Target position, rotation (row-major) and the two tolerances, for the pose kernels."""
    Tp = np.empty(14)
    Tp[0:3] = task.p
    Tp[3:12] = task.R.ravel()
    Tp[12], Tp[13] = prm.tol_p, prm.tol_o
    return Tp


def closed_form_yaw_planar(model, geo, task, seed: np.ndarray, prm,
                           compiled: bool = True) -> tuple:
    """The yaw-planar closed form (:func:`._cf_core.solve_yaw_planar`): (q, pe, oe, found)."""
    G = packed(geo, model)
    Tp = np.empty(16)
    Tp[0:3] = task.p
    Tp[3:12] = (task.R if task.R is not None else np.eye(3)).ravel()
    Tp[12] = task.pitch or 0.0
    Tp[13] = np.nan if task.roll is None else task.roll
    Tp[14], Tp[15] = prm.tol_p, prm.tol_o
    return _run("closed_form_yaw_planar", _cf_core.solve_yaw_planar, G, model, prm, seed, Tp,
                compiled, KIND[task.kind])


def closed_form_spherical(model, geo, task, seed: np.ndarray, prm,
                          compiled: bool = True) -> tuple:
    """The spherical-wrist closed form, perpendicular wrist axes
    (:func:`._cf_core.solve_spherical`): (q, pe, oe, found)."""
    G = packed(geo, model)
    return _run("closed_form_spherical", _cf_core.solve_spherical, G, model, prm, seed,
                _pose_pack(task, prm), compiled)


def closed_form_ur(model, geo, task, seed: np.ndarray, prm,
                   compiled: bool = True) -> tuple:
    """The UR-family closed form (:func:`._cf_core.solve_ur`): (q, pe, oe, found)."""
    G = packed(geo, model)
    return _run("closed_form_ur", _cf_core.solve_ur, G, model, prm, seed, _pose_pack(task, prm),
                compiled)
