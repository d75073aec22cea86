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

No I/O, deterministic, thread-safe (no state is changed by a call). A Chain is a description;
its kinematics run on one compiled form, :attr:`Chain.model` (a
:class:`~armctl.kinematics.model.ChainModel`: numpy, or the numba kernels once loaded), which
the IK, batch FK and the compiled kernels share.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol, cast

import numpy as np
from numpy.typing import ArrayLike

from armctl.errors import ChainError, KinematicsError
from armctl.kinematics.model import ChainModel
from armctl.kinematics.spatial import exp3_into, rotx, rotz

JOINT_TYPES = ("revolute", "prismatic", "fixed")
DH_CONVENTIONS = ("dh-standard", "dh-modified")

__all__ = ["DH_CONVENTIONS", "JOINT_TYPES", "Chain", "ChainLike", "DHRow", "Joint", "dh_transform"]


def _as_pose(T: ArrayLike | None, what: str) -> np.ndarray:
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
            exp3_into(a, float(value), T)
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


# A DH row as given: a DHRow, a table with a/alpha/d/theta[/type] (TOML-like values, checked
# in _as_dh_row), or a 4-sequence (a, alpha, d, theta).
DHRowLike = DHRow | Mapping[str, object] | Sequence[float]


def _as_dh_row(row: DHRowLike) -> DHRow:
    if isinstance(row, DHRow):
        return row
    if isinstance(row, Mapping):
        a, alpha, d, theta = (_dh_number(row, k) for k in ("a", "alpha", "d", "theta"))
        kind = row.get("type", "revolute")
        if not isinstance(kind, str):
            raise ChainError(f"a DH row's type must be one of {JOINT_TYPES}, got {kind!r}")
        return DHRow(a, alpha, d, theta, kind)
    a, alpha, d, theta = (float(v) for v in row)
    return DHRow(a, alpha, d, theta)


def _dh_number(row: Mapping[str, object], key: str) -> float:
    """A DH table's ``key`` (m or rad; 0 when absent) as a float, or a ChainError."""
    v = row.get(key, 0.0)
    if not isinstance(v, numbers.Real) or isinstance(v, bool):
        raise ChainError(f"a DH row's {key} must be a number (m or rad), got {v!r}")
    return float(v)


