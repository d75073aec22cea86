"""Loading configs: units to SI, chain, servos, poses, safety/jog defaults, bundled names."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from cfg_text import VALID, load_text, variant

from armctl.config import bundled_config_names, load_config, resolve_config_path
from armctl.errors import ArgumentError, ConfigError

BUNDLED = bundled_config_names()


def test_units_are_converted_once_to_si():
    cfg = load_text(VALID)
    assert cfg.units.length == "mm" and cfg.units.angle == "deg"
    shoulder, elbow = cfg.joints
    assert shoulder.limits == pytest.approx((-math.pi / 2, math.pi / 2))
    assert shoulder.max_velocity == pytest.approx(math.pi / 2)
    assert shoulder.max_acceleration == pytest.approx(math.pi)
    assert elbow.servo.offset == pytest.approx(math.radians(10))
    assert elbow.servo.direction == -1
    assert cfg.poses["park"] == pytest.approx(np.radians([-80, 110]))
    # base 50 mm up, links 100 + 80 mm, tool 10 mm along z
    T = cfg.chain.fk([0.0, 0.0])
    assert T[:3, 3] == pytest.approx([0.18, 0.0, 0.06])


def test_chain_matches_the_closed_form_of_the_two_link_arm():
    cfg = load_text(VALID)
    t1, t2 = 0.3, -0.8
    p = cfg.chain.fk([t1, t2])[:3, 3]
    assert p[0] == pytest.approx(0.1 * math.cos(t1) + 0.08 * math.cos(t1 + t2))
    assert p[1] == pytest.approx(0.1 * math.sin(t1) + 0.08 * math.sin(t1 + t2))


def test_soft_limits_shrink_by_the_safety_margin():
    cfg = load_text(VALID)
    lo, hi = cfg.joints[0].soft_limits
    assert lo == pytest.approx(-math.pi / 2 + math.radians(2))
    assert hi == pytest.approx(math.pi / 2 - math.radians(2))
    per_joint = variant('name = "elbow"\n', 'name = "elbow"\nsoft_margin = 5\n')
    cfg = load_text(per_joint)
    assert cfg.joints[1].soft_limits[0] == pytest.approx(math.radians(-115))


def test_defaults_of_safety_and_jog_are_the_contract_values():
    cfg = load_text(VALID)
    s, j = cfg.safety, cfg.jog
    assert s.on_exit == "hold" and s.park_timeout == 5.0
    assert s.soft_margin == pytest.approx(math.radians(2))
    assert s.max_tool_speed == 0.25 and s.max_step_per_tick == pytest.approx(math.radians(5))
    assert s.following_error == pytest.approx(math.radians(20))
    assert (s.command_timeout, s.control_rate_hz) == (0.15, 50.0)
    assert (s.warn_temperature_c, s.max_temperature_c) == (55.0, 65.0)
    assert (s.read_retries, s.max_consecutive_failures) == (2, 3)
    assert s.workspace is None and s.table_z is None
    assert (j.initial_speed, j.speed_cap, j.linear_speed) == (0.25, 0.5, 0.08)
    assert j.angular_speed == pytest.approx(math.radians(60))
    assert j.joint_speed == pytest.approx(math.radians(80))
    assert j.linear_steps == (0.0005, 0.001, 0.005, 0.01)
    assert j.default_frame == "base"


def test_safety_and_jog_values_are_read_in_file_units():
    text = VALID + """
[safety]
on_exit = "park_then_release"
soft_margin = 1
max_tool_speed = 100
workspace = { min = [-300, -300, 0], max = [300, 300, 400] }
table_z = 5
min_voltage_v = 10
max_voltage_v = 14

