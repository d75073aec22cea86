"""Tasks mean what the docs say; bad requests get clear errors; 5-DOF arms never pretend."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ik_helpers import random_q, shipped, target_for

from armctl.kinematics.ik import IKInputError, IKTarget, pitch_of, solve_ik
from armctl.kinematics.ik.solve import solver_for


@pytest.mark.parametrize("name", ["so101", "omx", "ur5", "panda"])
def test_pitch_ninety_degrees_points_the_tool_straight_down(name):
    chain = shipped(name)
    model = solver_for(chain).model
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(12):
        q = random_q(chain, rng)
        p = chain.fk(q)[:3, 3]
        res = solve_ik(chain, IKTarget(p, pitch=math.pi / 2), restarts=4, explain=False)
        if res.success:
            a = chain.fk(res.q)[:3, :3] @ model.approach
            assert a[2] == pytest.approx(-1.0, abs=1e-6)
            hits += 1
    assert hits >= 3


def test_pitch_of_is_zero_for_a_horizontal_outward_tool():
    T = np.eye(4)
    T[:3, 3] = [0.3, 0.0, 0.2]
    up, base = np.array([0.0, 0.0, 1.0]), np.zeros(3)
    assert pitch_of(T, np.array([1.0, 0, 0]), up, base) == pytest.approx(0.0)
    assert pitch_of(T, np.array([0, 0, -1.0]), up, base) == pytest.approx(math.pi / 2)  # down
    assert abs(pitch_of(T, np.array([-1.0, 0, 0]), up, base)) == pytest.approx(math.pi)


def test_wrist_roll_is_honoured_on_a_desktop_arm():
    chain = shipped("so101")
    rng = np.random.default_rng(8)
    q = random_q(chain, rng)
    tgt = target_for(chain, q, "position+pitch")
    res = solve_ik(chain, IKTarget(tgt.position, pitch=tgt.pitch, roll=q[4]))
    assert res.success and res.q[4] == pytest.approx(q[4], abs=1e-6)
    with pytest.raises(IKInputError, match="roll"):
        solve_ik(shipped("panda"), IKTarget(tgt.position, pitch=0.3, roll=0.1))


def test_auto_task_follows_the_target_kind():
    chain = shipped("ur5")
    T = chain.fk(chain.mid() + 0.2)
    assert solve_ik(chain, T).task == "pose"
    assert solve_ik(chain, T[:3, 3]).task == "position"
    assert solve_ik(chain, IKTarget(T[:3, 3], axis=T[:3, 2])).task == "position+axis"
    assert solve_ik(chain, IKTarget(T[:3, 3], pitch=0.5)).task == "position+pitch"
    assert solve_ik(chain, T, task="position").position_error < 1e-4


def test_five_dof_arm_asked_for_an_impossible_pose_says_what_it_can_do():
    chain = shipped("so101")
    T = chain.fk(chain.mid() + 0.1)
    # tilt the tool sideways (about its approach-perpendicular axis): out of the arm's plane
    tilt = np.eye(4)
    c, s = math.cos(0.4), math.sin(0.4)
    tilt[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    bad = T.copy()
    bad[:3, :3] = tilt[:3, :3] @ T[:3, :3]
    res = solve_ik(chain, bad)
    assert not res.success
    assert "position+pitch" in res.message and "orientation" in res.message
    # a pose that the 5-DOF arm does have is solved exactly
    assert solve_ik(chain, T).success


def test_position_out_of_reach_for_a_pose_is_named():
    chain = shipped("omx")
    T = np.eye(4)
    T[:3, 3] = [0.2, 0.0, 0.9]
    res = solve_ik(chain, T)
    assert not res.success and "reach" in res.message


@pytest.mark.parametrize(("target", "kw", "match"), [
    ([1.0, 2.0], {}, "4x4 pose, a 3-vector"),
    (np.eye(3), {}, "4x4 pose, a 3-vector"),
    ([0.1, 0.0, np.nan], {}, "finite"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), {}, "proper rotation"),
    ([0.2, 0.0, 0.2], {"task": "pose"}, "needs a rotation"),
    ([0.2, 0.0, 0.2], {"task": "spin"}, "unknown IK task"),
    ([0.2, 0.0, 0.2], {"method": "magic"}, "unknown IK method"),
    ([0.2, 0.0, 0.2], {"seed": [0.0, 1.0]}, "seed must be 6"),
    ([0.2, 0.0, 0.2], {"weights": [1, 1, 1, 1, 1, -1]}, "positive"),
    (IKTarget([0.2, 0, 0.2], axis=[0, 0, 0]), {}, "zero vector"),
    ([0.2, 0.0, 0.2], {"restarts": -1}, "restarts must be a whole number >= 0"),
    ([0.2, 0.0, 0.2], {"restarts": 2.5}, "restarts must be a whole number"),
    ([0.2, 0.0, 0.2], {"max_iterations": -3}, "max_iterations must be a whole number >= 0"),
])
def test_bad_requests_raise_clear_errors(target, kw, match):
    with pytest.raises(IKInputError, match=match):
        solve_ik(shipped("ur5"), target, **kw)


def test_analytic_method_on_a_chain_without_a_closed_form_is_refused():
    with pytest.raises(IKInputError, match="no closed-form family"):
        solve_ik(shipped("panda"), shipped("panda").fk(shipped("panda").mid()),
                 method="analytic")


def test_seed_defaults_to_mid_limits_and_an_unreachable_answer_is_the_closest_found():
    chain = shipped("koch")
    target = np.array([5.0, 0.0, 0.0])
    res = solve_ik(chain, target)
    again = solve_ik(chain, target, seed=chain.mid())
    assert np.array_equal(res.q, again.q)  # no seed means the middle of the limits
    assert not res.success and chain.within_limits(res.q)
    seed_miss = np.linalg.norm(chain.fk(chain.mid())[:3, 3] - target)
    miss = np.linalg.norm(chain.fk(res.q)[:3, 3] - target)
    assert miss < seed_miss  # the arm reaches towards the target, not left at the seed
    assert abs(miss - res.position_error) < 1e-9
    assert "out of reach" in res.message and f"{miss * 1000:.1f} mm" in res.message


def test_prismatic_joints_are_solved_numerically_within_their_stroke():
    from armctl.kinematics.chain import Chain, DHRow

    # SCARA-like: two revolute joints about z, then a vertical prismatic stroke of 0..0.2 m
    chain = Chain.from_dh([DHRow(0.3, 0.0, 0.0, 0.0), DHRow(0.2, math.pi, 0.0, 0.0),
                           DHRow(0.0, 0.0, 0.0, 0.0, "prismatic")],
                          limits=[(-2.5, 2.5), (-2.5, 2.5), (0.0, 0.2)])
    q = np.array([0.4, -0.9, 0.12])
    res = solve_ik(chain, chain.fk(q)[:3, 3])
    assert res.success and res.method == "lm"
    assert 0.0 <= res.q[2] <= 0.2
    past = chain.fk(np.array([0.4, -0.9, 0.3]))[:3, 3]  # 0.1 m past the end of the stroke
    res = solve_ik(chain, past, restarts=5)
    assert not res.success and 0.0 <= res.q[2] <= 0.2
