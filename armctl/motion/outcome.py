"""How a motion ends: settled at its end, or held short of it, and by which rule.

Every motion loop is bounded by ``duration + safety.settle_timeout`` (s): it never waits
for an end it cannot reach. What held a joint short is named by one of :data:`RULES`:

* rules of the safety chain (``soft_limit``, ``step_limit``) and of the workspace
  (``table``, ``base_keepout``, ``workspace_box``) and the collision clearance
  (``collision``): they keep the *goal* from where the plan
  wants it. Held more than one control step short for longer than ``settle_timeout``, the
  motion is stopped with a :class:`~armctl.errors.HeldShortError` naming the rule;
* ``blocked``: the goal arrived but the joint did not follow it (an obstacle, a sagging
  joint), by less than the following-error limit: the motion ends at its bound, unsettled;
* ``rate``: the goal was still on its way at the bound (it lagged after a rule let go);
* ``object``: the gripper closed on something (its goal stops ahead of the fingers).

Units: SI (rad, m for prismatic joints, s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from armctl.motion.executor import MotionStats, TickResult

RULES = {
    "soft_limit": "its soft limit (joints[].soft_limits)",
    "step_limit": "the step limiter (safety.max_step_per_tick)",
    "table": "the table plane (safety.table_z)",
    "base_keepout": "the keep-out around the base (safety.base_keepout)",
    "workspace_box": "the workspace box (safety.workspace)",
    "collision": "the collision clearance ([collision].clearance)",
    "blocked": "not following its goal (blocked or sagging)",
    "rate": "its velocity and acceleration limits (still on its way)",
    "object": "an object between the fingers",
}
# rules that hold the goal itself short: the motion stops on them (HeldShortError)
STOPPING = ("soft_limit", "step_limit", "table", "base_keepout", "workspace_box", "collision")
_ADVICE = {
    "soft_limit": "The trajectory leaves the soft limits: plan it with the Arm's moves, "
                  "which check them before moving",
    "step_limit": "The step limit (safety.max_step_per_tick x control_rate_hz) is slower "
                  "than this joint's max_velocity: raise the one or lower the other",
    "table": "The path crosses the table plane: plan one that stays above it",
    "base_keepout": "The path enters the keep-out around the base: plan one around it",
    "workspace_box": "The path leaves the workspace box: plan one inside it",
    "collision": "The path brings two shapes closer than the clearance: plan one around them",
}
GRACE_TICKS = 5  # a rule that lets go for fewer ticks than this still holds the goal


def amount(joint_type: str, value: float) -> str:
    """``value`` (rad or m) with its unit, as a message shows it."""
    if joint_type == "prismatic":
        return f"{value * 1000.0:.1f} mm"
    return f"{math.degrees(value):.1f} deg"


class HeldShortWatch:
    """Which rule holds which joint's goal short of what the plan wants, and since when.

    A joint is *held* while a rule (a non-rate clamp of its goal, or a workspace refusal)
    keeps touching it (within :data:`GRACE_TICKS`) and its goal is more than ``margin``
    (per joint: one control step, SI) from the wanted value. ``limit_s``: how long a hold
    may last before :meth:`overdue` names it.
    """

    def __init__(self, names: Sequence[str], margin: np.ndarray, dt: float,
                 limit_s: float) -> None:
        self.names = tuple(names)
        self.margin = np.asarray(margin, dtype=float)
        self.grace = GRACE_TICKS * float(dt)
        self.limit_s = float(limit_s)
        self.since: dict[int, float] = {}  # joint -> clock time its hold began
        self.touched: dict[int, float] = {}  # joint -> clock time a rule last touched it
        self.rule: dict[int, str] = {}  # joint -> the last rule that touched it
        self.why: str = ""  # the workspace's words for its last refusal

    def update(self, now: float, wanted: np.ndarray, res: TickResult) -> None:
        """Feed one tick: ``wanted`` (what the plan asked), ``res`` (a TickResult)."""
        index = {n: i for i, n in enumerate(self.names)}
        rules: dict[int, str] = {}
        for c in res.clamps:
            if c.rule != "rate" and c.joint in index:
                rules[index[c.joint]] = "step_limit" if c.rule == "step" else c.rule
        gap = np.abs(np.asarray(wanted, dtype=float) - res.goal)
        if res.refused:
            self.why = res.refused
            for i in range(len(self.names)):
                rules[i] = getattr(res, "refused_rule", None) or "workspace_box"
        for i, rule in rules.items():
            self.rule[i] = rule
            self.touched[i] = now
        for i in range(len(self.names)):
            if gap[i] > self.margin[i] and now - self.touched.get(i, -math.inf) <= self.grace:
                self.since.setdefault(i, now)
            else:
                self.since.pop(i, None)

    def current_rule(self, i: int, now: float) -> str:
        """The rule holding joint ``i`` now (one that touched it within ``limit_s``), else
        ``"rate"``: its goal is only lagging."""
        recent = now - self.touched.get(i, -math.inf) <= self.limit_s
        return self.rule[i] if recent and i in self.rule else "rate"

    def overdue(self, now: float) -> int | None:
        """The first joint held for ``limit_s`` or longer, else None."""
        late = [i for i, t in self.since.items() if now - t >= self.limit_s - 1e-9]
        return min(late) if late else None


def judge(stats: MotionStats, names: Sequence[str], end: np.ndarray, res: TickResult,
          tolerance: float,
          watch: HeldShortWatch, now: float) -> None:
    """Fill ``stats`` (a MotionStats) with how the motion ended at clock time ``now``, its
    last tick ``res``: ``final_errors`` per joint, and for each joint short of ``end`` by
    more than ``tolerance``, ``held`` (the rule)."""
    goal = res.goal
    err = np.abs(np.asarray(res.present, dtype=float) - end)
    stats.final_errors = {n: float(e) for n, e in zip(names, err)}
    stats.final_error = float(np.max(err)) if err.size else 0.0
    held = {}
    for i, name in enumerate(names):
        if err[i] <= tolerance:
            continue
        if abs(float(goal[i]) - float(end[i])) <= tolerance:
            held[name] = "blocked"
        else:
            held[name] = watch.current_rule(i, now)
    stats.held = held


def describe(stats: MotionStats, names: Sequence[str], types: Sequence[str]) -> str:
    """One sentence: which joints ended short of the end, by how much and why."""
    parts = []
    for name, rule in stats.held.items():
        t = types[list(names).index(name)]
        parts.append(f"{name} {amount(t, stats.final_errors[name])} short "
                     f"({RULES.get(rule, rule)})")
    return "ended unsettled: " + "; ".join(parts) if parts else ""


def held_message(joint: str, joint_type: str, rule: str, gap: float, held_for: float,
                 limit_s: float, why: str = "") -> str:
    """The words of a HeldShortError: the joint, the rule, how far, how long, what to do."""
    detail = f" ({why})" if why and rule in ("table", "base_keepout", "workspace_box",
                                                "collision") else ""
    return (f"motion stopped: joint {joint} was held {amount(joint_type, gap)} short of its "
            f"planned goal by {RULES.get(rule, rule)}{detail} for {held_for:.2f} s (longer "
            f"than safety.settle_timeout = {limit_s:g} s); the arm holds where it is. "
            f"{_ADVICE.get(rule, '')}")
