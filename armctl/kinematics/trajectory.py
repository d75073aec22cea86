"""Time parameterisation of joint-space and Cartesian motions (pure numpy).

Everything here is a function of numbers: no servo, no clock, no I/O. Units are SI:
joint values in rad (m for prismatic joints), times in s, velocities in units/s,
accelerations in units/s^2, positions in m.

Three kinds of trajectory, all exposing ``duration``, ``start``, ``end`` and
``sample(t) -> q`` (``t`` clamped to ``[0, duration]``):

* :class:`JointMove` - a straight line in joint space from ``q0`` to ``q1``, timed by a
  trapezoidal or minimum-jerk profile so that no joint exceeds its velocity or
  acceleration limit and all joints start and arrive together.
* :class:`PathTrajectory` - a densely sampled joint path (e.g. the IK solutions of a
  Cartesian straight line), timed by a forward/backward pass under per-joint velocity and
  acceleration limits and an optional limit on the path speed (the tool speed).
* :class:`SplineTrajectory` - a C2 cubic spline through timed keyframes, starting and
  ending at rest, uniformly slowed if the requested timing would break a limit.

:func:`line_poses` samples a Cartesian straight line (position lerp, orientation slerp);
:func:`spline_poses` a smooth tool path through keyframe poses (a C2 position spline and
SQUAD in orientation). Both are then solved point by point by the IK and timed by
:func:`time_parameterize_path` under the tool speed and the joint limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from armctl.errors import TrajectoryError
from armctl.kinematics.spatial import axis_angle_to_matrix, matrix_to_axis_angle, rotation_angle_of

# Peak speed and acceleration of the normalised minimum-jerk profile
# s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 over tau in [0, 1].
MINJERK_PEAK_VELOCITY = 1.875
MINJERK_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)

PROFILES = ("minjerk", "trapezoid")


def _as_vector(x: Sequence[float] | np.ndarray, n: int, what: str) -> np.ndarray:
    v = np.asarray(x, dtype=float).reshape(-1)
    if v.size == 1 and n != 1:
        v = np.full(n, float(v[0]))
    if v.shape != (n,):
        raise TrajectoryError(f"{what}: expected {n} values, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise TrajectoryError(f"{what}: values must be finite, got {v.tolist()}")
    return v


def _check_limits(vmax: np.ndarray, amax: np.ndarray) -> None:
    if np.any(vmax <= 0) or np.any(amax <= 0):
        raise TrajectoryError(
            f"velocity and acceleration limits must be > 0, got {vmax.tolist()}, {amax.tolist()}"
        )


# --------------------------------------------------------------------------- scalar profiles


@dataclass(frozen=True)
class Profile:
    """A normalised rest-to-rest profile s(t): s(0)=0, s(T)=1, zero speed at both ends.

    ``kind`` is "minjerk" or "trapezoid"; for a trapezoid ``v_peak``/``accel`` are the
    peak speed (1/s) and acceleration (1/s^2) of s.
    """

    kind: str
    duration: float
    v_peak: float = 0.0
    accel: float = 0.0

    def s(self, t: float | np.ndarray) -> np.ndarray:
        """Progress in [0, 1] at time(s) ``t`` (s)."""
        T = self.duration
        t = np.clip(np.asarray(t, dtype=float), 0.0, T)
        if T <= 0:
            return np.ones_like(t)
        if self.kind == "minjerk":
            tau = t / T
            return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        a, v = self.accel, self.v_peak
        ta = v / a  # time to reach the peak speed
        return np.where(
            t < ta,
            0.5 * a * t * t,
            np.where(t <= T - ta, 0.5 * a * ta * ta + v * (t - ta), 1.0 - 0.5 * a * (T - t) ** 2),
        )

    def ds(self, t: float | np.ndarray) -> np.ndarray:
        """Speed ds/dt (1/s) at time(s) ``t``."""
        T = self.duration
        t = np.clip(np.asarray(t, dtype=float), 0.0, T)
        if T <= 0:
            return np.zeros_like(t)
        if self.kind == "minjerk":
            tau = t / T
            return 30.0 * tau * tau * (1.0 - tau) ** 2 / T
        a, v = self.accel, self.v_peak
        ta = v / a
        return np.where(t < ta, a * t, np.where(t <= T - ta, v, a * (T - t)))


def _check_profile(kind: str) -> None:
    if kind not in PROFILES:
        raise TrajectoryError(f"profile must be one of {PROFILES}, got {kind!r}")


def minimum_profile(
    kind: str, v_max: float, a_max: float, duration: float | None = None
) -> Profile:
    """The fastest profile of ``kind`` moving s from 0 to 1 with |ds| <= v_max, |dds| <= a_max.

    If ``duration`` (s) is given and longer than the minimum, the profile is stretched to
    take exactly that long (same shape, lower speed). A shorter ``duration`` is never
    honoured: the limits win (see :attr:`JointMove.limited`).
    """
    _check_profile(kind)
    if kind == "minjerk":
        t_min = max(MINJERK_PEAK_VELOCITY / v_max, math.sqrt(MINJERK_PEAK_ACCELERATION / a_max))
        return Profile("minjerk", max(t_min, duration or 0.0))
    # Trapezoid (triangle when the peak speed is never reached).
    if v_max * v_max / a_max >= 1.0:  # triangular: accelerate to half way, then brake
        t_min = 2.0 * math.sqrt(1.0 / a_max)
    else:
        t_min = 1.0 / v_max + v_max / a_max
    T = max(t_min, duration or 0.0)
    # Peak speed of a trapezoid with acceleration a_max lasting T: v^2 - a T v + a = 0,
    # smaller root (the larger one would need more than distance 1).
    disc = max(a_max * a_max * T * T - 4.0 * a_max, 0.0)
    v = min((a_max * T - math.sqrt(disc)) / 2.0, v_max)
    a = v * v / (v * T - 1.0) if v * T - 1.0 > 1e-12 else a_max
    return Profile("trapezoid", T, v_peak=v, accel=min(a, a_max) if a > 0 else a_max)


class Trajectory(Protocol):
    """What every timed joint motion here offers the loop that follows it
    (:class:`JointMove`, :class:`PathTrajectory`, :class:`SplineTrajectory`): ``duration``
    (s), ``end`` (the joint values it ends at, rad/m) and ``sample(t)`` (the joint values at
    ``t`` s; an array of times gives one row each)."""

    @property
    def duration(self) -> float: ...

    @property
    def end(self) -> np.ndarray: ...

    def sample(self, t: float | np.ndarray) -> np.ndarray: ...


# --------------------------------------------------------------------------- joint move


@dataclass(frozen=True)
class JointMove:
    """A synchronised straight-line move in joint space, rest to rest.

    ``q(t) = q0 + (q1 - q0) * s(t)``: every joint follows the same normalised profile, so
    all start and arrive together and the path is a straight line in joint space. The
    profile's speed and acceleration are chosen so that
    ``|dq_i/dt| <= v_max_i`` and ``|d2q_i/dt2| <= a_max_i`` for every joint.
    ``limited`` is True when a requested duration was too short and was lengthened;
    ``bound`` names the limit that sets the fastest time: ``("velocity" | "acceleration",
    joint index)`` (None when nothing moves).
    """

    q0: np.ndarray
    q1: np.ndarray
    profile: Profile
    limited: bool = False
    bound: tuple[str, int] | None = None

    @property
    def duration(self) -> float:
        return self.profile.duration

    @property
    def start(self) -> np.ndarray:
        return self.q0

    @property
    def end(self) -> np.ndarray:
        return self.q1

    def sample(self, t: float | np.ndarray) -> np.ndarray:
        """Joint values at time ``t`` (s); an array of times gives shape (len(t), dof)."""
        s = self.profile.s(t)
        return self.q0 + np.multiply.outer(s, self.q1 - self.q0)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Joint velocities at time ``t`` (units/s)."""
        return np.multiply.outer(self.profile.ds(t), self.q1 - self.q0)


