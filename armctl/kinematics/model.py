"""The compiled chain: one representation of a serial chain's kinematics for every consumer.

A chain is compiled once into the *local product* form

    T(q) = F_0 · J_1(q_1) · F_1 · J_2(q_2) · ... · J_n(q_n) · F_n

with constant 4x4 transforms ``F_i`` (``F_0`` holds the base, ``F_n`` the flange and the tool)
and ``J_i`` a rotation about (revolute) or a translation along (prismatic) the local z axis:
each joint's frame is turned (:func:`~armctl.kinematics.spatial.frame_from_z`) so that its axis
is z, and the turn is undone in the next constant. The world axis of joint i is then column 2
of its *internal* frame; ``align[i]`` turns that frame back into the joint's own frame.

This one form serves :class:`~armctl.kinematics.chain.Chain` (fk, the Jacobian, fk_frames),
the IK model (:class:`~armctl.kinematics.ik.model.KinModel` extends this class), batch FK for
pictures (:meth:`ChainModel.frames_batch`) and every compiled kernel (``F``, ``revolute`` and
:attr:`ChainModel.packed`). Its maths is written twice only because it runs in two engines:
numpy here (the per-joint transforms are ``coef @ basis`` with ``coef = [1, cos q, sin q,
q]``, the product runs through ``np.dot`` into per-thread buffers) and numba in
:mod:`armctl.kinematics._chain_kernel`, used as soon as :mod:`armctl.kinematics.kernels` has
loaded it.

Jacobians are geometric, at the TCP, in world axes, rows ``(vx, vy, vz, wx, wy, wz)``: the
linear velocity of the TCP point first, then the angular velocity (Pinocchio calls this frame
LOCAL_WORLD_ALIGNED): hence the names ``jacobian_world_vw``.

Units: metres and radians. Thread-safe: a call changes no shared state.
"""

from __future__ import annotations

import threading

import numpy as np
from numpy.typing import ArrayLike

from armctl.errors import KinematicsError
from armctl.kinematics import kernels
from armctl.kinematics.kernels import note_numpy_calls

__all__ = ["ChainModel"]

_COMPILED = kernels.KERNELS  # name -> compiled kernel, filled when the kernels are loaded
_empty = np.empty
_SHAPE44 = (4, 4)


class _Workspace:
    """Scratch buffers of one model for one thread, with every view made once: fk and the
    Jacobian then cost a handful of numpy calls writing into existing memory."""

    def __init__(self, model: ChainModel) -> None:
        n = model.dof
        self.coef = np.zeros((n, 1, 4))  # [1, cos q, sin q, q (prismatic)] per joint
        self.coef[:, 0, 0] = 1.0
        self.cos = self.coef[:, 0, 1]
        self.sin = self.coef[:, 0, 2]
        self.slide = self.coef[:, 0, 3]
        self.flat = np.empty((n, 1, 16))
        local = [self.flat[i].reshape(4, 4) for i in range(n)] + [model.F[n]]
        # world frames with rows [r1, r2, r0, r1, r2, bottom] (Jacobian) and plain 4x4 (fk):
        # the pose is rows 2:6 and the cross products become two shifted 3-row windows
        self.frames6 = np.zeros((n + 2, 6, 4))
        self.frames6[0] = np.eye(4)[[1, 2, 0, 1, 2, 3]]
        f6 = list(self.frames6)
        self.steps6 = [(f6[i], local[i], f6[i + 1]) for i in range(n + 1)]
        self.frames4 = np.empty((n + 2, 4, 4))
        self.frames4[0] = np.eye(4)
        f4 = list(self.frames4)
        self.steps4 = [(f4[i], local[i], f4[i + 1]) for i in range(n + 1)]
        self.tcp4 = f4[n + 1]


