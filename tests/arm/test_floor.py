"""A floor by default: every desk arm ships its table plane and a keep-out around its own base;
targets and lines below or into them are refused before the arm moves; the jog shows the table
and stops at it; a config may move or drop them."""

from __future__ import annotations

import re

import numpy as np
import pytest

from armctl.cli.main import main
from armctl.clock import SimClock
from armctl.config import load_config
from armctl.errors import ConfigError, SafetyError
from armctl.motion.safety import CollisionGuard, Workspace

DESK_ARMS = ("so101", "koch", "wx250s", "px100", "omx")
FAST = ["--sim-speed", "max"]


def _tcp(cfg, q) -> np.ndarray:
    return np.linalg.solve(cfg.chain.base, cfg.chain.fk(q))[:3, 3]


@pytest.mark.parametrize("name", DESK_ARMS)
def test_desk_arms_ship_a_floor_and_their_poses_and_the_way_between_them_respect_it(name):
    cfg = load_config(name)
    assert cfg.safety.table_z is not None and cfg.safety.base_keepout is not None
    ws = Workspace.from_safety(cfg.safety)
    poses = [np.asarray(q, dtype=float) for q in cfg.poses.values()]
    for q in poses:
        assert ws.violation(_tcp(cfg, q)) is None
    for a in poses:  # every joint-space move between two shipped poses
        for b in poses:
            for s in np.linspace(0.0, 1.0, 41):
                assert ws.violation(_tcp(cfg, a + (b - a) * s)) is None, (name, a, b, s)


def test_a_target_below_the_table_is_refused_before_moving(open_sim):
    arm, tap = open_sim("so101")
    n = len(tap.goal_joints(arm))
    with pytest.raises(SafetyError, match="below the table plane"):
        arm.move_to((0.2, 0.0, -0.05))
    assert len(tap.goal_joints(arm)) == n  # not one goal packet


def test_a_target_inside_the_base_keepout_is_refused_before_moving(open_sim):
    arm, tap = open_sim("koch")
    n = len(tap.goal_joints(arm))
    with pytest.raises(SafetyError, match="keep-out around the base"):
        arm.move_to((0.0, 0.03, 0.03))
    assert len(tap.goal_joints(arm)) == n


def test_a_line_through_the_keepout_is_refused_naming_the_point():
    ws = Workspace.from_safety(load_config("so101").safety)
    line = np.linspace([0.04 + 0.09, 0.06, 0.04], [0.04 - 0.02, -0.06, 0.04], 25)
    assert ws.violation(line[0]) is None and ws.violation(line[-1]) is None
    with pytest.raises(SafetyError, match=r"straight line: refused at point \d+ of 25: .*keep-out"):
        ws.check_points(line, "straight line")


def test_move_below_the_table_on_the_command_line_exits_3_and_says_so(capsys):
    assert main(["move", "so101", "--xyz", "200mm", "0", "-50mm", *FAST]) == 3
    err = capsys.readouterr().err
    assert "below the table plane" in err and "Traceback" not in err


