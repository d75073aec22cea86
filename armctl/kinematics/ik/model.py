"""A fast, IK-private forward-kinematics model compiled from any Chain.

The IK loops call forward kinematics and the Jacobian many times per solve, so this module
compiles a chain once into the compact *local product* form

    T(q) = F_0 · J_1(q_1) · F_1 · J_2(q_2) · ... · J_n(q_n) · F_n

where each ``F_i`` is a constant 4x4 transform and ``J_i`` is a rotation about (revolute) or a
translation along (prismatic) the local z axis. The constants are read from the chain's own
``fk_frames`` at q = 0 (joint origins and world axes), never from joint names or DH tables, so any
chain that honours the Chain contract works, whatever convention its config used. The model is
checked against ``chain.fk`` at a few random configurations when it is built.

Units: metres and radians; world frame = the chain's world frame (base included, tool included).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from armctl.errors import ChainError
from armctl.kinematics.kernels import note_numpy_calls

__all__ = ["KinModel", "approach_axis", "frame_with_z", "rotation_angle", "rotation_error"]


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


def frame_with_z(origin: np.ndarray, z: np.ndarray, x_hint: np.ndarray | None = None) -> np.ndarray:
    """A 4x4 frame at ``origin`` whose z axis is the unit vector ``z`` (x from ``x_hint``)."""
    z = np.asarray(z, float) / np.linalg.norm(z)
    candidates = [x_hint] if x_hint is not None else []
    candidates += [np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])]
    for c in candidates:
        x = np.asarray(c, float) - z * float(np.dot(c, z))
        if np.linalg.norm(x) > 1e-6:
            break
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, origin
    return T


def rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Axis-angle vector ω (world frame, rad) with ``exp([ω]) · R = R_target``.

    Robust near 0 and near π (where the plain ``vee(Rd - Rdᵀ)`` formula loses the axis).
    """
    Rd = R_target @ R.T
    tr = Rd[0, 0] + Rd[1, 1] + Rd[2, 2]
    vx, vy, vz = Rd[2, 1] - Rd[1, 2], Rd[0, 2] - Rd[2, 0], Rd[1, 0] - Rd[0, 1]
    c = max(-1.0, min(1.0, 0.5 * (tr - 1.0)))
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    angle = math.atan2(s, c)
    if angle < 1e-7:
        return np.array([0.5 * vx, 0.5 * vy, 0.5 * vz])
    if c > -0.99:
        k = angle / (2.0 * s)
        return np.array([k * vx, k * vy, k * vz])
    # Near π: the axis comes from the symmetric part, its sign from the skew part.
    B = 0.5 * (Rd + Rd.T) - c * np.eye(3)
    i = int(np.argmax(np.diag(B)))
    axis = B[i] / math.sqrt(max(B[i, i], 1e-300))
    if axis @ np.array([vx, vy, vz]) < 0.0:
        axis = -axis
    return axis * (angle / np.linalg.norm(axis))


def rotation_angle(R_target: np.ndarray, R: np.ndarray) -> float:
    """Angle (rad) of the rotation between two rotation matrices, in [0, π]."""
    Rd = R_target @ R.T
    vx, vy, vz = Rd[2, 1] - Rd[1, 2], Rd[0, 2] - Rd[2, 0], Rd[1, 0] - Rd[0, 1]
    c = 0.5 * (Rd[0, 0] + Rd[1, 1] + Rd[2, 2] - 1.0)
    return math.atan2(0.5 * math.sqrt(vx * vx + vy * vy + vz * vz), c)


