"""The jog screen's text: the pose line contract, limit bars, the always-visible parts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from jog_helpers import RecordingTarget, params_for, six_dof_chain

pytest.importorskip("rich")

from armctl.jog import view
from armctl.jog.controller import JogController
from armctl.kinematics.spatial import make_pose


def test_pose_line_is_exactly_x_y_z_in_mm_then_rpy_in_degrees():
    T = make_pose([0.2124, -0.0005, 0.1489], [0.0, math.radians(-12.5), math.radians(17.0)])
    line = view.pose_line(T)
    assert line == "X 212.4 Y -0.5 Z 148.9 mm  roll 0.0 pitch -12.5 yaw 17.0 deg"
    assert view.parse_pose_line("junk " + line + " more") == (212.4, -0.5, 148.9, 0.0, -12.5, 17.0)
    assert view.parse_pose_line("no pose here") is None


def test_pose_line_never_shows_minus_zero_or_minus_180():
    line = view.pose_line(make_pose([-0.00001, 0.0, 0.0], [math.pi, 0.0, 0.0]))
    assert "X 0.0" in line and "roll 180.0" in line


def test_limit_levels_and_bars():
    lo, hi = -1.0, 1.0
    assert view.limit_level(0.0, lo, hi) == "ok"
    assert view.limit_level(0.85, lo, hi) == "near"
    assert view.limit_level(1.0, lo, hi) == "at"
    bar = view.limit_bar(lo, lo, hi)
    assert bar.startswith("[█") and len(bar) == view.BAR_WIDTH + 2
    assert view.limit_bar(hi, lo, hi).endswith("█]")


def test_screen_parts_name_port_loop_torque_joints_status_and_keys():
    chain = six_dof_chain()
    c = JogController(chain, RecordingTarget(np.array([0.0, 0.5, 0.3, 0.0, 0.6, 0.0])),
                      params_for(chain))
    s = c.snapshot
    header = view.header(s, "six", 49.8, 21.5, 50.0).plain
    assert "SIMULATED" in header and "loop 50 Hz" in header and "TORQUE ON" in header
    assert "MODE Cartesian" in view.settings_line(s) and "FRAME base" in view.settings_line(s)
    assert "SPEED 25%" in view.settings_line(s) and "STEP 1 mm" in view.settings_line(s)
    table = view.joint_table(s, chain.joint_types).plain
    assert all(name in table for name in chain.joint_names) and "°C" in table
    assert view.status_text(s).plain.startswith(" STATUS OK")
    assert "Space STOP" in view.help_line() and "q/a" in view.help_line()


def test_header_names_a_served_arm_remote_and_where_not_simulated():
    # `armctl jog NAME --remote ENDPOINT`: the keys move whatever is served there, so the header
    # says REMOTE and where, even when the server drives its simulator (a stand-in RemoteArm:
    # the session on a real served arm is tests/remote/test_jog_follow.py)
    from types import SimpleNamespace

    from armctl.remote.jog import remote_label

    chain = six_dof_chain()
    header = {}
    for simulated in (True, False):
        served = SimpleNamespace(port="six@tcp/127.0.0.1:7447", simulated=simulated)
        target = RecordingTarget(np.zeros(chain.dof))
        target.label = remote_label(served)
        s = JogController(chain, target, params_for(chain)).snapshot
        header[simulated] = view.header(s, "six", 50.0, 20.0, 50.0)
    for h in header.values():
        assert "REMOTE six@tcp/127.0.0.1:7447" in h.plain and "SIMULATED" not in h.plain
        assert any("cyan" in str(span.style) for span in h.spans)  # not the simulator's yellow
    assert "(simulator there)" in header[True].plain
    assert "simulator" not in header[False].plain