def plan_joint_move(
    q0: Sequence[float] | np.ndarray,
    q1: Sequence[float] | np.ndarray,
    v_max: Sequence[float] | np.ndarray,
    a_max: Sequence[float] | np.ndarray,
    *,
    duration: float | None = None,
    profile: str = "minjerk",
) -> JointMove:
    """Plan a synchronised joint move from ``q0`` to ``q1``.

    ``v_max``/``a_max`` are per-joint limits (already scaled by any speed fraction).
    ``duration`` (s) asks for a slower move; a duration shorter than the limits allow
    is lengthened and the result has ``limited=True``.
    """
    q0 = _as_vector(q0, int(np.size(q0)), "start joints")
    n = q0.size
    q1 = _as_vector(q1, n, "target joints")
    vmax = _as_vector(v_max, n, "v_max")
    amax = _as_vector(a_max, n, "a_max")
    _check_limits(vmax, amax)
    _check_profile(profile)
    if duration is not None and not (duration >= 0 and math.isfinite(duration)):
        raise TrajectoryError(f"duration must be a finite number of seconds >= 0, got {duration}")
    delta = np.abs(q1 - q0)
    moving = delta > 1e-12
    if not np.any(moving):  # nothing moves: hold for the requested time
        T = float(duration or 0.0)
        # A trapezoid needs its speed and acceleration even here: the triangle lasting T.
        if T > 0:
            return JointMove(q0, q1, Profile(profile, T, v_peak=2.0 / T, accel=4.0 / T**2))
        return JointMove(q0, q1, Profile(profile, 0.0))
    # Limits of the normalised progress s: joint i moves delta_i * s.
    safe = np.where(moving, delta, 1.0)
    rate_v = np.where(moving, vmax / safe, np.inf)  # the fastest s each joint allows
    rate_a = np.where(moving, amax / safe, np.inf)
    jv, ja = int(np.argmin(rate_v)), int(np.argmin(rate_a))
    sv, sa = float(rate_v[jv]), float(rate_a[ja])
    prof = minimum_profile(profile, sv, sa, duration)
    limited = duration is not None and prof.duration > duration + 1e-9
    # Which limit the fastest profile reaches: the peak speed (velocity) or not (acceleration).
    if profile == "minjerk":
        by_velocity = MINJERK_PEAK_VELOCITY / sv >= math.sqrt(MINJERK_PEAK_ACCELERATION / sa)
    else:
        by_velocity = sv * sv / sa < 1.0  # a trapezoid that reaches its peak speed
    bound = ("velocity", jv) if by_velocity else ("acceleration", ja)
    return JointMove(q0, q1, prof, limited, bound)


