"""Reachable workspace, sampled from the joint limits (numpy only).

Sampling is deterministic (a seeded generator): the same config gives the same picture.
Joint vectors are drawn uniformly inside the limits; that is *not* uniform in space, so
the pictures show occupancy (which cells any sample reached) rather than trusting the
density. With an approach pitch, only samples whose tool approach axis lies within
``pitch_tol`` of it are kept. To make a narrow band affordable, each random joint vector
first has its last four joints corrected by a few Gauss-Newton steps towards
the asked pitch; the final filter on the true pitch of every sample still
decides, so the correction only raises the yield, never admits a wrong sample. Batches
are drawn until enough samples are found (or a cap is hit).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from armctl.errors import ArgumentError
from armctl.viz.batch_fk import BatchFK
from armctl.viz.geometry import (
    ORIGIN_XY,
    approach_pitch,
    axis_centre,
    frames_in_base,
    radial,
    tool_axis,
)

DEFAULT_SAMPLES = 40_000
DEFAULT_PITCH_TOL = np.radians(5.0)
_BATCH = 50_000
_MAX_DRAWN = 400_000  # cap on joint vectors drawn when hunting for a narrow pitch band


def grid_bins(n: int) -> int:
    """Grid resolution for n samples: a few samples per occupied cell, 40..160 cells."""
    return int(np.clip(np.sqrt(n / 2.0), 40, 160))


def _dilate(mask: np.ndarray) -> np.ndarray:
    """Binary dilation by one cell (8-neighbourhood)."""
    padded = np.pad(mask, 1)
    out = np.zeros_like(mask)
    h, w = mask.shape
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            out |= padded[dy : dy + h, dx : dx + w]
    return out


def close_mask(mask: np.ndarray) -> np.ndarray:
    """Morphological closing by one cell: fills the pin holes that finite sampling leaves
    inside a reachable region without growing its outline."""
    return ~_dilate(~_dilate(mask))


@dataclass(frozen=True)
class Grid:
    """Occupancy of a 2D view: ``counts[i, j]`` samples in cell (x bin i, y bin j);
    ``occupied`` the cells reached (pin holes closed). Edges in metres."""

    counts: np.ndarray
    occupied: np.ndarray
    x_edges: np.ndarray
    y_edges: np.ndarray

    @classmethod
    def of(cls, x: np.ndarray, y: np.ndarray, extent, bins: int) -> Grid:
        (x0, x1), (y0, y1) = extent
        counts, xe, ye = np.histogram2d(x, y, bins=bins, range=[[x0, x1], [y0, y1]])
        return cls(counts, close_mask(counts > 0), xe, ye)

    def contains(self, x: float, y: float) -> bool:
        """True when (x, y) falls in an occupied cell."""
        i = int(np.searchsorted(self.x_edges, x, side="right")) - 1
        j = int(np.searchsorted(self.y_edges, y, side="right")) - 1
        if not (0 <= i < self.counts.shape[0] and 0 <= j < self.counts.shape[1]):
            return False
        return bool(self.occupied[i, j])


@dataclass(frozen=True)
class Workspace:
    """Tool positions reachable within the joint limits (base frame, metres).

    ``points`` are all samples; ``task_points`` the ones that also satisfy the pitch task
    (equal to ``points`` when no pitch was asked). ``shoulder`` is (r, z) of the centre of
    the reach circles in the side view; ``reach``/``dead_zone`` are the largest/smallest
    distance of a sample from it; ``reach_xy``/``dead_zone_xy`` the same horizontally from
    the arm's vertical axis at ``centre`` (top view; see
    :func:`armctl.viz.geometry.axis_centre`). Side-view r is measured from that axis too.
    """

    points: np.ndarray
    task_points: np.ndarray
    task_q: np.ndarray  # (len(task_points), dof) the joint vectors behind task_points
    pitch: float | None
    pitch_tol: float
    drawn: int
    shoulder: tuple[float, float]
    reach: float
    dead_zone: float
    reach_xy: float
    dead_zone_xy: float
    centre: np.ndarray = field(default_factory=ORIGIN_XY.copy)

    @property
    def task_fraction(self) -> float:
        """Share of drawn joint vectors that satisfy the task (1.0 without a task)."""
        return len(self.task_points) / max(self.drawn, 1)

    def top_extent(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Square (x, y) window around the arm's axis holding every sample (m)."""
        pad = 0.08 * self.reach_xy + 1e-3
        half = float(np.max(np.abs(self.points[:, :2] - self.centre))) + pad
        cx, cy = self.centre
        return (cx - half, cx + half), (cy - half, cy + half)

    def side_extent(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(r, z) window holding every sample (m), r from the arm's axis (≥ 0) outwards."""
        pad = 0.08 * self.reach_xy + 1e-3
        rho = radial(self.points, self.centre)
        z = self.points[:, 2]
        return ((-pad, float(rho.max()) + pad), (float(z.min()) - pad, float(z.max()) + pad))

    def top_grid(self, task: bool = True) -> Grid:
        """Occupancy seen from above (x, y) of the task samples (or of all with task=False)."""
        pts = self.task_points if task else self.points
        return Grid.of(pts[:, 0], pts[:, 1], self.top_extent(), grid_bins(len(pts)))

    def side_grid(self, task: bool = True) -> Grid:
        """Occupancy in the side view (r = horizontal distance from the arm's axis, z)."""
        pts = self.task_points if task else self.points
        return Grid.of(radial(pts, self.centre), pts[:, 2], self.side_extent(),
                       grid_bins(len(pts)))

    def explain(self, target: np.ndarray) -> tuple[bool, str]:
        """Is ``target`` (base frame, m) in the sampled region (in both the top and the side
        occupancy, as the picture shows it)? And a sentence saying why not: beyond the reach,
        inside the dead zone, reachable only at another pitch, or outside the joint limits."""
        t = np.asarray(target, dtype=float).reshape(3)
        rho = float(radial(t, self.centre))
        d_sh = float(np.hypot(rho - self.shoulder[0], t[2] - self.shoulder[1]))
        where = f"target ({t[0] * 1000:.0f}, {t[1] * 1000:.0f}, {t[2] * 1000:.0f}) mm"

        def inside(task: bool) -> bool:
            return (len(self.task_points if task else self.points) > 0
                    and self.top_grid(task).contains(t[0], t[1])
                    and self.side_grid(task).contains(rho, t[2]))

        if inside(True):
            return True, f"{where}: inside the sampled workspace"
        if d_sh > self.reach:
            return False, (f"{where}: out of reach — {d_sh * 1000:.0f} mm from the shoulder, "
                           f"reach {self.reach * 1000:.0f} mm")
        if d_sh < self.dead_zone:
            return False, (f"{where}: inside the dead zone — {d_sh * 1000:.0f} mm from the "
                           f"shoulder, closest reachable {self.dead_zone * 1000:.0f} mm")
        if self.pitch is not None and inside(False):
            return False, (f"{where}: reachable, but not at approach pitch "
                           f"{np.degrees(self.pitch):.0f}°")
        return False, f"{where}: outside the sampled workspace (the joint limits forbid it)"


def shoulder_point(chain) -> tuple[float, float]:
    """(r, z) in the arm plane of the first joint whose axis is not vertical, at the middle
    of the limits: the centre of the reach sphere of yaw-plus-planar arms."""
    q = np.asarray(chain.limits, dtype=float).mean(axis=1)
    frames = frames_in_base(chain, np.asarray(chain.fk_frames(q), dtype=float))
    axes = np.asarray(getattr(chain, "axes", np.tile([0.0, 0.0, 1.0], (chain.dof, 1))))
    pick = min(2, chain.dof)
    for i in range(chain.dof):
        world_axis = frames[i + 1][:3, :3] @ axes[i]
        if abs(world_axis[2]) < 0.99:
            pick = i + 1
            break
    p = frames[pick][:3, 3]
    return float(radial(p, axis_centre(chain))), float(p[2])


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


STEER_JOINTS = 4  # the last joints moved to steer a sample towards the asked pitch


def _steer_pitch(chain, fk: BatchFK, Q: np.ndarray, tool: np.ndarray, pitch: float,
                 tol: float, lim: np.ndarray, pitch_of, steps: int = 6) -> np.ndarray:
    """Move the last STEER_JOINTS columns of ``Q`` (in place, within limits) towards
    approach ``pitch``; ``tool``: the TCP poses (base frame) at ``Q``. Returns the TCP poses
    at the steered ``Q``.

    Each step is a minimum-norm Gauss-Newton step on the scalar pitch error, with the
    gradient over those joints taken numerically per sample (a spherical wrist's gradient
    varies from sample to sample), applied only to the samples still off by more than a
    quarter of ``tol`` and still improving. Four joints (the wrist plus one arm joint on
    6/7-DOF arms, all but the base yaw on 5-DOF desk arms) was the cheapest choice per kept
    sample across the bundled arms: fewer leave wrists stuck at their limits, more cost
    more FK per step. The base yaw is never moved (it does not change the pitch).
    """
    h = 1e-4
    joints = list(range(max(0, chain.dof - STEER_JOINTS), chain.dof))
    tool = tool.copy()
    err = _wrap(pitch_of(tool) - pitch)
    active = np.flatnonzero(np.abs(err) > 0.25 * tol)
    for _ in range(steps):
        if active.size == 0:
            break
        Qa, ea = Q[active], err[active]
        grad = np.empty((active.size, len(joints)))
        for k, j in enumerate(joints):
            Qh = Qa.copy()
            Qh[:, j] += h
            grad[:, k] = _wrap(pitch_of(frames_in_base(chain, fk.tool(Qh))) - pitch - ea) / h
        norm2 = np.einsum("ij,ij->i", grad, grad)
        scale = np.where(norm2 > 1e-6, ea / np.where(norm2 > 1e-6, norm2, 1.0), 0.0)
        for k, j in enumerate(joints):
            step = np.clip(scale * grad[:, k], -0.5, 0.5)
            Qa[:, j] = np.clip(Qa[:, j] - step, lim[j, 0], lim[j, 1])
        Q[active] = Qa
        tool[active] = frames_in_base(chain, fk.tool(Qa))
        new = _wrap(pitch_of(tool[active]) - pitch)
        err[active] = new
        # keep stepping the samples still off that improved; the others are stuck at a limit
        active = active[(np.abs(new) > 0.25 * tol) & (np.abs(new) < 0.9 * np.abs(ea))]
    return tool


def sample_workspace(chain, n: int = DEFAULT_SAMPLES, *, pitch: float | None = None,
                     pitch_tol: float = DEFAULT_PITCH_TOL, seed: int = 0,
                     batch: BatchFK | None = None, keep=None) -> Workspace:
    """Sample ``n`` joint vectors inside ``chain.limits`` and return where the tool went.

    ``keep``: joint vectors (k, dof) -> a (k,) bool mask of the ones to keep (e.g. those that
    do not collide with themselves, :class:`armctl.motion.safety.CollisionGuard`); the others
    are drawn again as if they had never been.

    ``pitch`` (rad, see :func:`armctl.viz.geometry.approach_pitch`; the approach axis is
    :func:`armctl.viz.geometry.tool_axis`) restricts the task points to tool poses
    approaching at that pitch ± ``pitch_tol``; up to ``n`` of those are collected.
    """
    if n < 1:
        raise ArgumentError(f"n (samples) must be at least 1, got {n}")
    fk = batch or BatchFK(chain)
    lim = np.asarray(chain.limits, dtype=float)
    rng = np.random.default_rng(seed)
    axis, centre = tool_axis(chain), axis_centre(chain)

    def pitch_of(tool: np.ndarray) -> np.ndarray:
        return approach_pitch(tool, axis, centre)

    all_pts: list[np.ndarray] = []
    task_pts: list[np.ndarray] = []
    task_qs: list[np.ndarray] = []
    drawn = kept = 0
    while True:
        if pitch is None or kept == 0:
            size = min(_BATCH, n)
        else:  # draw about what the yield so far says is still missing
            size = int(np.clip(1.2 * (n - kept) * drawn / kept, 1000, _BATCH))
        Q = rng.uniform(lim[:, 0], lim[:, 1], size=(size, chain.dof))
        if keep is not None:
            Q = Q[np.asarray(keep(Q), dtype=bool)]
        tool = frames_in_base(chain, fk.tool(Q))
        pts = tool[:, :3, 3]
        drawn += size
        if len(all_pts) * _BATCH < max(n, _BATCH):  # keep the full set bounded
            all_pts.append(pts)
        if pitch is None:
            task_pts.append(pts)
            task_qs.append(Q)
            kept += len(Q)
        else:
            tool = _steer_pitch(chain, fk, Q, tool, pitch, pitch_tol, lim, pitch_of)
            pts = tool[:, :3, 3]
            err = _wrap(pitch_of(tool) - pitch)
            good = np.abs(err) <= pitch_tol
            task_pts.append(pts[good])
            task_qs.append(Q[good])
            kept += int(good.sum())
        if kept >= n or drawn >= min(_MAX_DRAWN, 25 * max(n, 10_000)):
            break
    points = np.concatenate(all_pts)[: max(n, 1)] if pitch is not None else None
    task = np.concatenate(task_pts)[:n]
    task_q = np.concatenate(task_qs)[:n]
    if points is None:
        points = task
    shoulder = shoulder_point(chain)
    rho = radial(points, centre)
    dist = np.hypot(rho - shoulder[0], points[:, 2] - shoulder[1])
    return Workspace(points=points, task_points=task, task_q=task_q, pitch=pitch,
                     pitch_tol=pitch_tol, drawn=drawn, shoulder=shoulder, reach=float(dist.max()),
                     dead_zone=float(dist.min()), reach_xy=float(rho.max()),
                     dead_zone_xy=float(rho.min()), centre=centre)
