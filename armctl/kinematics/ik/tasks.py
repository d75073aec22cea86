"""IK targets and tasks: what the user asks for, turned into residuals and honest error measures.

Tasks (``task=``):

* ``"pose"``            full 6-D pose: position and rotation of the TCP.
* ``"position"``        TCP position only (3-D).
* ``"position+pitch"``  position and the *approach pitch*: the elevation of the tool's approach
                        axis in the arm's vertical plane, 0 = horizontal pointing away from the
                        base axis, +π/2 = pointing straight down, π = horizontal pointing back
                        (see :func:`pitch_of`). With ``roll`` (arms with a wrist-roll joint) the
                        roll joint is set to that angle, too.
* ``"position+axis"``   position and the direction of the tool's z axis (pointing / aiming).
* ``"auto"``            the task the target implies: a 4x4 pose → pose, a 3-vector → position,
                        an :class:`IKTarget` → the richest of rotation / pitch / axis it names.

The approach axis is the TCP axis (±x, ±y or ±z of the TCP frame) that points from the last joint
towards the TCP at q = 0 (tool z when the TCP sits on the last joint), so it follows the gripper
whatever the config's TCP convention.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypeAlias, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from armctl.errors import IKInputError
from armctl.kinematics.ik.model import KinModel, approach_axis, rotation_angle, rotation_error

__all__ = ["TASKS", "IKInputError", "IKTarget", "IKTargetLike", "Task", "approach_axis",
           "make_task", "pitch_of"]

TASKS = ("auto", "pose", "position", "position+pitch", "position+axis")

_V = TypeVar("_V")


def needed(value: _V | None, kind: str, what: str) -> _V:
    """A part of a :class:`Task` that its kind needs (``make_task`` always sets it); a Task
    built by hand without it gets an IKInputError naming the part."""
    if value is None:
        raise IKInputError(f"task {kind!r} needs its {what}")
    return value


@dataclass(frozen=True)
class IKTarget:
    """A Cartesian target short of (or equal to) a full pose. SI units, world frame.

    Attributes:
        position: TCP position (m), 3-vector.
        pitch: approach pitch (rad), see the module doc; task position+pitch.
        axis: desired direction of the tool z axis (any length), task position+axis.
        roll: wrist-roll joint angle (rad) with ``pitch``, on arms with a wrist-roll joint.
        rotation: 3x3 rotation of the TCP; task pose.
    """

    position: ArrayLike
    pitch: float | None = None
    axis: ArrayLike | None = None
    roll: float | None = None
    rotation: ArrayLike | None = None


# What an IK call takes as its target: a 4x4 world ← TCP pose, a 3-vector position (m) or an
# IKTarget (anything else is refused with an IKInputError by make_task).
IKTargetLike: TypeAlias = "IKTarget | ArrayLike"


@dataclass
class Task:
    """A resolved request: the data one task needs, in the world frame (SI)."""

    kind: str
    p: np.ndarray
    R: np.ndarray | None = None
    tool_axis: np.ndarray | None = None  # TCP-frame unit axis the task constrains
    axis: np.ndarray | None = None  # world direction that tool_axis must point along
    pitch: float | None = None
    roll: float | None = None
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    base_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # filled by the solvers
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    weights: np.ndarray | None = None
    local_p: np.ndarray | None = None
    local_R: np.ndarray | None = None
    local_up_sign: float = 1.0
    roll_grid: tuple[float, ...] = ()  # extra wrist-roll values the closed form may try

    @property
    def rows(self) -> int:
        return 3 if self.kind == "position" else 6


def pitch_of(T: np.ndarray, tool_axis: np.ndarray, up: np.ndarray, base_point: np.ndarray,
             position: np.ndarray | None = None) -> float:
    """Approach pitch (rad) of pose T, in (-π, π].

    a = the approach axis in the world; its elevation below the horizontal, measured in the
    vertical plane that contains it, facing away from the base axis (towards the TCP, or
    ``position``): 0 horizontal outwards, π/2 straight down, π horizontal back towards the base,
    -π/2 straight up. A sideways component of a does not change the pitch.
    """
    a = T[:3, :3] @ tool_axis
    y = -float(a @ up)
    ah = a + up * y
    x = float(np.linalg.norm(ah))
    rel = (T[:3, 3] if position is None else position) - base_point
    if float(ah @ rel) < 0:  # pointing back towards the base axis
        x = -x
    return math.atan2(y, x)


def _vec(x: ArrayLike, n: int, what: str) -> np.ndarray:
    try:
        v = np.asarray(x, float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise IKInputError(f"IK target: {what} must be {n} numbers, got {x!r}") from exc
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise IKInputError(f"IK target: {what} must be {n} finite numbers, got {x!r}")
    return v


def _rotation(x: ArrayLike) -> np.ndarray:
    R = np.asarray(x, float)
    if R.shape != (3, 3):
        raise IKInputError("IK target: rotation must be a 3x3 matrix")
    # columns orthonormal (NaN fails too) and right-handed: plain floats, it runs every solve
    (a0, b0, c0), (a1, b1, c1), (a2, b2, c2) = R.tolist()
    dots = (a0 * a0 + a1 * a1 + a2 * a2 - 1.0, b0 * b0 + b1 * b1 + b2 * b2 - 1.0,
            c0 * c0 + c1 * c1 + c2 * c2 - 1.0, a0 * b0 + a1 * b1 + a2 * b2,
            a0 * c0 + a1 * c1 + a2 * c2, b0 * c0 + b1 * c1 + b2 * c2)
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    if not (max(map(abs, dots)) <= 1e-6) or det < 0:
        raise IKInputError("IK target: rotation is not a proper rotation matrix "
                           "(R Rᵀ ≠ I or det < 0)")
    return R


def make_task(model: KinModel, target: IKTargetLike, task: str) -> Task:
    """Resolve (target, task) into a :class:`Task`; raise IKInputError for a bad request."""
    if task not in TASKS:
        raise IKInputError(f"unknown IK task {task!r}; choose one of {', '.join(TASKS)}")
    R = pitch = axis = roll = None
    if isinstance(target, IKTarget):
        p = _vec(target.position, 3, "position")
        if target.rotation is not None:
            R = _rotation(target.rotation)
        if target.pitch is not None:
            pitch = float(target.pitch)
        if target.axis is not None:
            axis = _vec(target.axis, 3, "axis")
        if target.roll is not None:
            roll = float(target.roll)
    else:
        try:
            arr = np.asarray(target, dtype=float) if not isinstance(target, str) else None
        except (TypeError, ValueError):
            arr = None
        if arr is not None and arr.shape == (4, 4):
            if not (arr[3, 0] == 0 and arr[3, 1] == 0 and arr[3, 2] == 0 and arr[3, 3] == 1):
                raise IKInputError("IK target: a 4x4 pose needs a last row of 0 0 0 1")
            p, R = arr[:3, 3].copy(), _rotation(arr[:3, :3])
            if not np.isfinite(p).all():
                raise IKInputError("IK target: the pose's position is not finite")
        elif arr is not None and arr.size == 3:
            p = _vec(arr, 3, "position")
        else:
            got = np.shape(target) if arr is not None else type(target).__name__
            raise IKInputError("IK target must be a 4x4 pose, a 3-vector position or an IKTarget, "
                               f"got {got}")
    if task == "auto":
        task = ("pose" if R is not None else "position+pitch" if pitch is not None
                else "position+axis" if axis is not None else "position")
    out = Task(kind=task, p=p, up=model.up, base_point=model.points0[0])
    if task == "pose":
        if R is None:
            raise IKInputError("task 'pose' needs a rotation (a 4x4 target or IKTarget.rotation)")
        out.R = R
    elif task == "position+axis":
        if axis is None:
            if R is None:
                raise IKInputError("task 'position+axis' needs an axis (IKTarget.axis)")
            axis = R[:, 2]
        n = float(np.linalg.norm(axis))
        if n < 1e-12:
            raise IKInputError("IK target: axis must not be the zero vector")
        out.axis = axis / n
        out.tool_axis = np.array([0.0, 0.0, 1.0])
    elif task == "position+pitch":
        out.tool_axis = model.approach
        if pitch is None:
            if R is None:
                raise IKInputError("task 'position+pitch' needs a pitch (IKTarget.pitch)")
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, p
            pitch = pitch_of(T, out.tool_axis, out.up, out.base_point)
        out.pitch = pitch
        out.roll = roll
        rel = p - out.base_point
        h = rel - out.up * float(out.up @ rel)
        nh = float(np.linalg.norm(h))
        h = h / nh if nh > 1e-9 else _perp_h(out.up)
        out.axis = math.cos(pitch) * h - math.sin(pitch) * out.up
    return out


def _perp_h(up: np.ndarray) -> np.ndarray:
    x = np.array([1.0, 0.0, 0.0]) - up * up[0]
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - up * up[1]
    return x / np.linalg.norm(x)


def residual(task: Task, T: np.ndarray, J: np.ndarray, scale: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Weighted error vector e (target minus current) and its Jacobian de/dq·(-1) (so dq = J⁺e)."""
    dp = task.p - T[:3, 3]
    if task.kind == "position":
        return dp, J[:3]
    if task.kind == "pose":
        e = np.empty(6)
        e[:3] = dp
        e[3:] = scale * rotation_error(needed(task.R, task.kind, "rotation"), T[:3, :3])
        Jr = J.copy()
        Jr[3:] *= scale
        return e, Jr
    a = T[:3, :3] @ task.tool_axis
    if task.kind == "position+pitch":
        return _pitch_residual(task, T, J, a, dp, scale)
    e = np.empty(6)
    e[:3] = dp
    e[3:] = scale * (task.axis - a)
    Jr = np.empty_like(J)
    Jr[:3] = J[:3]
    W = J[3:]  # d a/dq = ω × a = -[a]x ω
    Jr[3] = scale * (a[2] * W[1] - a[1] * W[2])
    Jr[4] = scale * (a[0] * W[2] - a[2] * W[0])
    Jr[5] = scale * (a[1] * W[0] - a[0] * W[1])
    return e, Jr


