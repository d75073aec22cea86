"""The IK's view of a chain: the chain's own compiled model plus what the solvers need.

:class:`KinModel` extends the compiled :class:`~armctl.kinematics.model.ChainModel` (the local
product form every kinematics call runs on: see there) with the joint limits, the joint axes
and points at q = 0 and the approach axis. Built from a :class:`~armctl.kinematics.chain.Chain`
it shares that chain's compiled form; any other object honouring the Chain contract
(``dof``, ``limits``, ``axes``, ``joint_types``, ``fk_frames``, ``fk``) is compiled from its
frames at q = 0 and checked against its ``fk`` at a few random configurations.

Units: metres and radians; world frame = the chain's world frame (base included, tool included).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from armctl.errors import ChainError
from armctl.kinematics.model import ChainModel
from armctl.kinematics.spatial import frame_from_z, log3, log3_into

if TYPE_CHECKING:
    from armctl.kinematics.chain import ChainLike

__all__ = ["KinModel", "approach_axis", "rotation_angle", "rotation_error"]


def approach_axis(model: KinModel) -> np.ndarray:
    """The TCP-frame unit axis (±x, ±y or ±z) that points from the last joint towards the TCP
    at q = 0: the direction the tool approaches along. Tool z when the TCP sits on the joint."""
    tip = model.tip0
    d = tip[:3, 3] - model.points0[-1]
    if np.linalg.norm(d) < 1e-3:
        return np.array([0.0, 0.0, 1.0])
    local = tip[:3, :3].T @ d
    i = int(np.argmax(np.abs(local)))
    out = np.zeros(3)
    out[i] = math.copysign(1.0, local[i])
    return out


def rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Axis-angle vector ω (world frame, rad) with ``exp([ω]) · R = R_target``: log3."""
    return log3(R_target @ R.T)


def rotation_angle(R_target: np.ndarray, R: np.ndarray) -> float:
    """Angle (rad) of the rotation between two rotation matrices, in [0, π]."""
    return log3_into(R_target @ R.T, np.empty(3))


