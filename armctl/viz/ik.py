"""``armctl ik ... --plot out.png``: an IK answer drawn next to what was asked.

The solution (or, on failure, the closest pose the solver found) is drawn as in
``armctl plot``; the target is a red X with its approach axis when the target has one,
and a dashed line joins tool and target when they differ. The side view is taken in the
vertical plane through the *target*, so a target the arm cannot reach shows how far off
the arm's best attempt is.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armctl.errors import ArgumentError
from armctl.viz import artists
from armctl.viz.geometry import (
    arm_pose,
    axis_centre,
    limit_status,
    reach_estimate,
    to_arm_plane,
    to_base,
    tool_axis,
)
from armctl.viz.render import DEFAULT_DPI, DEFAULT_SIZE, new_figure, save


@dataclass(frozen=True)
class _Target:
    position: np.ndarray  # (3,) base frame, m
    axis: np.ndarray | None  # (3,) approach direction (tool z), base frame
    label: str


def _target(chain, target) -> _Target:
    """Position (and approach axis if known) of an IK target: a 4x4 pose, a 3-vector or an
    object with ``position`` (and optionally ``rotation``/``axis``/``pitch``), world frame."""
    base_R = np.linalg.inv(np.asarray(getattr(chain, "base", np.eye(4)), dtype=float))[:3, :3]
    out_axis = tool_axis(chain)  # TCP-frame approach axis, as the IK's pitch uses
    if hasattr(target, "position"):
        pos = np.asarray(target.position, dtype=float).reshape(3)
        axis = None
        rot = getattr(target, "rotation", None)
        if rot is not None:
            axis = np.asarray(rot, dtype=float).reshape(3, 3) @ out_axis
        elif getattr(target, "axis", None) is not None:
            axis = np.asarray(target.axis, dtype=float).reshape(3)
        p_base = to_base(chain, pos)
        if axis is None and getattr(target, "pitch", None) is not None:
            # approach pitch in the vertical plane through the target, pointing outwards
            off = p_base[:2] - axis_centre(chain)
            yaw = np.arctan2(off[1], off[0])
            pitch = float(target.pitch)
            world = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw),
                              -np.sin(pitch)])
            return _Target(p_base, world, f"approach pitch {np.degrees(pitch):.0f}°")
        axis_b = base_R @ axis if axis is not None else None
        return _Target(p_base, axis_b, "position" if axis is None else "position+axis")
    arr = np.asarray(target, dtype=float)
    if arr.shape == (4, 4):
        return _Target(to_base(chain, arr[:3, 3]), base_R @ arr[:3, :3] @ out_axis, "pose")
    if arr.size == 3:
        return _Target(to_base(chain, arr.reshape(3)), None, "position")
    raise ArgumentError(f"cannot draw an IK target of shape {arr.shape}")


def _result_lines(result, target: _Target, tool: np.ndarray) -> list[str]:
    miss = float(np.linalg.norm(tool[:3, 3] - target.position))
    verdict = "SOLVED" if getattr(result, "success", False) else "NOT REACHED"
    lines = [
        f"{verdict}  method {getattr(result, 'method', '?')}  "
        f"iterations {getattr(result, 'iterations', '?')}",
        f"target ({target.label})  x {target.position[0] * 1000:.1f}  y "
        f"{target.position[1] * 1000:.1f}  z {target.position[2] * 1000:.1f} mm",
        f"position error {getattr(result, 'position_error', miss) * 1000:.2f} mm, orientation "
        f"error {np.degrees(getattr(result, 'orientation_error', float('nan'))):.2f}°",
    ]
    message = getattr(result, "message", "")
    if message:
        lines += textwrap.wrap(str(message), width=72)[:4]
    return lines


def draw_ik(chain, target, result, path: str | Path | None = None, *, seed=None,
            soft_limits=None, table_z: float | None = 0.0, title: str | None = None,
            size: tuple[int, int] = DEFAULT_SIZE, dpi: int = DEFAULT_DPI, window: bool = False):
    """Draw an IK ``result`` (an ``IKResult``: ``q``, ``success``, errors, ``message``) for
    ``target`` (4x4 pose / 3-vector / ``IKTarget``, world frame, m). ``seed`` (joint vector)
    is drawn as a faint ghost. Writes ``path`` when given; returns the Figure."""
    tgt = _target(chain, target)
    q = np.asarray(result.q, dtype=float).reshape(-1)
    centre = axis_centre(chain)
    off = tgt.position[:2] - centre
    yaw = float(np.arctan2(off[1], off[0])) if np.hypot(*off) > 1e-6 else None
    pose = arm_pose(chain, q, yaw=yaw)
    status = limit_status(q, chain.limits, soft_limits)
    reach = reach_estimate(chain)
    ok = bool(getattr(result, "success", False))

    fig = new_figure(size, dpi, window=window)
    ax3d, ax_side, ax_text = artists.pose_layout(fig, top=0.9)

    everything = np.vstack([pose.points, tgt.position[None, :]])
    artists.frame_3d(ax3d, everything, reach, table_z)
    if table_z is not None:
        artists.draw_table_3d(ax3d, table_z)
    if seed is not None:
        ghost = arm_pose(chain, np.asarray(seed, dtype=float), yaw=pose.yaw)
        artists.draw_arm_3d(ax3d, ghost, limit_status(ghost.q, chain.limits), reach, ghost=True,
                            label="seed")
        artists.draw_arm_side(ax_side, ghost, limit_status(ghost.q, chain.limits), reach,
                              ghost=True, label="seed")
    artists.draw_arm_3d(ax3d, pose, status, reach, label="solution" if ok else "closest found")
    artists.draw_arm_side(ax_side, pose, status, reach,
                          label="solution" if ok else "closest found", approach=tool_axis(chain))

    t_rz = to_arm_plane(tgt.position, pose.yaw, centre)
    colour = "#2ca02c" if ok else "#d62728"
    mark = ax3d.scatter(*tgt.position, marker="x", s=140, linewidths=3, color=colour, zorder=7)
    mark.set_gid("target-3d")
    (mark2,) = ax_side.plot([t_rz[0]], [t_rz[1]], "x", ms=14, mew=3, color=colour, zorder=7,
                            label="target")
    mark2.set_gid("target-side")
    if tgt.axis is not None:
        L = 0.15 * reach
        tip = tgt.position - L * tgt.axis  # drawn arriving at the target along the approach
        ax3d.plot(*zip(tip, tgt.position), color=colour, lw=1.5, ls="-.")
        tip_rz = to_arm_plane(tip, pose.yaw, centre)
        ax_side.annotate("", xy=(t_rz[0], t_rz[1]), xytext=(tip_rz[0], tip_rz[1]),
                         arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.5, "ls": "-."})
    tool = pose.tool[:3, 3]
    if np.linalg.norm(tool - tgt.position) > 1e-3:
        ax3d.plot(*zip(tool, tgt.position), color="#d62728", ls="--", lw=1.2)
        ax_side.plot([pose.plane[-1, 0], t_rz[0]], [pose.plane[-1, 1], t_rz[1]], "--",
                     color="#d62728", lw=1.2)
    artists.frame_side(ax_side, np.vstack([pose.plane[:, :2], t_rz[None, :2]]), reach, table_z)
    if table_z is not None:
        artists.draw_table_side(ax_side, table_z)
    ax_side.set_title(f"side view in the plane through the target (yaw "
                      f"{np.degrees(pose.yaw):.1f}°)", fontsize=9)
    ax_side.set_xlabel("r (m)")
    ax_side.set_ylabel("z (m)")
    ax_side.legend(loc="lower right", fontsize=7, framealpha=0.8)

    lines = _result_lines(result, tgt, pose.tool)
    lines += ["", *artists.pose_lines(chain, q, status, pose.tool)]
    artists.text_panel(ax_text, lines)
    headline = "IK solution" if ok else "IK failed — closest pose found"
    fig.suptitle(title or headline, fontsize=12, color="black" if ok else "#d62728")
    if path is not None:
        save(fig, path)
    return fig
