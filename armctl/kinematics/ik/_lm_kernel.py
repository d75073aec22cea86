"""The numba kernel behind :mod:`armctl.kinematics.ik.fast`: :mod:`._lm_core` compiled
(imported only when numba is there). ``_residual`` also serves the compiled closed forms."""

from __future__ import annotations

from numba import njit

from armctl.kinematics._chain_kernel import fk_jac_into
from armctl.kinematics._jit import compiled_copies
from armctl.kinematics.ik import _lm_core
from armctl.kinematics.spatial import log3_into

_residual, _step, lm_multi = compiled_copies(
    _lm_core, ["residual", "_step", "lm_multi"],
    {"fk_jac_into": fk_jac_into, "log3_into": njit(cache=True)(log3_into)})
