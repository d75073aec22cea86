"""Compile the scalar modules (see :mod:`armctl.kinematics._scalar`) with numba.

Imported only by the kernel modules, when numba is installed.
"""

from __future__ import annotations

import types
from typing import Any  # Any: numba's compiled functions (numba has no types)

import numpy as np
from numba import njit

__all__ = ["compiled_copies"]


@njit(cache=True)
def _zeros(n):
    return np.zeros(n)


@njit(cache=True)
def _zeros2(n, m):
    return np.zeros((n, m))


def compiled_copies(module: types.ModuleType, names: list[str],
                    compiled: dict[str, Any] | None = None) -> list[Any]:
    """numba copies of the functions ``names`` of ``module`` (the module stays plain Python).

    The copies see the module's globals, except that the allocators of ``_scalar`` become
    numpy's, each copy's calls to another of ``names`` go to that one's copy, and the names in
    ``compiled`` (functions imported from other scalar modules) to the compiled functions given.
    """
    env = dict(vars(module))
    env.update(zeros=_zeros, zeros2=_zeros2)
    env.update(compiled or {})
    for name in names:
        f = getattr(module, name)
        env[name] = njit(cache=True)(types.FunctionType(f.__code__, env, name, f.__defaults__))
    return [env[name] for name in names]
