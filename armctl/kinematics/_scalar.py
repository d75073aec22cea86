"""One source, two engines: scalar code that CPython runs on lists and numba compiles.

The numeric IK must give the same answer whether or not the compiled kernels are loaded (a
long-running process must not change its answers when they load). Two implementations of
one algorithm cannot: their rounding differs in the last bits, and an iteration that accepts
a step when the error drops turns such a difference into another solution on some targets.
So the LM loop (and the chain's fk + Jacobian under it) and the closed forms' common path are
written once, in modules that never import numba (:mod:`armctl.kinematics._chain_core`,
:mod:`armctl.kinematics.ik._lm_core`, :mod:`armctl.kinematics.ik._cf_core`):

* CPython runs them on nested lists of floats (fast element access, no numpy scalars);
* :func:`armctl.kinematics._jit.compiled_copies` compiles them with numba for arrays.

Both engines then do the same IEEE operations in the same order (numba compiles without
fast-math: no reassociation, no fused multiply-add; both call the C library's ``cos``,
``sin``, ``atan2``, ``sqrt``), so the two answers are the same to the last bit.

Rules for code written this way: keep arrays flat and compute the index (one subscript in
CPython, no array views once compiled; nested ``a[i][j]`` works too, more slowly: lists have
no tuple index), allocate with the helpers below (lists here, arrays once compiled), copy
element by element, no numpy call and no array arithmetic.
"""

from __future__ import annotations

__all__ = ["zeros", "zeros2"]


def zeros(n: int) -> list[float]:
    """n zeros (a numpy array once compiled)."""
    return [0.0] * n


def zeros2(n: int, m: int) -> list[list[float]]:
    """An n x m grid of zeros (a numpy array once compiled)."""
    return [[0.0] * m for _ in range(n)]