# --------------------------------------------------------------------------- sampled path


@dataclass(frozen=True)
class _Timed:
    """Joint ``points`` (N, dof) reached at ``times`` (N,), the first time 0."""

    times: np.ndarray
    points: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def start(self) -> np.ndarray:
        return self.points[0]

    @property
    def end(self) -> np.ndarray:
        return self.points[-1]


@dataclass(frozen=True)
class PathTrajectory(_Timed):
    """A joint path through ``points`` (N, dof) reached at ``times`` (N,), linear between.

    Built by :func:`time_parameterize_path`. Between samples the joints move linearly,
    so dense sampling (a few mm of tool travel per point) keeps the tool on the path.
    """

    def sample(self, t: float | np.ndarray) -> np.ndarray:
        """Joint values at time(s) ``t`` (s), linear interpolation between path points."""
        t_arr = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        out = np.stack(
            [np.interp(t_arr, self.times, self.points[:, j]) for j in range(self.points.shape[1])],
            axis=-1,
        )
        return out


def time_parameterize_path(
    points: Sequence[Sequence[float]] | np.ndarray,
    v_max: Sequence[float] | np.ndarray,
    a_max: Sequence[float] | np.ndarray,
    *,
    path_lengths: Sequence[float] | np.ndarray | None = None,
    max_path_speed: float | None = None,
    max_path_acceleration: float | None = None,
) -> PathTrajectory:
    """Time a joint path so that it starts and ends at rest and respects every limit.

    ``points`` (N, dof) are joint values along the path. ``path_lengths`` (N,) is the
    cumulative length of the tool path (m) at each point, used with ``max_path_speed``
    (m/s, the tool speed limit) and ``max_path_acceleration`` (m/s^2). Without them the
    path parameter is the point index.

    The speed along the path is bounded at each point by every joint's velocity limit
    (through the local slope dq/ds) and the tool speed; a forward then backward pass
    bounds its change by the acceleration limits, so the path can always brake in time.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise TrajectoryError(f"a path needs at least 2 points of shape (N, dof), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise TrajectoryError("path points must be finite (a NaN or inf joint value)")
    n = pts.shape[1]
    vmax = _as_vector(v_max, n, "v_max")
    amax = _as_vector(a_max, n, "a_max")
    _check_limits(vmax, amax)
    if path_lengths is None:
        s = np.arange(pts.shape[0], dtype=float)
    else:
        s = np.asarray(path_lengths, dtype=float).reshape(-1)
        if s.shape != (pts.shape[0],) or np.any(np.diff(s) < 0):
            raise TrajectoryError("path_lengths must be non-decreasing, one per point")
        if not np.all(np.isfinite(s)):
            raise TrajectoryError("path_lengths must be finite (m)")
    ds = np.diff(s)
    dq = np.diff(pts, axis=0)
    # A repeated point (no joint motion, no path progress) is no segment: it would read as a
    # bend and slow the path (to a crawl before a repeated last point). Time the path
    # without it; it is reached at the time of the point before.
    repeated = np.all(np.abs(dq) < 1e-15, axis=1) & ((ds <= 1e-12) | (path_lengths is None))
    if np.all(repeated):  # nothing moves: no time
        return PathTrajectory(np.zeros(pts.shape[0]), pts)
    if np.any(repeated):
        keep = np.concatenate([[True], ~repeated])
        lengths = None if path_lengths is None else s[keep]
        inner = time_parameterize_path(pts[keep], vmax, amax, path_lengths=lengths,
                                       max_path_speed=max_path_speed,
                                       max_path_acceleration=max_path_acceleration)
        return PathTrajectory(inner.times[np.cumsum(keep) - 1], pts)
    # Segments without path progress (pure joint motion) get a tiny length so their joint
    # motion is still timed by the joint limits.
    ds = np.where(ds < 1e-12, 1e-12, ds)
    signed_slope = dq / ds[:, None]  # dq/ds per segment
    slope = np.abs(signed_slope)
    # Speed limit of each segment (in path units per second).
    with np.errstate(divide="ignore"):
        seg_v = np.min(np.where(slope > 0, vmax / slope, np.inf), axis=1)
        seg_a = np.min(np.where(slope > 0, amax / slope, np.inf), axis=1)
    # Curvature: the joints' acceleration also holds a term q'' * sdot^2. Keep half of
    # each joint's acceleration for it by bounding the speed where the slope changes.
    # (The tool's own limits below have no such term: they are honoured in full.)
    seg_a = seg_a / 2.0
    if max_path_speed is not None:
        seg_v = np.minimum(seg_v, max_path_speed)
    if max_path_acceleration is not None:
        seg_a = np.minimum(seg_a, max_path_acceleration)
    seg_v = np.where(np.isfinite(seg_v), seg_v, 1e6)
    seg_a = np.where(np.isfinite(seg_a), seg_a, 1e6)
    m = pts.shape[0]
    v_node = np.empty(m)
    v_node[0] = v_node[-1] = 0.0
    v_node[1:-1] = np.minimum(seg_v[:-1], seg_v[1:])
    if m > 2:
        # |q''| from the signed slopes: a joint that turns back at a point has the largest.
        curv = np.abs(np.diff(signed_slope, axis=0)) / ((ds[:-1] + ds[1:]) / 2.0)[:, None]
        with np.errstate(divide="ignore"):
            v_curv = np.min(np.where(curv > 0, np.sqrt(amax / 2.0 / curv), np.inf), axis=1)
        # Between points the samples move at the segments' mean speeds, so the turn at a
        # point is made at the speed of its neighbours too: bound them alike.
        v_bend = v_curv.copy()
        v_bend[1:] = np.minimum(v_bend[1:], v_curv[:-1])
        v_bend[:-1] = np.minimum(v_bend[:-1], v_curv[1:])
        v_node[1:-1] = np.minimum(v_node[1:-1], v_bend)
    for k in range(m - 1):  # forward: accelerate no faster than allowed
        v_node[k + 1] = min(v_node[k + 1], math.sqrt(v_node[k] ** 2 + 2.0 * seg_a[k] * ds[k]))
    for k in range(m - 2, -1, -1):  # backward: always able to brake
        v_node[k] = min(v_node[k], math.sqrt(v_node[k + 1] ** 2 + 2.0 * seg_a[k] * ds[k]))
    # Within a segment speed changes linearly in time: dt = 2 ds / (v_k + v_k+1). A segment
    # at rest at both ends (a two-point path) speeds up over one half and brakes over the other.
    vsum = v_node[:-1] + v_node[1:]
    rest_to_rest = 2.0 * np.maximum(np.sqrt(ds / seg_a), ds / seg_v)
    dt = np.where(vsum > 0, 2.0 * ds / np.maximum(vsum, 1e-300), rest_to_rest)
    times = np.concatenate([[0.0], np.cumsum(dt)])
    return PathTrajectory(times, pts)


# --------------------------------------------------------------------------- keyframe spline


def _clamped_spline_moments(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Second derivatives at the knots of the C2 cubic spline with zero end slopes."""
    m = t.size
    h = np.diff(t)
    A = np.zeros((m, m))
    rhs = np.zeros((m, *y.shape[1:]))
    A[0, 0], A[0, 1] = 2.0 * h[0], h[0]
    rhs[0] = 6.0 * ((y[1] - y[0]) / h[0])
    A[-1, -1], A[-1, -2] = 2.0 * h[-1], h[-1]
    rhs[-1] = -6.0 * ((y[-1] - y[-2]) / h[-1])
    for i in range(1, m - 1):
        A[i, i - 1], A[i, i], A[i, i + 1] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
        rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1])
    return np.linalg.solve(A, rhs)


