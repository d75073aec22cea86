"""The doors to the physics: Arm.open(physics=True), --physics on the arm commands and on
`armctl sim serve`, and the hand's world commands (force, place, remove, payload)."""

from __future__ import annotations

import pytest

from armctl import Arm
from armctl.cli.main import main
from armctl.cli.sim_cmds import build_sim, control_joints
from armctl.config import load_config
from armctl.errors import ConfigError
from armctl.sim.control import SimControl

FAST = ["--sim-speed", "max", "--physics"]


def test_arm_commands_run_on_the_physics_and_keep_their_refusals(capsys):
    assert main(["park", "so101", *FAST]) == 0
    assert main(["torque", "so101", "off", *FAST]) == 3  # starts at home: raised, would fall
    assert "would fall" in capsys.readouterr().err


def test_an_arm_without_masses_is_refused_on_the_command_line_naming_them(capsys):
    assert main(["home", "ur5", *FAST]) == 2
    err = capsys.readouterr().err
    assert "no mass data" in err and "wrist_3" in err and "Traceback" not in err


def test_physics_needs_the_simulator():
    with pytest.raises(ConfigError, match="physics=True needs port='sim'"):
        Arm.open("so101", port="/dev/ttyUSB9", physics=True)


@pytest.fixture(scope="module")
def served():
    cfg = load_config("so101")
    sim = build_sim(cfg, physics=True)
    yield SimControl(sim.bus, control_joints(cfg, sim)), sim
    sim.close()


def test_the_hand_places_pushes_and_loads_the_physics_world(served):
    hand, sim = served
    assert hand.execute("place cube 0.03 0.03 0.03 0.05 0.25 0 0.015").startswith("ok: box cube")
    assert "cube" in sim.world.spec.objects
    assert hand.execute("payload 0.2").startswith("ok: payload 0.2 kg")
    assert sim.world.spec.payload_kg == pytest.approx(0.2)
    assert hand.execute("force elbow_flex 0 0 -3 0.2").startswith("ok: elbow_flex pushed")
    assert hand.execute("remove cube") == "ok: box cube removed"
    assert hand.execute("payload 0").startswith("ok:")
    assert sim.world.spec.objects == {} and sim.world.spec.payload_kg == 0.0


@pytest.mark.parametrize("line, words", [
    ("place cube 0.03 0.03 0.03 -0.05 0.25 0 0.1", "mass must be > 0 kg"),
    ("place cube 0.03 0.03 0.03 0.05 0.25 0 0.01", "inside the table"),
    ("force elbow_flex nan 0 0 0.2", "must be finite"),
    ("force elbow_flex 1 0 0 -1", "duration must be > 0 s"),
    ("payload -1", "finite mass >= 0 kg"),
    ("remove nothing", "no object named 'nothing'"),
])
def test_the_hand_refuses_what_the_physics_cannot_take(served, line, words):
    hand, sim = served
    before = (dict(sim.world.spec.objects), sim.world.spec.payload_kg)
    answer = hand.execute(line)
    assert answer.startswith("error:") and words in answer, answer
    assert (dict(sim.world.spec.objects), sim.world.spec.payload_kg) == before


def test_without_physics_the_world_commands_say_how_to_get_it():
    cfg = load_config("so101")
    sim = build_sim(cfg)
    try:
        answer = SimControl(sim.bus, control_joints(cfg, sim)).execute("payload 0.1")
        assert answer.startswith("error:") and "--physics" in answer
    finally:
        sim.close()


def test_the_physics_imports_mujoco_without_a_windowing_library_and_leaves_the_env():
    """A cold open (Arm.open(physics=True) in a fresh process) does not pay for MuJoCo's
    OpenGL / GLFW search: armctl never renders."""
    import os
    import subprocess
    import sys

    code = ("import os, sys; from armctl.sim.physics.world import load_mujoco; load_mujoco(); "
            "print('glfw' in sys.modules, 'MUJOCO_GL' in os.environ)")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=60, check=True).stdout.split()
    assert out == ["False", "False"]
