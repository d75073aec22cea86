"""Chain: forward kinematics, frames, the Jacobian, limits, trees."""

from __future__ import annotations

import math

import numpy as np
import pytest
from kin_helpers import numeric_jacobian, random_q

from armctl.errors import ChainError
from armctl.kinematics.chain import Chain, DHRow, Joint, dh_transform
from armctl.kinematics.spatial import make_pose, transl

L1, L2 = 0.3, 0.2
PLANAR_LIMITS = [(-math.pi, math.pi), (-math.pi, math.pi)]


def planar_standard() -> Chain:
    # A_i = Rz(q_i) Tx(L_i): the tool sits at the end of link 2
    return Chain.from_dh([(L1, 0, 0, 0), (L2, 0, 0, 0)], "dh-standard", limits=PLANAR_LIMITS)


def planar_modified() -> Chain:
    # Craig rows (a_{i-1}, alpha_{i-1}, d_i, theta_i); link 2's length is the tool offset
    return Chain.from_dh([(0, 0, 0, 0), (L1, 0, 0, 0)], "dh-modified", tool=transl([L2, 0, 0]),
                         limits=PLANAR_LIMITS)


def planar_axis_position() -> Chain:
    joints = [
        Joint("j1", "revolute", np.eye(4), (0, 0, 1), PLANAR_LIMITS[0]),
        Joint("j2", "revolute", transl([L1, 0, 0]), (0, 0, 1), PLANAR_LIMITS[1]),
    ]
    return Chain(joints, tool=transl([L2, 0, 0]))


@pytest.mark.parametrize("build", [planar_standard, planar_modified, planar_axis_position])
def test_two_link_planar_matches_closed_form(build):
    chain = build()
    rng = np.random.default_rng(0)
    for _ in range(50):
        t1, t2 = rng.uniform(-math.pi, math.pi, 2)
        T = chain.fk([t1, t2])
        x = L1 * math.cos(t1) + L2 * math.cos(t1 + t2)
        y = L1 * math.sin(t1) + L2 * math.sin(t1 + t2)
        assert T[:3, 3] == pytest.approx([x, y, 0.0], abs=1e-12)
        # the tool's x axis points along link 2
        assert T[:3, 0] == pytest.approx([math.cos(t1 + t2), math.sin(t1 + t2), 0.0], abs=1e-12)


def test_three_forms_of_the_planar_arm_agree_on_the_whole_pose():
    chains = [planar_standard(), planar_modified(), planar_axis_position()]
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, 2)
        poses = [c.fk(q) for c in chains]
        assert np.allclose(poses[0], poses[1], atol=1e-12)
        assert np.allclose(poses[0], poses[2], atol=1e-12)


def _spatial_arm_standard_rows():
    # a 4-DOF spatial arm with twists, offsets and one prismatic joint
    return [
        DHRow(a=0.05, alpha=math.pi / 2, d=0.10, theta=0.0),
        DHRow(a=0.25, alpha=0.0, d=0.02, theta=-0.3),
        DHRow(a=0.0, alpha=-math.pi / 2, d=0.05, theta=0.0, type="prismatic"),
        DHRow(a=0.03, alpha=0.4, d=0.07, theta=0.2),
    ]


def test_standard_dh_fk_equals_product_of_textbook_matrices():
    rows = _spatial_arm_standard_rows()
    chain = Chain.from_dh(rows, "dh-standard", limits=[(-3, 3), (-3, 3), (0.0, 0.2), (-3, 3)],
                          base=make_pose([0.1, 0, 0.2], [0, 0, 0.5]), tool=transl([0, 0, 0.04]))
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = random_q(chain, rng)
        T = chain.base
        for row, v in zip(rows, q):
            T = T @ dh_transform(row, v, "dh-standard")
        assert np.allclose(chain.fk(q), T @ chain.tool, atol=1e-12)