@dataclass(frozen=True)
class SplineTrajectory(_Timed):
    """A C2 cubic spline through keyframes ``points`` (M, dof) at ``times`` (M,), at rest at
    both ends; ``moments`` are its second derivatives at the keyframes.

    ``scale`` >= 1 is the factor by which the requested keyframe times were stretched so
    that no joint exceeds its limits (1 when the requested timing was already safe);
    ``bound`` then names the limit that set it: ``("velocity" | "acceleration", joint index)``.
    """

    moments: np.ndarray
    scale: float = 1.0
    bound: tuple[str, int] | None = None

    def _segment(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        last = self.points.shape[0] - 2
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, last)
        return t, i, self.times[i + 1] - self.times[i]

    def sample(self, t: float | np.ndarray) -> np.ndarray:
        """Joint values at time(s) ``t`` (s)."""
        t, i, h = self._segment(t)
        a = (self.times[i + 1] - t) / h
        b = 1.0 - a
        y0, y1 = self.points[i], self.points[i + 1]
        m0, m1 = self.moments[i], self.moments[i + 1]
        hh = (h * h / 6.0)[..., None] if np.ndim(h) else h * h / 6.0
        a_ = a[..., None] if np.ndim(a) else a
        b_ = b[..., None] if np.ndim(b) else b
        return a_ * y0 + b_ * y1 + ((a_**3 - a_) * m0 + (b_**3 - b_) * m1) * hh


