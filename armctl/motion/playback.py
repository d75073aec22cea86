"""Plan the playback of a hand-made recording: fit it, refuse only what cannot be followed,
slow what is too fast, and say how much.

The maths (a smoothing B-spline over the recorded time base) is
:mod:`armctl.kinematics.recording_fit`; this module is the policy: which recordings are
refused before moving and with which words. Units: s, rad (m for prismatic joints).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from armctl.errors import JointLimitError, MotionRefusedError
from armctl.kinematics.recording_fit import (
    KNOT_SPACING_S,
    FittedRecording,
    find_discontinuity,
    fit_recording,
    worst_ratios,
)

_SAFETY_MARGIN = 1.01  # stretch 1 % more than the sampled worst case needs


def _sample(t: np.ndarray, since_start: float) -> int:
    """The index of the recorded sample nearest ``since_start`` s after the first."""
    return int(np.argmin(np.abs(np.asarray(t) - t[0] - since_start)))


@dataclass(frozen=True)
class PlaybackPlan:
    """What playing a recording will do: the fitted, timed curve and what it took."""

    trajectory: FittedRecording
    slowdown: float  # >= 1: how much slower than asked the limits make it
    message: str
    bound: tuple[str, int] | None = None  # the limit that slowed it: (kind, joint index)


def plan_playback(t: np.ndarray, q: np.ndarray, names: Sequence[str], v_max: np.ndarray,
                  a_max: np.ndarray, lower: np.ndarray, upper: np.ndarray, *,
                  speed: float = 1.0, joint_types: Sequence[str] | None = None,
                  limit_tolerance: float = 0.01, knot_spacing: float = KNOT_SPACING_S
                  ) -> PlaybackPlan:
    """Fit and time a recording for playback at ``speed`` (1 = as recorded).

    Refuses (:class:`MotionRefusedError`) a discontinuity, naming time and joint, and a
    fitted path that leaves the soft limits ``lower``/``upper`` by more than
    ``limit_tolerance`` (rad / m; within it the path is clamped by the executor) with
    :class:`JointLimitError`. Anything
    too fast is slowed by one factor, reported in ``slowdown`` and ``message``."""
    if not (math.isfinite(speed) and speed > 0):
        raise MotionRefusedError(f"playback speed must be a number > 0, got {speed}")
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    v_max = np.asarray(v_max, dtype=float)
    a_max = np.asarray(a_max, dtype=float)
    n = len(t)
    jump = find_discontinuity(t, q, v_max, joint_types)
    if jump is not None:
        unit = "m" if joint_types and joint_types[jump.joint] == "prismatic" else "deg"
        step = jump.step if unit == "m" else math.degrees(jump.step)
        raise MotionRefusedError(
            f"recording sample {_sample(t, jump.time)} of {n} (t = {jump.time:.3f} s) refused "
            f"before moving: joint {names[jump.joint]} jumps {step:+.3g} {unit} in one "
            "sample, which no hand makes (an encoder glitch or a lost servo?): cut the "
            "recording there or record it again")
    fit = fit_recording(t, q, knot_spacing=knot_spacing).retimed(speed=speed)
    ts = np.linspace(0.0, fit.duration, max(16, int(fit.duration * 200)) + 1)
    path = fit.sample(ts)
    below = path < np.asarray(lower) - limit_tolerance
    above = path > np.asarray(upper) + limit_tolerance
    if below.any() or above.any():
        k, j = np.argwhere(below | above)[0]
        deg = joint_types is None or joint_types[j] != "prismatic"
        f = math.degrees if deg else (lambda v: v)
        unit = "deg" if deg else "m"
        at = ts[k] / fit.time_scale
        raise JointLimitError(
            f"recording sample {_sample(t, at)} of {n} (t = {at:.2f} s) refused before "
            f"moving: joint {names[j]} goes outside its soft limits there (recorded "
            f"{f(q[:, j].min()):.1f}.."
            f"{f(q[:, j].max()):.1f} {unit}, allowed {f(lower[j]):.1f}..{f(upper[j]):.1f} "
            f"{unit}): record it again inside the limits", joint=names[j],
            limits=(float(lower[j]), float(upper[j])))
    rv, ra, t_a, jv, ja = worst_ratios(fit, v_max, a_max)
    slowdown = max(1.0, rv, math.sqrt(ra))
    if slowdown <= 1.0 + 1e-9:
        return PlaybackPlan(fit, 1.0, f"played at speed {speed:g} as recorded")
    slowdown *= _SAFETY_MARGIN
    bound = ("velocity", jv) if rv >= math.sqrt(ra) else ("acceleration", ja)
    why = (f"joint {names[jv]} velocity" if bound[0] == "velocity"
           else f"joint {names[ja]} acceleration at t = {t_a / fit.time_scale:.2f} s")
    return PlaybackPlan(fit.retimed(slowdown=slowdown), slowdown,
                        f"played {slowdown:.2f}x slower than speed {speed:g} to stay within "
                        f"the limits ({why})", bound)
