"""Arm.move_spline, `path = "spline"` keyframes and `armctl move --via`: a smooth tool path
through the keyframes, under the tool speed, all or nothing (stepped-clock simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.cli.main import main
from armctl.errors import MotionRefusedError, UnreachableError

VIA = [(0.20, -0.05, 0.12), (0.22, 0.03, 0.16), (0.18, 0.08, 0.10)]


def test_move_spline_passes_the_keyframes_without_stopping_under_tool_speed(open_sim):
    arm, tap = open_sim("so101")
    arm.move_to((0.18, -0.10, 0.10), speed=1.0)
    n0 = len(tap.goal_joints(arm))
    arm.move_spline(VIA, speed=1.0)
    np.testing.assert_allclose(arm.pose()[:3, 3], VIA[-1], atol=1e-3)
    goals = tap.goal_joints(arm)[n0:]
    pts = np.array([arm.fk(g)[:3, 3] for g in goals])
    for p in VIA[:-1]:  # passes every keyframe (within a control tick of travel)
        assert np.linalg.norm(pts - p, axis=1).min() < 3e-3
    dt = 1.0 / arm.cfg.safety.control_rate_hz
    speed = np.linalg.norm(np.diff(pts, axis=0), axis=1) / dt
    assert speed.max() <= arm.cfg.safety.max_tool_speed * 1.05
    # it does not stop at the inner keyframes: the tool keeps moving near them
    k = int(np.argmin(np.linalg.norm(pts - VIA[0], axis=1)))
    assert speed[max(k - 1, 0)] > 0.2 * arm.cfg.safety.max_tool_speed


def test_a_spline_that_cannot_be_followed_moves_nothing_and_says_where(open_sim):
    arm, tap = open_sim("so101")
    n = len(tap.goal_joints(arm))
    with pytest.raises((UnreachableError, MotionRefusedError), match="refused before moving"):
        arm.move_spline([(0.2, 0.0, 0.1), (0.7, 0.0, 0.1)])
    with pytest.raises(UnreachableError, match="keyframe 2 at") as e:
        arm.move_spline([(0.2, 0.0, 0.1), (0.7, 0.0, 0.1)], pitch=1.0)
    assert e.value.reason == "out_of_reach"
    assert len(tap.goal_joints(arm)) == n


def test_a_sequence_spline_and_the_cli_via_flag(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path / "locks"))
    seq = tmp_path / "seq.toml"
    seq.write_text("".join(f'[[keyframe]]\nxyz = [{x * 1000:.0f}, {y * 1000:.0f}, '
                           f'{z * 1000:.0f}]\npath = "spline"\n' for x, y, z in VIA))
    assert main(["run", "so101", str(seq), "--sim-speed", "max"]) == 0
    assert "keyframes 0..2: tool spline through 3 keyframe(s)" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text('[[keyframe]]\nxyz = [200, 0, 100]\npath = "spline"\n'
                   '[[keyframe]]\nxyz = [700, 0, 100]\npath = "spline"\n')
    assert main(["run", "so101", str(bad), "--sim-speed", "max"]) == 3
    assert "keyframe[0]" in capsys.readouterr().err
    assert main(["move", "so101", "--via", "200mm", "-50mm", "120mm", "--via", "220mm",
                 "30mm", "160mm", "--xyz", "180mm", "80mm", "100mm", "--sim-speed",
                 "max"]) == 0
    out = capsys.readouterr().out
    line = [ln for ln in out.splitlines() if ln.startswith("tool:")][-1].split()
    x, y, z = (float(line[line.index(k) + 1]) for k in ("X", "Y", "Z"))
    assert abs(x - 180) < 1 and abs(y - 80) < 1 and abs(z - 100) < 1
    assert main(["move", "so101", "--via", "0.2", "0", "0.1", "--joints", "0", "0", "0", "0",
                 "0", "--sim-speed", "max"]) == 2


def test_teach_plot_draws_the_planned_spline_of_a_sequence(tmp_path, capsys, monkeypatch):
    pytest.importorskip("matplotlib")
    from armctl.arm import Arm
    from armctl.clock import SimClock
    from armctl.viz.planned import plan_recording

    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path / "locks"))
    seq = tmp_path / "seq.toml"
    seq.write_text("".join(f'[[keyframe]]\nxyz = [{x * 1000:.0f}, {y * 1000:.0f}, '
                           f'{z * 1000:.0f}]\npath = "spline"\n' for x, y, z in VIA))
    with Arm.open("so101", port="sim", clock=SimClock()) as arm:
        plan = arm.plan_sequence(seq)
        rec = plan_recording(plan, arm.joints(), arm="so101", joints=arm.names,
                             joint_types=["revolute"] * arm.dof)
        pts = np.array([arm.fk(q)[:3, 3] for q in rec.q])
    for p in VIA:  # the drawn path is the planned one: through every keyframe
        assert np.linalg.norm(pts - p, axis=1).min() < 3e-3
    out = tmp_path / "plan.png"
    assert main(["teach", "plot", str(seq), "--config", "so101", "-o", str(out)]) == 0
    assert out.stat().st_size > 1000
    assert main(["teach", "plot", str(seq), "-o", str(out)]) == 2  # a plan needs an arm
