"""``armctl workspace``: where the tool can go, seen from above and from the side.

Both views show occupancy of a grid (cells any sample reached, shaded by log count), its
boundary, the reach circle and the dead zone. With an approach pitch the region reachable
at that pitch is drawn in colour over the full region in grey: the gap between the two is
exactly where a target at that pitch is refused. An optional target is marked with an X.
"""

from __future__ import annotations

import numpy as np

from armctl.viz.artists import draw_table_side
from armctl.viz.geometry import radial
from armctl.viz.render import DEFAULT_DPI, DEFAULT_SIZE, new_figure
from armctl.viz.sampling import Grid, Workspace


def _occupancy(ax, grid: Grid, *, cmap: str | None, gid: str, flat: str | None = None,
               boundary: str | None = None):
    """Shade the occupied cells of ``grid`` on ``ax`` (log of the count with ``cmap``, or one
    ``flat`` colour) and outline them with ``boundary``."""
    xe, ye = grid.x_edges, grid.y_edges
    extent = (xe[0], xe[-1], ye[0], ye[-1])
    if flat is not None:
        from matplotlib.colors import ListedColormap

        shade = np.ma.masked_equal(grid.occupied.T.astype(float), 0.0)
        img = ax.imshow(shade, origin="lower", extent=extent, cmap=ListedColormap([flat]),
                        interpolation="nearest", aspect="equal", zorder=1)
    else:
        # holes closed by the morphology are shown at the lowest shade, not left blank
        level = np.where(grid.occupied, np.maximum(np.log1p(grid.counts), np.log1p(1.0)), 0.0)
        img = ax.imshow(np.ma.masked_equal(level.T, 0.0), origin="lower", extent=extent,
                        cmap=cmap, interpolation="nearest", aspect="equal", zorder=1)
    img.set_gid(gid)
    if boundary and grid.occupied.any():
        xc, yc = 0.5 * (xe[1:] + xe[:-1]), 0.5 * (ye[1:] + ye[:-1])
        ax.contour(xc, yc, grid.occupied.T.astype(float), levels=[0.5], colors=boundary,
                   linewidths=1.0, zorder=2)


def _circle(ax, centre, radius, **kw):
    from matplotlib.patches import Circle

    patch = Circle(centre, radius, fill=False, **kw)
    ax.add_patch(patch)
    return patch


def _box(ax_top, ax_side, box) -> None:
    """The configured workspace box ([safety].workspace, base frame): its rectangle from
    above, its floor and ceiling in the side view."""
    from matplotlib.patches import Rectangle

    lo, hi = (np.asarray(v, dtype=float) for v in box)
    rect = Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False, color="#ff7f0e",
                     lw=1.5, ls="-", label="workspace box", zorder=5)
    rect.set_gid("box-top")
    ax_top.add_patch(rect)
    for z in (lo[2], hi[2]):
        line = ax_side.axhline(z, color="#ff7f0e", lw=1.5, zorder=5)
        line.set_gid("box-side")
    ax_side.lines[-1].set_label("workspace box z")