def plan_keyframes(
    knots: Sequence[Sequence[float]] | np.ndarray,
    knot_times: Sequence[float] | np.ndarray,
    v_max: Sequence[float] | np.ndarray,
    a_max: Sequence[float] | np.ndarray,
) -> SplineTrajectory:
    """A smooth spline through keyframes, stretched in time until it respects the limits.

    ``knots`` (M, dof) joint values, ``knot_times`` (M,) strictly increasing, the first 0.
    The spline passes through every keyframe without stopping (a "pose script") and is at
    rest at the first and last. If a joint would exceed ``v_max`` or ``a_max`` the whole
    timing is scaled by one factor k (velocity / k, acceleration / k^2) and ``scale = k``.
    """
    y = np.asarray(knots, dtype=float)
    t = np.asarray(knot_times, dtype=float).reshape(-1)
    if y.ndim != 2 or y.shape[0] != t.size or t.size < 2:
        raise TrajectoryError("keyframes: need >= 2 knots of shape (M, dof) and M knot times")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(t))):
        raise TrajectoryError("keyframes and their times must be finite")
    if abs(t[0]) > 1e-12 or np.any(np.diff(t) <= 0):
        raise TrajectoryError(f"keyframe times must start at 0 and increase, got {t.tolist()}")
    n = y.shape[1]
    vmax = _as_vector(v_max, n, "v_max")
    amax = _as_vector(a_max, n, "a_max")
    _check_limits(vmax, amax)
    spline = SplineTrajectory(t, y, _clamped_spline_moments(t, y))
    ratio_v, ratio_a, jv, ja = _limit_ratios(spline, vmax, amax)
    k = max(1.0, ratio_v, math.sqrt(ratio_a))
    if k > 1.0 + 1e-9:
        k *= 1.0 + 1e-9  # the peaks are exact: a margin for rounding only
        ts = t * k
        bound = ("velocity", jv) if ratio_v >= math.sqrt(ratio_a) else ("acceleration", ja)
        spline = SplineTrajectory(ts, y, _clamped_spline_moments(ts, y), scale=k, bound=bound)
    return spline