[jog]
linear_speed = 40
angular_steps = [1, 10]
default_frame = "tool"
"""
    cfg = load_text(text)
    assert cfg.safety.on_exit == "park_then_release"
    assert cfg.safety.soft_margin == pytest.approx(math.radians(1))
    assert cfg.safety.max_tool_speed == pytest.approx(0.1)
    lo, hi = cfg.safety.workspace
    assert lo == pytest.approx((-0.3, -0.3, 0.0)) and hi == pytest.approx((0.3, 0.3, 0.4))
    assert cfg.safety.table_z == pytest.approx(0.005)
    assert cfg.jog.linear_speed == pytest.approx(0.04)
    assert cfg.jog.angular_steps == pytest.approx((math.radians(1), math.radians(10)))
    assert cfg.jog.default_frame == "tool"


def test_gripper_and_servo_ids():
    cfg = load_text(VALID)
    g = cfg.gripper
    assert g is not None and g.name == "gripper" and g.servo.model == "XL430-W250"
    assert g.open == pytest.approx(math.radians(80)) and g.closed == pytest.approx(math.radians(5))
    assert cfg.servo_ids() == (1, 2, 3)
    assert cfg.bus.protocol == "dxl2" and cfg.bus.baudrate == 1_000_000


def test_config_objects_are_frozen():
    cfg = load_text(VALID)
    with pytest.raises(AttributeError):
        cfg.name = "other"  # type: ignore[misc]
    with pytest.raises(TypeError):
        cfg.poses["new"] = np.zeros(2)  # type: ignore[index]
    with pytest.raises(ValueError):
        cfg.poses["home"][0] = 1.0


def test_servo_model_names_are_canonicalised():
    cfg = load_text(variant('model = "XM430-W350" }', 'model = "xm430-w350" }'))
    assert cfg.joints[0].servo.model == "XM430-W350"


def test_pose_lookup_names_the_known_poses():
    cfg = load_text(VALID)
    with pytest.raises(ConfigError, match=r"no pose named 'ready' .known: home, park"):
        cfg.pose("ready")


def test_an_unknown_pose_name_is_a_bad_argument_not_a_bad_file():
    # ArgumentError: the caller's name is wrong; still a ConfigError (except ConfigError
    # written before the two were told apart keeps working), exit code 2
    cfg = load_text(VALID)
    with pytest.raises(ArgumentError) as info:
        cfg.pose("ready")
    assert isinstance(info.value, ConfigError) and info.value.exit_code == 2
    assert str(info.value).endswith("poses: no pose named 'ready' (known: home, park)")


def test_every_documented_arm_is_bundled():
    assert BUNDLED == ["koch", "omx", "panda", "puma560", "px100", "so101", "ur5", "wx250s"]


def test_bundled_configs_cite_their_sources():
    for name in BUNDLED:
        text = resolve_config_path(name).read_text()
        assert "# Sources" in text, name


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_configs_resolve_by_name_and_load(name):
    path = resolve_config_path(name)
    assert path.name == f"{name}.toml" and path.is_file()
    assert resolve_config_path(f"{name}.toml") == path
    cfg = load_config(name)
    assert cfg.name == name
    assert cfg.dof == cfg.chain.dof == len(cfg.joints)
    assert {"home", "park"} <= set(cfg.poses)
    assert all(j.servo is not None for j in cfg.joints)
    for q in cfg.poses.values():
        assert cfg.chain.within_limits(q)


def test_bundled_configs_are_package_data():
    """Wheel and editable install both find them: the package-data glob covers
    armctl/data/configs, a link to the repository's configs/ (an sdist or wheel stores the
    files themselves), and the loader looks there through importlib.resources."""
    from importlib import resources

    pkg = resources.files("armctl").joinpath("data", "configs")
    packaged = sorted(p.name for p in pkg.iterdir() if p.name.endswith(".toml"))
    repo_dir = Path(__file__).resolve().parents[2] / "configs"
    assert packaged == sorted(p.name for p in repo_dir.glob("*.toml"))
    assert packaged == [f"{n}.toml" for n in BUNDLED]
    pyproject = (Path(__file__).resolve().parents[2] / "pyproject.toml").read_text()
    assert '"data/configs/*.toml"' in pyproject


def test_a_path_wins_over_a_bundled_name(tmp_path, monkeypatch):
    own = tmp_path / "so101.toml"
    own.write_text(VALID)
    monkeypatch.chdir(tmp_path)
    assert resolve_config_path("so101.toml") == Path("so101.toml")
    assert load_config("so101.toml").name == "tiny"


def test_unknown_name_lists_the_bundled_configs():
    with pytest.raises(ConfigError, match=r"nosuch: no such config .*bundled: koch, omx, panda"):
        resolve_config_path("nosuch")


def test_axis_position_tree_and_prismatic_joint():
    text = """