def test_modified_dh_fk_equals_product_of_textbook_matrices():
    rows = _spatial_arm_standard_rows()
    chain = Chain.from_dh(rows, "modified", limits=[(-3, 3), (-3, 3), (0.0, 0.2), (-3, 3)])
    q = np.array([0.3, -1.1, 0.05, 2.0])
    T = np.eye(4)
    for row, v in zip(rows, q):
        T = T @ dh_transform(row, v, "dh-modified")
    assert np.allclose(chain.fk(q), T, atol=1e-12)


def test_same_spatial_arm_in_dh_standard_modified_and_axis_position():
    """One arm, three descriptions: rewrite the standard rows as modified rows and as URDF-style
    joints by hand, and check the tool pose agrees at random q."""
    std = [(0.0, math.pi / 2, 0.2, 0.0), (0.3, 0.0, 0.0, 0.0), (0.25, -math.pi / 2, 0.0, 0.0)]
    lim = [(-3, 3)] * 3
    c_std = Chain.from_dh(std, "dh-standard", limits=lim)
    # modified rows carry the previous link's (a, alpha); the last link goes into the tool
    mod = [(0.0, 0.0, 0.2, 0.0), (0.0, math.pi / 2, 0.0, 0.0), (0.3, 0.0, 0.0, 0.0)]
    tool = make_pose([0.25, 0, 0], [-math.pi / 2, 0, 0])
    c_mod = Chain.from_dh(mod, "dh-modified", tool=tool, limits=lim)
    joints = [
        Joint("j1", "revolute", transl([0, 0, 0.0]), (0, 0, 1), lim[0]),
        Joint("j2", "revolute", make_pose([0, 0, 0.2], [math.pi / 2, 0, 0]), (0, 0, 1), lim[1]),
        Joint("j3", "revolute", transl([0.3, 0, 0]), (0, 0, 1), lim[2]),
    ]
    c_ap = Chain(joints, tool=tool)
    rng = np.random.default_rng(3)
    for _ in range(30):
        q = rng.uniform(-3, 3, 3)
        assert np.allclose(c_std.fk(q), c_mod.fk(q), atol=1e-12)
        assert np.allclose(c_std.fk(q), c_ap.fk(q), atol=1e-12)


def general_chain() -> Chain:
    """Axes not along z, a prismatic joint, a fixed joint folded into the next origin."""
    joints = [
        Joint("a", "revolute", make_pose([0, 0, 0.1], [0.3, 0.2, 0.1]), (0, 1, 0), (-2, 2)),
        Joint("b", "prismatic", make_pose([0.1, 0, 0]), (1, 1, 0), (0.0, 0.1)),
        Joint("mount", "fixed", make_pose([0, 0.05, 0], [0, 0, 1])),
        Joint("c", "revolute", make_pose([0, 0, 0.2]), (0, 0, -1), (-2, 2)),
        Joint("d", "revolute", make_pose([0.1, 0, 0.2], [1, 0, 0]), (1, 0, 0), (-2, 2)),
    ]
    return Chain(joints, base=make_pose([1, 2, 3], [0.1, 0.2, 0.3]), tool=transl([0, 0, 0.1]))


def test_general_axes_match_a_naive_product_and_frames_are_the_joints_own():
    chain = general_chain()
    assert chain.dof == 4
    assert chain.joint_names == ("a", "b", "c", "d")
    assert chain.joint_types == ("revolute", "prismatic", "revolute", "revolute")
    q = np.array([0.4, 0.05, -1.0, 0.7])
    T = chain.base
    frames = []
    joints = {j.name: j for j in chain.joints}
    for nm, v in zip(chain.joint_names, q):
        if nm == "c":
            T = T @ joints["mount"].origin
        T = T @ joints[nm].origin @ joints[nm].motion(v)
        frames.append(T)
    F = chain.fk_frames(q)
    assert F.shape == (6, 4, 4)
    assert np.allclose(F[0], chain.base)
    assert np.allclose(F[1:5], np.array(frames), atol=1e-12)
    assert np.allclose(F[5], T @ chain.tool, atol=1e-12)
    assert np.allclose(chain.fk(q), F[5], atol=1e-12)
    # the fixed joint's frame is still reachable by name
    frames_all = chain.fk_all(q)
    assert np.allclose(frames_all["mount"], frames[1] @ joints["mount"].origin, atol=1e-12)


