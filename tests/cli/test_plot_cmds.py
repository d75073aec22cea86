"""`armctl plot`, `armctl workspace` and `armctl teach plot` end to end, with no display."""

from __future__ import annotations

import math

import matplotlib.image as mpimg
import numpy as np
import pytest

from armctl.cli.main import main
from armctl.config import load_config
from armctl.teach_files import RecordingWriter


@pytest.fixture(autouse=True)
def _headless(headless):
    """Pictures go to files in a fresh folder (see conftest.headless)."""


def _png(path, size):
    img = mpimg.imread(str(path))
    assert (img.shape[1], img.shape[0]) == size
    rgb = img[..., :3]
    drawn = np.any(np.abs(rgb - rgb[0, 0]) > 0.05, axis=-1).mean()
    assert drawn > 0.03, "picture is blank"
    return rgb


def _differ(a, b) -> float:
    return float(np.any(np.abs(a - b) > 0.05, axis=-1).mean())


def test_plot_two_poses_differ(tmp_path, capsys):
    assert main(["plot", "so101", "-o", "home.png", "--size", "640x400"]) == 0
    assert "wrote home.png (640x400 px)" in capsys.readouterr().out
    assert main(["plot", "so101", "--pose", "park", "-o", "park.png", "--size", "640x400"]) == 0
    assert main(["plot", "so101", "--deg", "--joints", "30", "-20", "40", "10", "0",
                 "-o", "given.png", "--size", "640x400"]) == 0
    home, park, given = (_png(tmp_path / f, (640, 400)) for f in ("home.png", "park.png",
                                                                   "given.png"))
    assert _differ(home, park) > 0.01
    assert _differ(home, given) > 0.01


def test_plot_without_display_writes_a_default_file(tmp_path, capsys):
    assert main(["plot", "so101", "--size", "500x300"]) == 0
    out = capsys.readouterr().out
    assert "wrote so101-pose.png" in out
    _png(tmp_path / "so101-pose.png", (500, 300))


def test_plot_bad_input_is_one_clear_line(capsys):
    assert main(["plot", "so101", "--joints", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert "5 joints" in err and "shoulder_pan" in err and "Traceback" not in err
    assert main(["plot", "so101", "--pose", "nowhere"]) == 2
    assert "known: " in capsys.readouterr().err
    assert main(["plot", "so101", "--size", "big", "-o", "x.png"]) == 2
    assert main(["plot", "no-such-arm-config"]) == 2


def test_plot_warns_about_a_joint_outside_its_limits(capsys):
    assert main(["plot", "so101", "--deg", "--joints", "0", "0", "0", "170", "0",
                 "-o", "out.png", "--size", "400x300"]) == 0
    assert "wrist_flex" in capsys.readouterr().err


def test_workspace_with_pitch_and_target(tmp_path, capsys):
    assert main(["workspace", "so101", "--samples", "3000", "-o", "all.png",
                 "--size", "640x400", "--target", "600", "0", "50", "--mm"]) == 0
    out = capsys.readouterr().out
    assert "out of reach" in out and "reach" in out
    assert main(["workspace", "so101", "--samples", "2000", "--pitch", "90", "--deg",
                 "-o", "down.png", "--size", "640x400"]) == 0
    out = capsys.readouterr().out
    assert "joint samples have the approach pitch 90 deg" in out
    a = _png(tmp_path / "all.png", (640, 400))
    b = _png(tmp_path / "down.png", (640, 400))
    assert _differ(a, b) > 0.02


def test_workspace_rejects_silly_numbers(capsys):
    assert main(["workspace", "so101", "--samples", "5"]) == 2
    assert "--samples" in capsys.readouterr().err
    assert main(["workspace", "so101", "--pitch", "1", "--pitch-tol", "0"]) == 2
    assert main(["workspace", "so101", "--pitch", "90"]) == 2  # degrees without --deg
    assert "--deg" in capsys.readouterr().err


def test_a_bad_picture_path_or_target_is_refused_before_any_work(monkeypatch, capsys):
    # a mistyped -o (or workspace --target) used to be found after the sampling (a minute of
    # workspace), the arm's opening (plot --port) or the sequence's planning (teach plot)
    import armctl.cli.plot_cmds as plot_cmds
    import armctl.viz.sampling as sampling

    def work(*_args, **_kwargs):
        raise AssertionError("the command worked before it checked its input")

    monkeypatch.setattr(sampling, "sample_workspace", work)
    monkeypatch.setattr(plot_cmds, "read_present", work)
    monkeypatch.setattr(plot_cmds, "_planned_sequence", work)
    for argv, says in ((["workspace", "so101", "-o", "nodir/ws.png"], "does not exist"),
                       (["workspace", "so101", "--target", "250", "0", "50", "-o", "ws.png"],
                        "did you mean millimetres?"),
                       (["plot", "so101", "--port", "sim", "-o", "nodir/x.png"],
                        "does not exist"),
                       (["teach", "plot", "seq.toml", "--config", "so101", "-o", "x.docx"],
                        "unknown picture format .docx")):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert says in err and len(err.strip().splitlines()) == 1, err


def _record(path, phase: float):
    cfg = load_config("so101")
    mid = cfg.chain.mid()
    with RecordingWriter(path, arm="so101", joints=cfg.chain.joint_names) as w:
        for k in range(40):
            t = 0.05 * k
            w.add(t, mid + 0.4 * np.sin(t + phase + np.arange(cfg.chain.dof)))


def test_teach_plot(tmp_path, capsys):
    _record(tmp_path / "a.jsonl", 0.0)
    _record(tmp_path / "b.jsonl", math.pi / 2)
    assert main(["teach", "plot", "a.jsonl", "-o", "a.png", "--size", "640x480"]) == 0
    assert main(["teach", "plot", "b.jsonl", "--config", "so101", "-o", "b.png",
                 "--size", "640x480"]) == 0
    a = _png(tmp_path / "a.png", (640, 480))
    b = _png(tmp_path / "b.png", (640, 480))
    assert _differ(a, b) > 0.01
    assert main(["teach", "plot", "missing.jsonl"]) == 2
    assert "missing.jsonl" in capsys.readouterr().err


def test_plot_present_pose_of_the_simulated_arm_and_a_comparison(tmp_path):
    from armctl.cli.plot_cmds import read_present

    cfg = load_config("so101")
    q = read_present(cfg, "sim")  # the simulator starts at the home pose
    np.testing.assert_allclose(q, cfg.poses["home"], atol=np.radians(0.2))
    assert main(["plot", "so101", "--port", "sim", "-o", "present.png", "--size", "640x400"]) == 0
    assert main(["plot", "so101", "--port", "sim", "--compare", "park", "-o", "cmp.png",
                 "--size", "640x400"]) == 0
    a = _png(tmp_path / "present.png", (640, 400))
    b = _png(tmp_path / "cmp.png", (640, 400))
    assert _differ(a, b) > 0.005
    assert main(["plot", "so101", "--port", "sim", "--pose", "park"]) == 2
