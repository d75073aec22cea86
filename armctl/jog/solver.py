"""One jog tick's inverse kinematics: a target pose → joint angles, warm-started.

The task follows what the arm can serve: a full pose for 6+ DOF; position + approach pitch
(+ wrist roll) for 4/5-DOF desktop arms; position only below that. The solve itself is
:func:`armctl.solve_ik` seeded with the last commanded joints, without random restarts: a jog
must never jump to another IK branch, so a warm-started failure is an honest "unreachable here".
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from armctl.jog.frames import apply_increment, swing
from armctl.kinematics.chain import Chain
from armctl.kinematics.spatial import exp3, inv_pose, log3

if TYPE_CHECKING:  # pragma: no cover
    from armctl.kinematics.ik.tasks import IKTargetLike


def default_task(dof: int) -> str:
    """The IK task a jog uses for an arm with ``dof`` joints."""
    if dof >= 6:
        return "pose"
    if dof >= 4:
        return "position+pitch"
    return "position"


def served_axes(dof: int) -> tuple[bool, ...]:
    """Which of (X, Y, Z, roll, pitch, yaw) a jog can serve on an arm with ``dof`` joints.

    A 5-DOF arm sets position, approach pitch and wrist roll; its tool yaw follows from the base
    angle. A 4-DOF arm has no wrist roll either. Three joints or fewer: position only.
    """
    if dof >= 6:
        return (True,) * 6
    if dof == 5:
        return (True, True, True, True, True, False)
    if dof == 4:
        return (True, True, True, False, True, False)
    return (True, True, True, False, False, False)


UNSERVED_HINT = {
    3: "roll needs a wrist-roll joint this arm does not have",
    5: "a {dof}-DOF arm cannot set the tool yaw by itself (it follows from the base angle): "
       "use w/s in the arm frame to swing the base, or joint mode",
}


def unserved_hint(axis: int, dof: int) -> str:
    """Why ``axis`` (0..5) cannot be jogged on a ``dof``-joint arm, in words."""
    names = ("X", "Y", "Z", "roll", "pitch", "yaw")
    if axis in UNSERVED_HINT:
        return f"{names[axis]} disabled: " + UNSERVED_HINT[axis].format(dof=dof)
    return f"{names[axis]} disabled: a {dof}-DOF arm can only place the tool's position"


@dataclass(frozen=True)
class Solution:
    """What one jog solve found: ``q`` (rad/m), ``ok``, and the solver's words when not ok."""

    q: np.ndarray
    ok: bool
    message: str = ""
    position_error: float = 0.0
    orientation_error: float = 0.0


@dataclass(frozen=True)
class JogRef:
    """The Cartesian reference a jog moves, in the task's own coordinates (base frame).

    ``T``: 4x4 TCP pose. Its position is the target; its rotation is the target for the pose task,
    and the tool's present rotation otherwise (it only gives the tool frame's axes). ``pitch``:
    the approach pitch (rad, 0 = horizontal, + = pointing down; IK's definition) for the
    position+pitch task; ``roll``: the wrist-roll joint value (rad) on 5-DOF arms.
    """

    T: np.ndarray
    pitch: float | None = None
    roll: float | None = None


