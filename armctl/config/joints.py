"""``[[joints]]``: each row's name and type, its place on the chain (DH row or origin and
axis), its motion (limits, speeds) and servo → the chain's joints, the arm's moving joints
(q) and how the file wrote each one (SI)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from armctl import config_schema as S
from armctl.config.limits import read_limits
from armctl.config.reader import FRAMES, MovingRows, Reader, vec3
from armctl.config.servos import read_servo
from armctl.config_types import JointConfig, JointGeometry
from armctl.kinematics.chain import DH_CONVENTIONS, JOINT_TYPES, DHRow, Joint, dh_transform

CONVENTIONS = (*DH_CONVENTIONS, "axis-position")
_Z = (0.0, 0.0, 1.0)
_Vec3 = tuple[float, float, float]


@dataclass
class JointRows:
    """What the rows make: ``joints`` (the moving joints of the serial path, in q order; soft
    limits still the hard ones), ``geometry`` (each row as written), ``chain`` (every joint
    of the chain), ``moving`` (the rows of ``joints``) and ``flange`` (4x4, m: standard DH's
    last fixed part; identity otherwise)."""

    joints: list[JointConfig] = field(default_factory=list)
    geometry: list[JointGeometry] = field(default_factory=list)
    chain: list[Joint] = field(default_factory=list)
    moving: MovingRows = field(default_factory=list)
    flange: np.ndarray = field(default_factory=lambda: np.eye(4))


@dataclass(frozen=True)
class _Motion:
    """A moving row's required motion keys, as written (file units)."""

    limits: S.LimitsRaw
    max_velocity: float
    max_acceleration: float


def read_joints(rd: Reader, rows: list[S.JointRaw], convention: str) -> JointRows:
    """Every ``[[joints]]`` row in order, placed by ``convention`` ("dh-standard": each row's
    fixed part is carried to the next joint, the last one is the flange)."""
    out = JointRows()
    names: dict[str, int] = {}
    carry = np.eye(4)  # standard DH: the previous row's fixed part
    for i, j in enumerate(rows):
        key = f"joints[{i}]"
        _check_name(rd, key, j.name, names)
        names[j.name] = i
        jtype = rd.choice(f"{key}.type", j.type, JOINT_TYPES, "joint type")
        motion = _motion_keys(rd, key, j, jtype)
        parent: str | None = None
        if convention != "axis-position":
            geometry, fixed = _dh_row(rd, key, j, jtype, convention)
            out.geometry.append(geometry)
            axis = _Z
            if convention == "dh-standard":
                origin, carry = carry, fixed
                if motion is None:  # a fixed row: its whole transform is carried on
                    origin, carry = origin @ fixed, np.eye(4)
                    out.chain.append(Joint(j.name, "fixed", origin))
                    continue
            else:
                origin = fixed
        else:
            _check_axis_row(rd, key, j, moving=motion is not None, names=names)
            origin = rd.pose(f"{key}.origin", j.origin)
            axis = vec3(j.axis) if j.axis is not None else _Z
            parent = j.parent
            out.geometry.append(_axis_geometry(rd, j, jtype, None if motion is None else axis))
        if motion is None:
            out.chain.append(Joint(j.name, jtype, origin, axis, None, parent))
            continue
        limits = _read_motion(rd, key, j, jtype, motion)
        out.chain.append(Joint(j.name, jtype, origin, axis, limits, parent))
        if parent is None:
            out.moving.append((i, j))
            out.joints.append(_joint_config(rd, key, j, jtype, limits, motion))
    out.flange = carry  # standard DH: the last row's fixed part is the flange
    if not out.joints:
        raise rd.fail("joints", "no moving joint on the serial path (need at least one "
                      "revolute or prismatic joint without a parent)")
    return out


def _check_name(rd: Reader, key: str, name: str, names: Mapping[str, int]) -> None:
    if name in names:
        raise rd.fail(f"{key}.name", f"duplicate joint name {name!r} (also "
                      f"joints[{names[name]}])")
    if name in FRAMES:
        raise rd.fail(f"{key}.name", f"{name!r} is a reserved frame name")


def _motion_keys(rd: Reader, key: str, j: S.JointRaw, jtype: str) -> _Motion | None:
    """A moving row's motion keys (all three required); None for a fixed row, which may
    have none of them."""
    if jtype == "fixed":
        for field_name in ("limits", "max_velocity", "max_acceleration", "servo",
                           "soft_margin"):
            if getattr(j, field_name) is not None:
                raise rd.fail(f"{key}.{field_name}", "a fixed joint does not move: "
                              "remove this key")
        return None
    lim, vel, acc = j.limits, j.max_velocity, j.max_acceleration
    if lim is None or vel is None or acc is None:
        missing = next(name for name, v in (("limits", lim), ("max_velocity", vel),
                                            ("max_acceleration", acc)) if v is None)
        raise rd.fail(f"{key}.{missing}", f"missing required key (a {jtype} joint needs "
                      f"limits, max_velocity and max_acceleration)")
    return _Motion(lim, vel, acc)