def _limit_ratios(spline: SplineTrajectory, vmax: np.ndarray,
                  amax: np.ndarray) -> tuple[float, float, int, int]:
    """Worst |velocity| / v_max and |acceleration| / a_max of a keyframe spline, and the
    joints where they are, both exact (no sampling: a short spline's peak speed falls
    between any samples). On each cubic the acceleration is linear in time, so it is
    largest at a keyframe (the moment), and the velocity is quadratic, so it is largest at a
    keyframe or where the acceleration crosses zero inside the piece."""
    per_joint_a = np.max(np.abs(spline.moments) / amax, axis=0)
    per_joint_v = np.max(np.abs(spline_velocity_extremes(spline)), axis=0) / vmax
    jv, ja = int(np.argmax(per_joint_v)), int(np.argmax(per_joint_a))
    return float(per_joint_v[jv]), float(per_joint_a[ja]), jv, ja


def spline_velocity_extremes(spline: SplineTrajectory) -> np.ndarray:
    """Joint velocities (rad/s or m/s) at every place a keyframe spline's velocity can peak,
    shape (3 (M - 1), dof): each piece's start, end, and the instant inside it where the
    acceleration is zero (the start's value again where there is none)."""
    h = np.diff(spline.times)[:, None]
    y, m = spline.points, spline.moments
    m0, m1 = m[:-1], m[1:]
    chord = np.diff(y, axis=0) / h
    v_start = chord - h * (2.0 * m0 + m1) / 6.0
    v_end = chord + h * (m0 + 2.0 * m1) / 6.0
    # y'' = a m0 + (1 - a) m1 with a = (t1 - t) / h: zero at a = m1 / (m1 - m0), inside the
    # piece only where the moments have opposite signs
    inside = m0 * m1 < 0.0
    a = np.where(inside, m1 / np.where(inside, m1 - m0, 1.0), 1.0)
    b = 1.0 - a
    v_mid = chord + h * (-(3.0 * a * a - 1.0) * m0 + (3.0 * b * b - 1.0) * m1) / 6.0
    return np.concatenate([v_start, v_end, np.where(inside, v_mid, v_start)])


def limit_ratios(
    times: np.ndarray, points: np.ndarray, v_max: np.ndarray, a_max: np.ndarray
) -> tuple[float, float, int, int]:
    """Worst velocity and acceleration ratios (to the limits) of timed samples.

    Returns ``(ratio_v, ratio_a, index_v, index_a)``: a ratio > 1 means the samples move a
    joint faster than allowed; the index is the sample where it happens worst.
    """
    t = np.asarray(times, dtype=float)
    q = np.asarray(points, dtype=float)
    if t.size < 2:
        return 0.0, 0.0, 0, 0
    dt = np.diff(t)
    dt = np.where(dt <= 0, 1e-9, dt)
    v = np.diff(q, axis=0) / dt[:, None]
    rv_all = np.max(np.abs(v) / np.asarray(v_max), axis=1)
    if t.size < 3:
        return float(rv_all.max()), 0.0, int(rv_all.argmax()), 0
    dtm = (dt[:-1] + dt[1:]) / 2.0
    a = np.diff(v, axis=0) / dtm[:, None]
    ra_all = np.max(np.abs(a) / np.asarray(a_max), axis=1)
    return float(rv_all.max()), float(ra_all.max()), int(rv_all.argmax()), int(ra_all.argmax()) + 1


# --------------------------------------------------------------------------- Cartesian line


def rotation_angle(R0: np.ndarray, R1: np.ndarray) -> float:
    """Angle (rad) of the rotation taking R0 to R1."""
    return rotation_angle_of(R0.T @ R1)


