"""The limits every jog goal must pass: soft limits, workspace, collisions, singularity, rates.

:class:`Guard` judges one candidate step ``q_old → q_new`` (rad / m; TCP positions in the base
frame, m). Each check only refuses a step that makes things *worse* — further past a soft
limit, further out of the workspace (box, table, base keep-out), two shapes of the arm or its
scene within the clearance (:class:`armctl.motion.safety.Scene`), closer to a singularity — so
motion away is always allowed. Soft limits and workspace are the Arm's own rule set
(:class:`armctl.motion.safety.LimitPolicy`) in its "may only move away" mode.
Besides refusals it returns how much to slow down (``need`` > 1: scale the increment by
1 / need): near a soft limit, approaching a singularity, and the joint rate limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from armctl.jog.params import JogParams
from armctl.kinematics.chain import Chain
from armctl.motion.safety import LimitPolicy, SoftLimits, Workspace

LIMIT_SLOW_ZONE = math.radians(8)  # slow down when a joint moving toward a soft limit is this close
LIMIT_SLOW_FLOOR = 0.2  # ... down to this fraction of the set speed
SINGULARITY_DECEL = 150.0  # Jacobian condition number (angular rows scaled by half the reach);
SINGULARITY_HALT = 600.0  # ~p90 and ~p97 of random poses of the shipped 6-DOF arms
SINGULAR_SHARE = 0.25  # a motion with less of its twist along the weakest direction is not
#                        approaching the singularity (it needs no amplified joint speed)


@dataclass(frozen=True)
class Check:
    """The verdict on one step: refused (``code`` set, ``message`` says why) or allowed, with
    ``need`` (scale the increment down by this factor when > 1) and a status ``note``."""

    code: str | None = None
    message: str = ""
    need: float = 1.0
    note: tuple[str, str] | None = None

    @property
    def refused(self) -> bool:
        return self.code is not None


def fmt_joint(v: float, jtype: str) -> str:
    """A joint value in words: degrees, or mm for a prismatic joint."""
    return f"{v * 1000:.1f} mm" if jtype == "prismatic" else f"{math.degrees(v):.1f}°"


class Guard:
    """Soft limits, workspace, singularity and rate checks for one arm (see module doc)."""

    def __init__(self, chain: Chain, params: JogParams) -> None:
        self.chain = chain
        self.p = params
        self.lo = params.soft_limits[:, 0]
        self.hi = params.soft_limits[:, 1]
        limits = SoftLimits(params.joint_names, self.lo.tolist(), self.hi.tolist(),
                            chain.joint_types)
        self.policy = LimitPolicy(limits, Workspace.from_safety(params.safety), params.scene)
        self._L = max(0.5 * float(chain.reach()), 0.05)  # m, scales angular Jacobian rows
        self._cache: tuple[np.ndarray, tuple[float, np.ndarray, np.ndarray]] | None = None

    # -------------------------------------------------------------------- the checks
    def check(self, q_old: np.ndarray, q_new: np.ndarray, p_old: np.ndarray, p_new: np.ndarray,
              *, slowdowns: bool = True) -> Check:
        """Judge the step ``q_old → q_new`` (TCP ``p_old → p_new``). ``slowdowns=False`` skips
        the soft-limit and singularity slow-downs (they are judged once, on the full increment)."""
        names, types = self.p.joint_names, self.chain.joint_types
        j = self.limit_crossing(q_old, q_new)
        if j is not None:
            lim = self.lo[j] if q_new[j] < self.lo[j] else self.hi[j]
            return Check("JOINT_BOUND", f"{names[j]} at its soft limit "
                         f"({fmt_joint(lim, types[j])})")
        ws = self.workspace_violation(p_old, p_new)
        if ws:
            return Check("WORKSPACE_CLAMP", ws)
        hit = self.policy.collision_violation(q_new, start=q_old)
        if hit:  # stops before contact: the clearance is kept (or, in contact, not lessened)
            # a shape at the table is the table's stop, as the tool at the table plane
            table = self.policy.collision_on_table(q_new, q_old)
            return Check("WORKSPACE_CLAMP" if table else "COLLISION", hit)
        dq = q_new - q_old
        need, note = 1.0, None
        sing = self.singularity(q_old, q_new, dq)
        if sing.refused:
            return sing
        if slowdowns and sing.need > need:
            need, note = sing.need, sing.note
        if slowdowns:
            f, j = self.limit_slowdown(q_new, dq)
            if j is not None and 1.0 / f > need:
                need, note = 1.0 / f, ("JOINT_BOUND", f"slowing, {names[j]} near its soft limit")
        ratio, j = self.rate_ratio(dq)
        if ratio > need:
            need = ratio
            if ratio > 1.0:
                note = ("STEP_CLAMPED", f"slowed, {names[j]} at its speed limit")
        return Check(need=need, note=note)

    def limit_crossing(self, q_old: np.ndarray, q_new: np.ndarray) -> int | None:
        """The first joint that ``q_new`` puts past a soft limit further than ``q_old`` was."""
        return self.policy.joint_violation(q_new, start=q_old)

    def clip_goal(self, q_old: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``q`` clipped so no joint is further outside its soft limits than in ``q_old``."""
        return self.policy.clamp(q, start=q_old)[0]

    def workspace_violation(self, p_old: np.ndarray, p_new: np.ndarray) -> str:
        """Words when ``p_new`` leaves the workspace box, goes below the table or into the base
        keep-out (further than ``p_old`` was); "" when allowed."""
        return self.policy.tool_violation(p_new, start=p_old) or ""

    def nearest(self, q: np.ndarray) -> tuple[str, str, float] | None:
        """The closest pair of shapes at joints ``q`` (names, signed distance m), if checked."""
        scene = self.p.scene
        guard = None if scene is None else scene.guard
        return None if guard is None else guard.nearest(q)[0]

    def singularity(self, q_old: np.ndarray, q_new: np.ndarray, dq: np.ndarray) -> Check:
        """Halt or slow a step that heads into a singularity (condition number rising, and a
        real share of the motion along the arm's weakest direction); leaving is always allowed."""
        c_old, J_old, u_weak = self.singular(q_old)
        c_new, J_new, u_new = self._svd(q_new)
        self._cache = (np.array(q_new), (c_new, J_new, u_new))
        # e.g. a 6-DOF arm with its wrist straight can still translate: that needs no wrist speed
        twist = J_old @ dq
        norm = float(np.linalg.norm(twist))
        along = abs(float(u_weak @ twist)) / norm if norm > 1e-12 else 0.0
        if c_new <= c_old or along <= SINGULAR_SHARE:
            return Check()
        if c_new >= SINGULARITY_HALT:
            how = ("at a singularity (arm stretched or folded, or two axes aligned)"
                   if c_new > 1e6 else f"too close to a singularity (condition {c_new:.0f})")
            return Check("HALT_SINGULARITY", f"{how}; move another way or use joint mode")
        if c_new > SINGULARITY_DECEL:
            f = max((SINGULARITY_HALT - c_new) / (SINGULARITY_HALT - SINGULARITY_DECEL), 0.1)
            return Check(need=1.0 / f, note=("DECEL_APPROACHING_SINGULARITY",
                                             f"slowing, near a singularity (condition "
                                             f"{c_new:.0f})"))
        return Check()

    def limit_slowdown(self, q_new: np.ndarray, dq: np.ndarray) -> tuple[float, int | None]:
        """(speed factor, joint) when a moving joint is within its slow zone of a soft limit
        (the last 8° or 10 % of its range); (1, None) otherwise."""
        moving = np.abs(dq) > 1e-12
        if not np.any(moving):
            return 1.0, None
        toward = np.where(dq > 0, self.hi - q_new, q_new - self.lo)
        zone = np.minimum(LIMIT_SLOW_ZONE, 0.1 * (self.hi - self.lo))
        frac = np.where(moving, toward / zone, np.inf)
        j = int(np.argmin(frac))
        if frac[j] >= 1.0:
            return 1.0, None
        return max(float(frac[j]), LIMIT_SLOW_FLOOR), j

    def rate_ratio(self, dq: np.ndarray) -> tuple[float, int]:
        """(worst |dq| / allowed step, that joint): each joint's max velocity × period and the
        per-tick step bound."""
        step_max = np.minimum(self.p.max_velocity * self.p.period, self.p.safety.max_step_per_tick)
        r = np.abs(dq) / step_max
        j = int(np.argmax(r))
        return float(r[j]), j

    # --------------------------------------------------------------- singular values
    def singular(self, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(condition number, scaled Jacobian, its weakest task direction) at joints ``q``.

        The Jacobian's angular rows are scaled by half the reach, so metres and radians weigh
        alike; the weakest direction is the left singular vector of the smallest of its
        ``min(6, dof)`` singular values. The last candidate's answer is reused: it usually is
        the goal the next step starts from.
        """
        cached = self._cache
        if cached is not None and np.array_equal(cached[0], q):
            return cached[1]
        return self._svd(q)

    def _svd(self, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        J = np.asarray(self.chain.jacobian(q), dtype=float).copy()
        J[3:] *= self._L
        U, s, _vt = np.linalg.svd(J, full_matrices=False)
        cond = float(s[0] / s[-1]) if s[-1] > 1e-12 else math.inf
        return cond, J, U[:, -1]