def test_jacobian_matches_central_differences():
    rng = np.random.default_rng(4)
    chains = [general_chain(), planar_standard(),
              Chain.from_dh(_spatial_arm_standard_rows(), "dh-standard",
                            limits=[(-3, 3), (-3, 3), (0.0, 0.2), (-3, 3)])]
    for chain in chains:
        for _ in range(10):
            q = random_q(chain, rng)
            assert np.allclose(chain.jacobian(q), numeric_jacobian(chain, q), atol=1e-8)


def test_jacobian_columns_follow_the_textbook_formula():
    chain = general_chain()
    q = np.array([0.1, 0.02, 0.3, -0.2])
    F = chain.fk_frames(q)
    J = chain.jacobian(q)
    p_tool = F[-1][:3, 3]
    for i, kind in enumerate(chain.joint_types):
        a = F[i + 1][:3, :3] @ chain.axes[i]
        if kind == "revolute":
            expected = np.concatenate([np.cross(a, p_tool - F[i + 1][:3, 3]), a])
        else:
            expected = np.concatenate([a, np.zeros(3)])
        assert np.allclose(J[:, i], expected, atol=1e-12)


def test_fk_jacobian_equals_the_separate_calls():
    chain = general_chain()
    q = np.array([-0.5, 0.08, 1.2, 0.3])
    T, J = chain.fk_jacobian(q)
    assert np.allclose(T, chain.fk(q))
    assert np.allclose(J, chain.jacobian(q))


def test_results_are_fresh_arrays():
    chain = planar_standard()
    T1 = chain.fk([0.1, 0.2])
    T1[:] = 0.0
    assert chain.fk([0.1, 0.2])[3, 3] == 1.0
    with pytest.raises(ValueError):
        chain.limits[0, 0] = 5.0  # read-only


def test_wrong_number_of_joint_values_is_a_clear_error():
    with pytest.raises(ValueError, match="expected 2 joint values, got 3"):
        planar_standard().fk([0.0, 0.0, 0.0])


def test_limits_mid_clip_within():
    chain = Chain.from_dh([(0.1, 0, 0, 0), (0.1, 0, 0, 0)], limits=[(-1.0, 2.0), (0.0, 1.0)])
    assert np.allclose(chain.mid(), [0.5, 0.5])
    assert np.allclose(chain.clip([5.0, -5.0]), [2.0, 0.0])
    assert chain.within_limits([2.0, 0.0])
    assert not chain.within_limits([2.001, 0.0])
    assert chain.limit_violations([2.5, 0.5]) == [("joint1", 2.5, -1.0, 2.0)]


def test_with_tool_and_with_base_return_modified_copies():
    chain = planar_standard()
    q = [0.3, -0.4]
    longer = chain.with_tool(transl([0.1, 0, 0]))
    assert np.linalg.norm(longer.fk(q)[:3, 3] - chain.fk(q)[:3, 3]) == pytest.approx(0.1)
    lifted = chain.with_base(transl([0, 0, 1.0]))
    assert lifted.fk(q)[2, 3] == pytest.approx(chain.fk(q)[2, 3] + 1.0)
    assert np.allclose(chain.tool, np.eye(4))  # the original is unchanged