class KinModel(ChainModel):
    """A chain's compiled model with what the IK needs (see :class:`ChainModel` for fk, the
    Jacobian, frames and batches).

    Attributes:
        limits: (dof, 2) joint limits (rad / m); ``lower``, ``upper`` the two columns.
        names: joint names (for messages).
        points0, axes0: (dof, 3) a point on each joint axis and the unit axis, world frame, q = 0.
        tip0: world←TCP pose at q = 0.
        up, approach: the 'up' direction of approach pitch and the tool's approach axis.
    """

    def __init__(self, F: np.ndarray, prismatic: np.ndarray, limits: np.ndarray,
                 names: tuple[str, ...] | None = None, *, base: ArrayLike | None = None,
                 align: ArrayLike | None = None, name: str = "chain"):
        super().__init__(F, prismatic, base=base, align=align, name=name)
        self.limits = np.asarray(limits, float).reshape(self.dof, 2)
        self.lower = self.limits[:, 0].copy()
        self.upper = self.limits[:, 1].copy()
        self.names = tuple(names) if names else tuple(f"joint{i + 1}" for i in range(self.dof))
        self._has_pri = self._has_prismatic  # the closed forms' limit fitting reads it
        frames = self.joint_frames(np.zeros(self.dof))
        self.points0 = frames[:, :3, 3].copy()
        self.axes0 = frames[:, :3, 2].copy()
        self.tip0 = self._fk_numpy(np.zeros(self.dof))
        self._mid = self._compute_mid()
        self.lower_l, self.upper_l = self.lower.tolist(), self.upper.tolist()
        self.rev_l = self.revolute.tolist()
        self.F_flat = self.F.ravel().tolist()  # for the LM's CPython engine (flat floats)
        # 'up' for approach pitch: the first axis turned towards world +z (world z if it is
        # far from vertical); the approach axis is set by tasks.approach_axis on first use.
        a = self.axes0[0]
        self.up = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.5 else (a if a[2] > 0 else -a)
        self.approach = approach_axis(self)

    # ------------------------------------------------------------------ building
    @classmethod
    def from_frames(cls, points: np.ndarray, axes: np.ndarray, tip: np.ndarray,
                    prismatic: np.ndarray, limits: np.ndarray,
                    names: tuple[str, ...] | None = None) -> KinModel:
        """Build from the joint axes at q = 0: a point and a unit direction per joint (world),
        and the world←TCP pose at q = 0."""
        n = len(points)
        G = [frame_from_z(axes[i], points[i]) for i in range(n)]
        F = np.empty((n + 1, 4, 4))
        F[0] = G[0]
        for i in range(1, n):
            F[i] = np.linalg.solve(G[i - 1], G[i])
        F[n] = np.linalg.solve(G[n - 1], np.asarray(tip, float))
        return cls(F, prismatic, limits, names)

    @classmethod
    def from_chain(cls, chain: ChainLike) -> KinModel:
        """The IK model of a Chain (its own compiled form), or of any object honouring the
        Chain contract (compiled from its frames at q = 0, checked against its ``fk``)."""
        own = getattr(chain, "model", None)
        if isinstance(own, ChainModel):
            return cls(own.F, own.prismatic, np.asarray(chain.limits, float),
                       tuple(chain.joint_names), base=own.base, align=own.align,
                       name=own.name)
        n = int(chain.dof)
        q0 = np.zeros(n)
        frames = np.asarray(chain.fk_frames(q0), float)
        axes_local = np.asarray(chain.axes, float).reshape(n, 3)
        points = frames[1:n + 1, :3, 3]
        axes = np.einsum("nij,nj->ni", frames[1:n + 1, :3, :3], axes_local)
        axes /= np.linalg.norm(axes, axis=1)[:, None]
        tip = np.asarray(chain.fk(q0), float)
        prismatic = np.array([t == "prismatic" for t in chain.joint_types], bool)
        model = cls.from_frames(points, axes, tip, prismatic, np.asarray(chain.limits, float),
                                tuple(chain.joint_names))
        model.check_against(chain.fk)
        return model

    def check_against(self, fk: Callable[[np.ndarray], np.ndarray], samples: int = 3) -> None:
        """Raise ChainError when this model and ``fk`` disagree (a chain breaking the contract)."""
        rng = np.random.default_rng(12345)
        lo = np.where(np.isfinite(self.lower), self.lower, -math.pi)
        hi = np.where(np.isfinite(self.upper), self.upper, math.pi)
        for _ in range(samples):
            q = rng.uniform(lo, hi)
            err = np.abs(self.fk(q) - np.asarray(fk(q), float)).max()
            if err > 1e-9:
                raise ChainError(f"IK model of the chain disagrees with chain.fk by {err:.3g} "
                                 "(joint frames are not on their axes?)")

    # ------------------------------------------------------------------ limits
    def mid(self) -> np.ndarray:
        """Middle of the limits (a copy)."""
        return self._mid.copy()

    def _compute_mid(self) -> np.ndarray:
        lo = np.where(np.isfinite(self.lower), self.lower, 0.0)
        hi = np.where(np.isfinite(self.upper), self.upper, 0.0)
        both = np.isfinite(self.lower) & np.isfinite(self.upper)
        return np.where(both, 0.5 * (lo + hi), np.where(np.isfinite(self.lower), lo,
                                                       np.where(np.isfinite(self.upper), hi, 0.0)))

    def clip(self, q: np.ndarray) -> np.ndarray:
        return np.clip(q, self.lower, self.upper)

    def within(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def random_q(self, rng: np.random.Generator, k: int | None = None) -> np.ndarray:
        """Uniform joint vector(s) inside the limits (unbounded sides sampled over ±π)."""
        lo = np.where(np.isfinite(self.lower), self.lower, -math.pi)
        hi = np.where(np.isfinite(self.upper), self.upper, math.pi)
        return rng.uniform(lo, hi, size=None if k is None else (k, self.dof))