class KinModel:
    """Forward kinematics and geometric Jacobian of a serial chain in local product form.

    Attributes:
        dof: number of moving joints.
        prismatic: bool array (dof,), True for prismatic joints.
        limits: (dof, 2) joint limits (rad / m).
        names: joint names (for messages).
        points0, axes0: (dof, 3) a point on each joint axis and the unit axis, world frame, q = 0.
        tip0: world←TCP pose at q = 0.
    """

    def __init__(self, F: np.ndarray, prismatic: np.ndarray, limits: np.ndarray,
                 names: tuple[str, ...] | None = None):
        self.F = np.ascontiguousarray(F, dtype=float)  # (dof+1, 4, 4)
        self.dof = self.F.shape[0] - 1
        self.prismatic = np.asarray(prismatic, bool)
        self.revolute = ~self.prismatic
        self.limits = np.asarray(limits, float).reshape(self.dof, 2)
        self.lower = self.limits[:, 0].copy()
        self.upper = self.limits[:, 1].copy()
        self.names = tuple(names) if names else tuple(f"joint{i + 1}" for i in range(self.dof))
        self._rev_f = self.revolute.astype(float)
        self._pri_f = self.prismatic.astype(float)
        self._has_pri = bool(self.prismatic.any())
        F = self.F[:-1]
        # F·Rz(q): columns 0, 1 mix as x·c + y·s and y·c - x·s; columns 2, 3 are constant.
        self._C = F.copy()
        self._C[:, :3, :2] = 0.0
        self._Dc = np.zeros_like(F)
        self._Dc[:, :3, :2] = F[:, :3, :2]
        self._Ds = np.zeros_like(F)
        self._Ds[:, :3, 0] = F[:, :3, 1]
        self._Ds[:, :3, 1] = -F[:, :3, 0]
        self._Pz = np.zeros_like(F)
        self._Pz[:, :3, 3] = F[:, :3, 2]
        # prismatic joints do not rotate: keep their rotation part in the constant term
        self._C[self.prismatic, :3, :2] = F[self.prismatic, :3, :2]
        self._Dc[self.prismatic] = 0.0
        self._Ds[self.prismatic] = 0.0
        frames = self.joint_frames(np.zeros(self.dof))
        self.points0 = frames[:, :3, 3].copy()
        self.axes0 = frames[:, :3, 2].copy()
        self.tip0 = self.fk(np.zeros(self.dof))
        self._mid = self._compute_mid()
        self.lower_l, self.upper_l = self.lower.tolist(), self.upper.tolist()
        self.rev_l = self.revolute.tolist()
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
        G = [frame_with_z(np.asarray(points[i], float), np.asarray(axes[i], float))
             for i in range(n)]
        F = np.empty((n + 1, 4, 4))
        F[0] = G[0]
        for i in range(1, n):
            F[i] = np.linalg.solve(G[i - 1], G[i])
        F[n] = np.linalg.solve(G[n - 1], np.asarray(tip, float))
        return cls(F, prismatic, limits, names)

    @classmethod
    def from_chain(cls, chain: Any) -> KinModel:
        """Compile a Chain (contract of armctl.kinematics.chain); checked against ``chain.fk``."""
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

    def check_against(self, fk: Any, samples: int = 3) -> None:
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

    # ------------------------------------------------------------------ kinematics
    def _locals(self, q: np.ndarray) -> np.ndarray:
        """The dof local transforms F_{i-1}·J_i(q_i), vectorised over joints.

        F·Rz(q) = C + cos(q)·Dc + sin(q)·Ds (+ q·Pz for prismatic joints), with the three
        constant parts precomputed, so one call is a handful of array operations.
        """
        note_numpy_calls()
        c = np.cos(q * self._rev_f)
        s = np.sin(q * self._rev_f)
        L = self._C + c[:, None, None] * self._Dc
        L += s[:, None, None] * self._Ds
        if self._has_pri:
            L += (q * self._pri_f)[:, None, None] * self._Pz
        return L

    def joint_frames(self, q: np.ndarray) -> np.ndarray:
        """(dof, 4, 4) world frames of the joints after their motion (z = axis)."""
        L = self._locals(np.asarray(q, float))
        out = np.empty_like(L)
        out[0] = L[0]
        dot = np.dot
        for i in range(1, self.dof):
            dot(out[i - 1], L[i], out=out[i])
        return out

    def fk(self, q: np.ndarray) -> np.ndarray:
        """world←TCP pose (4x4) at q."""
        L = self._locals(np.asarray(q, float))
        T = L[0]
        dot = np.dot
        for i in range(1, self.dof):
            T = dot(T, L[i])
        return dot(T, self.F[-1])

    def fk_jac(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(world←TCP pose, 6 x dof geometric Jacobian, world frame, rows vx vy vz wx wy wz)."""
        L = self._locals(q)
        Ts = np.empty((self.dof + 1, 4, 4))  # per call: the model is shared between threads
        Ts[0] = L[0]
        dot = np.dot
        for i in range(1, self.dof):
            dot(Ts[i - 1], L[i], out=Ts[i])
        T = dot(Ts[self.dof - 1], self.F[-1])
        Z = Ts[:-1, :3, 2]
        D = T[:3, 3] - Ts[:-1, :3, 3]
        J = np.empty((6, self.dof))
        J[0] = Z[:, 1] * D[:, 2] - Z[:, 2] * D[:, 1]
        J[1] = Z[:, 2] * D[:, 0] - Z[:, 0] * D[:, 2]
        J[2] = Z[:, 0] * D[:, 1] - Z[:, 1] * D[:, 0]
        J[3:] = Z.T
        if self._has_pri:
            p = self.prismatic
            J[:3, p] = Z[p].T
            J[3:, p] = 0.0
        return T, J

    def fk_batch(self, Q: np.ndarray) -> np.ndarray:
        """(k, 4, 4) world←TCP poses for k joint vectors (rows of Q) at once."""
        Q = np.asarray(Q, float).reshape(-1, self.dof)
        c = np.cos(Q * self._rev_f)[:, :, None, None]
        s = np.sin(Q * self._rev_f)[:, :, None, None]
        L = self._C + c * self._Dc + s * self._Ds
        if self._has_pri:
            L += (Q * self._pri_f)[:, :, None, None] * self._Pz
        T = L[:, 0]
        for i in range(1, self.dof):
            T = np.matmul(T, L[:, i])
        return T @ self.F[-1]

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
