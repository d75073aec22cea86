"""An arm family's geometry packed for the closed forms' core (:mod:`.._cf_core`): one flat
float vector, the layout each core solver's docstring gives. Built once per geometry and kept
on it, as an array (for the compiled kernels) and as a list (for CPython)."""

from __future__ import annotations

import numpy as np

from armctl.kinematics.ik.analytic.geometry import ArmGeometry
from armctl.kinematics.ik.model import KinModel

__all__ = ["packed"]

_I3 = np.eye(3)


def _yaw_planar(geo: ArmGeometry, model: KinModel) -> list:
    roll_j = geo.wrist[0] if geo.wrist else -1
    u5 = geo.wrist_axes[0] if geo.wrist else np.zeros(3)
    c5 = geo.wrist_points[0] if geo.wrist else np.zeros(3)
    return [geo.S.ravel(), [c.real for c in geo.pivots], [c.imag for c in geo.pivots],
            np.asarray(geo.signs, float), [roll_j], u5, c5, geo.tip_p, geo.tip_R.ravel(),
            [1.0 if geo.exact else 0.0], model.approach, model.up, model.points0[0],
            [geo.up_sign(model.up)]]


def _spherical(geo: ArmGeometry, model: KinModel) -> list:
    # general wrist axes (no ZYZ): the arm part alone is used (identity placeholders)
    W0, Ryd, delta = geo.zyz if geo.zyz is not None else (_I3, _I3, 0.0)
    c0, c1 = geo.pivots[0], geo.pivots[1]
    return [geo.S.ravel(), [c0.real, c0.imag, c1.real, c1.imag], np.asarray(geo.signs, float),
            geo.centre, geo.tip_p, geo.tip_R.ravel(), W0.ravel(), Ryd.ravel(),
            [delta, 1.0 if geo.exact else 0.0]]


def _ur(geo: ArmGeometry, model: KinModel) -> list:
    C = geo.pivots
    return [geo.S.ravel(), [C[0].real, C[0].imag, C[1].real, C[1].imag, C[2].real, C[2].imag],
            np.asarray(geo.signs, float), geo.centre, geo.tip_p, geo.tip_R.ravel(),
            geo.wrist_axes[0], geo.wrist_axes[1], [1.0 if geo.exact else 0.0]]


_BUILD = {"yaw_planar": _yaw_planar, "spherical": _spherical, "ur": _ur}


def packed(geo: ArmGeometry, model: KinModel | None = None) -> tuple[np.ndarray, list[float]]:
    """(array, list) of ``geo``'s packed geometry; the yaw-planar family needs ``model`` (its
    approach axis, up and base point) the first time."""
    G = getattr(geo, "_cf_packed", None)
    if G is None:
        a = np.concatenate(_BUILD[geo.family](geo, model)).astype(float)  # type: ignore[arg-type]
        G = (a, a.tolist())
        geo._cf_packed = G  # type: ignore[attr-defined]
    return G
