"""The compiled (numba) engine of :class:`~armctl.kinematics.model.ChainModel`: fk, the world
Jacobian and the frames of the local product form, and the one fk + Jacobian loop the IK
kernels run. Imported only by :mod:`armctl.kinematics.kernels` (when numba is installed).

The Python-facing kernels take the model's ``packed`` array (one argument instead of two: numba
checks each argument's type on every call, and these calls take about a microsecond): ``F`` in
rows 0..2 of ``packed[0..dof]``, joint i+1's type in ``packed[i, 3, 0]`` (1 revolute), the base
in ``packed[dof + 1]``. Only rows 0..2 of each constant are ever read as a transform.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from armctl.kinematics import _chain_core
from armctl.kinematics._jit import compiled_copies

# the fk + Jacobian loop the IK shares with CPython (one source: see _chain_core)
_first, _times_next, _move, fk_jac_into = compiled_copies(
    _chain_core, ["_first", "_times_next", "_move", "fk_jac_into"])


@njit(cache=True)
def _joint_types(packed, q):
    n = packed.shape[0] - 2
    if q.shape[0] != n:
        raise ValueError("wrong number of joint values")
    rev = np.empty(n, dtype=np.bool_)
    for i in range(n):
        rev[i] = packed[i, 3, 0] != 0.0
    return rev


@njit(cache=True)
def fk_into(packed, q, T):
    """world ← TCP (4x4) at q into T (the caller's array: no array is boxed on the way out)."""
    n = packed.shape[0] - 2
    if q.shape[0] != n:
        raise ValueError("wrong number of joint values")
    Fp = packed.reshape(packed.size)  # the scalar code's flat layout (views, no copies)
    Tf = T.reshape(16)
    A = np.empty(16)
    _first(Fp, Tf, 0)
    for i in range(n):
        _move(Tf, 0, packed[i, 3, 0] != 0.0, q[i])
        _times_next(Fp, i + 1, Tf, 0, A, 0)
        Tf[:] = A


@njit(cache=True)
def fk_jacobian_into(packed, q, T, J):
    """world ← TCP into T (4x4) and the world Jacobian (rows v then ω) into J (6, n)."""
    rev = _joint_types(packed, q)
    n = rev.shape[0]
    if J.shape[1] != n:
        raise ValueError("wrong Jacobian shape")
    Ts = np.empty(16 * n)
    fk_jac_into(packed.reshape(packed.size), rev, q, Ts, T.reshape(16), J.reshape(6 * n))


@njit(cache=True)
def frames(packed, align, q):
    """(n+2, 4, 4): base, each joint's frame after its motion in its own orientation
    (internal frame · align[i], a 3x3 rotation), TCP."""
    rev = _joint_types(packed, q)
    n = rev.shape[0]
    Tsf = np.empty(16 * n)
    T = np.empty((4, 4))
    J = np.empty(6 * n)
    fk_jac_into(packed.reshape(packed.size), rev, q, Tsf, T.reshape(16), J)
    Ts = Tsf.reshape((n, 4, 4))
    out = np.empty((n + 2, 4, 4))
    out[0] = packed[n + 1]
    for i in range(n):
        for r in range(3):
            for c in range(3):
                out[i + 1, r, c] = (Ts[i, r, 0] * align[i, 0, c] + Ts[i, r, 1] * align[i, 1, c]
                                    + Ts[i, r, 2] * align[i, 2, c])
            out[i + 1, r, 3] = Ts[i, r, 3]
        out[i + 1, 3] = Ts[i, 3]
    out[n + 1] = T
    return out