def test_tree_fk_all_returns_both_gripper_fingers():
    joints = [
        Joint("pan", "revolute", np.eye(4), (0, 0, 1), (-3, 3)),
        Joint("wrist", "revolute", transl([0.2, 0, 0]), (0, 1, 0), (-2, 2)),
        Joint("finger_left", "prismatic", transl([0.05, 0.01, 0]), (0, 1, 0), (0.0, 0.03),
              parent="wrist"),
        Joint("finger_right", "prismatic", transl([0.05, -0.01, 0]), (0, -1, 0), (0.0, 0.03),
              parent="wrist"),
    ]
    chain = Chain(joints, tool=transl([0.06, 0, 0]))
    assert chain.dof == 2  # the fingers are branches, not part of q
    frames = chain.fk_all([0.0, 0.0], {"finger_left": 0.02, "finger_right": 0.02})
    assert set(frames) >= {"base", "pan", "wrist", "flange", "tool", "finger_left", "finger_right"}
    assert frames["finger_left"][:3, 3] == pytest.approx([0.25, 0.03, 0.0])
    assert frames["finger_right"][:3, 3] == pytest.approx([0.25, -0.03, 0.0])
    assert frames["tool"][:3, 3] == pytest.approx([0.26, 0.0, 0.0])
    with pytest.raises(ValueError, match="no moving branch joint named finger_middle"):
        chain.fk_all([0.0, 0.0], {"finger_middle": 0.01})
    turned = chain.fk_all([math.pi / 2, 0.0])
    assert turned["finger_left"][:3, 3] == pytest.approx([-0.01, 0.25, 0.0], abs=1e-12)


def test_bad_chain_definitions_raise():
    with pytest.raises(ValueError, match="duplicate joint names"):
        Chain([Joint("a"), Joint("a")])
    with pytest.raises(ValueError, match="parent frame 'nowhere'"):
        Chain([Joint("a"), Joint("b", parent="nowhere")])
    with pytest.raises(ValueError, match=r"min .* must be below max"):
        Joint("a", limits=(1.0, 0.0))
    with pytest.raises(ValueError, match="axis must not be zero"):
        Joint("a", axis=(0, 0, 0))


def test_reach_bounds_the_tool_distance():
    chain = Chain.from_dh(_spatial_arm_standard_rows(), "dh-standard",
                          limits=[(-3, 3), (-3, 3), (0.0, 0.2), (-3, 3)])
    rng = np.random.default_rng(5)
    origin = chain.fk_frames(chain.mid())[1][:3, 3]
    for _ in range(200):
        p = chain.fk(random_q(chain, rng))[:3, 3]
        assert np.linalg.norm(p - origin) <= chain.reach() + 1e-12


def test_returned_frames_are_not_overwritten_by_later_calls():
    chain = general_chain()
    q1, q2 = np.array([0.1, 0.02, 0.3, -0.2]), np.array([-1.0, 0.08, 1.0, 0.5])
    F1 = chain.fk_frames(q1)
    T1, J1 = chain.fk_jacobian(q1)
    keep = (F1.copy(), T1.copy(), J1.copy())
    chain.fk_frames(q2)
    chain.fk_jacobian(q2)
    chain.fk(q2)
    assert np.array_equal(F1, keep[0]) and np.array_equal(T1, keep[1])
    assert np.array_equal(J1, keep[2])


