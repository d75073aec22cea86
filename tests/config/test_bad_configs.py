"""Every broken config gives one ConfigError naming file, key path and the rule broken."""

from __future__ import annotations

import pytest
from cfg_text import VALID, load_text, variant

from armctl.config import load_config
from armctl.errors import ConfigError

F = "configs/tiny.toml"

CASES = {
    "missing key": (
        ("max_velocity = 90\nmax_acceleration = 180\nservo = { id = 1",
         "max_acceleration = 180\nservo = { id = 1"),
        f"{F}: joints[0].max_velocity: missing required key (a revolute joint needs limits, "
        "max_velocity and max_acceleration)",
    ),
    "missing section key": (
        ('name = "tiny"\n', ""),
        f"{F}: arm.name: missing required key",
    ),
    "wrong type": (
        ("limits = { min = -90, max = 90 }", 'limits = { min = "-90", max = 90 }'),
        f"{F}: joints[0].limits.min: expected a number, got string '-90'",
    ),
    "wrong type of table": (
        ("[bus]\nprotocol", "bus = 5\n[_x]\nprotocol"),
        None,  # checked by the generic assertion below (TOML itself may refuse it)
    ),
    "unknown unit": (
        ('length = "mm"', 'length = "cm"'),
        f'{F}: arm.units.length: unknown unit \'cm\' (use "mm", "m")',
    ),
    "min above max": (
        ("limits = { min = -120, max = 120 }", "limits = { min = 120, max = -120 }"),
        f"{F}: joints[1].limits: min (120 deg) must be below max (-120 deg)",
    ),
    "duplicate servo ids": (
        ('servo = { id = 2, model = "XM430-W350"', 'servo = { id = 1, model = "XM430-W350"'),
        f"{F}: joints[1].servo.id: duplicate servo id 1 (also joints[0].servo.id)",
    ),
    "duplicate gripper id": (
        ('servo = { id = 3, model = "XL430-W250" }', 'servo = { id = 2, model = "XL430-W250" }'),
        f"{F}: gripper.servo.id: duplicate servo id 2 (also joints[1].servo.id)",
    ),
    "duplicate shadow id": (
        ('servo = { id = 1, model = "XM430-W350" }',
         'servo = { id = 1, model = "XM430-W350", shadow = { id = 3 } }'),
        f"{F}: gripper.servo.id: duplicate servo id 3 (also joints[0].servo.shadow.id)",
    ),
    "pose outside limits": (
        ("park = [-80, 110]", "park = [-80, 130]"),
        f"{F}: poses.park: elbow = 130 deg is outside its limits [-120 deg, 120 deg]",
    ),
    "pose of the wrong length": (
        ("home = [0, 45]", "home = [0, 45, 3]"),
        f"{F}: poses.home: expected 2 joint values (shoulder, elbow), got 3",
    ),
    "unknown servo model": (
        ('servo = { id = 1, model = "XM430-W350" }', 'servo = { id = 1, model = "XM430-W999" }'),
        f"{F}: joints[0].servo.model: unknown servo model 'XM430-W999' (known: XL330-M288, "
        "XL330-M077, XC330-M288, XL430-W250, XM430-W350, AX-12A, MX-28, STS3215, SCS0009; "
        "did you mean 'XM430-W350'?)",
    ),
    "servo on the wrong protocol": (
        ('servo = { id = 1, model = "XM430-W350" }', 'servo = { id = 1, model = "STS3215" }'),
        f"{F}: joints[0].servo.model: STS3215 speaks protocol 'sts' but bus.protocol is 'dxl2'",
    ),
    "unknown key with a hint": (
        ("max_velocity = 120\n", "max_velocty = 120\n"),
        f"{F}: gripper.max_velocty: unknown key (did you mean 'max_velocity'?) "
        "(and 1 more problem(s))",
    ),
    "schema version": (
        ("schema_version = 1", "schema_version = 2"),
        f"{F}: schema_version: unsupported version 2 (this armctl reads schema_version = 1)",
    ),
    "unknown convention": (
        ('convention = "dh-standard"', 'convention = "dh"'),
        f'{F}: kinematics.convention: unknown convention \'dh\' (use "dh-standard", '
        '"dh-modified", "axis-position")',
    ),
    "unknown joint type": (
        ('name = "elbow"\n', 'name = "elbow"\ntype = "spherical"\n'),
        f'{F}: joints[1].type: unknown joint type \'spherical\' (use "revolute", "prismatic", '
        '"fixed")',
    ),
    "origin under a DH convention": (
        ('name = "elbow"\n', 'name = "elbow"\naxis = [0, 0, 1]\n'),
        f"{F}: joints[1].axis: not allowed with convention 'dh-standard' (use dh = "
        '{ a, alpha, d, theta }, or convention = "axis-position")',
    ),
    "baud rate zero": (
        ("baudrate = 1000000", "baudrate = 0"),
        f"{F}: bus.baudrate: must be a positive number of bit/s, got 0",
    ),
    "baud rate the servo cannot do": (
        ("baudrate = 1000000", "baudrate = 12345"),
        f"{F}: bus.baudrate: 12345 bit/s is not a baud rate of XM430-W350 (supported: 9600, "
        "57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000)",
    ),
    "limit beyond the servo's travel": (
        ("limits = { min = -90, max = 90 }", "limits = { min = -200, max = 90 }"),
        f"{F}: joints[0].servo: joint limit min (-200 deg) is tick -228, outside the "
        "XM430-W350's 0..4095 (change offset, gear_ratio or the limits)",
    ),
    "servo direction": (
        ("direction = -1", "direction = 2"),
        f"{F}: joints[1].servo.direction: must be 1 or -1, got 2",
    ),
    "gripper open outside its limits": (
        ("open = 80", "open = 95"),
        f"{F}: gripper.open: 95 deg is outside the gripper limits [0 deg, 90 deg]",
    ),
    "negative speed": (
        ("max_velocity = 90\nmax_acceleration = 180\nservo = { id = 2",
         "max_velocity = -5\nmax_acceleration = 180\nservo = { id = 2"),
        f"{F}: joints[1].max_velocity: must be > 0, got -5 deg/s",
    ),
    "not TOML": (
        ("[bus]", "[bus"),
        None,
    ),
    # nan and inf (TOML has both) are refused by name before they reach a transform: an
    # inf angle raised a math domain error, a nan length made a chain of nan silently
    "infinite angle of the base": (
        ("base = { xyz = [0, 0, 50], rpy = [0, 0, 0] }",
         "base = { xyz = [0, 0, 50], rpy = [0, inf, 0] }"),
        f"{F}: kinematics.base.rpy: must be finite numbers",
    ),
    "nan position of the tool": (
        ("tool = { xyz = [0, 0, 10]", "tool = { xyz = [0, nan, 10]"),
        f"{F}: kinematics.tool.xyz: must be finite numbers",
    ),
    "nan DH length": (
        ("dh = { a = 80,", "dh = { a = nan,"),
        f"{F}: joints[1].dh.a: must be a finite number",
    ),
    "nan servo offset": (
        ("direction = -1, offset = 10 }", "direction = -1, offset = nan }"),
        f"{F}: joints[1].servo.offset: must be a finite number",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_config_message(case):
    (old, new), expected = CASES[case]
    text = variant(old, new, VALID)
    with pytest.raises(ConfigError) as info:
        load_text(text, F)
    message = str(info.value)
    assert message.startswith(f"{F}: ")
    assert info.value.exit_code == 2
    assert "Traceback" not in message and "pydantic" not in message
    if expected is not None:
        assert message == expected


def test_toml_syntax_error_is_a_config_error():
    with pytest.raises(ConfigError, match=r"configs/tiny.toml: not valid TOML: .*line"):
        load_text(variant("[bus]", "[bus"), F)


@pytest.mark.parametrize("safety, pattern", [
    ('on_exit = "explode"', r"safety.on_exit: unknown on_exit action 'explode'"),
    ("warn_temperature_c = 70", r"safety.warn_temperature_c: .* must be below"),
    ("workspace = { min = [0, 0, 0], max = [100, -1, 100] }",
     r"safety.workspace: min y \(0 mm\) must be below max y"),
    ("table_z = inf", r"safety.table_z: must be a finite number$"),
    ("base_keepout = { radius = 30, top = 20, center = [nan, 0] }",
     r"safety.base_keepout.center: must be finite numbers$"),
])
def test_safety_rules_are_checked(safety, pattern):
    with pytest.raises(ConfigError, match=pattern):
        load_text(VALID + f"\n[safety]\n{safety}\n", F)


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "absent.toml")


@pytest.mark.parametrize("old, new, expected", [
    ("axis = [0, 0, 1]", "axis = [0, nan, 1]", "joints[0].axis: must be finite numbers"),
    ("axis = [0, -1, 0]", "axis = [0, -inf, 0]", "gripper.axis: must be finite numbers"),
    ("axis = [0, -1, 0]", "axis = [0, 0, 0]", "gripper.axis: must not be the zero vector"),
])
def test_an_axis_that_has_no_direction_is_refused(old, new, expected):
    # an axis-position arm (koch): a joint's or the gripper's axis must be a direction
    from armctl.config import parse_config, resolve_config_path

    text = resolve_config_path("koch").read_text(encoding="utf-8")
    assert old in text
    with pytest.raises(ConfigError) as info:
        parse_config(text.replace(old, new, 1), path=F)
    assert str(info.value) == f"{F}: {expected}"
