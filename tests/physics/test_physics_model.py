"""The physics model is the config's arm: its forward kinematics is the config's, its masses
are the shipped vendor data, and an arm or object the physics cannot take is refused."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.config import load_config
from armctl.errors import ConfigError
from armctl.motion.sim_factory import physics_spec
from armctl.sim import SimClock
from armctl.sim.physics.inertia import LinkInertia, data_file, load_inertials, urdf_inertials
from armctl.sim.physics.mjcf import BoxObject
from armctl.sim.physics.world import PhysicsWorld

DESK_ARMS = ["so101", "koch", "wx250s", "px100", "omx"]


@pytest.fixture(scope="module", params=DESK_ARMS)
def world(request):
    cfg = load_config(request.param)
    return cfg, PhysicsWorld(physics_spec(cfg), SimClock())


def test_fk_of_the_physics_model_is_the_configs(world):
    import mujoco

    cfg, w = world
    rng = np.random.default_rng(7)
    for _ in range(25):
        q = rng.uniform(cfg.chain.limits[:, 0], cfg.chain.limits[:, 1])
        for name, v in zip(cfg.joint_names, q):
            w.data.qpos[w.model.joint(name).qposadr[0]] = v
        mujoco.mj_kinematics(w.model, w.data)
        T = w.tool_pose()
        F = cfg.chain.fk(q)
        assert np.abs(T[:3, 3] - F[:3, 3]).max() < 1e-6  # m
        assert np.abs(T[:3, :3] - F[:3, :3]).max() < 1e-6


def test_every_moving_body_carries_the_shipped_mass(world):
    cfg, w = world
    data = load_inertials(data_file(cfg.name))
    for b in w.spec.bodies:
        assert w.model.body(b.name).mass[0] == pytest.approx(data[b.name].mass)
    assert 0.15 < sum(d.mass for d in data.values()) < 2.0  # kg: desk arms


def test_an_arm_without_mass_data_is_refused_naming_what_is_missing():
    cfg = load_config("ur5")
    with pytest.raises(ConfigError) as err:
        physics_spec(cfg)
    msg = str(err.value)
    assert "no mass data" in msg and cfg.joint_names[0] in msg and "import_inertials" in msg


def test_a_data_file_missing_one_joint_names_it(tmp_path, monkeypatch):
    cfg = load_config("px100")
    text = data_file("px100").read_text(encoding="utf-8")
    cut = text.replace("[links.elbow]", "[links.not_a_joint]")
    (tmp_path / "px100.toml").write_text(cut, encoding="utf-8")
    monkeypatch.setattr("armctl.sim.physics.inertia.DATA_DIR", tmp_path)
    with pytest.raises(ConfigError, match="no mass data for elbow;"):
        physics_spec(cfg)


@pytest.mark.parametrize("mass, inertia, words", [
    (-0.1, "[1e-5, 1e-5, 1e-5, 0, 0, 0]", "mass must be > 0 kg"),
    (0.1, "[1e-5, 1e-5, 5e-5, 0, 0, 0]", "not a rigid body"),
    ("nan", "[1e-5, 1e-5, 1e-5, 0, 0, 0]", "non-finite"),
])
def test_impossible_link_data_is_refused(tmp_path, mass, inertia, words):
    p = tmp_path / "arm.toml"
    p.write_text(f"[links.j1]\nmass = {mass}\ncom = [0, 0, 0]\ninertia = {inertia}\n",
                 encoding="utf-8")
    with pytest.raises(ConfigError, match=words):
        load_inertials(p)


URDF = """<robot name="r">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="0.2"/>
    <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.1"/>
    <inertia ixx="2e-5" iyy="2e-5" izz="2e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="dummy"><inertial><mass value="0.001"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/></joint>
  <joint name="mount" type="fixed"><origin xyz="0.3 0 0.1"/><parent link="a"/>
    <child link="b"/></joint>
  <joint name="tip" type="fixed"><parent link="b"/><child link="dummy"/></joint>
