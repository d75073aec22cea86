"""``armctl teach plot``: a recorded motion as joint curves over time plus the tool path.

Input is an :class:`armctl.teach_files.Recording` (the JSONL written by ``teach record``).
The tool path comes from the recorded ``xyz`` when present (what the arm reported at the
time), otherwise from ``chain.fk`` of the recorded joints.
"""

from __future__ import annotations

import numpy as np

from armctl.errors import ArgumentError
from armctl.viz.artists import draw_table_side
from armctl.viz.batch_fk import BatchFK
from armctl.viz.geometry import ORIGIN_XY, axis_centre, frames_in_base, radial
from armctl.viz.render import DEFAULT_DPI, new_figure

TEACH_SIZE = (1200, 800)


def tool_path(rec, chain=None) -> np.ndarray:
    """Tool positions (N, 3) in the base frame (m) for every sample of ``rec``."""
    if rec.xyz is not None:
        return np.asarray(rec.xyz, dtype=float)
    if chain is None:
        raise ArgumentError("the recording has no xyz and no chain was given to compute it")
    return frames_in_base(chain, BatchFK(chain).tool(rec.q))[:, :3, 3]


def _joint_scale(kind: str) -> tuple[float, str]:
    return (1000.0, "mm") if kind == "prismatic" else (180.0 / np.pi, "°")


def draw_teach(rec, chain=None, *, title: str | None = None, table_z: float | None = 0.0,
               size: tuple[int, int] = TEACH_SIZE, dpi: int = DEFAULT_DPI,
               window: bool = False):
    """Draw a recording and return the Figure.

    Left: one strip per joint, value against time (degrees or mm), the joint limits of
    ``chain`` drawn as red lines with the forbidden side shaded, samples outside marked;
    plus a strip for the gripper (fraction open) when the recording has one.
    Right: the tool path in 3D (base frame) and in the side view (r from the base yaw axis
    against z), coloured by time, start (circle) and end (square) marked.
    """
    t = np.asarray(rec.t, dtype=float) - float(rec.t[0])
    q = np.asarray(rec.q, dtype=float)
    dof = q.shape[1]
    names = list(rec.joint_names) or [f"j{i + 1}" for i in range(dof)]
    kinds = list(rec.joint_types) or ["revolute"] * dof
    limits = np.asarray(chain.limits, dtype=float) if chain is not None else None
    path = tool_path(rec, chain)

    fig = new_figure(size, dpi, window=window)
    outer = fig.add_gridspec(1, 2, width_ratios=(1.1, 1.0), left=0.07, right=0.98, top=0.92,
                             bottom=0.07, wspace=0.15)
    grip = getattr(rec, "gripper", None)
    rows = dof + (1 if grip is not None else 0)
    strips = outer[0, 0].subgridspec(rows, 1, hspace=0.15)
    right = outer[0, 1].subgridspec(2, 1, height_ratios=(1.3, 1.0), hspace=0.25)
    first = None
    for i in range(dof):
        ax = fig.add_subplot(strips[i, 0], sharex=first)
        first = first or ax
        scale, unit = _joint_scale(kinds[i])
        (line,) = ax.plot(t, q[:, i] * scale, color="#1f77b4", lw=1.3)
        line.set_gid(f"joint-{i}")
        if limits is not None:
            lo, hi = limits[i] * scale
            span = hi - lo
            for lim_v in (lo, hi):
                ax.axhline(lim_v, color="#d62728", lw=1.0, ls="--")
            ax.axhspan(hi, hi + 0.15 * span, color="#d62728", alpha=0.12)
            ax.axhspan(lo - 0.15 * span, lo, color="#d62728", alpha=0.12)
            bad = (q[:, i] < limits[i, 0]) | (q[:, i] > limits[i, 1])
            if bad.any():
                ax.plot(t[bad], q[bad, i] * scale, "x", color="#d62728", ms=4)
            vals = q[:, i] * scale  # keep samples beyond a limit in view
            ax.set_ylim(min(lo - 0.15 * span, vals.min() - 0.05 * span),
                        max(hi + 0.15 * span, vals.max() + 0.05 * span))
        ax.set_ylabel(f"{names[i]}\n({unit})", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        if i < rows - 1:
            ax.tick_params(labelbottom=False)
    if grip is not None:
        ax = fig.add_subplot(strips[dof, 0], sharex=first)
        (line,) = ax.plot(t, np.asarray(grip, dtype=float), color="#9467bd", lw=1.3)
        line.set_gid("gripper")
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel("gripper\n(open)", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    ax.set_xlabel("t (s)")

    colours = t / max(t[-1], 1e-9)
    ax3d = fig.add_subplot(right[0, 0], projection="3d")
    ax3d.plot(path[:, 0], path[:, 1], path[:, 2], color="#999999", lw=0.8)
    ax3d.scatter(path[:, 0], path[:, 1], path[:, 2], c=colours, cmap="plasma", s=4,
                 depthshade=False)
    ax3d.scatter(*path[0], marker="o", s=50, color="#2ca02c", label="start")
    ax3d.scatter(*path[-1], marker="s", s=50, color="#d62728", label="end")
    centre = 0.5 * (path.max(axis=0) + path.min(axis=0))
    half = max(0.5 * float(np.max(path.max(axis=0) - path.min(axis=0))), 0.02) * 1.2
    for setter, c in zip((ax3d.set_xlim, ax3d.set_ylim, ax3d.set_zlim), centre):
        setter(c - half, c + half)
    ax3d.set_box_aspect((1, 1, 1))
    ax3d.set_xlabel("x (m)", fontsize=8)
    ax3d.set_ylabel("y (m)", fontsize=8)
    ax3d.set_zlabel("z (m)", fontsize=8)
    ax3d.tick_params(labelsize=7)
    ax3d.legend(fontsize=7, loc="upper left")
    ax3d.set_title("tool path (base frame)", fontsize=9)

    ax_side = fig.add_subplot(right[1, 0])
    r = radial(path, axis_centre(chain) if chain is not None else ORIGIN_XY)
    (side,) = ax_side.plot(r, path[:, 2], color="#999999", lw=0.8)
    side.set_gid("path-side")
    ax_side.scatter(r, path[:, 2], c=colours, cmap="plasma", s=5, zorder=3)
    ax_side.plot(r[0], path[0, 2], "o", color="#2ca02c", ms=7, zorder=4)
    ax_side.plot(r[-1], path[-1, 2], "s", color="#d62728", ms=7, zorder=4)
    ax_side.plot([0.0], [0.0], "s", color="black", ms=6)
    ax_side.set_aspect("equal", adjustable="datalim")
    ax_side.grid(True, alpha=0.3)
    ax_side.set_xlabel("r (m), from the base yaw axis")
    ax_side.set_ylabel("z (m)")
    ax_side.set_title("tool path, side view (base yaw removed)", fontsize=9)
    if table_z is not None:
        ax_side.autoscale_view()
        draw_table_side(ax_side, table_z)

    arm = rec.arm
    cut = " (last line cut short)" if getattr(rec, "truncated", False) else ""
    fig.suptitle(title or f"recording of {arm}: {len(t)} samples over {t[-1]:.2f} s{cut}",
                 fontsize=11)
    return fig
