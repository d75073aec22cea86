"""The pictures: right size, not blank, different for different poses, and drawn where fk
says (checked on the plotted data, not only on pixels). No display is used."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from viz_helpers import assert_picture, desk_arm, pixel_difference, png_pixels, read_png, scara

from armctl.teach_files import RecordingWriter, load_recording
from armctl.viz import draw_ik, draw_pose, draw_teach, draw_workspace, sample_workspace, save
from armctl.viz.geometry import STATUS_COLOURS

SIZE = (640, 400)


def artist(fig, gid):
    found = fig.findobj(lambda a: a.get_gid() == gid)
    assert found, f"no artist with gid {gid!r}"
    return found[0]


def test_pose_picture_size_blank_and_difference(tmp_path):
    chain = desk_arm()
    a = draw_pose(chain, [0.2, 0.6, -1.0, 0.4, 0.0], size=SIZE)
    b = draw_pose(chain, [-0.8, 1.2, -0.3, -0.6, 1.0], size=SIZE)
    path = save(a, tmp_path / "a.png")
    img_a = read_png(path)
    assert_picture(img_a, SIZE)
    img_b = png_pixels(b)
    assert_picture(img_b, SIZE)
    assert pixel_difference(img_a, img_b) > 0.01


def test_side_view_places_the_tool_where_fk_says():
    chain = desk_arm()
    q = np.array([0.9, 0.7, -1.1, 0.5, 0.3])
    fig = draw_pose(chain, q, size=SIZE)
    T = chain.fk(q)
    tool = artist(fig, "tool-side")
    assert tool.get_xdata()[0] == pytest.approx(math.hypot(T[0, 3], T[1, 3]), abs=1e-12)
    assert tool.get_ydata()[0] == pytest.approx(T[2, 3], abs=1e-12)
    # every frame origin of the side-view stick figure, against fk_frames
    line = artist(fig, "arm-side")
    frames = chain.fk_frames(q)
    yaw = math.atan2(T[1, 3], T[0, 3])
    r = frames[:, 0, 3] * math.cos(yaw) + frames[:, 1, 3] * math.sin(yaw)
    np.testing.assert_allclose(line.get_xdata(), r, atol=1e-12)
    np.testing.assert_allclose(line.get_ydata(), frames[:, 2, 3], atol=1e-12)
    # and the 3D line goes through the 3D frame origins
    xs, ys, zs = artist(fig, "arm-3d").get_data_3d()
    np.testing.assert_allclose(np.c_[xs, ys, zs], frames[:, :3, 3], atol=1e-12)
    # the written text carries the tool position in mm
    texts = " ".join(t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text")))
    assert f"{T[0, 3] * 1000:7.1f}" in texts


def test_joint_near_its_limit_is_drawn_red():
    chain = desk_arm()
    q = chain.mid()
    q[2] = chain.limits[2, 1]  # elbow at its hard limit
    fig = draw_pose(chain, q, size=SIZE)
    colours = artist(fig, "joints-side").get_facecolors()
    from matplotlib.colors import to_rgba

    red = np.array(to_rgba(STATUS_COLOURS["limit"]))
    green = np.array(to_rgba(STATUS_COLOURS["ok"]))
    assert sum(np.allclose(c, red) for c in colours) == 1
    assert sum(np.allclose(c, green) for c in colours) == 4


def test_workspace_picture_and_pitch_layer():
    chain = desk_arm()
    ws = sample_workspace(chain, 3000)
    fig = draw_workspace(ws, size=SIZE, target=[0.2, 0.1, 0.15])
    img = png_pixels(fig)
    assert_picture(img, SIZE)
    mark = artist(fig, "target-side")
    assert mark.get_xdata()[0] == pytest.approx(math.hypot(0.2, 0.1))
    assert not fig.findobj(lambda a: a.get_gid() == "workspace-side-all")
    fig_box = draw_workspace(ws, size=SIZE, box=((-0.1, -0.2, 0.0), (0.3, 0.2, 0.35)))
    rect = artist(fig_box, "box-top")
    assert rect.get_xy() == (-0.1, -0.2) and rect.get_width() == pytest.approx(0.4)
    assert sorted(ln.get_ydata()[0] for ln in fig_box.findobj(
        lambda a: a.get_gid() == "box-side")) == [0.0, 0.35]
    wp = sample_workspace(chain, 2000, pitch=math.radians(90))
    fig_p = draw_workspace(wp, size=SIZE)
    artist(fig_p, "workspace-side-all")  # the full region in grey under the pitch region
    assert pixel_difference(img, png_pixels(fig_p)) > 0.02
    assert "approach pitch 90" in fig_p._suptitle.get_text()


def _recording(path, chain, phase):
    with RecordingWriter(path, arm="desk", joints=chain.joint_names) as w:
        for k in range(60):
            t = k * 0.05
            w.add(t, chain.mid() + 0.5 * np.sin(t * np.arange(1, chain.dof + 1) + phase))
    return load_recording(path)


def test_teach_plot_joints_limits_and_path(tmp_path):
    chain = desk_arm()
    rec = _recording(tmp_path / "a.jsonl", chain, 0.0)
    fig = draw_teach(rec, chain, size=SIZE)
    img = png_pixels(fig)
    assert_picture(img, SIZE)
    np.testing.assert_allclose(artist(fig, "joint-2").get_ydata(), np.degrees(rec.q[:, 2]))
    side = artist(fig, "path-side")
    tools = np.array([chain.fk(q)[:3, 3] for q in rec.q])
    np.testing.assert_allclose(side.get_xdata(), np.hypot(tools[:, 0], tools[:, 1]), atol=1e-12)
    np.testing.assert_allclose(side.get_ydata(), tools[:, 2], atol=1e-12)
    other = draw_teach(_recording(tmp_path / "b.jsonl", chain, 1.0), chain, size=SIZE)
    assert pixel_difference(img, png_pixels(other)) > 0.01


def test_teach_plot_uses_recorded_xyz_without_a_chain(tmp_path):
    path = tmp_path / "xyz.jsonl"
    with RecordingWriter(path, arm="nowhere", joints=["a", "b"]) as w:
        for k in range(20):
            w.add(k * 0.1, [0.1 * k, -0.1 * k], xyz=[0.1 + 0.01 * k, 0.0, 0.05],
                  gripper=k / 19)
    fig = draw_teach(load_recording(path), None, size=SIZE)
    np.testing.assert_allclose(artist(fig, "path-side").get_xdata()[-1], 0.29)
    np.testing.assert_allclose(artist(fig, "gripper").get_ydata(), np.arange(20) / 19,
                               atol=1e-4)


def test_teach_plot_keeps_samples_beyond_a_limit_in_view(tmp_path):
    chain = desk_arm()
    path = tmp_path / "over.jsonl"
    with RecordingWriter(path, arm="desk", joints=chain.joint_names) as w:
        for k in range(10):
            q = chain.mid()
            q[1] = chain.limits[1, 1] + 0.05 * k  # creeping past the lift limit
            w.add(0.1 * k, q)
    fig = draw_teach(load_recording(path), chain, size=SIZE)
    strip = artist(fig, "joint-1").axes
    assert strip.get_ylim()[1] >= math.degrees(chain.limits[1, 1] + 0.45)


def test_ik_picture_success_and_failure(tmp_path):
    chain = desk_arm()
    q = np.array([0.4, 0.8, -1.2, 0.2, 0.0])
    T = chain.fk(q)
    ok = SimpleNamespace(q=q, success=True, position_error=0.0, orientation_error=0.0,
                         iterations=5, method="analytic", message="")
    fig = draw_ik(chain, T, ok, tmp_path / "ok.png", size=SIZE)
    assert_picture(read_png(tmp_path / "ok.png"), SIZE)
    target = artist(fig, "target-side")
    tool = artist(fig, "tool-side")
    assert target.get_xdata()[0] == pytest.approx(tool.get_xdata()[0], abs=1e-9)
    assert target.get_ydata()[0] == pytest.approx(tool.get_ydata()[0], abs=1e-9)

    far = np.array([0.5, 0.2, 0.3])  # beyond the 0.32 m reach
    bad = SimpleNamespace(q=q, success=False, position_error=0.2, orientation_error=0.0,
                          iterations=100, method="dls", message="target beyond reach")
    fig_bad = draw_ik(chain, far, bad, size=SIZE)
    mark = artist(fig_bad, "target-side")
    assert mark.get_xdata()[0] == pytest.approx(math.hypot(0.5, 0.2))
    assert mark.get_ydata()[0] == pytest.approx(0.3)
    assert "failed" in fig_bad._suptitle.get_text()
    texts = " ".join(t.get_text() for t in fig_bad.findobj(lambda a: hasattr(a, "get_text")))
    assert "target beyond reach" in texts and "NOT REACHED" in texts
    assert pixel_difference(read_png(tmp_path / "ok.png"), png_pixels(fig_bad)) > 0.01


def test_pose_of_a_prismatic_arm_with_offset_base():
    chain = scara()
    q = np.array([0.3, -0.6, 0.1, 0.5])
    fig = draw_pose(chain, q, size=SIZE)
    T = np.linalg.inv(chain.base) @ chain.fk(q)
    tool = artist(fig, "tool-side")
    assert tool.get_xdata()[0] == pytest.approx(math.hypot(T[0, 3], T[1, 3]), abs=1e-12)
    assert tool.get_ydata()[0] == pytest.approx(T[2, 3], abs=1e-12)
    texts = " ".join(t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text")))
    assert "100.0 mm" in texts  # the prismatic joint is written in mm


def test_ghost_pose_is_drawn_in_the_same_arm_plane():
    chain = desk_arm()
    q = np.array([0.6, 0.7, -1.1, 0.5, 0.3])
    other = np.array([0.6, 1.2, -0.4, 0.0, 0.3])
    fig = draw_pose(chain, q, ghost=other, size=SIZE)
    ghost = artist(fig, "tool-side-ghost")
    T = chain.fk(other)
    yaw = math.atan2(chain.fk(q)[1, 3], chain.fk(q)[0, 3])
    assert ghost.get_xdata()[0] == pytest.approx(T[0, 3] * math.cos(yaw) + T[1, 3] * math.sin(yaw))
    assert ghost.get_ydata()[0] == pytest.approx(T[2, 3])