</robot>"""


def test_urdf_import_keeps_inertial_and_lumps_fixed_children():
    link = urdf_inertials(URDF, {"shoulder": "j1"})["shoulder"]
    assert link.mass == pytest.approx(0.3)  # the placeholder (1 g, 0.001 kg m^2) is skipped
    assert link.com == pytest.approx((0.1, 0.0, 0.1))  # (0.2*0 + 0.1*0.3) / 0.3
    # parallel axis: about the joint com, each body's offset along x is -0.1 / +0.2 m
    assert link.inertia[1] == pytest.approx(1e-4 + 2e-5 + 0.2 * 0.01 + 0.1 * 0.04)
    assert link.inertia[0] == pytest.approx(1e-4 + 2e-5)


def test_urdf_import_names_an_unknown_joint():
    with pytest.raises(ConfigError, match="no joint named j9"):
        urdf_inertials(URDF, {"shoulder": "j9"})


@pytest.mark.parametrize("box, words", [
    (BoxObject((0.03, 0.03, 0.03), 0.05, (0.2, 0.0, 0.01)), "inside the table"),
    (BoxObject((0.03, 0.03, 0.03), -0.05, (0.2, 0.0, 0.1)), "mass must be > 0 kg"),
    (BoxObject((0.03, 0.0, 0.03), 0.05, (0.2, 0.0, 0.1)), "sizes must be > 0 m"),
    (BoxObject((0.03, 0.03, 0.03), 0.05, (float("nan"), 0.0, 0.1)), "finite"),
])
def test_a_box_the_physics_cannot_take_is_refused_and_changes_nothing(box, words):
    cfg = load_config("so101")
    w = PhysicsWorld(physics_spec(cfg), SimClock())
    with pytest.raises(ConfigError, match=words):
        w.place("cube", box)
    assert w.spec.objects == {}


@pytest.mark.parametrize("force, duration, words", [
    ((float("nan"), 0, 0), 0.1, "finite"),
    ((1, 0), 0.1, "3 finite numbers"),
    ((1, 0, 0), 0.0, "duration must be > 0 s"),
])
def test_a_push_the_physics_cannot_take_is_refused(force, duration, words):
    w = PhysicsWorld(physics_spec(load_config("so101")), SimClock())
    with pytest.raises(ConfigError, match=words):
        w.push("elbow_flex", force, duration)
    with pytest.raises(ConfigError, match="no link 'elbo'"):
        w.push("elbo", (1, 0, 0), 0.1)


@pytest.mark.parametrize("kg", [-0.1, float("nan"), float("inf")])
def test_an_impossible_payload_is_refused(kg):
    w = PhysicsWorld(physics_spec(load_config("so101")), SimClock())
    with pytest.raises(ConfigError, match="finite mass >= 0 kg"):
        w.set_payload(kg)
    assert w.spec.payload_kg == 0.0


def test_link_lumping_is_the_parallel_axis_theorem():
    a = LinkInertia(1.0, (0.0, 0.0, 0.0), (1e-3, 1e-3, 1e-3, 0, 0, 0))
    b = LinkInertia(1.0, (0.2, 0.0, 0.0), (1e-3, 1e-3, 1e-3, 0, 0, 0))
    both = a.plus(b)
    assert both.com == pytest.approx((0.1, 0.0, 0.0))
    assert both.inertia[:3] == pytest.approx((2e-3, 2e-3 + 0.02, 2e-3 + 0.02))


@pytest.mark.parametrize("name", ["px100", "wx250s"])
def test_the_interbotix_fingers_slide_as_their_linkage_turns_the_horn(name):
    """The gripper servo's horn drives both fingers through a crank-slider: the model's
    fingers sit where the linkage puts them over the horn's whole range (the MuJoCo
    coupling is a quartic fit: within 0.05 mm), mirrored, inside the vendor's 15..37 mm."""
    import mujoco

    from armctl.sim.physics.linkage import load_fingers

    cfg = load_config(name)
    w = PhysicsWorld(physics_spec(cfg), SimClock())
    fingers = load_fingers(data_file(name))
    assert fingers is not None and [f.name for f in w.spec.fingers] == list(fingers.names)
    g = cfg.gripper
    for q in np.linspace(g.limits[0], g.limits[1], 9):
        w.set_q(g.name, float(q))
        travel = float(fingers.linkage.travel(q))
        assert 0.015 - 1e-3 < travel < 0.037 + 1e-3
        for f in w.spec.fingers:
            assert w.joint_q(f.name) == pytest.approx(travel, abs=5e-5)  # m
    # the open gripper's pads stand its config width apart, less the pads' inset
    w.set_q(g.name, g.open)
    mujoco.mj_kinematics(w.model, w.data)
    left, right = (w.data.geom(f"{f.name}_pad_0") for f in w.spec.fingers)
    gap = float(np.linalg.norm(left.xpos - right.xpos)) - 2 * w.model.geom(
        f"{w.spec.fingers[0].name}_pad_0").size[0]
    assert gap == pytest.approx(2 * (float(fingers.linkage.travel(g.open)) - fingers.pad_inset),
                                abs=1e-4)
    assert 2 * float(fingers.linkage.travel(g.open)) <= g.width + 1e-3  # m: the config's width