def test_the_jog_shows_the_table_and_stops_at_it():
    from armctl.jog.controller import JogController
    from armctl.jog.keymap import action_for
    from armctl.jog.params import JogParams
    from armctl.jog.view import pose_text

    cfg = load_config("so101")
    params = JogParams.from_config(cfg)

    class Target:  # servos that reach every goal at once
        label = "SIMULATED"

        def __init__(self, q):
            self.q = np.array(q, dtype=float)

        def read_joints(self):
            return self.q.copy()

        def send_goal(self, q):
            self.q = np.array(q, dtype=float)
            self.goals.append(self.q)

        def idle(self):
            pass

        def read_health(self):
            return []

    clock = SimClock()
    target = Target(cfg.poses["home"])
    target.goals = []
    c = JogController(cfg.chain, target, params, clock=clock)
    snap = c.tick()
    assert re.search(r"table \d+\.\d mm below", pose_text(snap))
    down = action_for("d")  # -Z
    lowest, stopped_at, held = np.inf, None, []
    for k in range(2500):  # hold -Z until the stop, then 6 s more (300 ticks) against it
        c.press(down, clock.now())
        clock.advance(params.period)
        snap = c.tick(clock.now())
        lowest = min(lowest, float(snap.pose[2, 3]))
        if stopped_at is None and c.last_refusal is not None:
            stopped_at = k
        elif stopped_at is not None:
            held.append(snap.pose[2, 3])
            if k - stopped_at >= 300:
                break
    assert stopped_at is not None and len(held) == 300
    assert np.ptp(held) < 1e-9  # it stays stopped while the key is held into the table
    assert lowest >= cfg.safety.table_z - 1e-9  # the TCP never below the table
    # the gripper's shapes reach past the TCP: the first of the arm's shapes to meet the table
    # stops it (not one goal sent has a shape in it), and it did get down to it
    gaps = CollisionGuard.from_config(cfg).table_distance(target.goals)
    assert gaps.min() >= 0.0
    assert gaps[-1] < cfg.collision.clearance + 0.005
    assert c.last_refusal is not None and "table" in c.last_refusal.message


def _edited(tmp_path, name: str, pattern: str, repl: str):
    text, n = re.subn(pattern, repl, load_config(name).path.read_text())
    assert n == 1
    path = tmp_path / f"{name}_edited.toml"
    path.write_text(text)
    return path


def test_a_user_can_move_the_table_in_the_config(open_sim, tmp_path):
    # the arm on a 10 cm riser at the table's edge: the tool may go 5 cm below its base plate
    path = _edited(tmp_path, "so101", r"(?m)^table_z = \S+", "table_z = -0.1")
    arm, _tap = open_sim(str(path))
    arm.move_to((0.2, 0.0, -0.05))
    assert arm.pose()[2, 3] == pytest.approx(-0.05, abs=2e-3)


def test_keepout_and_arm_size_mistakes_are_refused_with_a_hint(tmp_path):
    path = _edited(tmp_path, "px100", r"\{ radius = 50", "{ radius = 0")
    with pytest.raises(ConfigError, match=r"base_keepout\.radius: must be > 0"):
        load_config(path)
    path = _edited(tmp_path, "so101", r"top = 0.07", "top = -0.01")
    with pytest.raises(ConfigError, match=r"base_keepout.top: \(-0.01 m\) must be above table_z"):
        load_config(path)
    # the so101's metres read as millimetres: links add up to 0.4 mm
    path = _edited(tmp_path, "so101", r'length = "m"', 'length = "mm"')
    with pytest.raises(ConfigError, match=r"links add up to .* mm, less than 1 cm: are the "
                                          r"lengths written in metres"):
        load_config(path)
    # the px100's millimetres read as metres: links add up to hundreds of metres
    path = _edited(tmp_path, "px100", r'length = "mm"', 'length = "m"')
    with pytest.raises(ConfigError, match="more than 10 m: are the lengths written in "
                                          "millimetres"):
        load_config(path)


RESTING_BELOW = np.array([0.0, -1.7, 1.6, 1.3, 0.0])  # so101: the TCP 2.8 mm below the table


def test_an_arm_that_starts_below_the_table_may_move_out_but_not_further_in(open_sim):
    cfg = load_config("so101")
    assert "below the table" in Workspace.from_safety(cfg.safety).violation(
        _tcp(cfg, RESTING_BELOW))
    arm, tap = open_sim("so101", sim_start=RESTING_BELOW)
    np.testing.assert_allclose(arm.joints(), RESTING_BELOW, atol=0.01)
    n = len(tap.goal_joints(arm))
    with pytest.raises(SafetyError, match="below the table plane"):
        arm.move_joints(RESTING_BELOW + np.array([0, 0, 0, 0.05, 0]))  # deeper: refused
    assert len(tap.goal_joints(arm)) == n
    arm.home()  # back out and up: allowed
    np.testing.assert_allclose(arm.joints(), cfg.poses["home"], atol=0.01)
