"""Drawing pieces shared by every picture: stick figures (3D and arm-plane side view),
frame triads, the table, equal-aspect framing and the joint/pose text.

Every artist that a test (or a user script) may want to read back carries a ``gid``:
``arm-3d``, ``arm-side`` (line through the frame origins), ``tool-side``/``tool-3d``
(the TCP marker), ``joints-side`` (joint markers), ``target-side``/``target-3d``; a faint
second pose adds ``-ghost`` to each. The teach plot uses ``joint-<i>``, ``gripper`` and
``path-side``; the workspace picture ``workspace-top``/``workspace-side`` (and ``-all``),
``box-top``/``box-side``, ``target-top``. Coordinates are metres in the base frame (3D)
or in the arm plane (side view: r, z).
"""

from __future__ import annotations

import numpy as np

from armctl.viz.geometry import STATUS_COLOURS, ArmPose

TRIAD_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")  # X red, Y green, Z blue (RViz habit)
LINK_COLOUR = "#404040"
TABLE_COLOUR = "#c8b48a"


def _worst_last(status: list[str]) -> np.ndarray:
    """Joint drawing order: joints nearer a limit last, so that where joint origins coincide
    (a spherical wrist) the warning colour is the one on top."""
    rank = {"ok": 0, "near": 1, "limit": 2}
    return np.argsort([rank[s] for s in status], kind="stable")


def pose_layout(fig, top: float = 0.92):
    """The pose-picture layout: a 3D axes on the left, side view top right, text below it.
    Returns (ax3d, ax_side, ax_text)."""
    gs = fig.add_gridspec(2, 2, width_ratios=(1.25, 1.0), height_ratios=(1.6, 1.0),
                          left=0.02, right=0.98, top=top, bottom=0.06, wspace=0.2, hspace=0.25)
    return (fig.add_subplot(gs[:, 0], projection="3d"), fig.add_subplot(gs[0, 1]),
            fig.add_subplot(gs[1, 1]))


def draw_triad(ax3d, T: np.ndarray, length: float, *, lw: float = 1.2, alpha: float = 1.0):
    """Small x/y/z axes of pose ``T`` (base frame) on a 3D axes."""
    origin = T[:3, 3]
    for k in range(3):
        tip = origin + length * T[:3, k]
        ax3d.plot(*zip(origin, tip), color=TRIAD_COLOURS[k], lw=lw, alpha=alpha)


def draw_arm_3d(ax3d, pose: ArmPose, status: list[str], reach: float, *,
                ghost: bool = False, triads: bool = True, label: str | None = None):
    """The stick figure: links through the frame origins, joints coloured by limit status,
    a triad at every joint frame and a bigger one at the TCP."""
    pts = pose.points
    alpha = 0.35 if ghost else 1.0
    (line,) = ax3d.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-", color=LINK_COLOUR, lw=3 if not ghost
                        else 2, alpha=alpha, label=label, solid_capstyle="round")
    line.set_gid("arm-3d-ghost" if ghost else "arm-3d")
    order = _worst_last(status)
    joints = pts[1:-1][order]
    ax3d.scatter(joints[:, 0], joints[:, 1], joints[:, 2], s=45, depthshade=False,
                 c=[STATUS_COLOURS[status[i]] for i in order], edgecolors="black", alpha=alpha,
                 zorder=5)
    ax3d.scatter(*pts[0], marker="s", s=50, color="black", alpha=alpha)
    tool = ax3d.scatter(*pts[-1], marker="*", s=120, color="#9467bd", alpha=alpha, zorder=6)
    tool.set_gid("tool-3d-ghost" if ghost else "tool-3d")
    if triads and not ghost:
        for T in pose.frames[1:-1]:
            draw_triad(ax3d, T, 0.06 * reach, lw=1.0)
        draw_triad(ax3d, pose.tool, 0.14 * reach, lw=2.0)
    return line


def draw_arm_side(ax, pose: ArmPose, status: list[str], reach: float, *,
                  ghost: bool = False, label: str | None = None,
                  approach: np.ndarray | None = None):
    """The stick figure in the arm plane (r, z), with the tool's approach axis (``approach``:
    the TCP-frame axis, default z) drawn as an arrow."""
    rz = pose.plane[:, :2]
    alpha = 0.35 if ghost else 1.0
    (line,) = ax.plot(rz[:, 0], rz[:, 1], "-", color=LINK_COLOUR, lw=3 if not ghost else 2,
                      alpha=alpha, label=label, solid_capstyle="round", zorder=3)
    line.set_gid("arm-side-ghost" if ghost else "arm-side")
    order = _worst_last(status)
    jrz = rz[1:-1][order]
    joints = ax.scatter(jrz[:, 0], jrz[:, 1], s=55, c=[STATUS_COLOURS[status[i]] for i in order],
                        edgecolors="black", alpha=alpha, zorder=4)
    joints.set_gid("joints-side-ghost" if ghost else "joints-side")
    (tool,) = ax.plot([rz[-1, 0]], [rz[-1, 1]], "*", ms=14, color="#9467bd", alpha=alpha,
                      zorder=5)
    tool.set_gid("tool-side-ghost" if ghost else "tool-side")
    ax.plot([rz[0, 0]], [rz[0, 1]], "s", color="black", ms=7, alpha=alpha)
    if not ghost:
        # approach (tool z) axis, projected into the plane
        c, s = np.cos(pose.yaw), np.sin(pose.yaw)
        a = pose.tool[:3, :3] @ (approach if approach is not None else np.array([0.0, 0, 1]))
        ar, az = a[0] * c + a[1] * s, a[2]
        L = 0.12 * reach
        ax.annotate("", xy=(rz[-1, 0] + L * ar, rz[-1, 1] + L * az), xytext=tuple(rz[-1]),
                    arrowprops={"arrowstyle": "->", "color": TRIAD_COLOURS[2], "lw": 1.5})
    return line