def draw_workspace(ws: Workspace, *, title: str | None = None, target=None,
                   table_z: float | None = 0.0, box=None,
                   size: tuple[int, int] = DEFAULT_SIZE, dpi: int = DEFAULT_DPI,
                   window: bool = False):
    """Draw a sampled :class:`Workspace` (top view x/y, side view r/z) and return the Figure.

    ``target``: optional (3,) position in the base frame (m), marked in both views.
    ``box``: optional (min xyz, max xyz) workspace box (base frame, m), drawn in orange.
    """
    fig = new_figure(size, dpi, window=window)
    gs = fig.add_gridspec(1, 2, left=0.06, right=0.98, top=0.84, bottom=0.08, wspace=0.18)
    ax_top = fig.add_subplot(gs[0, 0])
    ax_side = fig.add_subplot(gs[0, 1])
    has_task = ws.pitch is not None
    grey = "#c7c7c7"

    # --- top view -------------------------------------------------------------------
    if has_task:
        _occupancy(ax_top, ws.top_grid(task=False), cmap=None, flat=grey,
                   gid="workspace-top-all")
    if len(ws.task_points):
        _occupancy(ax_top, ws.top_grid(), cmap="viridis", gid="workspace-top",
                   boundary="black")
    centre = tuple(ws.centre)
    _circle(ax_top, centre, ws.reach_xy, color="#d62728", ls="--", lw=1.2,
            label=f"outline {ws.reach_xy * 1000:.0f} mm from the base axis")
    if ws.dead_zone_xy > 0.01 * ws.reach_xy:
        _circle(ax_top, centre, ws.dead_zone_xy, color="#9467bd", ls=":", lw=1.2,
                label=f"dead zone {ws.dead_zone_xy * 1000:.0f} mm")
    ax_top.plot([0], [0], "s", color="black", ms=6)
    (x0, x1), (y0, y1) = ws.top_extent()
    ax_top.set_xlim(x0, x1)
    ax_top.set_ylim(y0, y1)
    ax_top.set_aspect("equal")
    ax_top.set_xlabel("x (m)")
    ax_top.set_ylabel("y (m)")
    ax_top.set_title("top view (base frame)", fontsize=10)
    ax_top.grid(True, alpha=0.3)

    # --- side view (base yaw removed) ------------------------------------------------
    if has_task:
        _occupancy(ax_side, ws.side_grid(task=False), cmap=None, flat=grey,
                   gid="workspace-side-all")
    if len(ws.task_points):
        _occupancy(ax_side, ws.side_grid(), cmap="viridis", gid="workspace-side",
                   boundary="black")
    _circle(ax_side, ws.shoulder, ws.reach, color="#d62728", ls="--", lw=1.2,
            label=f"reach {ws.reach * 1000:.0f} mm from shoulder")
    if ws.dead_zone > 0.01 * ws.reach:
        _circle(ax_side, ws.shoulder, ws.dead_zone, color="#9467bd", ls=":", lw=1.2,
                label=f"dead zone {ws.dead_zone * 1000:.0f} mm")
    ax_side.plot(*ws.shoulder, "o", color="#d62728", ms=5)
    (r0, r1), (z0, z1) = ws.side_extent()
    if table_z is not None:
        z0, z1 = min(z0, table_z - 0.02 * ws.reach), max(z1, table_z + 0.02 * ws.reach)
    ax_side.set_xlim(r0, r1)
    ax_side.set_ylim(z0, z1)
    ax_side.set_aspect("equal")
    if table_z is not None:
        draw_table_side(ax_side, table_z)
    ax_side.set_xlabel("r (m), horizontal distance from the base yaw axis")
    ax_side.set_ylabel("z (m)")
    ax_side.set_title("side view (base yaw removed)", fontsize=10)
    ax_side.grid(True, alpha=0.3)

    if box is not None:
        _box(ax_top, ax_side, box)
    verdict = None
    if target is not None:
        t = np.asarray(target, dtype=float).reshape(3)
        verdict = ws.explain(t)[1]
        (m1,) = ax_top.plot([t[0]], [t[1]], "x", color="#d62728", ms=12, mew=3, zorder=6,
                            label="target")
        (m2,) = ax_side.plot([float(radial(t, ws.centre))], [t[2]], "x", color="#d62728", ms=12,
                             mew=3, zorder=6, label="target")
        m1.set_gid("target-top")
        m2.set_gid("target-side")
    ax_top.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax_side.legend(loc="upper right", fontsize=7, framealpha=0.8)

    sub = f"{len(ws.points)} samples"
    if ws.pitch is not None:  # has_task
        sub = (f"approach pitch {np.degrees(ws.pitch):.0f}° ± {np.degrees(ws.pitch_tol):.0f}°: "
               f"{len(ws.task_points)} of {ws.drawn} joint samples "
               f"({100 * ws.task_fraction:.1f} %) — colour: reachable at this pitch, grey: "
               "reachable at some pitch")
    if verdict:
        sub += "\n" + verdict
    fig.suptitle((title or "reachable workspace") + "\n" + sub, fontsize=10)
    return fig
