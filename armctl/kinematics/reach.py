"""The arm's reach: one figure, one definition, used by every command that prints it.

**Reach** is the largest distance from the *shoulder* to the TCP over all joint values inside
the (hard) joint limits, in metres. The shoulder is the point of the second joint's axis, which
the first joint carries round on a circle; the distance is measured to that circle (for a desk
arm: in the arm's vertical plane, from the shoulder joint). It is what the arm can really
stretch to, so it is never above :attr:`armctl.kinematics.ik.reach.Reach.outer`, the sum of the
link lengths that the IK uses as its quick, conservative bound (equal when the limits let the
arm stretch out straight).

Found by a deterministic search (seeded samples, then a few coordinate ascents), so the same
chain always gives the same figure; computed once per chain and cached.
"""

from __future__ import annotations

import contextlib
import weakref
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from armctl.kinematics.chain import ChainLike

__all__ = ["arm_reach"]

SAMPLES = 1024  # seeded random joint vectors inside the limits
REFINED = 6  # the farthest samples are then pushed outward joint by joint
STEP_FLOOR = 1e-5  # rad / m: the ascent stops when its steps are this small

_cache: weakref.WeakKeyDictionary[ChainLike, float] = weakref.WeakKeyDictionary()


def arm_reach(chain: ChainLike) -> float:
    """The reach of ``chain`` (m, see module doc): largest shoulder-to-TCP distance within
    the joint limits."""
    try:
        return _cache[chain]
    except (KeyError, TypeError):
        pass
    value = _search(chain)
    with contextlib.suppress(TypeError):  # not weak-referenceable: no cache
        _cache[chain] = value
    return value


def _search(chain: ChainLike) -> float:
    from armctl.kinematics.ik.model import KinModel
    from armctl.kinematics.ik.reach import Reach

    shell = Reach(KinModel.from_chain(chain))
    lo = np.asarray(chain.limits, dtype=float)[:, 0]
    hi = np.asarray(chain.limits, dtype=float)[:, 1]

    def distance(q: np.ndarray) -> float:
        return shell.distance_range(chain.fk(q)[:3, 3])[0]

    rng = np.random.default_rng(0)
    Q = lo + (hi - lo) * rng.random((SAMPLES, chain.dof))
    d = np.array([distance(q) for q in Q])
    best = float(d.max())
    for k in np.argsort(d)[-REFINED:]:
        best = max(best, _ascend(distance, Q[k].copy(), float(d[k]), lo, hi))
    return best


def _ascend(distance: Callable[[np.ndarray], float], q: np.ndarray, f: float, lo: np.ndarray,
            hi: np.ndarray) -> float:
    """Coordinate ascent of ``distance`` from ``q`` inside [lo, hi]; the best value found."""
    step = 0.1 * (hi - lo)
    while float(step.max()) > STEP_FLOOR:
        improved = False
        for j in range(q.size):
            for sign in (1.0, -1.0):
                trial = q.copy()
                trial[j] = min(max(trial[j] + sign * step[j], lo[j]), hi[j])
                value = distance(trial)
                if value > f + 1e-12:
                    q, f, improved = trial, value, True
                    break
        if not improved:
            step = step * 0.5
    return f