class JogSolver:
    """Warm-started IK for jog references on one chain (references in the *base* frame)."""

    def __init__(self, chain: Chain, *, task: str | None = None,
                 tol_position: float = 1e-4, tol_orientation: float = 1e-3) -> None:
        self.chain = chain
        self.task = task or default_task(chain.dof)
        self.tol_position = tol_position
        self.tol_orientation = tol_orientation
        self._base = np.asarray(chain.base, dtype=float)
        self._base_inv = inv_pose(self._base)
        # the wrist-roll joint of a 5-DOF yaw-plus-planar arm is its last joint
        self.roll_joint: int | None = chain.dof - 1 if self.task == "position+pitch" and \
            chain.dof == 5 else None
        self._loaded = False  # armctl.kinematics.ik: imported on first use (see _load)
        # target (position, pitch, roll) -> the IK's diagnosis (see _why)
        self._why_cache: dict[tuple[tuple[float, ...], object, object], str] = {}
        self._pitch_args: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _load(self) -> None:
        import armctl.kinematics.ik  # noqa: F401  (the methods below take its names from here)

        self._loaded = True
        if self.task == "position+pitch":
            # the IK's own definition of approach pitch: its approach axis (TCP frame), its 'up'
            # and the base axis point, read from its compiled model of this chain
            from armctl.kinematics.ik.model import KinModel

            model = KinModel.from_chain(self.chain)
            approach = getattr(model, "approach", None)
            if approach is None:  # older layout of the IK package: the helper computes it
                from armctl.kinematics.ik.tasks import approach_axis

                approach = approach_axis(model)
            up = getattr(model, "up", None)
            if up is None:
                up = np.array([0.0, 0.0, 1.0])
            self._pitch_args = (np.asarray(approach, dtype=float), np.asarray(up, dtype=float),
                                np.asarray(model.points0[0], dtype=float).copy())

    def warm_up(self, q: np.ndarray, T_base: np.ndarray) -> None:
        """Import and compile the IK now (one solve where the arm stands), so the first key
        press does not pay for it inside a control tick."""
        self.solve(self.ref_at(q, T_base), q)

    def pitch_of(self, T_base: np.ndarray) -> float:
        """Approach pitch (rad) of a base-frame TCP pose, as the IK defines it."""
        if not self._loaded:
            self._load()
        from armctl.kinematics.ik import pitch_of

        assert self._pitch_args is not None
        return float(pitch_of(self._base @ T_base, *self._pitch_args))

    def ref_at(self, q: np.ndarray, T_base: np.ndarray) -> JogRef:
        """The reference of the arm standing at joints ``q`` with TCP pose ``T_base``."""
        if self.task != "position+pitch":
            return JogRef(np.array(T_base, dtype=float))
        roll = None if self.roll_joint is None else float(q[self.roll_joint])
        return JogRef(np.array(T_base, dtype=float), self.pitch_of(T_base), roll)

    def moved(self, ref: JogRef, d: np.ndarray, R_frame: np.ndarray) -> JogRef:
        """``ref`` moved by increment ``d`` (dx dy dz droll dpitch dyaw) in the frame ``R_frame``.

        Reduced tasks: pitch and roll are the arm's own (approach pitch, wrist-roll joint), the
        same in every frame.
        """
        if self.task == "pose":
            return JogRef(apply_increment(ref.T, d, R_frame))
        T = np.array(ref.T)
        T[:3, 3] = ref.T[:3, 3] + R_frame @ d[:3]
        pitch = None if ref.pitch is None else ref.pitch + float(d[4])
        roll = None if ref.roll is None else ref.roll + float(d[3])
        return JogRef(T, pitch, roll)

    def toward(self, ref: JogRef, T_target: np.ndarray, q: np.ndarray, max_linear: float,
               max_angular: float) -> JogRef | None:
        """``ref`` moved toward the base-frame TCP pose ``T_target`` by at most ``max_linear``
        (m) and ``max_angular`` (rad), in what the task serves: the whole pose (6+ DOF), the
        position with the target's approach pitch and, on 5-DOF arms, the roll of the tool
        about the wrist-roll joint's axis (its yaw is free: it follows from the base angle),
        or the position alone. ``q``: the joints ``ref`` stands at. None when there already."""
        T = np.array(ref.T, dtype=float)
        dp = np.asarray(T_target, dtype=float)[:3, 3] - T[:3, 3]
        dp *= min(1.0, max_linear / max(float(np.linalg.norm(dp)), 1e-12))
        T[:3, 3] += dp
        moved = float(np.linalg.norm(dp)) > 1e-6
        if self.task == "pose":
            w = log3(T[:3, :3].T @ T_target[:3, :3])  # tool frame, rad
            angle = float(np.linalg.norm(w))
            if angle > 1e-5:
                T[:3, :3] = T[:3, :3] @ exp3(w * min(1.0, max_angular / angle))
                moved = True
            return JogRef(T) if moved else None
        if self.task != "position+pitch":
            return JogRef(T, ref.pitch, ref.roll) if moved else None
        pitch, roll = ref.pitch, ref.roll
        if pitch is not None:
            d = float(np.clip(self.pitch_of(T_target) - pitch, -max_angular, max_angular))
            moved = moved or abs(d) > 1e-5
            pitch += d
        if roll is not None and self.roll_joint is not None:
            # the roll the handle asks for: its turn about the wrist-roll axis, in tool axes
            axis_world = np.asarray(self.chain.jacobian(q), dtype=float)[3:, self.roll_joint]
            R_world = self._base[:3, :3] @ ref.T[:3, :3]
            axis_tool = R_world.T @ axis_world
            axis_tool /= max(float(np.linalg.norm(axis_tool)), 1e-12)
            w = log3(ref.T[:3, :3].T @ T_target[:3, :3])
            d = float(np.clip(w @ axis_tool, -max_angular, max_angular))
            moved = moved or abs(d) > 1e-5
            roll += d
        return JogRef(T, pitch, roll) if moved else None

    def swung(self, ref: JogRef, angle: float) -> JogRef:
        """``ref`` turned by ``angle`` (rad) about base z (pitch and roll are unchanged by it)."""
        return replace(ref, T=swing(ref.T, angle))

    def followed(self, asked: JogRef, T_reached: np.ndarray) -> JogRef:
        """The reference after a committed solve: what was asked, with the rotation the arm
        actually has where the task leaves it free (so tool-frame axes follow the real tool)."""
        if self.task == "pose":
            return asked
        T = np.array(T_reached, dtype=float)
        T[:3, 3] = asked.T[:3, 3]
        return replace(asked, T=T)

    def solve(self, ref: JogRef, seed: np.ndarray) -> Solution:
        """Joints that reach ``ref``, warm-started from ``seed`` (no restarts: no branch jumps)."""
        if not self._loaded:
            self._load()
        from armctl.kinematics.ik import IKTarget, solve_ik

        T_world = self._base @ ref.T
        if self.task == "pose":
            target: IKTargetLike = T_world
        elif self.task == "position+pitch":
            target = IKTarget(position=T_world[:3, 3].copy(), pitch=ref.pitch, roll=ref.roll)
        else:
            target = T_world[:3, 3].copy()
        try:
            res = solve_ik(self.chain, target, seed=seed, task=self.task,
                           tol_position=self.tol_position, tol_orientation=self.tol_orientation,
                           restarts=0, explain=False)
            message = str(res.message or "") if res.success else self._why(target, seed)
        except (ValueError, ArithmeticError) as exc:  # a malformed target: refuse, never crash
            return Solution(np.asarray(seed, dtype=float), False, str(exc))
        return Solution(np.asarray(res.q, dtype=float), bool(res.success), message,
                        float(res.position_error), float(res.orientation_error))

    def _why(self, target: IKTargetLike, seed: np.ndarray) -> str:
        """The IK's diagnosis of a refused target, for the status line. It costs a few solves,
        so it is remembered for the last targets: a key held against a boundary (the same
        few candidates every tick) pays for it once."""
        pos = getattr(target, "position", target)
        key = (tuple(np.round(np.asarray(pos, dtype=float).ravel(), 4)),
               getattr(target, "pitch", None), getattr(target, "roll", None))
        why = self._why_cache.get(key)
        if why is None:
            from armctl.kinematics.ik import diagnose

            diag = diagnose(self.chain, target, task=self.task, seed=seed)
            why = diag.message if diag is not None else "no IK solution from here"
            if len(self._why_cache) >= 16:
                self._why_cache.clear()
            self._why_cache[key] = why
        return why
