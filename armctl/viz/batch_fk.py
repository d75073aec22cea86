"""Forward kinematics of many joint vectors at once (numpy, for pictures).

The workspace picture needs the tool position of 10^4..10^5 joint vectors; calling
``chain.fk`` in a Python loop would take seconds. :class:`BatchFK` learns each joint's
motion from the chain itself (through the public ``fk_frames`` contract only, so it works
whatever convention the chain was built from) and then evaluates all samples with
batched 4x4 products.

How: frame *i* of ``fk_frames`` depends on the frame before it and on ``q[i]`` only, so
``F_i(q) = F_{i-1}(q) · B_i(q_i)``. Around a reference vector ``m`` (the middle of the
limits) ``B_i(q_i) = B_i(m_i) · S_i(q_i − m_i)`` where ``S_i`` is a screw motion: a
rotation about a fixed line (revolute) or a translation along a fixed direction
(prismatic), both in frame *i*'s coordinates. The line is identified from one probe and
the whole model is checked against ``chain.fk_frames`` at a few random vectors; if the
check fails (a chain that breaks the assumption) we fall back to a plain loop, which is
slower but always right.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armctl.errors import KinematicsError

_PROBE = 0.5  # rad (or m for prismatic) used to identify each joint's screw axis
_CHECK_TOL = 1e-7  # m / rad: agreement required between the batched model and chain.fk_frames


@dataclass(frozen=True)
class _Screw:
    """One joint's motion in its own (moving) frame: rotate about ``axis`` through ``point``
    (revolute), or translate along ``axis`` (prismatic)."""

    prismatic: bool
    axis: np.ndarray  # (3,) unit
    point: np.ndarray  # (3,) a point on the axis (revolute only)


def _skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix [v]x."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class BatchFK:
    """Vectorised forward kinematics of a :class:`~armctl.kinematics.chain.Chain`.

    ``frames(Q)`` returns the same frames as ``chain.fk_frames(q)`` for every row of ``Q``
    (world frame, metres), ``tool(Q)`` only the TCP poses.
    """

    def __init__(self, chain, *, rng_seed: int = 12345):
        self.chain = chain
        self.dof = int(chain.dof)
        limits = np.asarray(chain.limits, dtype=float)
        self._ref = limits.mean(axis=1)
        ref_frames = np.asarray(chain.fk_frames(self._ref), dtype=float)
        self._base = ref_frames[0]
        self._fixed: list[np.ndarray] = []  # B_i(m_i), then the constant flange->TCP last
        self._screws: list[_Screw] = []
        types = tuple(getattr(chain, "joint_types", ("revolute",) * self.dof))
        for i in range(self.dof):
            rel_ref = np.linalg.inv(ref_frames[i]) @ ref_frames[i + 1]
            probe = self._ref.copy()
            probe[i] += _PROBE
            probe_frames = np.asarray(chain.fk_frames(probe), dtype=float)
            rel_probe = np.linalg.inv(probe_frames[i]) @ probe_frames[i + 1]
            motion = np.linalg.inv(rel_ref) @ rel_probe  # S_i(_PROBE)
            self._fixed.append(rel_ref)
            self._screws.append(_identify_screw(motion, types[i] == "prismatic"))
        self._fixed.append(np.linalg.inv(ref_frames[self.dof]) @ ref_frames[self.dof + 1])
        self.exact = self._check(np.random.default_rng(rng_seed), limits)

    def _check(self, rng: np.random.Generator, limits: np.ndarray) -> bool:
        """True when the batched model reproduces ``chain.fk_frames`` at random vectors."""
        Q = rng.uniform(limits[:, 0], limits[:, 1], size=(4, self.dof))
        mine = self._frames_model(Q)
        for k, q in enumerate(Q):
            theirs = np.asarray(self.chain.fk_frames(q), dtype=float)
            if theirs.shape != mine[k].shape or not np.allclose(mine[k], theirs, atol=_CHECK_TOL):
                return False
        return True

    def _frames_model(self, Q: np.ndarray, tool_only: bool = False) -> np.ndarray:
        # Rotation R (n, 3, 3) and position p (n, 3) are kept apart so that every product
        # is either elementwise or against a constant 3x3 / 3-vector (no (n,4,4)@(n,4,4));
        # a rotation about a fixed axis is R·(I + sinθ K + (1 − cosθ) K²).
        n = Q.shape[0]
        out = None if tool_only else np.empty((n, self.dof + 2, 4, 4))
        R = np.broadcast_to(self._base[:3, :3], (n, 3, 3)).copy()
        p = np.broadcast_to(self._base[:3, 3], (n, 3)).copy()
        if out is not None:
            out[:, :, 3, :] = (0.0, 0.0, 0.0, 1.0)
            out[:, 0, :3, :3], out[:, 0, :3, 3] = R, p
        for i, screw in enumerate(self._screws):
            F = self._fixed[i]
            p = p + _rot_apply(R, F[:3, 3])
            R = _right_const3(R, F[:3, :3])
            delta = Q[:, i] - self._ref[i]
            if screw.prismatic:
                p = p + delta[:, None] * _rot_apply(R, screw.axis)
            else:
                k = _skew(screw.axis)
                s = np.sin(delta)
                c1 = 1.0 - np.cos(delta)
                # about a line through `point`: t = −(sinθ K p + (1 − cosθ) K² p), in frame i
                kp = k @ screw.point
                p = p - s[:, None] * _rot_apply(R, kp) - c1[:, None] * _rot_apply(R, k @ kp)
                RK = _right_const3(R, k)
                R = R + s[:, None, None] * RK + c1[:, None, None] * _right_const3(RK, k)
            if out is not None:
                out[:, i + 1, :3, :3], out[:, i + 1, :3, 3] = R, p
        F = self._fixed[-1]
        p = p + _rot_apply(R, F[:3, 3])
        R = _right_const3(R, F[:3, :3])
        if out is None:
            out_tool = np.zeros((n, 4, 4))
            out_tool[:, 3, 3] = 1.0
            out_tool[:, :3, :3], out_tool[:, :3, 3] = R, p
            return out_tool
        out[:, -1, :3, :3], out[:, -1, :3, 3] = R, p
        return out

    def frames(self, Q: np.ndarray, *, chunk: int = 50_000) -> np.ndarray:
        """All frames (n, dof+2, 4, 4), world frame, for joint vectors ``Q`` (n, dof) in SI."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.shape[1] != self.dof:
            raise KinematicsError(f"expected {self.dof} joint values per row, got {Q.shape[1]}")
        if not self.exact:
            return np.stack([np.asarray(self.chain.fk_frames(q), dtype=float) for q in Q])
        parts = [self._frames_model(Q[s : s + chunk]) for s in range(0, Q.shape[0], chunk)]
        return np.concatenate(parts) if parts else np.empty((0, self.dof + 2, 4, 4))

    def tool(self, Q: np.ndarray, *, chunk: int = 50_000) -> np.ndarray:
        """TCP poses (n, 4, 4), world frame (cheaper than ``frames`` when only the tool counts)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if not self.exact or Q.shape[1] != self.dof:
            return self.frames(Q)[:, -1]
        parts = [self._frames_model(Q[s : s + chunk], tool_only=True)
                 for s in range(0, Q.shape[0], chunk)]
        return np.concatenate(parts) if parts else np.empty((0, 4, 4))


def _right_const3(stack: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``stack @ M`` for a stack (n, 3, 3) and one (3, 3). Broadcast matmul runs numpy's own
    small-matrix loop; a reshaped single GEMM is faster in isolation but goes through
    multi-threaded BLAS, which stalls badly on a loaded 2-core machine."""
    return stack @ M


def _rot_apply(stack: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``stack @ v`` for rotations (n, 3, 3) and one vector (3,) → (n, 3)."""
    return stack @ v


def _identify_screw(motion: np.ndarray, prismatic: bool) -> _Screw:
    """The screw axis of ``motion`` = S(_PROBE), a pure rotation or a pure translation."""
    R = motion[:3, :3]
    t = motion[:3, 3]
    if prismatic:
        norm = np.linalg.norm(t)
        axis = t / norm if norm > 0 else np.array([0.0, 0.0, 1.0])
        return _Screw(True, axis, np.zeros(3))
    skew = 0.5 * (R - R.T)
    w = np.array([skew[2, 1], skew[0, 2], skew[1, 0]]) / np.sin(_PROBE)
    norm = np.linalg.norm(w)
    axis = w / norm if norm > 0 else np.array([0.0, 0.0, 1.0])
    # (I − R) p = t has a line of solutions; lstsq gives the one nearest the frame origin.
    point = np.linalg.lstsq(np.eye(3) - R, t, rcond=None)[0]
    return _Screw(False, axis, point)