class ChainModel:
    """A serial chain in local product form (see the module doc).

    Attributes:
        F: (dof+1, 4, 4) constant transforms, world frame in ``F[0]``, TCP after ``F[dof]``.
        dof: number of moving joints.
        revolute, prismatic: (dof,) bool joint types.
        base: world ← base (4x4), the first frame of :meth:`frames`.
        align: (dof, 4, 4) internal joint frame ← the joint's own frame (rotations).
        align3: their 3x3 rotations, C-contiguous (for the compiled kernels).
        packed: ``F`` and the base in one (dof+2, 4, 4) array for the compiled kernels: the
            bottom row of a rigid transform is always 0 0 0 1, so ``packed[i, 3, 0]`` carries
            joint i+1's type (1 revolute, 0 prismatic) and ``packed[dof+1]`` is the base.
        name: used in messages.
    """

    def __init__(self, F: np.ndarray, prismatic: ArrayLike, *, base: ArrayLike | None = None,
                 align: ArrayLike | None = None, name: str = "chain"):
        self.F = np.ascontiguousarray(F, dtype=float)
        n = self.F.shape[0] - 1
        self.dof = n
        self.name = name
        self.prismatic = np.asarray(prismatic, bool).reshape(n).copy()
        self.revolute = ~self.prismatic
        self.base = np.eye(4) if base is None else np.array(base, dtype=float)
        self.align = (np.tile(np.eye(4), (n, 1, 1)) if align is None
                      else np.ascontiguousarray(align, dtype=float))
        self._aligned = bool(np.allclose(self.align, np.eye(4), atol=0.0))
        self._has_prismatic = bool(self.prismatic.any())
        self._rev = self.revolute.astype(float)
        # basis rows: joint i's local 4x4 F_i · J(q_i), flattened, as coef_i @ basis_i
        basis = np.zeros((n, 4, 16))
        for i in range(n):
            O = self.F[i]
            const = O.copy()
            if self.revolute[i]:
                const[:3, :2] = 0.0  # columns 0 and 1 turn with q: Rz(q)
                cos_part = np.zeros((4, 4))
                cos_part[:3, :2] = O[:3, :2]
                sin_part = np.zeros((4, 4))
                sin_part[:3, 0] = O[:3, 1]  # new x = cos x + sin y
                sin_part[:3, 1] = -O[:3, 0]  # new y = -sin x + cos y
                basis[i, 1] = cos_part.ravel()
                basis[i, 2] = sin_part.ravel()
            else:
                slide = np.zeros((4, 4))
                slide[:3, 3] = O[:3, 2]  # Tz(q): translation along the joint's z
                basis[i, 3] = slide.ravel()
            basis[i, 0] = const.ravel()
        self._basis = basis
        self.packed = np.empty((n + 2, 4, 4))
        self.packed[: n + 1] = self.F
        self.packed[:n, 3, 0] = self.revolute
        self.packed[n + 1] = self.base
        self.align3 = np.ascontiguousarray(self.align[:, :3, :3])
        self._shape_j = (6, n)
        self._tls = threading.local()

    @classmethod
    def from_joints(cls, origins: np.ndarray, axes: np.ndarray, prismatic: ArrayLike,
                    base: ArrayLike, tip: ArrayLike, name: str = "chain") -> ChainModel:
        """Compile folded joints: ``origins[i]`` (4x4, previous joint frame ← joint frame
        before the motion), unit ``axes[i]`` in the joint frame, the world ← base pose and the
        last joint frame ← TCP ``tip`` (flange and tool)."""
        from armctl.kinematics.spatial import frame_from_z

        n = len(origins)
        F = np.empty((n + 1, 4, 4))
        align = np.empty((n, 4, 4))
        carry = np.asarray(base, dtype=float)
        for i in range(n):
            Ra = frame_from_z(axes[i])
            F[i] = carry @ origins[i] @ Ra
            align[i] = Ra.T
            carry = Ra.T
        F[n] = carry @ np.asarray(tip, dtype=float)
        return cls(F, prismatic, base=base, align=align, name=name)

    def __getstate__(self) -> dict[str, object]:
        state = self.__dict__.copy()  # the per-thread scratch buffers are not state
        del state["_tls"]
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._tls = threading.local()

    # ------------------------------------------------------------------ input
    def check_q(self, q: ArrayLike) -> np.ndarray:
        """``q`` as a (dof,) float array; KinematicsError naming the chain when it is not."""
        qa = np.asarray(q, dtype=float)
        if qa.shape != (self.dof,):
            qa = qa.reshape(-1)
            if qa.shape != (self.dof,):
                raise KinematicsError(
                    f"{self.name}: expected {self.dof} joint values, got {qa.size}")
        return qa

    # ------------------------------------------------------------------ numpy path
    def _work(self) -> _Workspace:
        ws = getattr(self._tls, "ws", None)
        if ws is None:
            ws = self._tls.ws = _Workspace(self)
        return ws

    def _locals(self, q: np.ndarray, ws: _Workspace) -> None:
        """Fill ``ws.flat``: per joint the 4x4 internal frame i-1 ← internal frame i."""
        note_numpy_calls()
        if self._has_prismatic:
            th = q * self._rev
            np.multiply(q, 1.0 - self._rev, out=ws.slide)
        else:
            th = q
        np.cos(th, out=ws.cos)
        np.sin(th, out=ws.sin)
        np.matmul(ws.coef, self._basis, out=ws.flat)

    def _frames6(self, q: np.ndarray) -> np.ndarray:
        """(dof+2, 6, 4) internal world frames, rows [r1, r2, r0, r1, r2, bottom]; the array
        is this thread's scratch buffer: copy what you return."""
        ws = self._work()
        self._locals(q, ws)
        dot = np.dot
        for prev, local, nxt in ws.steps6:
            dot(prev, local, out=nxt)
        return ws.frames6

    def _jac(self, F6: np.ndarray) -> np.ndarray:
        n = self.dof
        Z = F6[1 : n + 1, 0:5, 2]  # world joint axes, rows [y, z, x, y, z]
        d = F6[n + 1, 0:4, 3] - F6[1 : n + 1, 0:4, 3]  # joint -> TCP, rows [y, z, x, y]
        J = np.empty((6, n))
        # a x d = [a_y d_z - a_z d_y, a_z d_x - a_x d_z, a_x d_y - a_y d_x]
        J[:3] = (Z[:, 0:3] * d[:, 1:4] - Z[:, 1:4] * d[:, 0:3]).T
        J[3:] = Z[:, 2:5].T
        if self._has_prismatic:
            pri = self.prismatic
            J[:3, pri] = J[3:, pri]
            J[3:, pri] = 0.0
        return J

    def _frames4(self, q: np.ndarray) -> _Workspace:
        """This thread's workspace with ``frames4`` filled: identity, the internal world
        frames of joints 1..n (z = axis), the TCP. Copy what you return."""
        ws = self._work()
        self._locals(q, ws)
        dot = np.dot
        for prev, local, nxt in ws.steps4:
            dot(prev, local, out=nxt)
        return ws

    def _fk_numpy(self, q: np.ndarray) -> np.ndarray:
        return self._frames4(q).tcp4.copy()

    def _internal_numpy(self, q: np.ndarray) -> np.ndarray:
        return self._frames4(q).frames4.copy()

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: ArrayLike) -> np.ndarray:
        """4x4 world ← TCP at joint vector ``q`` (rad / m)."""
        kernel = _COMPILED.get("chain_fk")
        if kernel is not None:
            T = _empty(_SHAPE44)
            try:
                kernel(self.packed, q, T)
                return T
            except (TypeError, ValueError):  # not a (dof,) float64 array: the checked path
                pass
        return self._fk_numpy(self.check_q(q))

    def fk_into(self, q: ArrayLike, out: np.ndarray) -> np.ndarray:
        """:meth:`fk` written into ``out`` (a (4, 4) float64 array, returned): no allocation,
        for tight loops that keep their own buffer."""
        kernel = _COMPILED.get("chain_fk")
        if kernel is not None:
            try:
                kernel(self.packed, q, out)
                return out
            except (TypeError, ValueError):
                pass
        out[...] = self._fk_numpy(self.check_q(q))
        return out

    def fk_jacobian_world_vw(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(fk(q), jacobian_world_vw(q))`` from one pass over the chain."""
        kernel = _COMPILED.get("chain_fk_jacobian")
        if kernel is not None:
            T, J = _empty(_SHAPE44), _empty(self._shape_j)
            try:
                kernel(self.packed, q, T, J)
                return T, J
            except (TypeError, ValueError):
                pass
        F6 = self._frames6(self.check_q(q))
        return F6[-1, 2:6].copy(), self._jac(F6)

    def jacobian_world_vw(self, q: ArrayLike) -> np.ndarray:
        """(6, dof) geometric Jacobian of the TCP in world axes, rows (vx, vy, vz, wx, wy, wz).

        Revolute column ``[a × (p_tcp − p_joint); a]``, prismatic column ``[a; 0]``, with ``a``
        the joint's world axis.
        """
        return self.fk_jacobian_world_vw(q)[1]


    def frames(self, q: ArrayLike) -> np.ndarray:
        """(dof+2, 4, 4) world poses: [base, joint 1 .. joint N (after motion, each in its own
        orientation), TCP]."""
        kernel = _COMPILED.get("chain_frames")
        if kernel is not None:
            try:
                return kernel(self.packed, self.align3, q)
            except (TypeError, ValueError):
                pass
        return self.frames_of_internal(self._frames4(self.check_q(q)).frames4)

    def frames_of_internal(self, internal: np.ndarray) -> np.ndarray:
        """(dof+2, 4, 4) :meth:`frames` (a new array) from the internal frames ``internal`` of
        :meth:`internal_frames` at the same joints: no FK again."""
        F = internal.copy()
        F[0] = self.base
        if not self._aligned:  # back from the internal z-aligned frames to the joints' own
            F[1:-1] = F[1:-1] @ self.align
        return F

    def internal_frames(self, q: ArrayLike) -> np.ndarray:
        """(dof+2, 4, 4) the internal world frames at ``q``: the identity, joints 1..n after
        their motion with z along each axis (:meth:`frames` is ``base``, then these times
        ``align``, then the TCP), the TCP. numpy, and this thread's scratch array: read it
        before the next kinematics call of this thread, never keep or change it."""
        return self._frames4(self.check_q(q)).frames4

    def joint_frames(self, q: ArrayLike) -> np.ndarray:
        """(dof, 4, 4) internal world frames of the joints after their motion (z = axis)."""
        return self._internal_numpy(self.check_q(q))[1:-1]

    # ------------------------------------------------------------------ batches
    def _locals_batch(self, Q: np.ndarray) -> np.ndarray:
        """(k, dof, 4, 4): every joint's local transform for k joint vectors at once."""
        coef = np.empty((Q.shape[0], self.dof, 1, 4))
        th = Q * self._rev
        coef[:, :, 0, 0] = 1.0
        coef[:, :, 0, 1] = np.cos(th)
        coef[:, :, 0, 2] = np.sin(th)
        coef[:, :, 0, 3] = Q * (1.0 - self._rev)
        return np.matmul(coef, self._basis).reshape(Q.shape[0], self.dof, 4, 4)

    def frames_batch(self, Q: ArrayLike) -> np.ndarray:
        """(k, dof+2, 4, 4): :meth:`frames` for every row of ``Q`` (k, dof), vectorised."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.shape[1] != self.dof:
            raise KinematicsError(
                f"{self.name}: expected {self.dof} joint values per row, got {Q.shape[1]}")
        L = self._locals_batch(Q)
        out = np.empty((Q.shape[0], self.dof + 2, 4, 4))
        out[:, 0] = self.base
        T = L[:, 0]
        out[:, 1] = T
        for i in range(1, self.dof):
            T = np.matmul(T, L[:, i])
            out[:, i + 1] = T
        out[:, -1] = T @ self.F[-1]
        if not self._aligned:
            out[:, 1:-1] = out[:, 1:-1] @ self.align
        return out

    def fk_batch(self, Q: ArrayLike) -> np.ndarray:
        """(k, 4, 4) world ← TCP for every row of ``Q`` (k, dof), vectorised."""
        Q = np.asarray(Q, dtype=float).reshape(-1, self.dof)
        L = self._locals_batch(Q)
        T = L[:, 0]
        for i in range(1, self.dof):
            T = np.matmul(T, L[:, i])
        return T @ self.F[-1]