def line_poses(
    T0: np.ndarray,
    T1: np.ndarray,
    *,
    max_step: float = 0.002,
    max_angle_step: float = math.radians(1.0),
    orientation_length: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Sample the straight line from pose T0 to pose T1 (4x4, m).

    Position is interpolated linearly, orientation by slerp (constant angular speed about
    one axis), both with the same progress s, so the tool arrives in position and in
    orientation together. Samples are at most ``max_step`` (m) and ``max_angle_step``
    (rad) apart. Returns ``(poses (N, 4, 4), path_lengths (N,))`` where the path length
    counts metres of travel plus ``orientation_length`` m per radian of rotation, so a
    pure rotation still has a length (used with the tool speed limit).
    """
    T0 = np.asarray(T0, dtype=float)
    T1 = np.asarray(T1, dtype=float)
    dp = T1[:3, 3] - T0[:3, 3]
    w = matrix_to_axis_angle(T0[:3, :3].T @ T1[:3, :3])
    dist = float(np.linalg.norm(dp))
    angle = float(np.linalg.norm(w))
    n = max(1, math.ceil(dist / max_step), math.ceil(angle / max_angle_step))
    s = np.linspace(0.0, 1.0, n + 1)
    poses = np.repeat(np.eye(4)[None], n + 1, axis=0)
    poses[:, :3, 3] = T0[:3, 3] + np.outer(s, dp)
    for k, sk in enumerate(s):
        poses[k, :3, :3] = T0[:3, :3] @ axis_angle_to_matrix(w * sk)
    length = s * (dist + orientation_length * angle)
    return poses, length


# --------------------------------------------------------------------------- Cartesian spline


def _natural_spline_moments(u: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Second derivatives at the knots of the natural C2 cubic spline (zero curvature at
    both ends) through ``y`` (M, d) at parameters ``u`` (M,)."""
    m = u.size
    h = np.diff(u)
    A = np.zeros((m, m))
    rhs = np.zeros((m, *y.shape[1:]))
    A[0, 0] = A[-1, -1] = 1.0
    for i in range(1, m - 1):
        A[i, i - 1], A[i, i], A[i, i + 1] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
        rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1])
    return np.linalg.solve(A, rhs)


def _cubic(u: np.ndarray, y: np.ndarray, M: np.ndarray, i: int, x: np.ndarray) -> np.ndarray:
    """The cubic of segment ``i`` (between knots i and i+1) at parameters ``x``."""
    h = u[i + 1] - u[i]
    a = ((u[i + 1] - x) / h)[:, None]
    b = 1.0 - a
    return a * y[i] + b * y[i + 1] + ((a**3 - a) * M[i] + (b**3 - b) * M[i + 1]) * (h * h / 6.0)


def _log(R: np.ndarray) -> np.ndarray:
    return matrix_to_axis_angle(R)


