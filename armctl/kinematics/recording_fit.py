"""Fit a hand-made recording so it can be played back: smooth, at rest at both ends, timed.

A recording made by hand is a list of samples ``(t_i, q_i)``: timestamps that jitter by a few
milliseconds on a loaded computer, positions on the encoder's tick grid (±1 tick of noise),
now and then a lost sample. Finite differences of such samples give accelerations many
times the real ones, although the motion itself is slow. So the samples are not played as
they are: they are fitted by a smoothing cubic B-spline over the recorded time base, which
keeps the motion (knots every ``knot_spacing`` s, finer than a hand moves) and drops the
noise; the fitted curve starts and ends at rest. Its velocity and acceleration are then
exact (derivatives of the spline), and one time-scale factor ``slowdown`` >= 1 stretches
it until no joint exceeds its limits (velocity / k, acceleration / k²).

Only what cannot be followed at all is a discontinuity: a jump between two consecutive
samples that no hand makes (an encoder glitch, a servo that answered for another);
:func:`find_discontinuity` names its time and joint. Playback policy (what is refused,
what is reported) lives in :mod:`armctl.motion.playback`.

Units: seconds, joint units (rad, m for prismatic joints) and their rates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from armctl.errors import TrajectoryError

#: Default spacing of the spline knots (s): a hand's motion lives below ~3 Hz, encoder
#: and timing noise above ~10 Hz; knots every 80 ms keep the first and drop the second.
KNOT_SPACING_S = 0.08

#: A step between two consecutive samples counts as a discontinuity when it is both larger
#: than this (rad for revolute, m for prismatic joints) ...
JUMP_FLOOR = {"revolute": 0.15, "prismatic": 0.015}
#: ... and faster than this many times the joint's velocity limit.
JUMP_SPEED_FACTOR = 10.0




# --------------------------------------------------------------------------- uniform cubic B-spline


def _basis(u: np.ndarray, order: int = 0) -> np.ndarray:
    """The 4 non-zero uniform cubic B-spline weights (or their ``order``-th derivative with
    respect to ``u``) at fractional positions ``u`` in [0, 1]; shape (len(u), 4)."""
    if order == 0:
        return np.stack([(1 - u) ** 3, 3 * u**3 - 6 * u**2 + 4, -3 * u**3 + 3 * u**2 + 3 * u + 1,
                         u**3], axis=-1) / 6.0
    if order == 1:
        return np.stack([-((1 - u) ** 2), 3 * u**2 - 4 * u, -3 * u**2 + 2 * u + 1, u**2],
                        axis=-1) / 2.0
    return np.stack([1 - u, 3 * u - 2, -3 * u + 1, u], axis=-1)


def _locate(t: np.ndarray, t0: float, h: float, intervals: int) -> tuple[np.ndarray, np.ndarray]:
    """Interval index and fractional position of each time on the knot grid."""
    x = (np.asarray(t, dtype=float) - t0) / h
    i = np.clip(np.floor(x).astype(int), 0, intervals - 1)
    return i, x - i


def _solve_banded_spd(diagonals: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve A x = rhs for a symmetric positive definite banded A.

    ``diagonals[k, d]`` holds A[k, k + d] for d = 0..bw (the upper band). A banded
    Cholesky factorisation, so a 10-minute recording (thousands of knots) costs
    milliseconds and little memory."""
    n, w = diagonals.shape
    bw = w - 1
    L = np.zeros_like(diagonals)  # L[k, d] = factor[k + d, k] (lower band, by column)
    for k in range(n):
        lo = max(0, k - bw)
        # Column k of the factor: diagonal then the entries below it.
        s = diagonals[k].copy()
        for j in range(lo, k):
            off = k - j
            # factor[k + d, j] * factor[k, j] for d = 0..bw - off
            m = bw - off + 1
            s[:m] -= L[j, off:off + m] * L[j, off]
        if s[0] <= 0:
            raise np.linalg.LinAlgError("matrix not positive definite")
        piv = math.sqrt(s[0])
        L[k, 0] = piv
        L[k, 1:] = s[1:] / piv
    # Forward: factor y = rhs; backward: factor^T x = y.
    y = np.array(rhs, dtype=float)
    for k in range(n):
        for d in range(1, min(bw, k) + 1):
            y[k] -= L[k - d, d] * y[k - d]
        y[k] /= L[k, 0]
    x = y
    for k in range(n - 1, -1, -1):
        for d in range(1, min(bw, n - 1 - k) + 1):
            x[k] -= L[k, d] * x[k + d]
        x[k] /= L[k, 0]
    return x