def test_one_chain_is_safe_to_share_between_threads():
    import threading

    chain = Chain.from_dh(_spatial_arm_standard_rows(), "dh-standard",
                          limits=[(-3, 3), (-3, 3), (0.0, 0.2), (-3, 3)])
    rng = np.random.default_rng(9)
    qs = [random_q(chain, rng) for _ in range(100)]
    expected = [(chain.fk(q), chain.jacobian(q)) for q in qs]
    wrong: list[int] = []

    def hammer() -> None:
        for _ in range(5):
            for k, q in enumerate(qs):
                T, J = chain.fk_jacobian(q)
                if not (np.array_equal(T, expected[k][0]) and np.array_equal(J, expected[k][1])):
                    wrong.append(k)

    threads = [threading.Thread(target=hammer) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert wrong == []


def test_chain_pickles_and_deep_copies():
    import copy
    import pickle

    chain = general_chain()
    q = np.array([0.2, 0.05, -0.3, 0.4])
    chain.fk(q)  # scratch buffers exist now
    for other in (pickle.loads(pickle.dumps(chain)), copy.deepcopy(chain)):
        assert np.allclose(other.fk(q), chain.fk(q))
        assert np.allclose(other.jacobian(q), chain.jacobian(q))


@pytest.mark.parametrize("convention", ["dh-standard", "dh-modified"])
def test_fixed_dh_rows_are_constant_transforms(convention):
    rows = [
        DHRow(a=0.1, alpha=0.5, d=0.2, theta=0.1),
        DHRow(a=0.05, alpha=-0.3, d=0.01, theta=0.7, type="fixed"),
        DHRow(a=0.2, alpha=1.0, d=0.0, theta=-0.2),
    ]
    chain = Chain.from_dh(rows, convention, limits=[(-3, 3), None, (-3, 3)])
    assert chain.dof == 2
    q = np.array([0.4, -0.9])
    T = dh_transform(rows[0], q[0], convention) @ dh_transform(rows[1], 0.0, convention)
    T = T @ dh_transform(rows[2], q[1], convention)
    assert np.allclose(chain.fk(q), T, atol=1e-12)
    assert np.allclose(chain.jacobian(q), numeric_jacobian(chain, q), atol=1e-8)


def test_dh_rows_as_tables_are_the_rows_and_bad_values_are_refused():
    tables = [{"a": 0.1, "alpha": 0.5, "d": 0.2, "theta": 0.1},
              {"a": 0.05, "alpha": -0.3, "d": 0.01, "theta": 0.7, "type": "fixed"},
              {"a": np.float32(0.2), "alpha": 1}]  # absent: 0; numpy and int numbers are numbers
    rows = [DHRow(0.1, 0.5, 0.2, 0.1), DHRow(0.05, -0.3, 0.01, 0.7, "fixed"),
            DHRow(float(np.float32(0.2)), 1.0)]
    q = np.array([0.4, -0.9])
    lim = [(-3, 3), None, (-3, 3)]
    assert np.allclose(Chain.from_dh(tables, limits=lim).fk(q),
                       Chain.from_dh(rows, limits=lim).fk(q))
    for bad, words in (({"a": "0.1"}, "a DH row's a must be a number"),
                       ({"theta": True}, "a DH row's theta must be a number"),
                       ({"type": 1}, "a DH row's type must be one of")):
        with pytest.raises(ChainError, match=words):
            Chain.from_dh([bad])


def test_with_limits_narrows_and_keeps_the_geometry():
    chain = planar_standard()
    narrow = chain.with_limits([(-1, 1), (-0.5, 0.5)])
    assert np.allclose(narrow.limits, [[-1, 1], [-0.5, 0.5]])
    assert np.allclose(narrow.fk([0.3, 0.2]), chain.fk([0.3, 0.2]))


def test_kinematics_errors_are_armctl_errors_and_value_errors():
    from armctl.errors import ArmctlError, ChainError, KinematicsError, TrajectoryError, URDFError
    from armctl.kinematics.trajectory import minimum_profile
    from armctl.kinematics.urdf import URDFError as URDFErrorFromUrdf
    from armctl.kinematics.urdf import chain_from_urdf_string

    assert URDFErrorFromUrdf is URDFError  # the old import path keeps working
    with pytest.raises(KinematicsError) as bad_q:
        planar_standard().fk([0.0, 0.0, 0.0])
    with pytest.raises(ChainError) as bad_chain:
        Chain([Joint("a"), Joint("a")])
    with pytest.raises(URDFError) as bad_urdf:
        chain_from_urdf_string("<robt/>")
    with pytest.raises(TrajectoryError) as bad_profile:
        minimum_profile("wobbly", 1.0, 1.0)
    for err in (bad_q, bad_chain, bad_urdf, bad_profile):
        assert isinstance(err.value, ArmctlError) and isinstance(err.value, ValueError)
        assert err.value.exit_code == 2  # the CLI prints one line and exits 2, no traceback


def test_fk_into_writes_the_callers_buffer_and_the_jacobian_is_world_vw():
    chain = planar_standard()
    out = np.zeros((4, 4))
    q = [0.3, -0.2]
    assert chain.fk_into(q, out) is out
    assert np.allclose(out, chain.fk(q))
    # rows v then ω in world axes: both joints of the planar arm turn about world z
    J = chain.jacobian(q)
    assert np.allclose(J[5], [1.0, 1.0]) and np.allclose(J[3:5], 0.0)
    T, J2 = chain.fk_jacobian(q)
    assert np.allclose(T, out) and np.allclose(J2, J)
