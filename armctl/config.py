"""Arm config files: TOML → validated, frozen, SI config objects.

    cfg = load_config("so101")            # a bundled name, or a path to a .toml file
    cfg.chain.fk(cfg.poses["home"])      # 4x4 world ← TCP, metres

Pipeline: read TOML (``tomllib``; ``tomli`` on Python 3.10) → check the shape with the
pydantic schema in :mod:`armctl.config_schema` (unknown keys and wrong types refused) →
check the rules that need context (units, convention, limits, servo models and ids, poses)
→ convert every length and angle once from the file's ``[arm].units`` to SI → build the
:class:`~armctl.kinematics.chain.Chain` and the frozen objects of :mod:`armctl.config_types`.

Every failure is one :class:`armctl.errors.ConfigError` whose text names the file, the key
path and the rule broken, e.g. ``configs/so101.toml: joints[2].limits: min (100 deg) must
be below max (90 deg)``. See docs/config.md for the format.
"""

from __future__ import annotations

import difflib
import math
import os
import sys
from collections.abc import Callable, Sequence, Sized
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from pydantic import ValidationError

from armctl import config_schema as S
from armctl.config_types import (
    ANGLE_UNITS,
    LENGTH_UNITS,
    ON_EXIT,
    AllowedPair,
    ArmConfig,
    BusConfig,
    CollisionConfig,
    FrozenDict,
    GripperConfig,
    JogConfig,
    JointConfig,
    JointGeometry,
    KeepOut,
    LinkShapes,
    Obstacle,
    SafetyConfig,
    ServoConfig,
    ShadowConfig,
    Units,
    base_overlap,
)
from armctl.errors import ConfigError, KinematicsError
from armctl.kinematics.chain import Chain, DHRow, Joint, dh_transform
from armctl.kinematics.geometry import Box, Capsule, Cylinder, Shape, Sphere, check_shape
from armctl.kinematics.spatial import make_pose, rpy_to_matrix
from armctl.protocol.families import PROTOCOLS, family

if TYPE_CHECKING:  # pragma: no cover
    from pydantic_core import ErrorDetails

    from armctl.protocol.tables import ModelTable

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = [
    "ArmConfig",
    "bundled_config_names",
    "load_config",
    "parse_config",
    "resolve_config_path",
]

SCHEMA_VERSION = 1
CONVENTIONS = ("dh-standard", "dh-modified", "axis-position")
JOINT_TYPES = ("revolute", "prismatic", "fixed")
JOG_FRAMES = ("base", "arm", "tool")
SHADOW_MODES = ("secondary-id", "mirrored")
# An arm whose links add up to less / more than this (m) is written in the wrong length unit
MIN_ARM_SIZE = 0.01
MAX_ARM_SIZE = 10.0

# The bundled configs live in configs/ at the repository root; armctl/data/configs is a
# symlink to it, so they are package data in a wheel and found in an editable checkout.
_PACKAGE_CONFIGS = ("data", "configs")
_REPO_CONFIGS = Path(__file__).resolve().parent.parent / "configs"


# ------------------------------------------------------------------------- locating
def _bundled_dirs() -> list[Path]:
    dirs: list[Path] = []
    try:
        pkg = resources.files("armctl")
        for part in _PACKAGE_CONFIGS:  # one part at a time: Traversable.joinpath takes one
            pkg = pkg.joinpath(part)
        if pkg.is_dir():
            dirs.append(Path(str(pkg)))
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError):  # pragma: no cover
        pass
    if _REPO_CONFIGS.is_dir():  # a checkout where the symlink is missing (e.g. Windows)
        dirs.append(_REPO_CONFIGS)
    return dirs


def bundled_config_names() -> list[str]:
    """Names of the configs shipped with armctl (``so101``, ``ur5``, ...), sorted."""
    names = {p.stem for d in _bundled_dirs() for p in d.glob("*.toml")}
    return sorted(names)


def resolve_config_path(name_or_path: str | os.PathLike[str]) -> Path:
    """The config file for a path or a bundled name.

    An existing file wins; otherwise a bare name (no directory, optional ``.toml``) is looked
    up among the bundled configs. ConfigError (exit 2) lists the bundled names when nothing fits.
    """
    text = os.fspath(name_or_path)
    path = Path(text).expanduser()
    if path.is_file():
        return path
    if path.is_dir():
        raise ConfigError("is a directory, expected an arm config (.toml) file", path=text)
    bare = path.name == text or (len(path.parts) == 1)
    if bare:
        stem = path.name[:-5] if path.name.endswith(".toml") else path.name
        for d in _bundled_dirs():
            candidate = d / f"{stem}.toml"
            if candidate.is_file():
                return candidate.resolve()  # through the symlink: configs/<name>.toml
    known = ", ".join(bundled_config_names()) or "none"
    raise ConfigError(f"no such config file or bundled config (bundled: {known})", path=text)


