"""URDF import of ``<collision>`` geometry into [[link]] shapes: primitives with their origins,
links carried through fixed joints, meshes as covering capsules, and the links that get no
shape named with the reason (fixtures/collision_primitives.urdf, fixtures/meshes/lbar.stl)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from cfg_text_urdf import config_for_fixture

from armctl.cli.main import main
from armctl.kinematics.chain import Chain
from armctl.kinematics.shape_fit import covers, read_stl
from armctl.kinematics.spatial import make_pose
from armctl.kinematics.urdf_collision import shapes_from_urdf, shapes_toml

FIX = Path(__file__).parent / "fixtures"
URDF = FIX / "collision_primitives.urdf"
MESHES = FIX / "meshes"
JOINTS = ["shoulder", "elbow"]


def _imported():
    return shapes_from_urdf(URDF, joints=JOINTS, mesh_dirs=[MESHES])


def _by_link(imported):
    return {link: (joint, shapes) for link, joint, shapes in imported.links}


def test_primitives_keep_their_origins_in_the_carrying_joints_frame():
    links = _by_link(_imported())
    joint, (box,) = links["base_link"]
    assert joint == "base" and box["box"] == [0.12, 0.10, 0.02]
    assert np.allclose(box["center"], [0, 0, 0.01]) and np.allclose(box["rpy"], [0, 0, 0.3])
    joint, (cyl, sph) = links["upper"]
    # a cylinder along its z, turned onto the link's x: the capsule on that axis, ends 0..0.1
    assert joint == "shoulder" and cyl["radius"] == 0.02
    assert np.allclose(cyl["capsule"], [[0, 0, 0], [0.1, 0, 0]], atol=1e-12)
    assert np.allclose(sph["sphere"], [0.1, 0, 0]) and sph["radius"] == 0.025
    # through the fixed joint cover_mount (0.06, 0.02, 0, yaw 0.5): still the shoulder's frame
    joint, (cover,) = links["upper_cover"]
    expected = make_pose([0.06, 0.02, 0], [0, 0, 0.5]) @ np.array([0, 0.01, 0, 1])
    assert joint == "shoulder" and np.allclose(cover["sphere"], expected[:3])
    joint, shapes = links["fore"]
    capsule = shapes[-1]  # the <capsule> extension: radius, length along its z
    assert joint == "elbow" and capsule["radius"] == 0.012
    assert np.allclose(capsule["capsule"], [[0.015, 0, 0], [0.065, 0, 0]], atol=1e-12)


def test_a_mesh_becomes_capsules_that_hold_every_vertex_wherever_the_joints_are():
    """Posed by the URDF's own FK at random joint values, every vertex of the L-bar lies in
    the capsules posed by the frame of the joint they were put on."""
    links = _by_link(_imported())
    joint, shapes = links["fore"]
    caps = [s for s in shapes if s.get("mesh") == "lbar.stl"]
    assert 1 <= len(caps) <= 3
    tip = Chain.from_urdf(URDF, base_link="base_link", tip_link="fore")
    verts = read_stl((MESHES / "lbar.stl").read_bytes()).reshape(-1, 3) * 0.001
    T_mesh = make_pose([0, 0, 0], [0, 0, 0.2])  # the <collision> origin
    rng = np.random.default_rng(3)
    from armctl.kinematics.shape_fit import FittedCapsule

    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 2)
        T = tip.fk(q) @ T_mesh  # world <- mesh, by the URDF
        world = verts @ T[:3, :3].T + T[:3, 3]
        F = tip.fk_frames(q)[JOINTS.index(joint) + 1]  # the frame the shapes were put on
        posed = [FittedCapsule(*(F[:3, :3] @ np.asarray(c["capsule"]).T + F[:3, 3:]).T,
                               c["radius"]) for c in caps]
        assert covers(posed, world, tol=1e-9)


def test_links_without_shapes_are_named_with_the_reason():
    lacking = dict(_imported().lacking)
    assert lacking["finger"] == "it moves with joint 'finger_joint', which the arm does not have"
    assert lacking["camera"].startswith("mesh 'package://shapes_arm/meshes/camera.stl' not found")
    assert set(lacking) == {"finger", "camera"}


def test_without_trimesh_a_non_stl_mesh_is_named_with_the_extra(tmp_path, monkeypatch):
    (tmp_path / "lbar.dae").write_text("<COLLADA/>")
    text = URDF.read_text().replace("lbar.stl", "lbar.dae")
    (tmp_path / "arm.urdf").write_text(text)
    monkeypatch.setitem(sys.modules, "trimesh", None)  # import trimesh -> ImportError
    lacking = dict(shapes_from_urdf(tmp_path / "arm.urdf", joints=JOINTS,
                                    mesh_dirs=[tmp_path]).lacking)
    assert "needs trimesh (pip install armctl-servos[mesh])" in lacking["fore"]


def test_the_printed_toml_loads_as_the_arms_link_shapes():
    cfg = config_for_fixture(shapes_toml(_imported()))
    names = [lk.name for lk in cfg.collision.links]
    assert names == ["base_link", "upper", "upper_cover", "fore"]
    assert [lk.joint for lk in cfg.collision.links] == ["base", "shoulder", "shoulder", "elbow"]


def test_the_shapes_command_prints_toml_and_names_what_it_left_out(capsys):
    rc = main(["shapes", str(URDF), "--mesh-dir", str(MESHES), "--joints", *JOINTS])
    out, err = capsys.readouterr()
    assert rc == 0 and out.count("[[link]]") == 4
    assert "link 'finger' has no shape" in err and "link 'camera' has no shape" in err


def test_the_shapes_command_refuses_a_urdf_it_cannot_read(capsys, tmp_path):
    rc = main(["shapes", str(tmp_path / "missing.urdf")])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot read" in err and "Traceback" not in err
