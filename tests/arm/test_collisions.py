"""The arm never plans into itself or its scene: refusals name the two shapes, the distance and
the time, and write nothing (wire-tapped); ticks of a stream stop before contact; a path that
starts in contact may only move away; obstacles from Python are checked like the config's."""

from __future__ import annotations

import re

import numpy as np
import pytest

from armctl.config import load_config
from armctl.config_types import Obstacle
from armctl.errors import ArgumentError, SafetyError
from armctl.kinematics.geometry import Sphere
from armctl.motion.safety import CollisionGuard, Workspace

REFUSAL = re.compile(r"refused: (\w+) (capsule|sphere|box)( \d+)? (within [\d.]+ mm of|"
                     r"touching \([\d.]+ mm into\)|[\d.]+ mm into) (\w+) (capsule|sphere|box|"
                     r"halfspace)( \d+)? at t = [\d.]+ s")


def _self_colliding_target(name: str = "so101", seed: int = 3) -> np.ndarray:
    """A joint vector of ``name`` whose links collide, reached from home by a joint path that
    keeps the tool in the workspace."""
    cfg = load_config(name)
    guard = CollisionGuard.from_config(cfg)
    ws = Workspace.from_safety(cfg.safety)
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    rng = np.random.default_rng(seed)
    for _ in range(2000):
        q = lo + rng.random(len(lo)) * (hi - lo)
        way = np.linspace(cfg.pose("home"), q, 50)
        tcp = [np.linalg.solve(cfg.chain.base, cfg.chain.fk(x))[:3, 3] for x in way]
        d = guard.distances(q)[0]
        if d.min() < -0.01 and all(ws.violation(p) is None for p in tcp):
            return q
    raise AssertionError("no self-colliding target found")


def test_a_self_colliding_move_is_refused_naming_shapes_distance_and_time_writing_nothing(open_sim):
    arm, tap = open_sim("so101")
    arm.torque(True)
    arm.move_joints(arm.cfg.pose("home"))
    n = len(tap.writes())
    with pytest.raises(SafetyError) as info:
        arm.move_joints(_self_colliding_target())
    assert REFUSAL.search(str(info.value)), str(info.value)
    assert "[collision].clearance" in str(info.value)
    assert len(tap.writes()) == n  # not one packet


def test_an_obstacle_added_from_python_refuses_a_move_through_it_until_removed(open_sim):
    arm, tap = open_sim("so101")
    arm.torque(True)
    target = np.array([0.0, 0.6, -0.4, 0.9, 0.0])  # reaching down in front of the arm
    arm.move_joints(arm.cfg.pose("home"))
    arm.scene.add_box("block", size=(0.06, 0.1, 0.06), center=(0.35, 0.0, 0.03))
    n = len(tap.goal_joints(arm))
    with pytest.raises(SafetyError, match=r"block box at t = [\d.]+ s"):
        arm.move_joints(target)
    assert len(tap.goal_joints(arm)) == n
    arm.scene.remove("block")
    arm.move_joints(target)
    assert np.allclose(arm.joints(), target, atol=0.01)


def test_a_streamed_goal_stops_before_contact(open_sim):
    arm, tap = open_sim("so101")
    arm.torque(True)
    arm.move_joints(arm.cfg.pose("home"))
    arm.scene.add_box("block", size=(0.06, 0.1, 0.06), center=(0.35, 0.0, 0.03))
    start = arm.joints()
    target = np.array([0.0, 0.6, -0.4, 0.9, 0.0])
    refused = None
    for k in range(400):
        want = start + (target - start) * min(1.0, k / 300)
        res = arm.stream_goal(want)
        arm.clock.sleep(arm.executor.dt)
        if res.refused:
            refused = res.refused
            break
    assert refused is not None and "block box" in refused
    d = arm.scene.guard.distances(res.goal)[0].min()
    assert d >= arm.scene.guard.clearance - 1e-9  # held outside the clearance, never in contact
    for _ in range(50):  # pushing on: the goal creeps up to the clearance, never into it
        again = arm.stream_goal(target)
        arm.clock.sleep(arm.executor.dt)
        assert arm.scene.guard.distances(again.goal)[0].min() >= arm.scene.guard.clearance - 1e-9
    assert not np.allclose(again.goal, target, atol=0.05)
    # on the wire: no goal packet ever put two shapes in contact (ticks round by < 0.1 deg)
    sent = tap.goal_joints(arm)
    assert arm.scene.guard.distances(sent).min() > 0.0