class ChainLike(Protocol):
    """What IK, the reach and the viewers read of a chain: a :class:`Chain`, or any object
    honouring its contract (limits (dof, 2) in rad / m; ``axes`` (dof, 3) in joint frames;
    poses world ← frame, m)."""

    @property
    def dof(self) -> int: ...
    @property
    def limits(self) -> np.ndarray: ...
    @property
    def joint_names(self) -> tuple[str, ...]: ...
    @property
    def joint_types(self) -> tuple[str, ...]: ...
    @property
    def axes(self) -> np.ndarray: ...
    def fk(self, q: ArrayLike) -> np.ndarray: ...
    def fk_frames(self, q: ArrayLike) -> np.ndarray: ...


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
        base: ArrayLike | None = None,
        tool: ArrayLike | None = None,
        *,
        flange: ArrayLike | None = None,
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
        # the one compiled form every kinematics call runs on (numpy, or numba when loaded)
        self.model = ChainModel.from_joints(
            self.origins, self.axes, [t == "prismatic" for t in self.joint_types], self._base,
            self._flange @ self._tool, name=name)

    # -------------------------------------------------------------- properties
    @property
    def base(self) -> np.ndarray:
        """4x4 world ← base (copy)."""
        return np.copy(self._base, order="C")  # ndarray.copy() is typed Any

    @property
    def tool(self) -> np.ndarray:
        """4x4 flange ← TCP (copy)."""
        return np.copy(self._tool, order="C")  # ndarray.copy() is typed Any

    @property
    def flange(self) -> np.ndarray:
        """4x4 last joint frame ← flange: the fixed joints after the last moving one (copy)."""
        return np.copy(self._flange, order="C")  # ndarray.copy() is typed Any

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

    # -------------------------------------------------------------- kinematics
    # (the maths is ChainModel's: see armctl.kinematics.model)
    def _check_q(self, q: ArrayLike) -> np.ndarray:
        return self.model.check_q(q)

    def fk(self, q: ArrayLike) -> np.ndarray:
        """4x4 world ← TCP at joint vector ``q`` (rad / m)."""
        return self.model.fk(q)

    def fk_into(self, q: ArrayLike, out: np.ndarray) -> np.ndarray:
        """:meth:`fk` written into ``out`` (a (4, 4) float64 array, returned): for tight loops
        that keep their own buffer (no allocation per call)."""
        return self.model.fk_into(q, out)

    def fk_frames(self, q: ArrayLike) -> np.ndarray:
        """(dof+2, 4, 4) world-frame poses: [base, joint 1 .. joint N (after motion), TCP].

        Joint frame i has its origin on joint i's axis; its world axis is ``R_i @ axes[i]``.
        """
        return self.model.frames(q)

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """(6, dof) geometric Jacobian of the TCP in world axes, rows (vx, vy, vz, wx, wy, wz):
        the TCP's linear velocity, then the angular velocity (Pinocchio's LOCAL_WORLD_ALIGNED).

        Revolute column ``[a × (p_tcp − p_joint); a]``, prismatic column ``[a; 0]``, with ``a``
        the joint's world axis.
        """
        return self.model.jacobian_world_vw(q)

    def fk_jacobian(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(fk(q), jacobian(q))`` from one pass over the chain (for IK loops)."""
        return self.model.fk_jacobian_world_vw(q)

    def fk_all(self, q: ArrayLike, branch_q: Mapping[str, float] | None = None
               ) -> dict[str, np.ndarray]:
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
        middle: np.ndarray = self.limits.mean(axis=1)
        return middle

    def clip(self, q: ArrayLike) -> np.ndarray:
        """``q`` clipped into the joint limits (a new array)."""
        clipped: np.ndarray = np.clip(self._check_q(q), self.limits[:, 0], self.limits[:, 1])
        return clipped

    def within_limits(self, q: ArrayLike, tol: float = 1e-9) -> bool:
        """True if every joint value lies within its limits, ``tol`` of slack."""
        qa = self._check_q(q)
        return bool(np.all(qa >= self.limits[:, 0] - tol) and np.all(qa <= self.limits[:, 1] + tol))

    def limit_violations(self, q: ArrayLike, tol: float = 1e-9
                         ) -> list[tuple[str, float, float, float]]:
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
        total += float(np.linalg.norm((self._flange @ self._tool)[:3, 3]))
        for i, t in enumerate(self.joint_types):
            if t == "prismatic":
                total += float(np.max(np.abs(self.limits[i])))
        return total

    # ------------------------------------------------------------ derived copies
    def _rebuilt(self, base: ArrayLike | None, tool: ArrayLike | None) -> Chain:
        return Chain(self._joints_in, base=base, tool=tool, flange=self._flange_in, name=self.name)

    def with_tool(self, T: ArrayLike | None) -> Chain:
        """A copy with a different flange ← TCP transform."""
        return self._rebuilt(self._base, T)

    def with_base(self, T: ArrayLike | None) -> Chain:
        """A copy with a different world ← base transform."""
        return self._rebuilt(T, self._tool)

    def with_limits(self, limits: ArrayLike) -> Chain:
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
        rows: Sequence[DHRowLike],
        convention: str = "dh-standard",
        base: ArrayLike | None = None,
        tool: ArrayLike | None = None,
        limits: Sequence[Sequence[float] | None] | None = None,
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
        lim = [None] * n if limits is None else [
            None if v is None else cast("tuple[float, float]", tuple(v)) for v in limits]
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
        cls, path: str | os.PathLike[str], base_link: str | None = None, tip_link: str | None = None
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
