"""What a page may send, checked before anything reaches the arm (as the remote checks its
targets): every number finite, every vector its length, every value in its range. A message
that fails is dropped and counted (:class:`Dropped`), never sent on, and the page says why.

Frames and units: poses are world-frame (the page's scene), metres, unit quaternions
``wxyz``; joints are the chain's SI values (rad, m for prismatic joints); fractions 0..1.
"""

from __future__ import annotations

import threading
from collections import Counter
from collections.abc import Sequence

import numpy as np

from armctl.errors import ConfigError, PageInputError
from armctl.kinematics.spatial import quat_to_matrix
from armctl.motion.core import finite_number
from armctl.motion.core import finite_vector as core_finite_vector

REACH_MARGIN = 1.5  # a dragged tool farther than this many reaches from the base is no target
QUAT_NORM_TOL = 0.05  # a quaternion whose norm is off by more than this is malformed


def finite_vector(value: object, n: int, what: str) -> np.ndarray:
    """``value`` as ``n`` finite floats (the motion core's one check), or PageInputError."""
    try:
        return core_finite_vector(value, n, what)
    except ConfigError as exc:
        raise PageInputError(str(exc)) from None


def fraction(value: object, what: str) -> float:
    """A number in 0..1, or PageInputError."""
    try:
        f = finite_number(value, what)
    except ConfigError as exc:
        raise PageInputError(str(exc)) from None
    if not 0.0 <= f <= 1.0:
        raise PageInputError(f"{what}: {f} is not a fraction 0..1")
    return f


def world_pose(position: object, wxyz: object, base: np.ndarray, reach: float) -> np.ndarray:
    """A dragged handle's world pose (m, unit quaternion w x y z) as a 4x4 base-frame pose;
    PageInputError when malformed or farther than ``REACH_MARGIN`` reaches from the base."""
    p = finite_vector(position, 3, "handle position")
    q = finite_vector(wxyz, 4, "handle orientation")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        raise PageInputError(f"handle orientation: quaternion of norm {norm:.3f}, needs 1")
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(np.array([q[1], q[2], q[3], q[0]]) / norm)
    T[:3, 3] = p
    T_base = np.linalg.inv(base) @ T
    far = float(np.linalg.norm(T_base[:3, 3]))
    if far > REACH_MARGIN * reach:
        raise PageInputError(f"handle {far * 1000:.0f} mm from the base: more than "
                       f"{REACH_MARGIN:g} x the reach ({reach * 1000:.0f} mm)")
    return T_base


def joint_goal(value: object, limits: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """A joint vector inside the joints' hard ``limits`` ((dof, 2), rad / m), or PageInputError."""
    q = finite_vector(value, len(names), "joint goal")
    for i, name in enumerate(names):
        lo, hi = float(limits[i, 0]), float(limits[i, 1])
        if not lo - 1e-9 <= q[i] <= hi + 1e-9:
            raise PageInputError(f"joint goal: {name} {q[i]:.4g} outside its limits "
                           f"[{lo:.4g}, {hi:.4g}] (rad / m)")
    return q


class Dropped:
    """Counts page messages dropped as malformed, by kind (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.by_kind: Counter[str] = Counter()
        self.last = ""

    def add(self, kind: str, why: str) -> None:
        with self._lock:
            self.by_kind[kind] += 1
            self.last = why

    @property
    def total(self) -> int:
        with self._lock:
            return sum(self.by_kind.values())
