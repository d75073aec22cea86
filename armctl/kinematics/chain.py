"""The kinematic chain: joints, forward kinematics, the geometric Jacobian.

Every joint is stored in one form, whatever the source (DH row, URDF joint, config):

    T_parent_joint(q) = origin @ motion(axis, q)

``origin`` is the fixed 4x4 transform from the parent frame to the joint frame *before* the
motion, ``axis`` the unit joint axis in the joint frame, ``motion`` a rotation about it
(revolute) or a translation along it (prismatic). Standard DH ``Rz(θ)Tz(d)Tx(a)Rx(α)`` folds into
this form by moving each row's fixed part ``Rz(θ0)Tz(d0)Tx(a)Rx(α)`` into the *next* joint's
origin (the last one into the flange); modified DH ``Rx(α)Tx(a)Rz(θ0)Tz(d0)`` already is
fixed-then-motion. Fixed joints on the serial path are folded into the next origin.

Frames: world ← ``base`` ← joint 1 ← ... ← joint N ← flange ← ``tool`` (TCP). The serial path
from base to tool is what ``q`` covers (``dof`` values, SI: rad or m). Joints given with a
``parent`` (e.g. two gripper fingers, a camera mount) form side branches: they are not in ``q``
but :meth:`Chain.fk_all` returns their frames.

Pure numpy, no I/O, deterministic, thread-safe (no state is changed by a call). fk and the
Jacobian are written for speed: the per-joint local transforms are built for all joints at
once from precomputed terms (Rodrigues split as ``C + cos(q) D + sin(q) B``), and the product
runs through ``np.dot`` into preallocated slots of one array.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armctl.errors import ChainError, KinematicsError
from armctl.kinematics.kernels import note_numpy_calls
from armctl.kinematics.spatial import rotx, rotz, skew

JOINT_TYPES = ("revolute", "prismatic", "fixed")
DH_CONVENTIONS = ("dh-standard", "dh-modified")

__all__ = ["DH_CONVENTIONS", "JOINT_TYPES", "Chain", "DHRow", "Joint", "dh_transform"]


def _as_pose(T: Any, what: str) -> np.ndarray:
    if T is None:
        return np.eye(4)
    A = np.array(T, dtype=float)
    if A.shape != (4, 4):
        raise ChainError(f"{what} must be a 4x4 matrix, got shape {A.shape}")
    return A


@dataclass(frozen=True)
class Joint:
    """One joint in origin + axis form.

    ``origin``: 4x4 parent-frame ← joint frame before the motion (m). ``axis``: unit 3-vector in
    the joint frame (ignored for fixed joints). ``limits``: (min, max) in rad (revolute) or m
    (prismatic); None means unlimited (±pi for a continuous revolute joint). ``parent``: name of
    the parent frame for a side branch (None = the previous joint on the serial path).
    """

    name: str
    type: str = "revolute"
    origin: np.ndarray = field(default_factory=lambda: np.eye(4))
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    limits: tuple[float, float] | None = None
    parent: str | None = None

    def __post_init__(self) -> None:
        if self.type not in JOINT_TYPES:
            raise ChainError(
                f"joint {self.name!r}: type must be one of {JOINT_TYPES}, got {self.type!r}"
            )
        origin = _as_pose(self.origin, f"joint {self.name!r} origin")
        origin.setflags(write=False)  # a joint is a value: its origin cannot change under a chain
        object.__setattr__(self, "origin", origin)
        a = np.asarray(self.axis, dtype=float).reshape(3)
        n = float(np.linalg.norm(a))
        if self.type != "fixed":
            if n < 1e-12:
                raise ChainError(f"joint {self.name!r}: axis must not be zero")
            a = a / n
        object.__setattr__(self, "axis", tuple(float(v) for v in a))
        if self.limits is not None:
            lo, hi = (float(v) for v in self.limits)
            if not lo < hi:
                raise ChainError(f"joint {self.name!r}: limits min ({lo}) must be below max ({hi})")
            object.__setattr__(self, "limits", (lo, hi))

    def motion(self, value: float) -> np.ndarray:
        """4x4 motion of this joint at ``value`` (rad or m), in the joint frame."""
        T = np.eye(4)
        a = np.asarray(self.axis)
        if self.type == "revolute":
            K = skew(a)
            T[:3, :3] = np.eye(3) + math.sin(value) * K + (1.0 - math.cos(value)) * (K @ K)
        elif self.type == "prismatic":
            T[:3, 3] = a * value
        return T


@dataclass(frozen=True)
class DHRow:
    """One Denavit–Hartenberg row: ``a``, ``d`` (m), ``alpha``, ``theta`` (rad).

    ``theta`` (revolute) or ``d`` (prismatic) is the constant offset added to the joint variable.
    For modified DH the row holds (a_{i-1}, alpha_{i-1}, d_i, theta_i), as in Craig.
    """

    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    type: str = "revolute"


def dh_transform(row: DHRow, q: float, convention: str) -> np.ndarray:
    """The textbook 4x4 of one DH row at joint value ``q`` (reference implementation, slow)."""
    theta = row.theta + (q if row.type == "revolute" else 0.0)
    d = row.d + (q if row.type == "prismatic" else 0.0)
    Rz = np.eye(4)
    Rz[:3, :3] = rotz(theta)
    Rx = np.eye(4)
    Rx[:3, :3] = rotx(row.alpha)
    Tz = np.eye(4)
    Tz[2, 3] = d
    Tx = np.eye(4)
    Tx[0, 3] = row.a
    if convention == "dh-standard":
        return Rz @ Tz @ Tx @ Rx
    if convention == "dh-modified":
        return Rx @ Tx @ Rz @ Tz
    raise ChainError(f"convention must be one of {DH_CONVENTIONS}, got {convention!r}")


def _as_dh_row(row: Any) -> DHRow:
    if isinstance(row, DHRow):
        return row
    if isinstance(row, Mapping):
        return DHRow(**{k: row[k] for k in ("a", "alpha", "d", "theta", "type") if k in row})
    a, alpha, d, theta = (float(v) for v in row)
    return DHRow(a, alpha, d, theta)


def _z_onto(a: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis onto unit vector ``a`` (identity when ``a`` is z)."""
    a = np.asarray(a, dtype=float)
    if a[2] > 1.0 - 1e-15:
        return np.eye(3)
    if a[2] < -1.0 + 1e-15:
        return rotx(math.pi)
    v = np.array([-a[1], a[0], 0.0])  # z x a
    angle = math.acos(max(-1.0, min(1.0, float(a[2]))))
    K = skew(v / np.linalg.norm(v))
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