def test_the_so101_jaw_faces_stand_where_the_vendor_meshes_put_them():
    """At the gripper's zero the faces' spheres touch the measured planes (wrist link x;
    armctl/data/physics/so101.toml [jaws]): 23.5 mm apart where the moving jaw's long face
    meets the fixed jaw's middle step, 19.8 mm a step lower, 17.8 mm at the tips."""
    import mujoco

    cfg = load_config("so101")
    w = PhysicsWorld(physics_spec(cfg), SimClock())
    w.set_q(cfg.gripper.name, 0.0)
    mujoco.mj_kinematics(w.model, w.data)
    wrist = w.data.body("wrist_roll")

    def face_x(name: str) -> list[float]:  # the sphere's surface toward the other jaw (m)
        out = []
        for k in range(12):
            g = w.data.geom(f"{name}_pad_{k}")
            x = float((wrist.xmat.reshape(3, 3).T @ (g.xpos - wrist.xpos))[0])
            r = float(w.model.geom(f"{name}_pad_{k}").size[0])
            out.append(x + r if name.endswith("fixed") else x - r)
        return out

    fixed, moving = face_x("gripper_fixed"), face_x("gripper")
    # the faces in order from the wrist to the tip: 0..3, 4..7, 8..11 on each jaw
    assert moving[0] - fixed[4] == pytest.approx(0.0235, abs=1e-4)  # m: level with each other
    assert moving[4] - fixed[8] == pytest.approx(0.0198, abs=1e-4)
    assert moving[8] - fixed[8] == pytest.approx(0.0178, abs=1e-4)  # the tips


def test_the_koch_jaw_faces_meet_at_closed_and_part_as_the_config_opens():
    """The Koch's faces (its URDF meshes', mirrored so +q opens as the config says): 3 mm
    apart at the tips at the joint's zero, wider at the config's open."""
    import mujoco

    cfg = load_config("koch")
    w = PhysicsWorld(physics_spec(cfg), SimClock())

    def tip_gap(q: float) -> float:  # m: between the tip faces' surfaces, wrist link x
        w.set_q(cfg.gripper.name, q)
        mujoco.mj_kinematics(w.model, w.data)
        wrist = w.data.body("wrist_roll")
        x = [float((wrist.xmat.reshape(3, 3).T @ (w.data.geom(n).xpos - wrist.xpos))[0])
             for n in ("gripper_fixed_pad_4", "gripper_pad_4")]
        return x[1] - x[0] - 2 * float(w.model.geom("gripper_pad_4").size[0])

    assert tip_gap(0.0) == pytest.approx(0.003, abs=1e-3)
    assert tip_gap(cfg.gripper.open) > tip_gap(0.0) + 0.02


@pytest.mark.parametrize("arm, edit, words", [
    ("so101", ("palm = [0.0, 0.0, -0.03]", 'palm = ["0.0", 0.0, -0.03]'), r"\[jaws\] needs"),
    ("so101", ("sphere_radius = 0.002", "sphere_radius = true"), r"\[jaws\] needs"),
    ("px100", ("pad_inset = 0.009", 'pad_inset = "0.009"'), r"\[fingers\] needs"),
    ("px100", ("[fingers]", "[x]"), r"\[fingers\] must be a table"),
])
def test_a_gripper_table_takes_numbers_not_strings_or_bools(tmp_path, arm, edit, words):
    """The [jaws] and [fingers] tables of a physics file are read value by value: a number
    written as a string, or a bool, is refused naming what the table needs (float() took
    them before); a [fingers] that is no table too."""
    from armctl.sim.physics.jaws import load_jaws
    from armctl.sim.physics.linkage import load_fingers

    text = data_file(arm).read_text(encoding="utf-8")
    assert edit[0] in text
    text = text.replace(*edit)
    if edit[1] == "[x]":
        text = "fingers = 3\n" + text
    path = tmp_path / f"{arm}.toml"
    path.write_text(text, encoding="utf-8")
    load = load_jaws if arm == "so101" else load_fingers
    assert load(data_file(arm)) is not None  # the shipped file reads
    with pytest.raises(ConfigError, match=words):
        load(path)