def _display_path(path: Path) -> str:
    """The path as a user would write it: relative to the working directory when inside it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


# --------------------------------------------------------------------------- loading
def load_config(name_or_path: str | os.PathLike[str]) -> ArmConfig:
    """Load, validate and convert an arm config (a path or a bundled name) → :class:`ArmConfig`."""
    path = resolve_config_path(name_or_path)
    shown = _display_path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read: {exc}", path=shown) from None
    return parse_config(text, path=path, shown=shown)


def parse_config(text: str, *, path: str | os.PathLike[str] = "<string>",
                 shown: str | None = None) -> ArmConfig:
    """Validate and convert config TOML ``text`` (``path`` is used in messages and ``cfg.path``)."""
    where = shown if shown is not None else os.fspath(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", path=where) from None
    return _Builder(data, Path(os.fspath(path)), where).build()


# -------------------------------------------------------------------- error wording
def _keypath(loc: Sequence[int | str]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _type_name(value: object) -> str:
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)


_EXPECTED = {
    "float_type": "a number", "int_type": "an integer", "string_type": "a string",
    "bool_type": "true or false", "list_type": "an array", "dict_type": "a table",
    "model_type": "a table", "int_from_float": "an integer",
}


def _pydantic_message(err: ErrorDetails) -> tuple[str, str]:
    """(key path, rule) for one pydantic error, in config-file words."""
    loc = tuple(err["loc"])
    etype = err["type"]
    value = err["input"]
    if etype == "missing":
        return _keypath(loc), "missing required key"
    if etype == "extra_forbidden":
        key = str(loc[-1]) if loc else "?"
        hint = difflib.get_close_matches(key, sorted(S.all_key_names()), n=1)
        extra = f" (did you mean {hint[0]!r}?)" if hint else ""
        return _keypath(loc), f"unknown key{extra}"
    if etype in _EXPECTED:
        return _keypath(loc), (f"expected {_EXPECTED[etype]}, got {_type_name(value)} "
                               f"{value!r}")
    if etype in ("too_short", "too_long"):
        ctx = err.get("ctx", {})
        n = ctx.get("min_length") if etype == "too_short" else ctx.get("max_length")
        got = len(value) if isinstance(value, Sized) else "?"
        return _keypath(loc), f"expected {n} values, got {got}"
    return _keypath(loc), str(err.get("msg", "invalid value"))


_T = TypeVar("_T")
# the moving joints of the serial path: (index in [[joints]], the row as written)
_MovingRows = list[tuple[int, S.JointRaw]]


def _given(value: _T | None, default: _T) -> _T:
    """A key's value, or when the file leaves it unset (None) the SI config's ``default``
    (a value that needs no unit conversion: s, Hz, °C, counts, fractions, names)."""
    return default if value is None else value


def _vec3(v: Sequence[float], scale: float | None = None) -> tuple[float, float, float]:
    """A 3-vector of the file (schema: exactly three numbers) as a tuple, times ``scale``
    (SI per file unit) when given; without it the numbers are kept as written."""
    if scale is None:
        return (v[0], v[1], v[2])
    return (v[0] * scale, v[1] * scale, v[2] * scale)


def _fmt(value: float, unit: str) -> str:
    return f"{value:g} {unit}".strip()


# ------------------------------------------------------------------------- building
class _Builder:
    """Turns parsed TOML into an ArmConfig; every check raises a ConfigError via ``fail``."""

    def __init__(self, data: dict[str, Any], path: Path, where: str) -> None:
        self.data = data
        self.path = path
        self.where = where

    def fail(self, key: str, message: str) -> ConfigError:
        return ConfigError(message, path=self.where, key=key or None)

    # -- entry point
    def build(self) -> ArmConfig:
        version = self.data.get("schema_version")
        if version is None:
            raise self.fail("schema_version", f"missing required key (this armctl reads "
                            f"schema_version = {SCHEMA_VERSION})")
        if version != SCHEMA_VERSION or isinstance(version, bool):
            raise self.fail("schema_version", f"unsupported version {version!r} (this armctl "
                            f"reads schema_version = {SCHEMA_VERSION})")
        try:
            raw = S.ConfigRaw.model_validate(self.data)
        except ValidationError as exc:
            # an unknown key first: a typo also shows up as the "missing" key it was meant to be
            errors = sorted(exc.errors(), key=lambda e: e.get("type") != "extra_forbidden")
            key, rule = _pydantic_message(errors[0])
            more = f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""
            raise self.fail(key, rule + more) from None
        self.raw = raw
        self.units = self._units(raw.arm.units)
        self.convention = self._choice("kinematics.convention", raw.kinematics.convention,
                                       CONVENTIONS, "convention")
        bus = self._bus(raw.bus)
        joints, geometry, chain_joints, moving_raw = self._joints(raw.joints)
        gripper, gripper_joint = self._gripper(raw.gripper, bus)
        if gripper_joint is not None:
            chain_joints.append(gripper_joint)
        self._check_servos(moving_raw, raw.gripper, bus)
        base = self._pose("kinematics.base", raw.kinematics.base)
        tool = self._pose("kinematics.tool", raw.kinematics.tool)
        try:
            chain = Chain(chain_joints, base=base, tool=tool, flange=self.flange,
                          name=raw.arm.name)
        except ValueError as exc:
            raise self.fail("joints", str(exc)) from None
        self._check_size(chain)
        safety = self._safety(raw.safety)
        joints = self._soft_limits(joints, moving_raw, safety.soft_margin)
        poses = self._poses(raw.poses, joints)
        jog = self._jog(raw.jog)
        lerobot_motors = self._lerobot(raw.lerobot, joints, gripper)
        collision = self._collision(raw, chain, safety)
        return ArmConfig(
            name=raw.arm.name, description=raw.arm.description, path=self.path,
            units=self.units, convention=self.convention, chain=chain, joints=tuple(joints),
            bus=bus, gripper=gripper, poses=FrozenDict(poses), safety=safety, jog=jog,
            geometry=tuple(geometry), lerobot_motors=FrozenDict(lerobot_motors),
            collision=collision,
        )

    def _check_size(self, chain: Chain) -> None:
        """Refuse an arm whose size says its lengths are in the wrong unit: links adding up
        to less than MIN_ARM_SIZE or more than MAX_ARM_SIZE (m)."""
        size = chain.reach()  # the sum of the link lengths: cheap, and the reach's bound
        unit = self.units.length
        if MIN_ARM_SIZE <= size <= MAX_ARM_SIZE:
            return
        if size < MIN_ARM_SIZE:
            guess = ("metres" if unit == "mm" else "millimetres"
                     if unit == "m" else "another unit")
            hint = (f"are the lengths written in {guess}? [arm].units says length = "
                    f"\"{unit}\"")
            raise self.fail("arm.units.length", f"the arm's links add up to {size * 1e3:.3g} mm, "
                            f"less than {MIN_ARM_SIZE * 1e2:g} cm: {hint}")
        hint = (f"are the lengths written in millimetres? [arm].units says length = "
                f"\"{unit}\"" if unit == "m" else "check the lengths and [arm].units")
        raise self.fail("arm.units.length", f"the arm's links add up to {size:.4g} m, more than "
                        f"{MAX_ARM_SIZE:g} m: {hint}")

    # -- small pieces
    def _choice(self, key: str, value: str, allowed: Sequence[str], what: str) -> str:
        if value not in allowed:
            opts = ", ".join(f'"{a}"' for a in allowed)
            raise self.fail(key, f"unknown {what} {value!r} (use {opts})")
        return value

    def _units(self, u: S.UnitsRaw) -> Units:
        self._choice("arm.units.length", u.length, tuple(LENGTH_UNITS), "unit")
        self._choice("arm.units.angle", u.angle, tuple(ANGLE_UNITS), "unit")
        return Units(u.length, u.angle)

    @property
    def to_metres(self) -> float:
        """Metres per length unit of the file (``value * to_metres`` is SI)."""
        return self.units.length_scale

    @property
    def to_radians(self) -> float:
        """Radians per angle unit of the file (``value * to_radians`` is SI)."""
        return self.units.angle_scale


    def _pose(self, key: str, p: S.PoseRaw | None) -> np.ndarray:
        if p is None:
            return np.eye(4)
        return make_pose(np.array(p.xyz) * self.to_metres, np.array(p.rpy) * self.to_radians)

    def _positive(self, key: str, value: float | None, unit: str, *, allow_zero: bool = False
                  ) -> None:
        if value is None:
            return
        if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
            raise self.fail(key, f"must be {'>= 0' if allow_zero else '> 0'}, got "
                            f"{_fmt(value, unit)}")

    def _bus(self, b: S.BusRaw) -> BusConfig:
        self._choice("bus.protocol", b.protocol, PROTOCOLS, "protocol")
        if b.baudrate <= 0:
            raise self.fail("bus.baudrate", f"must be a positive number of bit/s, got "
                            f"{b.baudrate}")
        return BusConfig(b.protocol, b.baudrate)

    def _limits(self, key: str, lim: S.LimitsRaw, scale: float, unit: str) -> tuple[float, float]:
        for side in ("min", "max"):
            if not math.isfinite(getattr(lim, side)):
                raise self.fail(f"{key}.{side}", "must be a finite number")
        if not lim.min < lim.max:
            raise self.fail(key, f"min ({_fmt(lim.min, unit)}) must be below max "
                            f"({_fmt(lim.max, unit)})")
        return (lim.min * scale, lim.max * scale)

    # -- joints
    def _joints(self, raw_joints: list[S.JointRaw]
                ) -> tuple[list[JointConfig], list[JointGeometry], list[Joint], _MovingRows]:
        names: dict[str, int] = {}
        joints: list[JointConfig] = []
        geometry: list[JointGeometry] = []
        chain_joints: list[Joint] = []
        moving_raw: list[tuple[int, S.JointRaw]] = []
        dh_mode = self.convention != "axis-position"
        carry = np.eye(4)  # standard DH: the previous row's fixed part
        for i, j in enumerate(raw_joints):
            key = f"joints[{i}]"
            if j.name in names:
                raise self.fail(f"{key}.name", f"duplicate joint name {j.name!r} (also "
                                f"joints[{names[j.name]}])")
            if j.name in ("base", "flange", "tool"):
                raise self.fail(f"{key}.name", f"{j.name!r} is a reserved frame name")
            names[j.name] = i
            jtype = self._choice(f"{key}.type", j.type, JOINT_TYPES, "joint type")
            moving = jtype != "fixed"
            unit = self.units.joint_unit(jtype)
            scale = self.units.joint_scale(jtype)
            if moving:
                for field_name in ("limits", "max_velocity", "max_acceleration"):
                    if getattr(j, field_name) is None:
                        raise self.fail(f"{key}.{field_name}", f"missing required key (a "
                                        f"{jtype} joint needs limits, max_velocity and "
                                        f"max_acceleration)")
            else:
                for field_name in ("limits", "max_velocity", "max_acceleration", "servo",
                                   "soft_margin"):
                    if getattr(j, field_name) is not None:
                        raise self.fail(f"{key}.{field_name}", "a fixed joint does not move: "
                                        "remove this key")
            # geometry per convention
            if dh_mode:
                for k in ("origin", "axis", "parent"):
                    if getattr(j, k) is not None:
                        raise self.fail(f"{key}.{k}", f"not allowed with convention "
                                        f"{self.convention!r} (use dh = {{ a, alpha, d, "
                                        f"theta }}, or convention = \"axis-position\")")
                if j.dh is None:
                    raise self.fail(f"{key}.dh", f"missing required key (convention "
                                    f"{self.convention!r} needs dh = {{ a, alpha, d, theta }})")
                row = DHRow(j.dh.a * self.to_metres, j.dh.alpha * self.to_radians,
                            j.dh.d * self.to_metres, j.dh.theta * self.to_radians, jtype)
                geometry.append(JointGeometry(j.name, jtype, dh=(row.a, row.alpha, row.d,
                                                                  row.theta)))
                fixed = dh_transform(DHRow(row.a, row.alpha, row.d, row.theta, "fixed"), 0.0,
                                     self.convention)
                if self.convention == "dh-standard":
                    origin, carry = carry, fixed
                    if not moving:  # a fixed row: its whole transform is carried on
                        origin, carry = origin @ fixed, np.eye(4)
                        chain_joints.append(Joint(j.name, "fixed", origin))
                        continue
                else:
                    origin = fixed
                axis = (0.0, 0.0, 1.0)
                parent = None
            else:
                if j.dh is not None:
                    raise self.fail(f"{key}.dh", "not allowed with convention "
                                    "'axis-position' (use origin and axis)")
                if moving and j.axis is None:
                    raise self.fail(f"{key}.axis", "missing required key (a moving joint "
                                    "needs axis = [x, y, z])")
                if j.axis is not None and moving and float(np.linalg.norm(j.axis)) < 1e-12:
                    raise self.fail(f"{key}.axis", "must not be the zero vector")
                if j.parent is not None and j.parent not in names and j.parent not in (
                        "base", "flange", "tool"):
                    raise self.fail(f"{key}.parent", f"unknown frame {j.parent!r} (a joint "
                                    "listed earlier, or base / flange / tool)")
                if j.parent is not None and j.servo is not None:
                    raise self.fail(f"{key}.servo", "a side-branch joint (with parent) is not "
                                    "part of q and is not driven; describe a driven gripper "
                                    "in [gripper]")
                origin = self._pose(f"{key}.origin", j.origin)
                axis = _vec3(j.axis) if j.axis is not None else (0.0, 0.0, 1.0)
                parent = j.parent
                o = j.origin or S.PoseRaw()
                geometry.append(JointGeometry(
                    j.name, jtype,
                    origin=(_vec3(o.xyz, self.to_metres), _vec3(o.rpy, self.to_radians)),
                    axis=axis if moving else None, parent=parent))
            limits = None
            if moving:
                assert j.limits is not None
                limits = self._limits(f"{key}.limits", j.limits, scale, unit)
                self._positive(f"{key}.max_velocity", j.max_velocity, f"{unit}/s")
                self._positive(f"{key}.max_acceleration", j.max_acceleration, f"{unit}/s^2")
                self._positive(f"{key}.soft_margin", j.soft_margin, unit, allow_zero=True)
            chain_joints.append(Joint(j.name, jtype, origin, axis, limits, parent))
            if moving and parent is None:
                moving_raw.append((i, j))
                servo = self._servo(f"{key}.servo", j.servo, jtype) if j.servo else None
                assert limits is not None and j.max_velocity is not None
                assert j.max_acceleration is not None
                joints.append(JointConfig(j.name, jtype, limits, limits,
                                          j.max_velocity * scale, j.max_acceleration * scale,
                                          servo))
        self.flange = carry  # standard DH: the last row's fixed part is the flange
        if not joints:
            raise self.fail("joints", "no moving joint on the serial path (need at least one "
                            "revolute or prismatic joint without a parent)")
        return joints, geometry, chain_joints, moving_raw

    def _servo(self, key: str, s: S.ServoRaw, jtype: str) -> ServoConfig:
        from armctl.protocol.tables import get_model

        model = self._model(f"{key}.model", s.model, get_model)
        if s.direction not in (1, -1):
            raise self.fail(f"{key}.direction", f"must be 1 or -1, got {s.direction}")
        if not (math.isfinite(s.gear_ratio) and s.gear_ratio > 0):
            raise self.fail(f"{key}.gear_ratio", f"must be > 0, got {s.gear_ratio:g}")
        shadow = None
        if s.shadow is not None:
            sh = s.shadow
            sh_model = self._model(f"{key}.shadow.model", sh.model or model, get_model)
            if sh.direction not in (1, -1):
                raise self.fail(f"{key}.shadow.direction", f"must be 1 or -1, got "
                                f"{sh.direction}")
            self._choice(f"{key}.shadow.mode", sh.mode, SHADOW_MODES, "shadow mode")
            shadow = ShadowConfig(sh.id, sh_model, sh.direction, sh.mode)
        return ServoConfig(s.id, model, s.direction, s.offset * self.units.joint_scale(jtype),
                           float(s.gear_ratio), shadow)

    def _model(self, key: str, name: str, get_model: Callable[[str], ModelTable]) -> str:
        from armctl.protocol.tables import UnknownModelError

        try:
            return get_model(name).name
        except UnknownModelError:
            from armctl.protocol.tables import model_names

            hint = difflib.get_close_matches(name.upper(), model_names(), n=1)
            extra = f"; did you mean {hint[0]!r}?" if hint else ""
            raise self.fail(key, f"unknown servo model {name!r} (known: "
                            f"{', '.join(model_names())}{extra})") from None

    def _check_servos(self, moving_raw: _MovingRows, gripper_raw: S.GripperRaw | None,
                      bus: BusConfig) -> None:
        """Unique ids across joints, shadows and gripper; protocol, baud rate, servo range."""
        from armctl.protocol.tables import get_model

        seen: dict[int, str] = {}
        entries: list[tuple[str, S.ServoRaw, str, S.LimitsRaw | None]] = []
        for i, j in moving_raw:
            if j.servo is not None:
                entries.append((f"joints[{i}].servo", j.servo, j.type, j.limits))
        if gripper_raw is not None:
            entries.append(("gripper.servo", gripper_raw.servo, gripper_raw.type,
                            gripper_raw.limits))
        for key, s, jtype, lim in entries:
            ids = [(f"{key}.id", s.id, s.model)]
            if s.shadow is not None:
                ids.append((f"{key}.shadow.id", s.shadow.id, s.shadow.model or s.model))
            for id_key, sid, model_name in ids:
                limit = family(bus.protocol).max_id
                if not 0 <= sid <= limit:
                    raise self.fail(id_key, f"servo id {sid} is outside 0..{limit}")
                if sid in seen:
                    raise self.fail(id_key, f"duplicate servo id {sid} (also {seen[sid]})")
                seen[sid] = id_key
                model = get_model(model_name)
                if model.protocol != bus.protocol:
                    raise self.fail(f"{id_key[:-3]}.model", f"{model.name} speaks protocol "
                                    f"{model.protocol!r} but bus.protocol is {bus.protocol!r}")
                if model.baud_rates and bus.baudrate not in set(model.baud_rates.values()):
                    rates = ", ".join(str(r) for r in sorted(set(model.baud_rates.values())))
                    raise self.fail("bus.baudrate", f"{bus.baudrate} bit/s is not a baud rate "
                                    f"of {model.name} (supported: {rates})")
            if lim is not None:
                self._check_servo_range(key, s, jtype, lim, get_model(s.model))

    def _check_servo_range(self, key: str, s: S.ServoRaw, jtype: str, lim: S.LimitsRaw,
                           model: ModelTable) -> None:
        """Both joint limits must map to ticks the servo can reach in position mode."""
        scale = self.units.joint_scale(jtype)
        unit = self.units.joint_unit(jtype)
        top = model.resolution - 1
        for side in ("min", "max"):
            q = getattr(lim, side)
            ticks = model.centre + s.direction * (q - s.offset) * scale * s.gear_ratio \
                / model.radians_per_tick
            # one tick of slack: ±180° on a 4096-step servo lands on tick 0 or 4096
            if ticks < -1.0 - 1e-6 or ticks > top + 1.0 + 1e-6:
                raise self.fail(key, f"joint limit {side} ({_fmt(q, unit)}) is tick "
                                f"{ticks:.0f}, outside the {model.name}'s 0..{top} (change "
                                f"offset, gear_ratio or the limits)")

    # -- gripper
    def _gripper(self, g: S.GripperRaw | None, bus: BusConfig
                 ) -> tuple[GripperConfig | None, Joint | None]:
        if g is None:
            return None, None
        key = "gripper"
        jtype = self._choice(f"{key}.type", g.type, ("revolute", "prismatic"), "gripper type")
        unit = self.units.joint_unit(jtype)
        scale = self.units.joint_scale(jtype)
        limits = self._limits(f"{key}.limits", g.limits, scale, unit)
        for side in ("open", "closed"):
            v = getattr(g, side)
            if not g.limits.min <= v <= g.limits.max:
                raise self.fail(f"{key}.{side}", f"{_fmt(v, unit)} is outside the gripper "
                                f"limits [{_fmt(g.limits.min, unit)}, "
                                f"{_fmt(g.limits.max, unit)}]")
        self._positive(f"{key}.max_velocity", g.max_velocity, f"{unit}/s")
        self._positive(f"{key}.max_acceleration", g.max_acceleration, f"{unit}/s^2")
        self._positive(f"{key}.width", g.width, self.units.length)
        if not 0.0 < g.max_effort <= 1.0:
            raise self.fail(f"{key}.max_effort", f"must be a fraction in (0, 1], got "
                            f"{g.max_effort:g}")
        servo = self._servo(f"{key}.servo", g.servo, jtype)
        cfg = GripperConfig(
            name=g.name, type=jtype, servo=servo, limits=limits, open=g.open * scale,
            closed=g.closed * scale, max_velocity=g.max_velocity * scale,
            max_acceleration=None if g.max_acceleration is None else g.max_acceleration * scale,
            width=None if g.width is None else g.width * self.to_metres, max_effort=g.max_effort)
        joint = None
        if g.axis is not None or g.origin is not None:
            if g.axis is None:
                raise self.fail(f"{key}.axis", "missing required key (origin given: the "
                                "gripper joint also needs axis = [x, y, z])")
            parent = g.parent or "flange"
            names = {j.name for j in self.raw.joints} | {"base", "flange", "tool"}
            if parent not in names:
                raise self.fail(f"{key}.parent", f"unknown frame {parent!r}")
            joint = Joint(g.name, jtype, self._pose(f"{key}.origin", g.origin), _vec3(g.axis),
                          limits, parent)
        return cfg, joint

    # -- safety, soft limits, poses, jog
    def _safety(self, s: S.SafetyRaw) -> SafetyConfig:
        d = SafetyConfig()
        ang, lng = self.units.angle, self.units.length
        on_exit = self._choice("safety.on_exit", _given(s.on_exit, d.on_exit), ON_EXIT,
                               "on_exit action")
        park_timeout = _given(s.park_timeout, d.park_timeout)
        settle_timeout = _given(s.settle_timeout, d.settle_timeout)
        command_timeout = _given(s.command_timeout, d.command_timeout)
        control_rate_hz = _given(s.control_rate_hz, d.control_rate_hz)
        warn_c = _given(s.warn_temperature_c, d.warn_temperature_c)
        max_c = _given(s.max_temperature_c, d.max_temperature_c)
        read_retries = _given(s.read_retries, d.read_retries)
        max_failures = _given(s.max_consecutive_failures, d.max_consecutive_failures)
        checks = [("park_timeout", park_timeout, "s"), ("settle_timeout", settle_timeout, "s"),
                  ("max_tool_speed", s.max_tool_speed,
                  f"{lng}/s"), ("max_step_per_tick", s.max_step_per_tick, ang),
                  ("following_error", s.following_error, ang),
                  ("command_timeout", command_timeout, "s"),
                  ("control_rate_hz", control_rate_hz, "Hz")]
        for name, value, unit in checks:
            self._positive(f"safety.{name}", value, unit)
        self._positive("safety.soft_margin", s.soft_margin, ang, allow_zero=True)
        if warn_c >= max_c:
            raise self.fail("safety.warn_temperature_c", f"({warn_c:g} °C) must "
                            f"be below max_temperature_c ({max_c:g} °C)")
        if (s.min_voltage_v is not None and s.max_voltage_v is not None
                and s.min_voltage_v >= s.max_voltage_v):
            raise self.fail("safety.min_voltage_v", f"({s.min_voltage_v:g} V) must be below "
                            f"max_voltage_v ({s.max_voltage_v:g} V)")
        if read_retries < 0:
            raise self.fail("safety.read_retries", f"must be >= 0, got {read_retries}")
        if max_failures < 1:
            raise self.fail("safety.max_consecutive_failures", f"must be >= 1, got "
                            f"{max_failures}")
        workspace = None
        if s.workspace is not None:
            lo, hi = s.workspace.min, s.workspace.max
            for axis, a, b in zip("xyz", lo, hi):
                if not a < b:
                    raise self.fail("safety.workspace", f"min {axis} ({_fmt(a, lng)}) must be "
                                    f"below max {axis} ({_fmt(b, lng)})")
            workspace = (_vec3(lo, self.to_metres), _vec3(hi, self.to_metres))

        table_z = None if s.table_z is None else s.table_z * self.to_metres
        keepout = None
        if s.base_keepout is not None:
            k = s.base_keepout
            if not k.radius > 0:
                raise self.fail("safety.base_keepout.radius", f"must be > 0, got "
                                f"{_fmt(k.radius, lng)}")
            top = k.top * self.to_metres
            if s.table_z is not None and not top > s.table_z * self.to_metres:
                raise self.fail("safety.base_keepout.top", f"({_fmt(k.top, lng)}) must be above "
                                f"table_z ({_fmt(s.table_z, lng)})")
            keepout = KeepOut((k.center[0] * self.to_metres, k.center[1] * self.to_metres),
                              k.radius * self.to_metres, top)

        def opt(value: float | None, scale: float, default: float) -> float:
            return default if value is None else value * scale

        return SafetyConfig(
            on_exit=on_exit, park_timeout=park_timeout, settle_timeout=settle_timeout,
            soft_margin=opt(s.soft_margin, self.to_radians, d.soft_margin),
            max_tool_speed=opt(s.max_tool_speed, self.to_metres, d.max_tool_speed),
            max_step_per_tick=opt(s.max_step_per_tick, self.to_radians, d.max_step_per_tick),
            workspace=workspace,
            table_z=table_z, base_keepout=keepout,
            following_error=opt(s.following_error, self.to_radians, d.following_error),
            command_timeout=command_timeout, control_rate_hz=control_rate_hz,
            warn_temperature_c=warn_c, max_temperature_c=max_c,
            min_voltage_v=s.min_voltage_v, max_voltage_v=s.max_voltage_v,
            read_retries=read_retries, max_consecutive_failures=max_failures,
        )

    def _soft_limits(self, joints: list[JointConfig], moving_raw: _MovingRows,
                     default_margin: float) -> list[JointConfig]:
        out = []
        for jc, (i, j) in zip(joints, moving_raw):
            scale = self.units.joint_scale(jc.type)
            if j.soft_margin is not None:
                margin = j.soft_margin * scale
            elif jc.type == "prismatic":
                margin = 0.0  # [safety].soft_margin is an angle; prismatic joints opt in
            else:
                margin = default_margin
            lo, hi = jc.limits
            if 2 * margin >= hi - lo:
                unit = self.units.joint_unit(jc.type)
                raise self.fail(f"joints[{i}].soft_margin", f"margin "
                                f"{_fmt(margin / scale, unit)} leaves no range inside the "
                                f"limits [{_fmt(lo / scale, unit)}, {_fmt(hi / scale, unit)}]")
            out.append(JointConfig(jc.name, jc.type, jc.limits, (lo + margin, hi - margin),
                                   jc.max_velocity, jc.max_acceleration, jc.servo))
        return out

    def _poses(self, poses: dict[str, list[float]], joints: list[JointConfig]
               ) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for name, values in poses.items():
            key = f"poses.{name}"
            if len(values) != len(joints):
                raise self.fail(key, f"expected {len(joints)} joint values "
                                f"({', '.join(j.name for j in joints)}), got {len(values)}")
            q = np.empty(len(joints))
            for k, (v, jc) in enumerate(zip(values, joints)):
                scale = self.units.joint_scale(jc.type)
                unit = self.units.joint_unit(jc.type)
                lo, hi = jc.limits
                if not lo - 1e-9 <= v * scale <= hi + 1e-9:
                    raise self.fail(key, f"{jc.name} = {_fmt(v, unit)} is outside its limits "
                                    f"[{_fmt(lo / scale, unit)}, {_fmt(hi / scale, unit)}]")
                q[k] = v * scale
            q.setflags(write=False)
            out[name] = q
        return out

    def _lerobot(self, raw: S.LeRobotRaw | None, joints: list[JointConfig],
                 gripper: GripperConfig | None) -> dict[str, str]:
        """[lerobot].motors: every value a servo-driven joint or the gripper, each used once."""
        if raw is None:
            return {}
        driven = [j.name for j in joints if j.servo is not None]
        if gripper is not None and gripper.servo is not None:
            driven.append(gripper.name)
        seen: dict[str, str] = {}
        for motor, joint in raw.motors.items():
            key = f"lerobot.motors.{motor}"
            if joint not in driven:
                raise self.fail(key, f"{joint!r} is not a servo-driven joint or the gripper "
                                f"(known: {', '.join(driven)})")
            if joint in seen:
                raise self.fail(key, f"joint {joint!r} is already LeRobot motor {seen[joint]!r}")
            seen[joint] = motor
        return dict(raw.motors)

    # -- collision shapes, allowed pairs, obstacles (metres and radians: fixed by the schema)
    def _shape(self, key: str, r: S.ShapeRaw, *, fixed: bool) -> Shape:
        given = [k for k in ("capsule", "sphere", "box", "cylinder") if getattr(r, k) is not None]
        if len(given) != 1:
            raise self._not_one_shape(key, given, fixed=fixed)
        kind = given[0]
        if kind == "cylinder" and not fixed:
            raise self.fail(f"{key}.cylinder", "a link carries capsules, spheres and boxes "
                            "(a cylinder is a scene obstacle; use a capsule)")
        needs_radius = kind in ("capsule", "sphere")
        if needs_radius and r.radius is None:
            raise self.fail(f"{key}.radius", f"missing required key (a {kind} needs a radius "
                            "in m)")
        if not needs_radius and r.radius is not None:
            raise self.fail(f"{key}.radius", f"not allowed with a {kind}")
        if needs_radius and (r.center is not None or r.rpy is not None):
            raise self.fail(key, f"a {kind} is placed by its own points (no center or rpy)")
        rot = tuple(map(tuple, rpy_to_matrix(*(r.rpy or (0.0, 0.0, 0.0)))))
        center = _vec3(r.center or (0.0, 0.0, 0.0))
        # exactly one shape is given (checked above), and a radius with a capsule or a sphere
        shape: Shape
        if r.capsule is not None and r.radius is not None:
            shape = Capsule(_vec3(r.capsule[0]), _vec3(r.capsule[1]), r.radius)
        elif r.sphere is not None and r.radius is not None:
            shape = Sphere(_vec3(r.sphere), r.radius)
        elif r.box is not None:
            shape = Box(center, _vec3(r.box), rot)
        elif r.cylinder is not None:
            shape = Cylinder(center, r.cylinder[0], r.cylinder[1], rot)
        else:
            raise self._not_one_shape(key, given, fixed=fixed)
        try:
            check_shape(shape)
        except KinematicsError as exc:
            what = str(exc).split(": ", 1)[1]
            field_name = what.split(" ", 1)[0]
            sub = {"size": kind, "a": kind, "b": kind, "length": kind}.get(field_name, field_name)
            raise self.fail(f"{key}.{sub}", what) from None
        if not np.all(np.isfinite(r.rpy or (0.0, 0.0, 0.0))):
            raise self.fail(f"{key}.rpy", "must be finite numbers")
        return shape

    def _not_one_shape(self, key: str, given: list[str], *, fixed: bool) -> ConfigError:
        kinds = "capsule, sphere, box" + (", cylinder" if fixed else "")
        return self.fail(key, f"give exactly one shape ({kinds}), got "
                         f"{', '.join(given) or 'none'}")

    def _collision(self, raw: S.ConfigRaw, chain: Chain, safety: SafetyConfig) -> CollisionConfig:
        frames = ("base", *chain.joint_names, "tool")
        links: list[LinkShapes] = []
        for i, lk in enumerate(raw.link):
            key = f"link[{i}]"
            if lk.name in {x.name for x in links}:
                raise self.fail(f"{key}.name", f"duplicate link name {lk.name!r}")
            if lk.joint not in frames:
                raise self.fail(f"{key}.joint", f"unknown frame {lk.joint!r} (a moving joint: "
                                f"{', '.join(chain.joint_names)}; or base / tool)")
            shapes = tuple(self._shape(f"{key}.collision[{k}]", r, fixed=False)
                           for k, r in enumerate(lk.collision))
            links.append(LinkShapes(lk.name, lk.joint, shapes))
        obstacles: list[Obstacle] = []
        for i, ob in enumerate(raw.obstacle):
            key = f"obstacle[{i}]"
            if ob.name in {x.name for x in links} | {x.name for x in obstacles} | {"table"}:
                raise self.fail(f"{key}.name", f"{ob.name!r} already names a link, an obstacle "
                                "or the table")
            shape = self._shape(key, ob, fixed=True)
            why = base_overlap(shape, links, safety)
            if why:
                raise self.fail(key, f"obstacle {ob.name!r} is inside the base ({why}): move "
                                "it away from the arm's base")
            obstacles.append(Obstacle(ob.name, shape))
        bodies = {x.name for x in links} | {x.name for x in obstacles} | {"table"}
        allowed = []
        for i, a in enumerate(raw.collision.allow):
            key = f"collision.allow[{i}]"
            unknown = [n for n in a.links if n not in bodies]
            if unknown:
                raise self.fail(f"{key}.links", f"unknown link {unknown[0]!r} (known: "
                                f"{', '.join(sorted(bodies))})")
            if a.links[0] == a.links[1]:
                raise self.fail(f"{key}.links", "a pair of two different links")
            if not (math.isfinite(a.apart_at_most) and a.apart_at_most >= 0):
                raise self.fail(f"{key}.apart_at_most", f"must be >= 0 m, got {a.apart_at_most}")
            if not a.reason.strip():
                raise self.fail(f"{key}.reason", "say why the pair may touch")
            allowed.append(AllowedPair((a.links[0], a.links[1]), a.reason, a.apart_at_most))
        clearance = CollisionConfig().clearance
        if raw.collision.clearance is not None:
            clearance = raw.collision.clearance
            if not (math.isfinite(clearance) and clearance >= 0):
                raise self.fail("collision.clearance", f"must be >= 0 m, got {clearance}")
        return CollisionConfig(tuple(links), tuple(allowed), clearance, tuple(obstacles))

    def _jog(self, j: S.JogRaw) -> JogConfig:
        d = JogConfig()
        initial = _given(j.initial_speed, d.initial_speed)
        cap = _given(j.speed_cap, d.speed_cap)
        for name, v in (("initial_speed", initial), ("speed_cap", cap)):
            if not 0.0 < v <= 1.0:
                raise self.fail(f"jog.{name}", f"must be a fraction in (0, 1], got {v:g}")
        if initial > cap:
            raise self.fail("jog.initial_speed", f"({initial:g}) must not exceed "
                            f"speed_cap ({cap:g})")
        lng, ang = self.units.length, self.units.angle
        self._positive("jog.linear_speed", j.linear_speed, f"{lng}/s")
        self._positive("jog.angular_speed", j.angular_speed, f"{ang}/s")
        self._positive("jog.joint_speed", j.joint_speed, f"{ang}/s")
        frame = self._choice("jog.default_frame", _given(j.default_frame, d.default_frame),
                             JOG_FRAMES, "jog frame")

        def steps(key: str, values: list[float] | None, scale: float,
                  default: tuple[float, ...], unit: str) -> tuple[float, ...]:
            if values is None:
                return default
            if not values:
                raise self.fail(key, "needs at least one step size")
            for v in values:
                self._positive(key, v, unit)
            return tuple(v * scale for v in values)

        return JogConfig(
            initial_speed=initial, speed_cap=cap,
            linear_speed=(d.linear_speed if j.linear_speed is None
                          else j.linear_speed * self.to_metres),
            angular_speed=(d.angular_speed if j.angular_speed is None
                           else j.angular_speed * self.to_radians),
            joint_speed=(d.joint_speed if j.joint_speed is None
                         else j.joint_speed * self.to_radians),
            linear_steps=steps("jog.linear_steps", j.linear_steps, self.to_metres,
                               d.linear_steps, lng),
            angular_steps=steps("jog.angular_steps", j.angular_steps, self.to_radians,
                                d.angular_steps, ang),
            default_frame=frame,
        )
