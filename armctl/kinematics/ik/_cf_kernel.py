"""The closed forms' numba kernels: :mod:`._cf_core` compiled (imported only when numba is
there; see :mod:`.fast`). The chain's fk, the LM's task residual and spatial's Rodrigues are
their own sources' compiled copies."""

from __future__ import annotations

import types

from numba import njit

from armctl.kinematics._chain_kernel import fk_jac_into
from armctl.kinematics._jit import compiled_copies
from armctl.kinematics.ik import _cf_core
from armctl.kinematics.ik._lm_kernel import _residual
from armctl.kinematics.spatial import exp3_into

# every function of the core (a copy's call goes to the copy of the function it names)
_NAMES = [name for name, f in vars(_cf_core).items()
          if isinstance(f, types.FunctionType) and f.__module__ == _cf_core.__name__]
_copies = dict(zip(_NAMES, compiled_copies(
    _cf_core, _NAMES, {"fk_jac_into": fk_jac_into, "residual": _residual,
                       "exp3_into": njit(cache=True)(exp3_into)})))
solve_packed = _copies["solve_yaw_planar"]
solve_spherical_packed = _copies["solve_spherical"]
solve_ur_packed = _copies["solve_ur"]
