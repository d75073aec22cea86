"""Optional compiled kernels (numba): LM (as ``numeric.attempt_lm``) and the hot closed forms.

Pure numpy spends most of an LM iteration in Python-level overhead of tiny array operations
(about 50 µs per iteration for a 7-joint arm on a 2-core VM), so a 7-DOF pose solve from a cold
start costs ~0.5–1 ms. This module compiles the whole attempt loop — forward kinematics, the
geometric Jacobian, the task residual, the damped normal equations (a small Cholesky solve) and
the adaptive damping — into one function, and runs all restarts in one call.

``closed_form_yaw_planar`` / ``closed_form_spherical`` / ``closed_form_ur`` do the same for the
closed forms' success path (see ``_cf_kernel``); a miss falls back to the numpy code, which
also writes the failure messages.

They run once :mod:`armctl.kinematics.kernels` has loaded them (in the background, never
in a caller's way: see there); until then, without numba (``pip install 'armctl-servos[fast]'``) or
with ``ARMCTL_IK_NUMBA=0``, the numpy path runs, with identical semantics (limits respected
inside the iteration, the same acceptance rules, the same deterministic restart points).
``AVAILABLE`` is read at each solve: True once the kernels are loaded.
"""

from __future__ import annotations

import numpy as np

from armctl.kinematics import kernels

__all__ = ["lm_multi"]  # and AVAILABLE (module __getattr__)

KIND = {"pose": 0, "position": 1, "position+axis": 2, "position+pitch": 3}


def __getattr__(name: str):
    if name == "AVAILABLE":  # read at each solve: the kernels may have become ready since
        return kernels.ready()
    raise AttributeError(name)


def lm_multi(model, task, starts: np.ndarray, prm) -> tuple:
    """Run LM from each row of ``starts`` until one meets the tolerances.

    Returns (q, pe, oe, total iterations, index of the last start used, success). Every array
    goes in C-contiguous float64: the one signature the kernel is compiled for.
    """
    c = np.ascontiguousarray
    I3 = np.eye(3)
    z3 = np.zeros(3)
    return kernels.get("lm_multi")(
        model.F, model.revolute, model.lower, model.upper, c(prm.w, dtype=float),
        KIND[task.kind], c(task.p, dtype=float), c(task.R if task.R is not None else I3,
                                                     dtype=float),
        c(task.tool_axis if task.tool_axis is not None else z3, dtype=float),
        c(task.axis if task.axis is not None else z3, dtype=float), c(task.up, dtype=float),
        c(task.base_point, dtype=float), float(task.pitch or 0.0), float(prm.scale),
        float(prm.tol_p), float(prm.tol_o), int(prm.max_iter), c(starts, dtype=float))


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