class _Workspace:
    """Scratch buffers of one chain for one thread, with every view made once.

    fk and the Jacobian then cost a handful of numpy calls writing into existing memory:
    no allocation and no view creation inside the loop over the joints.
    """

    def __init__(self, chain: Chain) -> None:
        n = chain.dof
        self.coef = chain._coef.copy()  # (n, 1, 4): [1, cos q, sin q, q (prismatic)]
        self.cos = self.coef[:, 0, 1]
        self.sin = self.coef[:, 0, 2]
        self.slide = self.coef[:, 0, 3]
        self.flat = np.empty((n, 1, 16))
        local = [self.flat[i].reshape(4, 4) for i in range(n)] + [chain._tip]
        # world frames with rows [r1, r2, r0, r1, r2, bottom] (Jacobian) and plain 4x4 (fk)
        self.frames6 = np.empty((n + 2, 6, 4))
        self.frames6[0] = chain._base6
        f6 = list(self.frames6)
        self.steps6 = [(f6[i], local[i], f6[i + 1]) for i in range(n + 1)]
        self.frames4 = np.empty((n + 2, 4, 4))
        self.frames4[0] = chain._base
        f4 = list(self.frames4)
        self.steps4 = [(f4[i], local[i], f4[i + 1]) for i in range(n + 1)]
        self.tcp4 = f4[n + 1]


@dataclass(frozen=True)
class _Branch:
    """A frame off the serial path: ``parent`` frame name, fixed origin, optional motion."""

    name: str
    parent: str
    joint: Joint