# --------------------------------------------------------------------------- the fit


@dataclass(frozen=True)
class Discontinuity:
    """A jump between two consecutive samples that no hand makes."""

    time: float  # s since the start of the recording, at the second sample
    joint: int
    step: float  # rad or m


@dataclass(frozen=True)
class FittedRecording:
    """A recording fitted by a smoothing cubic B-spline, at rest at both ends.

    ``sample(t)`` gives joint values ``t`` s into the playback, which lasts ``duration`` s:
    the recorded duration times ``slowdown / speed``. ``slowdown`` >= 1 is the stretch the
    limits required beyond the asked ``speed`` (1: played as recorded).
    """

    t0: float  # s, recorded time of the first sample
    knot_spacing: float  # s, in recorded time
    intervals: int
    coefficients: np.ndarray  # (intervals + 3, dof)
    recorded_duration: float  # s
    speed: float = 1.0
    slowdown: float = 1.0

    @property
    def time_scale(self) -> float:
        """Playback seconds per recorded second."""
        return self.slowdown / self.speed

    @property
    def duration(self) -> float:
        return self.recorded_duration * self.time_scale

    def _eval(self, t: float | np.ndarray, order: int) -> np.ndarray:
        tr = self.t0 + np.clip(np.asarray(t, dtype=float), 0.0, self.duration) / self.time_scale
        scalar = np.ndim(tr) == 0
        tr = np.atleast_1d(tr)
        i, u = _locate(tr, self.t0, self.knot_spacing, self.intervals)
        w = _basis(u, order)
        c = self.coefficients
        out = (w[:, 0, None] * c[i] + w[:, 1, None] * c[i + 1] + w[:, 2, None] * c[i + 2]
               + w[:, 3, None] * c[i + 3])
        out = out / (self.knot_spacing * self.time_scale) ** order
        return out[0] if scalar else out

    def sample(self, t: float | np.ndarray) -> np.ndarray:
        """Joint values (rad / m) at playback time(s) ``t`` (s)."""
        return self._eval(t, 0)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Joint velocities (rad/s, m/s) at playback time(s) ``t`` (s)."""
        return self._eval(t, 1)

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """Joint accelerations (rad/s², m/s²) at playback time(s) ``t`` (s)."""
        return self._eval(t, 2)

    @property
    def start(self) -> np.ndarray:
        return self.sample(0.0)

    @property
    def end(self) -> np.ndarray:
        return self.sample(self.duration)

    def retimed(self, *, speed: float | None = None, slowdown: float | None = None
                ) -> FittedRecording:
        """The same curve played at another ``speed`` or ``slowdown``."""
        return FittedRecording(self.t0, self.knot_spacing, self.intervals, self.coefficients,
                               self.recorded_duration,
                               self.speed if speed is None else speed,
                               self.slowdown if slowdown is None else slowdown)


def find_discontinuity(t: np.ndarray, q: np.ndarray, v_max: np.ndarray,
                       joint_types: Sequence[str] | None = None) -> Discontinuity | None:
    """The first jump between consecutive samples larger than a hand makes, or None.

    A step counts when it is larger than :data:`JUMP_FLOOR` for its joint type and faster
    than :data:`JUMP_SPEED_FACTOR` times the joint's velocity limit. A gap in time (lost
    samples) is no discontinuity: the step is judged against the time it took."""
    types = list(joint_types or ["revolute"] * q.shape[1])
    floor = np.array([JUMP_FLOOR.get(k, JUMP_FLOOR["revolute"]) for k in types])
    dq = np.abs(np.diff(q, axis=0))
    dt = np.diff(t)[:, None]
    bad = (dq > floor) & (dq > JUMP_SPEED_FACTOR * np.asarray(v_max) * dt)
    if not bad.any():
        return None
    k, j = np.argwhere(bad)[0]
    return Discontinuity(float(t[k + 1] - t[0]), int(j), float(q[k + 1, j] - q[k, j]))


def fit_recording(t: Sequence[float] | np.ndarray, q: Sequence[Sequence[float]] | np.ndarray,
                  *, knot_spacing: float = KNOT_SPACING_S, smoothing: float = 1e-3
                  ) -> FittedRecording:
    """Least-squares cubic B-spline through the samples, at rest at both ends.

    ``t`` (N,) s, increasing; ``q`` (N, dof). Knots every ``knot_spacing`` s (shrunk to fit
    short recordings); ``smoothing`` weights a penalty on the coefficients' second
    differences, which bridges gaps with no samples (lost samples) smoothly. The first and
    last three coefficients are tied, which makes velocity and acceleration zero at both
    ends: the playback starts and stops like a hand does."""
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] != t.size or t.size < 2:
        raise TrajectoryError(f"need >= 2 samples: t (N,), q (N, dof); got {t.shape}, {q.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise TrajectoryError("samples must be finite")
    if np.any(np.diff(t) <= 0):
        raise TrajectoryError("sample times must increase")
    duration = float(t[-1] - t[0])
    intervals = max(1, math.ceil(duration / knot_spacing - 1e-9))
    h = duration / intervals
    n_coef = intervals + 3
    # Reduced unknowns: coefficient k of the spline is unknown idx[k]; 0..2 share one,
    # the last three share one.
    idx = np.clip(np.arange(n_coef) - 2, 0, None)
    idx[-3:] = idx[-3]
    n = int(idx[-1]) + 1
    i, u = _locate(t, t[0], h, intervals)
    w = _basis(u)  # (N, 4)
    cols = idx[i[:, None] + np.arange(4)]  # (N, 4) reduced columns
    bw = 3
    A = np.zeros((n, bw + 1))
    rhs = np.zeros((n, q.shape[1]))
    for a in range(4):
        np.add.at(rhs, cols[:, a], w[:, a, None] * q)
        for b in range(4):
            d = cols[:, b] - cols[:, a]
            keep = d >= 0
            np.add.at(A, (cols[keep, a], d[keep]), w[keep, a] * w[keep, b])
    # Penalty: smoothing * sum over k of (c[k] - 2 c[k+1] + c[k+2])^2, in reduced unknowns.
    lam = smoothing * max(1.0, t.size / n)
    stencil = np.array([1.0, -2.0, 1.0])
    for k in range(n_coef - 2):
        r = idx[k:k + 3]
        for a in range(3):
            for b in range(3):
                if r[b] >= r[a]:
                    A[r[a], r[b] - r[a]] += lam * stencil[a] * stencil[b]
    A[:, 0] += 1e-12  # a sample-free stretch is still determined by the penalty
    x = _solve_banded_spd(A, rhs)
    return FittedRecording(float(t[0]), h, intervals, x[idx], duration)


def worst_ratios(fit: FittedRecording, v_max: np.ndarray, a_max: np.ndarray,
                 per_interval: int = 16) -> tuple[float, float, float, int, int]:
    """Worst |velocity| / v_max and |acceleration| / a_max over the playback, where the
    acceleration is worst (playback s) and the joints: ``(rv, ra, t_a, joint_v, joint_a)``.

    The acceleration of a cubic spline is linear between knots, so its extremes sit on the
    knots, which are among the points judged; the velocity is judged ``per_interval`` times
    between knots."""
    u = np.linspace(0.0, 1.0, per_interval + 1)[:-1]
    knots = np.arange(fit.intervals)[:, None] + u[None, :]
    recorded = np.append(knots.reshape(-1), fit.intervals) * fit.knot_spacing
    ts = recorded * fit.time_scale
    rv_all = np.abs(fit.velocity(ts)) / np.asarray(v_max)
    ra_all = np.abs(fit.acceleration(ts)) / np.asarray(a_max)
    kv = np.unravel_index(int(np.argmax(rv_all)), rv_all.shape)
    ka = np.unravel_index(int(np.argmax(ra_all)), ra_all.shape)
    return (float(rv_all[kv]), float(ra_all[ka]), float(ts[ka[0]]), int(kv[1]), int(ka[1]))
