"""``armctl plot``: one joint vector drawn as a 3D stick figure plus the arm-plane side view."""

from __future__ import annotations

import numpy as np

from armctl.viz import artists
from armctl.viz.geometry import arm_pose, limit_status, reach_estimate, tool_axis
from armctl.viz.render import DEFAULT_DPI, DEFAULT_SIZE, new_figure


def collision_outlines(cfg, q) -> list[np.ndarray]:
    """Outline points (m, base frame) of every ``[[link]]`` collision shape of ``cfg`` at
    joints ``q``: one (n, 3) array per shape, for :func:`draw_pose`'s ``outlines``."""
    from armctl.kinematics.geometry import shape_points

    chain = cfg.chain
    F = np.linalg.solve(chain.base, chain.fk_frames(np.asarray(q, dtype=float)))
    index = {"base": 0, **{n: i + 1 for i, n in enumerate(chain.joint_names)},
             "tool": chain.dof + 1}
    return [shape_points(s, F[index[lk.joint]]) for lk in cfg.collision.links for s in lk.shapes]


def draw_pose(chain, q, *, soft_limits=None, table_z: float | None = 0.0, ghost=None,
              ghost_label: str = "compare", title: str | None = None,
              size: tuple[int, int] = DEFAULT_SIZE, dpi: int = DEFAULT_DPI,
              window: bool = False, outlines=()):
    """Draw ``chain`` at joint vector ``q`` (rad / m) and return the matplotlib Figure.

    Left: 3D stick figure in the base frame with a triad at every joint frame, a larger
    one at the TCP and the table plane at ``table_z`` (m, base frame; None hides it).
    Top right: side view in the arm plane (signed radial distance r vs height z, base yaw
    removed). Bottom right: joint values with limits, and the tool pose. Joints are green,
    amber (within 10 % of the range from a limit) or red (outside ``soft_limits``, (dof, 2)
    SI, or the hard limits). ``ghost``: a second joint vector drawn faint in both views
    (e.g. the commanded goal next to the measured pose), labelled ``ghost_label``.
    ``outlines``: collision shapes as point outlines (base frame, :func:`collision_outlines`),
    drawn faint in the 3D view.
    """
    q = np.asarray(q, dtype=float).reshape(-1)
    pose = arm_pose(chain, q)
    status = limit_status(q, chain.limits, soft_limits)
    reach = reach_estimate(chain)
    # the ghost is projected into the same arm plane, so both figures share one side view
    other = None if ghost is None else arm_pose(chain, np.asarray(ghost, dtype=float),
                                                yaw=pose.yaw)

    fig = new_figure(size, dpi, window=window)
    ax3d, ax_side, ax_text = artists.pose_layout(fig, top=0.92)

    shown = pose.points if other is None else np.vstack([pose.points, other.points])
    artists.frame_3d(ax3d, shown, reach, table_z)
    if table_z is not None:
        artists.draw_table_3d(ax3d, table_z)
    if other is not None:
        other_status = limit_status(other.q, chain.limits, soft_limits)
        artists.draw_arm_3d(ax3d, other, other_status, reach, ghost=True, label=ghost_label)
        artists.draw_arm_side(ax_side, other, other_status, reach, ghost=True,
                              label=ghost_label)
        ax_side.legend(loc="lower right", fontsize=7, framealpha=0.8)
    artists.draw_arm_3d(ax3d, pose, status, reach)
    for pts in outlines:  # the collision shapes, faint around the stick figure
        ax3d.plot(pts[:, 0], pts[:, 1], pts[:, 2], color="0.55", lw=0.5, alpha=0.6,
                  gid="collision-shape")
    ax3d.set_title("3D (base frame)", fontsize=10)

    artists.draw_arm_side(ax_side, pose, status, reach, approach=tool_axis(chain))
    side_pts = pose.plane[:, :2] if other is None else np.vstack(
        [pose.plane[:, :2], other.plane[:, :2]])
    artists.frame_side(ax_side, side_pts, reach, table_z)
    if table_z is not None:
        artists.draw_table_side(ax_side, table_z)
    off_plane = float(np.max(np.abs(pose.plane[1:, 2])))  # joints and tool, not the base origin
    note = f", links up to {off_plane * 1000:.0f} mm off-plane" if off_plane > 1e-3 else ""
    ax_side.set_title(f"side view in the arm plane (yaw {np.degrees(pose.yaw):.1f}°{note})",
                      fontsize=9)
    ax_side.set_xlabel("r (m), radial towards the tool")
    ax_side.set_ylabel("z (m)")
    artists.text_panel(ax_text, artists.pose_lines(chain, q, status, pose.tool))
    artists.status_legend(ax_text)
    fig.suptitle(title or "arm pose", fontsize=12)
    return fig