schema_version = 1
[arm]
name = "tree"
units = { length = "m", angle = "rad" }
[kinematics]
convention = "axis-position"
[bus]
protocol = "dxl2"
[[joints]]
name = "pan"
axis = [0, 0, 1]
limits = { min = -3, max = 3 }
max_velocity = 1
max_acceleration = 2
[[joints]]
name = "mount"
type = "fixed"
origin = { xyz = [0, 0, 0.1] }
[[joints]]
name = "slide"
type = "prismatic"
origin = { xyz = [0.2, 0, 0], rpy = [0, 1.5707963267948966, 0] }
axis = [0, 0, 1]
limits = { min = 0, max = 0.3 }
max_velocity = 0.05
max_acceleration = 0.1
[[joints]]
name = "finger"
type = "prismatic"
parent = "slide"
origin = { xyz = [0, 0.01, 0] }
axis = [0, 1, 0]
limits = { min = 0, max = 0.02 }
max_velocity = 0.01
max_acceleration = 0.1
"""
    cfg = load_text(text)
    assert cfg.joint_names == ("pan", "slide")
    assert cfg.joints[1].type == "prismatic"
    assert cfg.joints[1].soft_limits == (0.0, 0.3)  # the angular soft margin is not applied
    T = cfg.chain.fk([0.0, 0.1])
    assert T[:3, 3] == pytest.approx([0.3, 0.0, 0.1])
    frames = cfg.chain.fk_all([0.0, 0.1], {"finger": 0.02})
    assert frames["finger"][:3, 3] == pytest.approx([0.3, 0.03, 0.1])
    assert frames["mount"][:3, 3] == pytest.approx([0.0, 0.0, 0.1])


def test_config_pickles_and_deep_copies_and_stays_read_only():
    import copy
    import pickle

    cfg = load_text(VALID)
    for other in (pickle.loads(pickle.dumps(cfg)), copy.deepcopy(cfg)):
        assert other.name == "tiny" and other.joints == cfg.joints
        assert np.allclose(other.chain.fk(other.poses["home"]), cfg.chain.fk(cfg.poses["home"]))
        assert not other.poses["home"].flags.writeable
        with pytest.raises(TypeError):
            other.poses["x"] = np.zeros(2)  # type: ignore[index]


def test_fixed_dh_row_in_a_config_is_a_constant_transform():
    fixed = '''[[joints]]
name = "spacer"
type = "fixed"
dh = { a = 20, alpha = 0, d = 0, theta = 90 }

[[joints]]
name = "elbow"
'''
    cfg = load_text(variant('[[joints]]\nname = "elbow"\n', fixed))
    assert cfg.joint_names == ("shoulder", "elbow")
    # link 100 mm along x, then Rz(90°)·Tx(20 mm), then 80 mm: the last 100 mm run along y
    assert cfg.chain.fk([0.0, 0.0])[:3, 3] == pytest.approx([0.1, 0.1, 0.06])
    with pytest.raises(ConfigError, match=r"joints\[1\].limits: a fixed joint does not move"):
        moved = fixed.replace("theta = 90 }", "theta = 90 }\nlimits = { min = 0, max = 1 }")
        load_text(variant('[[joints]]\nname = "elbow"\n', moved))