def test_a_path_that_starts_in_contact_may_only_move_away(monkeypatch):
    g = CollisionGuard.from_config(load_config("so101"))
    P = len(g.model.pairs)
    times = np.array([0.0, 0.02, 0.04])

    def path(*rows):  # distances per sample: pair 0 as given, every other pair far apart
        D = np.full((len(rows), P), 0.1)
        D[:, 0] = rows
        monkeypatch.setattr(g, "distances", lambda qs, below=None: D)
        return np.zeros((len(rows), 5))

    g.check_path(path(-0.01, -0.005, 0.02), "leaving", times=times)  # in contact, moving out
    g.check_path(path(-0.01, -0.01, 0.0), "staying", times=times)
    g.check_path(path(-0.01, -0.003, -0.008), "wavering", times=times)  # never deeper than -0.01
    with pytest.raises(SafetyError, match=r"pushing in refused: .* 12\.0 mm into .* t = 0\.02 s"):
        g.check_path(path(-0.01, -0.012, 0.0), "pushing in", times=times)
    with pytest.raises(SafetyError, match=r"back in refused: .* at t = 0\.04 s"):
        g.check_path(path(-0.01, 0.01, 0.0005), "back in", times=times)  # cleared: strict again
    with pytest.raises(SafetyError, match=r"from clear refused: .*within 0\.5 mm of.* t = 0\.02"):
        g.check_path(path(0.02, 0.0005, 0.03), "from clear", times=times)


def test_obstacles_inside_the_base_or_with_bad_sizes_are_refused(open_sim):
    arm, _ = open_sim("so101")
    with pytest.raises(ArgumentError, match="inside the base"):
        arm.scene.add_box("in_base", size=(0.05, 0.05, 0.05), center=(0.02, 0.0, 0.03))
    with pytest.raises(ArgumentError, match="radius must be > 0"):
        arm.scene.add_sphere("ball", -0.01, (0.3, 0, 0.1))
    with pytest.raises(ArgumentError, match="not a link's or 'table'"):
        arm.scene.add_sphere("table", 0.01, (0.3, 0, 0.1))
    with pytest.raises(ArgumentError, match="no obstacle named 'ghost'"):
        arm.scene.remove("ghost")
    assert arm.scene.obstacles == ()