def _squad_controls(Rs: np.ndarray, chord: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """SQUAD's inner control rotations for segments of unequal length ``chord``: A_i leaves
    keyframe i, B_i arrives at it, chosen so the rotation rate per unit path length is the
    same on both sides, ω_i = (log(R_iᵀR_i+1) - log(R_iᵀR_i-1)) / (len_i-1 + len_i) (body
    frame), hence continuous; with equal lengths both reduce to Shoemake's
    R_i exp(-(log(R_iᵀR_i+1) + log(R_iᵀR_i-1)) / 4). The ends are their own keyframes."""
    A, B = Rs.copy(), Rs.copy()
    for i in range(1, len(Rs) - 1):
        nxt, prv = _log(Rs[i].T @ Rs[i + 1]), _log(Rs[i].T @ Rs[i - 1])
        w = (nxt - prv) / (chord[i - 1] + chord[i])
        A[i] = Rs[i] @ axis_angle_to_matrix(0.5 * (chord[i] * w - nxt))
        B[i] = Rs[i] @ axis_angle_to_matrix(-0.5 * (chord[i - 1] * w + prv))
    return A, B


def _slerp_body(Ra: np.ndarray, Rb: np.ndarray, h: float) -> np.ndarray:
    return Ra @ axis_angle_to_matrix(h * _log(Ra.T @ Rb))


def _segment_poses(u: np.ndarray, P: np.ndarray, M: np.ndarray, Rs: np.ndarray,
                   S: tuple[np.ndarray, np.ndarray], i: int, chord: float, n: int
                   ) -> np.ndarray:
    """``n`` poses along segment i (after keyframe i, ending exactly on keyframe i+1)."""
    h = np.linspace(0.0, 1.0, n + 1)[1:]
    pts = _cubic(u, P, M, i, u[i] + h * chord)
    out = np.repeat(np.eye(4)[None], n, axis=0)
    for k, hk in enumerate(h[:-1]):
        out[k, :3, :3] = _squad(Rs, S, i, float(hk))
        out[k, :3, 3] = pts[k]
    out[-1, :3, :3], out[-1, :3, 3] = Rs[i + 1], P[i + 1]
    return out


def _squad(Rs: np.ndarray, S: tuple[np.ndarray, np.ndarray], i: int, h: float) -> np.ndarray:
    """SQUAD between keyframes i and i+1 at local progress h in [0, 1] (S = (A, B))."""
    outer = _slerp_body(Rs[i], Rs[i + 1], h)
    inner = _slerp_body(S[0][i], S[1][i + 1], h)
    return _slerp_body(outer, inner, 2.0 * h * (1.0 - h))


@dataclass(frozen=True)
class ToolSpline:
    """Dense samples of a smooth tool path through keyframe poses (see :func:`spline_poses`).

    ``poses`` (N, 4, 4) world poses (m), ``lengths`` (N,) cumulative path length (m of travel
    plus ``orientation_length`` m per rad of rotation, as :func:`line_poses`), ``knots`` (K,)
    the sample index of each keyframe (the first 0, the last N-1).
    """

    poses: np.ndarray
    lengths: np.ndarray
    knots: np.ndarray

    def segment_of(self, index: int) -> tuple[int, float]:
        """(keyframe k, fraction 0..1 of the way from keyframe k to k+1) of sample ``index``."""
        k = int(np.clip(np.searchsorted(self.knots, index, side="right") - 1, 0,
                        len(self.knots) - 2))
        a, b = int(self.knots[k]), int(self.knots[k + 1])
        return k, (index - a) / max(b - a, 1)


def spline_poses(
    keyframes: Sequence[np.ndarray] | np.ndarray,
    *,
    max_step: float = 0.002,
    max_angle_step: float = math.radians(1.0),
    orientation_length: float = 0.1,
) -> ToolSpline:
    """Sample a smooth tool path through keyframe poses (4x4, m), in order.

    Position: the natural C2 cubic spline through the keyframe positions, parameterised by
    the keyframes' distance (chord length, plus ``orientation_length`` m per rad of rotation so
    that a keyframe that only turns the tool still has a length). Orientation: SQUAD (spherical
    quadrangle interpolation) through the keyframe rotations, with the same progress per
    segment as the position, so the tool passes every keyframe in position and orientation
    at once, with a continuous angular velocity. Two keyframes give the straight line.
    Samples are at most ``max_step`` (m) and ``max_angle_step`` (rad) apart.
    """
    Ts = np.asarray(keyframes, dtype=float)
    if Ts.ndim != 3 or Ts.shape[1:] != (4, 4) or len(Ts) < 2:
        raise TrajectoryError(f"a tool spline needs at least 2 keyframe poses (K, 4, 4), got "
                         f"shape {Ts.shape}")
    if not np.all(np.isfinite(Ts)):
        raise TrajectoryError("tool spline keyframes must be finite")
    P, Rs = Ts[:, :3, 3], Ts[:, :3, :3]
    seg_d = np.linalg.norm(np.diff(P, axis=0), axis=1)
    seg_a = np.array([rotation_angle(Rs[i], Rs[i + 1]) for i in range(len(Ts) - 1)])
    chord = seg_d + orientation_length * seg_a
    if np.any(chord < 1e-9):
        k = int(np.argmax(chord < 1e-9))
        raise TrajectoryError(f"tool spline keyframes {k} and {k + 1} are the same pose: drop one")
    u = np.concatenate([[0.0], np.cumsum(chord)])
    M = _natural_spline_moments(u, P) if len(Ts) > 2 else np.zeros_like(P)
    S = _squad_controls(Rs, chord)
    poses: list[np.ndarray] = [Ts[0].copy()]
    knots = [0]
    for i in range(len(Ts) - 1):
        n = max(1, math.ceil(1.25 * seg_d[i] / max_step), math.ceil(seg_a[i] / max_angle_step))
        while True:  # refine until the samples of this segment are close enough
            seg = _segment_poses(u, P, M, Rs, S, i, chord[i], n)
            prev = np.vstack([poses[-1][None], seg[:-1]])
            steps = np.linalg.norm(seg[:, :3, 3] - prev[:, :3, 3], axis=1)
            turns = np.array([rotation_angle(a[:3, :3], b[:3, :3]) for a, b in zip(prev, seg)])
            worst = max(steps.max() / max_step, turns.max() / max_angle_step)
            if worst <= 1.0 + 1e-9 or n > 100_000:
                break
            n = math.ceil(n * worst) + 1
        poses.extend(seg)
        knots.append(len(poses) - 1)
    out = np.array(poses)
    dp = np.linalg.norm(np.diff(out[:, :3, 3], axis=0), axis=1)
    da = np.array([rotation_angle(out[k, :3, :3], out[k + 1, :3, :3])
                   for k in range(len(out) - 1)])
    lengths = np.concatenate([[0.0], np.cumsum(dp + orientation_length * da)])
    return ToolSpline(out, lengths, np.array(knots))
