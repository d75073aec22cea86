"""URDF reader: joint types, defaults, path selection and errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from armctl.kinematics.urdf import URDFError, chain_from_urdf, chain_from_urdf_string

ARM = """<robot name="t">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="e"/>
  <joint name="j1" type="continuous"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/></joint>
  <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0.2 0 0" rpy="0 0 1.5707963267948966"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="c"/><child link="d"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="tcp" type="fixed"><parent link="d"/><child link="e"/>
    <origin xyz="0 0 0.05"/></joint>
</robot>"""


def test_types_defaults_and_fixed_folding():
    chain = chain_from_urdf_string(ARM)
    assert chain.joint_names == ("j1", "j2", "j3")
    assert chain.joint_types == ("revolute", "prismatic", "revolute")
    assert np.allclose(chain.limits, [[-math.pi, math.pi], [0, 0.3], [-1, 1]])
    assert np.allclose(chain.axes[2], [1, 0, 0])  # URDF's default axis
    # j2 slides along the rotated x (= world y at j1 = 0); TCP 5 cm above j3
    assert chain.fk([0, 0.1, 0])[:3, 3] == pytest.approx([0.2, 0.1, 0.15])


def test_tip_and_base_can_be_chosen():
    chain = chain_from_urdf_string(ARM, base_link="b", tip_link="d")
    assert chain.joint_names == ("j2", "j3")


def test_several_leaves_need_a_tip():
    text = ARM.replace("</robot>", '<link name="f"/><joint name="x" type="fixed">'
                       '<parent link="b"/><child link="f"/></joint></robot>')
    with pytest.raises(URDFError, match=r"several tip links .*e, f.*pass tip_link"):
        chain_from_urdf_string(text)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('type="prismatic"', 'type="floating"', "type 'floating' is not supported"),
        ('<limit lower="-1" upper="1" effort="1" velocity="1"/>', "",
         "a revolute joint needs <limit"),
        ('xyz="0.2 0 0"', 'xyz="0.2 0"', "origin xyz: expected 3 numbers"),
        ("<robot", "<robt", "not valid XML"),
    ],
)
def test_errors_name_the_joint_and_the_rule(old, new, message):
    with pytest.raises(URDFError, match=message):
        chain_from_urdf_string(ARM.replace(old, new, 1))


def test_unknown_tip_and_unreadable_file(tmp_path):
    with pytest.raises(URDFError, match="no link named 'zz'"):
        chain_from_urdf_string(ARM, tip_link="zz")
    with pytest.raises(URDFError, match="cannot read"):
        chain_from_urdf(tmp_path / "missing.urdf")


# ------------------------------------------------------------ files as real packages write them
FIXTURES = Path(__file__).parent / "fixtures"
MOBILE = FIXTURES / "mobile_manipulator.urdf"
INDUSTRIAL = FIXTURES / "industrial_6r.urdf"


def test_a_broken_joint_off_the_chain_does_not_stop_the_import():
    # the caster is 'floating' and the leg has no <limit>: neither is on the arm
    chain = chain_from_urdf(MOBILE, tip_link="grasp_point")
    assert chain.joint_names == ("arm_joint_1", "arm_joint_2", "arm_joint_3", "arm_joint_4")
    frames = chain.fk_all(np.zeros(4))
    assert "caster_joint" not in frames and "caster_wheel_joint" not in frames
    assert "leg_joint" not in frames
    assert frames["tool"][:3, 3] == pytest.approx([0.1 + 0.03 + 0.14 + 0.12, 0, 0.25 + 0.05
                                                   + 0.06 + 0.15])


def test_a_broken_joint_on_the_chain_is_still_named():
    with pytest.raises(URDFError, match="joint 'leg_joint': a revolute joint needs <limit"):
        chain_from_urdf(MOBILE, tip_link="leg_link")


def test_ambiguous_tips_are_listed():
    with pytest.raises(URDFError) as err:
        chain_from_urdf(MOBILE)
    msg = str(err.value)
    for tip in ("grasp_point", "finger_link", "camera_link", "wheel_left_link"):
        assert tip in msg
    assert "pass tip_link" in msg


def test_fixed_only_leaves_are_no_tips():
    # ROS-Industrial layout: base_link -> base (fixed only) beside the arm ending in tool0
    chain = chain_from_urdf(INDUSTRIAL)
    assert chain.dof == 6
    assert np.allclose(chain.fk(np.zeros(6)), chain.fk_all(np.zeros(6))["flange-tool0"])
    assert chain.fk_all(np.zeros(6))["base_link-base"][:3, 3] == pytest.approx([0, 0, 0.3])
    # the flange link splits flange and tool: the tool is flange -> tool0
    assert chain.tool[:3, 3] == pytest.approx([0, 0, 0.02])


def test_rounded_quarter_turns_still_get_the_spherical_wrist_closed_form():
    from armctl.kinematics.ik import solve_ik
    from armctl.kinematics.ik.analytic.geometry import detect_geometry
    from armctl.kinematics.ik.model import KinModel

    chain = chain_from_urdf(INDUSTRIAL)
    geo = detect_geometry(KinModel.from_chain(chain))
    assert geo is not None and geo.family == "spherical"
    assert geo.exact and geo.zyz is not None  # π/2 written with 9-11 digits is still exact
    q = np.array([0.3, -0.4, 0.8, 0.5, -0.7, 1.0])
    result = solve_ik(chain, chain.fk(q))
    assert result.success and result.method == "analytic:spherical"


def test_branches_off_the_chain_are_kept_with_their_frames():
    chain = chain_from_urdf(MOBILE, tip_link="grasp_point")
    finger_path = chain_from_urdf(MOBILE, tip_link="finger_link")
    camera_path = chain_from_urdf(MOBILE, tip_link="camera_link")
    q = np.array([0.4, -0.3, 0.6, 0.2])
    frames = chain.fk_all(q, {"finger_joint": 0.015})
    assert np.allclose(frames["finger_joint"], finger_path.fk(np.append(q, 0.015)), atol=1e-12)
    assert np.allclose(frames["camera_joint"], camera_path.fk(q[:2]), atol=1e-12)
    assert "wheel_left_joint" in frames  # hangs off the base


def test_a_tree_written_to_urdf_reads_back_with_its_branches():
    from armctl.config import load_config

    cfg = load_config("omx")  # OpenManipulator-X with its gripper finger off joint4
    back = chain_from_urdf_string(cfg.chain.to_urdf())  # no tip_link needed: 'tool' is the tip
    assert back.joint_names == cfg.chain.joint_names
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(cfg.chain.limits[:, 0], cfg.chain.limits[:, 1])
        finger = {"gripper": float(rng.uniform(-0.011, 0.02))}
        mine, theirs = cfg.chain.fk_all(q, finger), back.fk_all(q, finger)
        for name in mine:  # base, joints, flange, tool and the finger
            assert np.allclose(theirs[name], mine[name], atol=1e-12), name