def test_ik_takes_a_branch_that_does_not_collide():
    from armctl.kinematics.ik import analytic_solutions
    from armctl.motion.core import solve_within_limits

    cfg = load_config("so101")
    g = CollisionGuard.from_config(cfg)
    chain = cfg.chain
    rng = np.random.default_rng(4)
    lo, hi = np.array([j.soft_limits for j in cfg.joints]).T
    mixed = blocked = None
    for _ in range(3000):  # a target with a colliding and a clear branch; one with only bad ones
        q = lo + rng.random(len(lo)) * (hi - lo)
        target = chain.fk(q)[:3, 3]
        try:
            branches = analytic_solutions(chain, target, seed=q)
        except ValueError:
            continue
        ok = [g.violation(b) is None for b in branches]
        if mixed is None and len(ok) == 2 and all(ok):
            # a post (2 cm sphere) at the first branch's elbow, away from the other's: the
            # refit shapes seldom make one branch meet itself where the other is clear
            elbows = [chain.fk_frames(b)[3][:3, 3] for b in branches]
            post = Obstacle("post", Sphere(tuple(float(v) for v in elbows[0]), 0.02))
            g_post = CollisionGuard.from_config(cfg, [post])
            if g_post.violation(branches[0]) and g_post.violation(branches[1]) is None:
                mixed = (q, target, branches[1], g_post)
        if blocked is None and branches and not any(ok):
            blocked = (q, target)
        if mixed and blocked:
            break
    assert mixed is not None and blocked is not None
    q, target, clear, g_post = mixed
    got = solve_within_limits(chain, target, q, g_post)
    assert g_post.violation(got) is None and np.allclose(got, clear, atol=1e-6)
    # every branch collides: a refusal that says so and names the pair of the least bad one
    with pytest.raises(SafetyError, match=r"every IK solution \(\d+ tried\) brings the arm into "
                       r"itself.*: \w+ (capsule|sphere|box)( \d+)? .*(within|into).* of|into"):
        solve_within_limits(chain, blocked[1], blocked[0], g)
    # unless the tool breaks a workspace rule there too: then the plan refuses in those words
    got = solve_within_limits(chain, blocked[1], blocked[0], g, tool_ok=lambda q: False)
    assert g.violation(got) is not None


# a reach down in front of the arm, through a block put there (the test above)
REACH = np.array([0.0, 0.6, -0.4, 0.9, 0.0])


def _arm_with_block(open_sim):
    arm, tap = open_sim("so101")
    arm.torque(True)
    arm.move_joints(arm.cfg.pose("home"))
    arm.scene.add_box("block", size=(0.06, 0.1, 0.06), center=(0.35, 0.0, 0.03))
    return arm, tap


def _recording(arm, q0, q1):
    from armctl.teach_files import Recording

    t = np.linspace(0.0, 3.0, 151)
    s = (1 - np.cos(np.pi * t / t[-1]))[:, None] / 2  # at rest at both ends
    return Recording({"arm": "so101", "joints": list(arm.cfg.joint_names)}, t,
                     q0 + s * (q1 - q0))


def test_every_planner_refuses_a_plan_into_the_scene_when_it_plans_writing_nothing(open_sim):
    from armctl.teach_files import Keyframe, KeyframeSequence

    arm, tap = _arm_with_block(open_sim)
    n = len(tap.writes())
    seq = KeyframeSequence((Keyframe("joints", 0, joints=REACH),))
    off_home = arm.cfg.pose("home") + np.array([0.05, 0.0, 0.0, 0.0, 0.0])  # the approach moves
    rec = _recording(arm, off_home, REACH)
    planners = {
        "plan_move_joints": lambda: arm.plan_move_joints(REACH),
        "plan_sequence": lambda: arm.plan_sequence(seq),
        "run_sequence": lambda: arm.run_sequence(seq),
        "plan_play": lambda: arm.plan_play(rec),
        "play": lambda: arm.play(rec),  # the approach is clear: the replay is checked first
        "plan_line": lambda: arm.plan_line(arm.fk(REACH), rotation=False),
    }
    for name, plan in planners.items():
        with pytest.raises(SafetyError, match=r"block box at t = [\d.]+ s") as info:
            plan()
        assert REFUSAL.search(str(info.value)), (name, str(info.value))
        assert len(tap.writes()) == n, name  # not one packet, torque included


def test_a_plan_checked_when_made_runs_and_one_made_before_the_scene_changed_is_checked_again(
        open_sim):
    arm, tap = open_sim("so101")
    arm.torque(True)
    arm.move_joints(arm.cfg.pose("home"))
    plan = arm.plan_move_joints(REACH)  # clear now
    arm.scene.add_box("block", size=(0.06, 0.1, 0.06), center=(0.35, 0.0, 0.03))
    n = len(tap.writes())
    with pytest.raises(SafetyError, match="block box"):
        arm.execute(plan)
    assert len(tap.writes()) == n
    arm.scene.remove("block")
    arm.execute(plan)
    assert np.allclose(arm.joints(), REACH, atol=0.01)