def draw_table_3d(ax3d, table_z: float):
    """The table as a translucent square at height ``table_z`` (base frame), filling the
    horizontal extent of the axes (call after :func:`frame_3d`)."""
    X, Y = np.meshgrid(np.array(ax3d.get_xlim()), np.array(ax3d.get_ylim()))
    ax3d.plot_surface(X, Y, np.full_like(X, table_z), color=TABLE_COLOUR, alpha=0.25,
                      shade=False, zorder=0)


def draw_table_side(ax, table_z: float, label: str = "table"):
    """The table as a hatched band below ``table_z`` in a side/top-less 2D view."""
    line = ax.axhline(table_z, color="#8c6d31", lw=1.5, zorder=1)
    line.set_gid("table-side")
    lo = ax.get_ylim()[0]
    if lo < table_z:
        ax.axhspan(lo, table_z, color=TABLE_COLOUR, alpha=0.3, zorder=0)
    ax.text(ax.get_xlim()[0], table_z, f" {label} z={table_z * 1000:.0f} mm", va="bottom",
            fontsize=8, color="#8c6d31")


def frame_3d(ax3d, points: np.ndarray, reach: float, table_z: float | None):
    """Equal-aspect cube around the points (and the base), so angles look like angles."""
    pts = np.vstack([points, [[0.0, 0.0, 0.0]]])
    if table_z is not None:
        pts = np.vstack([pts, [[0.0, 0.0, table_z]]])
    centre = 0.5 * (pts.max(axis=0) + pts.min(axis=0))
    half = max(0.5 * float(np.max(pts.max(axis=0) - pts.min(axis=0))), 0.25 * reach) * 1.15
    ax3d.set_xlim(centre[0] - half, centre[0] + half)
    ax3d.set_ylim(centre[1] - half, centre[1] + half)
    ax3d.set_zlim(centre[2] - half, centre[2] + half)
    ax3d.set_box_aspect((1, 1, 1))
    ax3d.set_xlabel("x (m)")
    ax3d.set_ylabel("y (m)")
    ax3d.set_zlabel("z (m)")
    return half


def frame_side(ax, rz: np.ndarray, reach: float, table_z: float | None):
    """Equal-aspect limits for a side view holding the points ``rz`` (n, 2)."""
    pts = np.vstack([rz, [[0.0, 0.0]]])
    if table_z is not None:
        pts = np.vstack([pts, [[0.0, table_z]]])
    pad = 0.12 * reach
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    # Grow the shorter side so that equal scaling fills the axes box instead of shrinking it.
    fig = ax.get_figure()
    box = ax.get_position()
    box_ratio = (box.height * fig.get_figheight()) / max(box.width * fig.get_figwidth(), 1e-9)
    span = hi - lo
    if span[1] / span[0] < box_ratio:
        extra = span[0] * box_ratio - span[1]
        lo[1], hi[1] = lo[1] - extra / 2, hi[1] + extra / 2
    else:
        extra = span[1] / box_ratio - span[0]
        lo[0], hi[0] = lo[0] - extra / 2, hi[0] + extra / 2
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, alpha=0.3)
    ax.axvline(0.0, color="black", lw=0.6, ls=":")


def format_joint(value: float, kind: str) -> str:
    """A joint value in the unit people read: degrees, or millimetres for prismatic joints."""
    return f"{value * 1000:8.1f} mm" if kind == "prismatic" else f"{np.degrees(value):8.1f}°"


def pose_lines(chain, q: np.ndarray, status: list[str], tool_base: np.ndarray) -> list[str]:
    """Text: one line per joint (value, limits, status) and the tool pose (mm, deg)."""
    from armctl.kinematics.spatial import matrix_to_rpy

    kinds = tuple(getattr(chain, "joint_types", ("revolute",) * len(q)))
    names = tuple(getattr(chain, "joint_names", [f"j{i + 1}" for i in range(len(q))]))
    lim = np.asarray(chain.limits, dtype=float)
    width = max(len(n) for n in names)
    mark = {"ok": "", "near": "  near limit", "limit": "  AT/PAST LIMIT"}
    lines = []
    for i, name in enumerate(names):
        lines.append(
            f"{name:<{width}} {format_joint(q[i], kinds[i])}  "
            f"[{format_joint(lim[i, 0], kinds[i]).strip()} .. "
            f"{format_joint(lim[i, 1], kinds[i]).strip()}]{mark[status[i]]}"
        )
    xyz = tool_base[:3, 3] * 1000
    rpy = np.degrees(matrix_to_rpy(tool_base[:3, :3]))
    lines.append("")
    lines.append(f"tool  x {xyz[0]:7.1f}  y {xyz[1]:7.1f}  z {xyz[2]:7.1f} mm")
    lines.append(f"  rpy roll {rpy[0]:6.1f}  pitch {rpy[1]:6.1f}  yaw {rpy[2]:6.1f} deg")
    return lines


def text_panel(ax, lines: list[str], *, title: str | None = None):
    """A monospace text block filling an axes with no frame."""
    ax.axis("off")
    if title:
        ax.set_title(title, loc="left", fontsize=10)
    ax.text(0.0, 1.0, "\n".join(lines), va="top", ha="left", family="monospace", fontsize=8.5,
            transform=ax.transAxes)


def status_legend(ax, loc: str = "lower right"):
    """Legend for the joint colours."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], marker="o", ls="", color=c, markeredgecolor="black",
                      label={"ok": "joint ok", "near": "near limit", "limit": "at/past limit"}[k])
               for k, c in STATUS_COLOURS.items()]
    ax.legend(handles=handles, loc=loc, fontsize=7, framealpha=0.8)