class Chain:
    """A serial kinematic chain (plus optional side branches), world ← base ← joints ← tool.

    Build it from :class:`Joint` objects (``Chain(joints, base, tool)``), from DH rows
    (:meth:`from_dh`) or from a URDF (:meth:`from_urdf`). All values are SI.
    """

    def __init__(
        self,
        joints: Sequence[Joint],
        base: Any = None,
        tool: Any = None,
        *,
        flange: Any = None,
        name: str = "chain",
    ) -> None:
        self.name = name
        self._joints_in = tuple(joints)
        self._base = _as_pose(base, "base")
        self._tool = _as_pose(tool, "tool")
        self._flange_in = _as_pose(flange, "flange")
        names = [j.name for j in self._joints_in]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ChainError(f"duplicate joint names: {dup}")
        reserved = {"base", "tool", "flange"} & set(names)
        if reserved:
            raise ChainError(f"joint names {sorted(reserved)} are reserved frame names")

        moving: list[Joint] = []
        origins: list[np.ndarray] = []
        branches: list[_Branch] = []
        pending = np.eye(4)  # fixed transforms since the last moving joint
        last = "base"
        for j in self._joints_in:
            if j.parent is not None:
                branches.append(_Branch(j.name, j.parent, j))
                continue
            pending = pending @ j.origin
            if j.type == "fixed":
                # keep the named frame for fk_all, hung off the last moving frame
                branches.append(_Branch(j.name, last, Joint(j.name, "fixed", pending.copy())))
                continue
            moving.append(j)
            origins.append(pending)
            pending = np.eye(4)
            last = j.name
        self._moving = tuple(moving)
        # last moving joint frame ← flange: folded trailing fixed joints, then ``flange``
        self._flange = pending @ self._flange_in
        self._branches = tuple(branches)
        known = {"base", "flange", "tool"} | {j.name for j in self._joints_in}
        for b in branches:
            if b.parent not in known:
                raise ChainError(f"joint {b.name!r}: parent frame {b.parent!r} does not exist")

        n = len(moving)
        self.dof = n
        self.joint_names: tuple[str, ...] = tuple(j.name for j in moving)
        self.joint_types: tuple[str, ...] = tuple(j.type for j in moving)
        self.axes = np.array([j.axis for j in moving], dtype=float).reshape(n, 3)
        lim = []
        for j in moving:
            if j.limits is not None:
                lim.append(j.limits)
            elif j.type == "revolute":
                lim.append((-math.pi, math.pi))
            else:
                raise ChainError(f"prismatic joint {j.name!r} needs limits")
        self.limits = np.array(lim, dtype=float).reshape(n, 2)
        self.origins = np.array(origins, dtype=float).reshape(n, 4, 4)
        for arr in (self.axes, self.limits, self.origins):
            arr.setflags(write=False)
        self._precompute()

    # ----------------------------------------------------------------- set-up
    def _precompute(self) -> None:
        """Terms that make the per-call work a handful of vectorised numpy operations.

        Internally every joint turns about (or slides along) its own z axis: a joint with
        axis ``a`` is rewritten as ``origin @ Ra @ Rz(q) @ Ra.T`` (``Ra`` takes z onto ``a``) and
        ``Ra.T`` is folded into the next origin. The world axis of joint i is then simply
        column 2 of its internal frame. The local transform of joint i is
        ``coef_i @ basis_i`` with ``coef_i = [1, cos q_i, sin q_i, q_i (prismatic)]``:
        one batched matmul for all joints.
        """
        n = self.dof
        self._align = np.empty((n, 4, 4))  # Ra per joint (4x4)
        internal = np.empty((n, 4, 4))
        carry = np.eye(4)
        for i in range(n):
            Ra = np.eye(4)
            Ra[:3, :3] = _z_onto(self.axes[i])
            self._align[i] = Ra
            internal[i] = carry @ self.origins[i] @ Ra
            carry = Ra.T.copy()
        self._aligned = bool(np.allclose(self._align, np.eye(4), atol=0.0))
        self._align_t = np.transpose(self._align, (0, 2, 1)).copy()
        rev = np.array([t == "revolute" for t in self.joint_types], dtype=float)
        self._rev = rev
        self._has_prismatic = bool((rev == 0.0).any())
        # basis rows: the 4x4 local transform flattened, as a combination of 4 coefficients
        basis = np.zeros((n, 4, 16))
        for i in range(n):
            O = internal[i]
            const = O.copy()
            if rev[i]:
                const[:3, :2] = 0.0  # columns 0 and 1 turn with q
                cos_part = np.zeros((4, 4))
                cos_part[:3, :2] = O[:3, :2]
                sin_part = np.zeros((4, 4))
                sin_part[:3, 0] = O[:3, 1]  # Rz(q): new x = cos x + sin y
                sin_part[:3, 1] = -O[:3, 0]  # new y = -sin x + cos y
                basis[i, 1] = cos_part.ravel()
                basis[i, 2] = sin_part.ravel()
            else:
                slide = np.zeros((4, 4))
                slide[:3, 3] = O[:3, 2]  # Tz(q): translation along the joint's z
                basis[i, 3] = slide.ravel()
            basis[i, 0] = const.ravel()
        self._basis = basis
        self._coef = np.zeros((n, 1, 4))
        self._coef[:, 0, 0] = 1.0
        self._tip = carry @ self._flange @ self._tool  # last internal joint frame ← TCP
        # world frames are kept with rows [r1, r2, r0, r1, r2, bottom]: the pose is rows 2:6 and
        # the cross products of the Jacobian become two shifted 3-row windows (no gathers)
        self._base6 = self._base[[1, 2, 0, 1, 2, 3]].copy()
        self._tls = threading.local()  # per-thread _Workspace

    # -------------------------------------------------------------- properties
    @property
    def base(self) -> np.ndarray:
        """4x4 world ← base (copy)."""
        return self._base.copy()

    @property
    def tool(self) -> np.ndarray:
        """4x4 flange ← TCP (copy)."""
        return self._tool.copy()

    @property
    def flange(self) -> np.ndarray:
        """4x4 last joint frame ← flange: the fixed joints after the last moving one (copy)."""
        return self._flange.copy()

    @property
    def joints(self) -> tuple[Joint, ...]:
        """The joints as given (serial path, fixed and branch joints included)."""
        return self._joints_in

    @property
    def moving_joints(self) -> tuple[Joint, ...]:
        """The moving joints of the serial path as given (origins not folded)."""
        return self._moving

    @property
    def branches(self) -> tuple[tuple[str, Joint], ...]:
        """Frames off the serial path as ``(parent frame name, joint)``: joints given with a
        ``parent`` and the fixed joints folded out of the serial path (their origin then is
        relative to the last moving joint before them)."""
        return tuple((b.parent, b.joint) for b in self._branches)

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of every frame :meth:`fk_all` returns."""
        return ("base", *self.joint_names, "flange", "tool", *(b.name for b in self._branches))

    def __repr__(self) -> str:
        return f"Chain(name={self.name!r}, dof={self.dof}, joints={list(self.joint_names)})"

    def __getstate__(self) -> dict[str, Any]:
        # the per-thread scratch buffers are not state: pickling and deepcopy leave them out
        state = self.__dict__.copy()
        del state["_tls"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._tls = threading.local()

    # -------------------------------------------------------------- kinematics
    def _work(self) -> _Workspace:
        """This thread's scratch buffers (made on first use): calls never share them."""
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

    def _check_q(self, q: Any) -> np.ndarray:
        qa = np.asarray(q, dtype=float)
        if qa.shape != (self.dof,):
            qa = qa.reshape(-1)
            if qa.shape != (self.dof,):
                raise KinematicsError(
                    f"{self.name}: expected {self.dof} joint values, got {qa.size}")
        return qa

    def _frames6(self, q: np.ndarray) -> np.ndarray:
        """(n+2, 6, 4) internal world frames, rows [r1, r2, r0, r1, r2, bottom] (_precompute).

        The array is this thread's scratch buffer: copy what you return.
        """
        ws = self._work()
        self._locals(q, ws)
        dot = np.dot
        for prev, local, nxt in ws.steps6:
            dot(prev, local, out=nxt)
        return ws.frames6

    def fk(self, q: Any) -> np.ndarray:
        """4x4 world ← TCP at joint vector ``q`` (rad / m)."""
        ws = self._work()
        self._locals(self._check_q(q), ws)
        dot = np.dot
        for prev, local, nxt in ws.steps4:
            dot(prev, local, out=nxt)
        return ws.tcp4.copy()

    def fk_frames(self, q: Any) -> np.ndarray:
        """(dof+2, 4, 4) world-frame poses: [base, joint 1 .. joint N (after motion), TCP].

        Joint frame i has its origin on joint i's axis; its world axis is ``R_i @ axes[i]``.
        """
        F = self._frames6(self._check_q(q))[:, 2:6].copy()
        if not self._aligned:  # back from the internal z-aligned frames to the joints' own
            F[1:-1] = F[1:-1] @ self._align_t
        return F

    def _jac(self, F: np.ndarray) -> np.ndarray:
        n = self.dof
        Z = F[1 : n + 1, 0:5, 2]  # world joint axes, rows [y, z, x, y, z]
        d = F[n + 1, 0:4, 3] - F[1 : n + 1, 0:4, 3]  # joint -> TCP, rows [y, z, x, y]
        J = np.empty((6, n))
        # a x d = [a_y d_z - a_z d_y, a_z d_x - a_x d_z, a_x d_y - a_y d_x]
        J[:3] = (Z[:, 0:3] * d[:, 1:4] - Z[:, 1:4] * d[:, 0:3]).T
        J[3:] = Z[:, 2:5].T
        if self._has_prismatic:
            pri = self._rev == 0.0
            J[:3, pri] = J[3:, pri]
            J[3:, pri] = 0.0
        return J

    def jacobian(self, q: Any) -> np.ndarray:
        """(6, dof) geometric Jacobian at the TCP in the world frame, rows (vx, vy, vz, wx, wy, wz).

        Revolute column ``[a × (p_tcp − p_joint); a]``, prismatic column ``[a; 0]``, with ``a``
        the joint's world axis.
        """
        return self._jac(self._frames6(self._check_q(q)))

    def fk_jacobian(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(fk(q), jacobian(q))`` from one pass over the chain (for IK loops)."""
        F = self._frames6(self._check_q(q))
        return F[-1, 2:6].copy(), self._jac(F)

    def fk_all(self, q: Any, branch_q: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
        """World pose of every named frame: base, each joint, flange, tool and every branch frame.

        ``branch_q`` gives values for moving branch joints (e.g. gripper fingers; default 0 —
        or the middle of the limits when 0 lies outside them).
        """
        F = self.fk_frames(q)
        out: dict[str, np.ndarray] = {"base": F[0]}
        for i, nm in enumerate(self.joint_names):
            out[nm] = F[i + 1]
        out["flange"] = F[self.dof] @ self._flange
        out["tool"] = F[self.dof + 1]
        branch_q = dict(branch_q or {})
        movable = {b.name for b in self._branches if b.joint.type != "fixed"}
        unknown = sorted(set(branch_q) - movable)
        if unknown:
            raise KinematicsError(f"{self.name}: no moving branch joint named {', '.join(unknown)}")
        todo = list(self._branches)
        while todo:  # parents may be listed after their children
            progressed = False
            for b in list(todo):
                if b.parent in out:
                    j = b.joint
                    v = branch_q.get(b.name)
                    if v is None:
                        v = 0.0
                        if j.limits is not None and not j.limits[0] <= 0.0 <= j.limits[1]:
                            v = 0.5 * (j.limits[0] + j.limits[1])
                    out[b.name] = out[b.parent] @ j.origin @ j.motion(float(v))
                    todo.remove(b)
                    progressed = True
            if not progressed:
                raise ChainError(f"branch frames with a parent cycle: {[b.name for b in todo]}")
        return out

    # ------------------------------------------------------------------ limits
    def mid(self) -> np.ndarray:
        """Middle of the joint limits (rad / m)."""
        return self.limits.mean(axis=1)

    def clip(self, q: Any) -> np.ndarray:
        """``q`` clipped into the joint limits (a new array)."""
        return np.clip(self._check_q(q), self.limits[:, 0], self.limits[:, 1])

    def within_limits(self, q: Any, tol: float = 1e-9) -> bool:
        """True if every joint value lies within its limits, ``tol`` of slack."""
        qa = self._check_q(q)
        return bool(np.all(qa >= self.limits[:, 0] - tol) and np.all(qa <= self.limits[:, 1] + tol))

    def limit_violations(self, q: Any, tol: float = 1e-9) -> list[tuple[str, float, float, float]]:
        """``(joint name, value, min, max)`` for every joint outside its limits."""
        qa = self._check_q(q)
        out = []
        for nm, v, (lo, hi) in zip(self.joint_names, qa, self.limits):
            if v < lo - tol or v > hi + tol:
                out.append((nm, float(v), float(lo), float(hi)))
        return out

    def reach(self) -> float:
        """Upper bound (m) of the TCP's distance from the first joint axis origin.

        The sum of the fixed offsets along the chain plus the prismatic strokes: no pose can
        be farther away.
        """
        total = 0.0
        for i in range(1, self.dof):
            total += float(np.linalg.norm(self.origins[i, :3, 3]))
        total += float(np.linalg.norm(self._tip[:3, 3]))
        for i, t in enumerate(self.joint_types):
            if t == "prismatic":
                total += float(np.max(np.abs(self.limits[i])))
        return total

    # ------------------------------------------------------------ derived copies
    def _rebuilt(self, base: Any, tool: Any) -> Chain:
        return Chain(self._joints_in, base=base, tool=tool, flange=self._flange_in, name=self.name)

    def with_tool(self, T: Any) -> Chain:
        """A copy with a different flange ← TCP transform."""
        return self._rebuilt(self._base, T)

    def with_base(self, T: Any) -> Chain:
        """A copy with a different world ← base transform."""
        return self._rebuilt(T, self._tool)

    def with_limits(self, limits: Any) -> Chain:
        """A copy with other (dof, 2) joint limits (rad / m)."""
        lim = np.asarray(limits, dtype=float).reshape(self.dof, 2)
        new = {nm: (float(lo), float(hi)) for nm, (lo, hi) in zip(self.joint_names, lim)}
        joints = [
            Joint(j.name, j.type, j.origin, j.axis, new.get(j.name, j.limits), j.parent)
            if j.name in new else j
            for j in self._joints_in
        ]
        return Chain(joints, base=self._base, tool=self._tool, flange=self._flange_in,
                     name=self.name)

    # ----------------------------------------------------------- constructors
    @classmethod
    def from_dh(
        cls,
        rows: Sequence[Any],
        convention: str = "dh-standard",
        base: Any = None,
        tool: Any = None,
        limits: Any = None,
        names: Sequence[str] | None = None,
        *,
        name: str = "chain",
    ) -> Chain:
        """A chain from DH rows (``DHRow``, mappings with a/alpha/d/theta[/type], or 4-tuples
        ``(a, alpha, d, theta)``).

        ``convention``: "dh-standard" (A = Rz(θ)Tz(d)Tx(a)Rx(α)) or "dh-modified"
        (A = Rx(α)Tx(a)Rz(θ)Tz(d)); also accepted: "standard", "modified". A row of type
        "fixed" is a constant transform (no joint variable).
        """
        conv = {"standard": "dh-standard", "modified": "dh-modified"}.get(convention, convention)
        if conv not in DH_CONVENTIONS:
            raise ChainError(f"convention must be one of {DH_CONVENTIONS}, got {convention!r}")
        dh = [_as_dh_row(r) for r in rows]
        n = len(dh)
        names = list(names) if names is not None else [f"joint{i + 1}" for i in range(n)]
        if len(names) != n:
            raise ChainError(f"{len(names)} names for {n} DH rows")
        lim = [None] * n if limits is None else [None if v is None else tuple(v) for v in limits]
        if len(lim) != n:
            raise ChainError(f"{len(lim)} limits for {n} DH rows")
        joints: list[Joint] = []
        carry = np.eye(4)  # standard DH: the previous row's fixed part
        for row, nm, lm in zip(dh, names, lim):
            fixed = dh_transform(DHRow(row.a, row.alpha, row.d, row.theta, "fixed"), 0.0, conv)
            jtype = row.type
            if conv == "dh-standard":
                # Rz(q) Rz(θ0)Tz(d0)Tx(a)Rx(α) (Tz(q) commutes with Rz(θ0) for prismatic)
                joints.append(Joint(nm, jtype, carry, (0.0, 0.0, 1.0), lm))
                carry = fixed
            else:
                # Rx(α)Tx(a)Rz(θ0)Tz(d0) Rz(q) (Rz(q), Tz(q) commute with Rz(θ0)Tz(d0))
                joints.append(Joint(nm, jtype, fixed, (0.0, 0.0, 1.0), lm))
        # standard DH: the last row's fixed part is the flange (the tool stays the user's)
        return cls(joints, base=base, tool=tool, flange=carry, name=name)

    @classmethod
    def from_urdf(
        cls, path: Any, base_link: str | None = None, tip_link: str | None = None
    ) -> Chain:
        """A chain from a URDF file's serial path ``base_link`` → ``tip_link``.

        See :func:`armctl.kinematics.urdf.chain_from_urdf`.
        """
        from armctl.kinematics.urdf import chain_from_urdf

        return chain_from_urdf(path, base_link=base_link, tip_link=tip_link)

    def to_urdf(self, robot_name: str | None = None) -> str:
        """This chain as URDF text (links and joints only; see armctl.kinematics.urdf)."""
        from armctl.kinematics.urdf import chain_to_urdf

        return chain_to_urdf(self, robot_name=robot_name)
