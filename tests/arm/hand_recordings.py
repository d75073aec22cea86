"""Recordings as hands and loaded computers make them: jittery clocks, tick-grid positions,
lost samples (shared by the fit and playback tests)."""

from __future__ import annotations

import math

import numpy as np

TICK = 2 * math.pi / 4096  # one step of a 12-bit encoder (rad)
V_MAX = np.array([2.0, 1.5, 1.5])
A_MAX = np.array([6.0, 4.0, 4.0])


def wave(t: np.ndarray) -> np.ndarray:
    """A slow hand motion over 3 s: starts and ends at rest (rad)."""
    s = np.clip(t / 3.0, 0.0, 1.0)
    w = 0.5 - 0.5 * np.cos(2 * np.pi * s)
    return np.stack([0.5 * w, -0.2 * w, 0.3 * np.sin(np.pi * s) ** 2], axis=-1)


def hand_recording(seed: int = 0, *, jitter: float = 0.004, lost: tuple[int, ...] = (40, 41, 90)
                   ) -> tuple[np.ndarray, np.ndarray]:
    """50 Hz samples of :func:`wave` as a loaded computer records them: timestamps off by
    up to ``jitter`` s, positions on the tick grid with ±1 tick of noise, ``lost`` samples."""
    rng = np.random.default_rng(seed)
    nominal = np.arange(0.0, 3.0 + 1e-9, 0.02)
    stamp = nominal + rng.uniform(-jitter, jitter, nominal.size)
    stamp[0] = 0.0
    keep = np.ones(nominal.size, bool)
    keep[list(lost)] = False
    q = np.round(wave(nominal[keep]) / TICK + rng.integers(-1, 2, (keep.sum(), 3))) * TICK
    return stamp[keep], q