def _dh_row(rd: Reader, key: str, j: S.JointRaw, jtype: str, convention: str
            ) -> tuple[JointGeometry, np.ndarray]:
    """A row of a DH convention: how it was written (SI), and its fixed 4x4 (m) at q = 0."""
    for k in ("origin", "axis", "parent"):
        if getattr(j, k) is not None:
            raise rd.fail(f"{key}.{k}", f"not allowed with convention "
                          f"{convention!r} (use dh = {{ a, alpha, d, "
                          f"theta }}, or convention = \"axis-position\")")
    if j.dh is None:
        raise rd.fail(f"{key}.dh", f"missing required key (convention "
                      f"{convention!r} needs dh = {{ a, alpha, d, theta }})")
    for name in ("a", "alpha", "d", "theta"):
        rd.finite(f"{key}.dh.{name}", [getattr(j.dh, name)])
    row = DHRow(j.dh.a * rd.to_metres, j.dh.alpha * rd.to_radians,
                j.dh.d * rd.to_metres, j.dh.theta * rd.to_radians, jtype)
    geometry = JointGeometry(j.name, jtype, dh=(row.a, row.alpha, row.d, row.theta))
    fixed = dh_transform(DHRow(row.a, row.alpha, row.d, row.theta, "fixed"), 0.0, convention)
    return geometry, fixed


def _check_axis_row(rd: Reader, key: str, j: S.JointRaw, *, moving: bool,
                    names: Mapping[str, int]) -> None:
    """A row of convention "axis-position": origin and axis (no dh), a parent that exists."""
    if j.dh is not None:
        raise rd.fail(f"{key}.dh", "not allowed with convention "
                      "'axis-position' (use origin and axis)")
    if moving and j.axis is None:
        raise rd.fail(f"{key}.axis", "missing required key (a moving joint "
                      "needs axis = [x, y, z])")
    if j.axis is not None and moving:
        rd.finite(f"{key}.axis", j.axis)
    if j.axis is not None and moving and float(np.linalg.norm(j.axis)) < 1e-12:
        raise rd.fail(f"{key}.axis", "must not be the zero vector")
    if j.parent is not None and j.parent not in names and j.parent not in FRAMES:
        raise rd.fail(f"{key}.parent", f"unknown frame {j.parent!r} (a joint "
                      "listed earlier, or base / flange / tool)")
    if j.parent is not None and j.servo is not None:
        raise rd.fail(f"{key}.servo", "a side-branch joint (with parent) is not "
                      "part of q and is not driven; describe a driven gripper "
                      "in [gripper]")


def _axis_geometry(rd: Reader, j: S.JointRaw, jtype: str, axis: _Vec3 | None
                   ) -> JointGeometry:
    """How an "axis-position" row was written (SI); ``axis`` None for a fixed joint."""
    o = j.origin or S.PoseRaw()
    return JointGeometry(j.name, jtype,
                         origin=(vec3(o.xyz, rd.to_metres), vec3(o.rpy, rd.to_radians)),
                         axis=axis, parent=j.parent)


def _read_motion(rd: Reader, key: str, j: S.JointRaw, jtype: str, m: _Motion
                 ) -> tuple[float, float]:
    """A moving row's limits (SI), its speeds and margin checked."""
    unit = rd.units.joint_unit(jtype)
    limits = read_limits(rd, f"{key}.limits", m.limits, rd.units.joint_scale(jtype), unit)
    rd.positive(f"{key}.max_velocity", m.max_velocity, f"{unit}/s")
    rd.positive(f"{key}.max_acceleration", m.max_acceleration, f"{unit}/s^2")
    rd.positive(f"{key}.soft_margin", j.soft_margin, unit, allow_zero=True)
    return limits


def _joint_config(rd: Reader, key: str, j: S.JointRaw, jtype: str,
                  limits: tuple[float, float], m: _Motion) -> JointConfig:
    """A moving joint of q (SI), its servo read; soft limits are set later (safety)."""
    scale = rd.units.joint_scale(jtype)
    servo = read_servo(rd, f"{key}.servo", j.servo, jtype) if j.servo is not None else None
    return JointConfig(j.name, jtype, limits, limits, m.max_velocity * scale,
                       m.max_acceleration * scale, servo)