def _pitch_residual(task: Task, T: np.ndarray, J: np.ndarray, a: np.ndarray, dp: np.ndarray,
                    scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Position rows plus the approach axis pulled to the nearest direction with the wanted pitch.

    That direction keeps the approach's own azimuth (front or back half-plane as now), so only
    the pitch is constrained: a 4-D task. dA/dq = ω × a (the target direction is held fixed
    for the derivative; it moves slowly and LM's step acceptance absorbs it).
    """
    up = task.up
    pitch = needed(task.pitch, task.kind, "pitch")
    ah = a - up * float(a @ up)
    nh = float(np.linalg.norm(ah))
    # cos(pitch)·(radial horizontal) from make_task
    h = needed(task.axis, task.kind, "axis") + up * math.sin(pitch)
    if nh > 1e-9:
        side = 1.0 if float(ah @ h) * math.cos(pitch) >= 0 else -1.0
        hd = side * ah / nh * math.copysign(1.0, math.cos(pitch) or 1.0)
    else:
        hd = h / (np.linalg.norm(h) or 1.0)
    a_des = abs(math.cos(pitch)) * hd - math.sin(pitch) * up
    e = np.empty(6)
    e[:3] = dp
    e[3:] = scale * (a_des - a)
    Jr = np.empty_like(J)
    Jr[:3] = J[:3]
    W = J[3:]
    Jr[3] = scale * (a[2] * W[1] - a[1] * W[2])
    Jr[4] = scale * (a[0] * W[2] - a[2] * W[0])
    Jr[5] = scale * (a[1] * W[0] - a[0] * W[1])
    return e, Jr


def errors(task: Task, T: np.ndarray) -> tuple[float, float]:
    """(position error m, orientation error rad) of pose T for this task (0 rad: unconstrained)."""
    pe = float(np.linalg.norm(task.p - T[:3, 3]))
    if task.kind == "position":
        return pe, 0.0
    if task.kind == "pose":
        return pe, rotation_angle(needed(task.R, task.kind, "rotation"), T[:3, :3])
    tool = needed(task.tool_axis, task.kind, "tool axis")
    if task.kind == "position+axis":
        a = T[:3, :3] @ tool
        axis = needed(task.axis, task.kind, "axis")
        return pe, math.atan2(float(np.linalg.norm(np.cross(a, axis))), float(a @ axis))
    d = pitch_of(T, tool, task.up, task.base_point) - needed(task.pitch, task.kind, "pitch")
    return pe, abs(math.remainder(d, 2 * math.pi))


def errors_batch(task: Task, Ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`errors` for a stack of poses."""
    pe = np.linalg.norm(task.p - Ts[:, :3, 3], axis=1)
    if task.kind == "position":
        return pe, np.zeros(len(Ts))
    if task.kind == "pose":
        Rd = np.einsum("ij,kjl->kil", needed(task.R, task.kind, "rotation"),
                       Ts[:, :3, :3].transpose(0, 2, 1))
        v = np.stack([Rd[:, 2, 1] - Rd[:, 1, 2], Rd[:, 0, 2] - Rd[:, 2, 0],
                      Rd[:, 1, 0] - Rd[:, 0, 1]], 1)
        c = 0.5 * (np.trace(Rd, axis1=1, axis2=2) - 1.0)
        return pe, np.arctan2(0.5 * np.linalg.norm(v, axis=1), c)
    return pe, np.array([errors(task, T)[1] for T in Ts])
