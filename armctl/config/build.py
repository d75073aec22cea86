"""The order of the steps: parsed TOML → the raw schema → each part of the file read and
checked in SI → the chain → one frozen :class:`~armctl.config_types.ArmConfig`."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from armctl.config.collision import read_collision
from armctl.config.file_units import check_size, read_units
from armctl.config.gripper import read_gripper
from armctl.config.jog import read_jog
from armctl.config.joints import CONVENTIONS, read_joints
from armctl.config.lerobot import read_lerobot
from armctl.config.limits import soft_limits
from armctl.config.poses import read_poses
from armctl.config.reader import Keys, Reader
from armctl.config.safety import read_safety
from armctl.config.servos import check_servos, read_bus
from armctl.config.validate import validated
from armctl.config_types import ArmConfig, FrozenDict
from armctl.kinematics.chain import Chain


def build_config(data: Mapping[str, object], path: Path, where: str) -> ArmConfig:
    """Parsed TOML ``data`` as an ArmConfig (``path`` becomes ``cfg.path``; ``where`` names
    the file in messages); the first problem found raises its ConfigError."""
    keys = Keys(where)
    raw = validated(keys, data)
    rd = Reader(where, read_units(keys, raw.arm.units))
    convention = rd.choice("kinematics.convention", raw.kinematics.convention, CONVENTIONS,
                           "convention")
    bus = read_bus(rd, raw.bus)
    rows = read_joints(rd, raw.joints, convention)
    gripper, gripper_joint = read_gripper(rd, raw.gripper, [j.name for j in raw.joints])
    chain_joints = rows.chain if gripper_joint is None else [*rows.chain, gripper_joint]
    check_servos(rd, rows.moving, rows.joints, raw.gripper, gripper, bus)
    base = rd.pose("kinematics.base", raw.kinematics.base)
    tool = rd.pose("kinematics.tool", raw.kinematics.tool)
    try:
        chain = Chain(chain_joints, base=base, tool=tool, flange=rows.flange,
                      name=raw.arm.name)
    except ValueError as exc:
        raise rd.fail("joints", str(exc)) from None
    check_size(rd, chain)
    safety = read_safety(rd, raw.safety)
    joints = soft_limits(rd, rows.joints, rows.moving, safety.soft_margin)
    poses = read_poses(rd, raw.poses, joints)
    jog = read_jog(rd, raw.jog)
    lerobot_motors = read_lerobot(rd, raw.lerobot, joints, gripper)
    collision = read_collision(rd, raw, chain, safety)
    return ArmConfig(
        name=raw.arm.name, description=raw.arm.description, path=path,
        units=rd.units, convention=convention, chain=chain, joints=tuple(joints),
        bus=bus, gripper=gripper, poses=FrozenDict(poses), safety=safety, jog=jog,
        geometry=tuple(rows.geometry), lerobot_motors=FrozenDict(lerobot_motors),
        collision=collision,
    )
