"""The calibration file of one physical arm (TOML), kept apart from the arm config.

The config says where each joint's kinematic zero is (``servo.offset``, SI); the calibration
file says what one physical arm's encoders read there. Layout (schema_version 1)::

    schema_version = 1
    config = "so101"                 # the arm config it belongs to (name or path)
    arm_id = "so101-left"
    created = "2026-12-13T09:30:00Z"

    [joints.shoulder_pan]
    servo_id = 1
    model = "STS3215"
    pose_q = 0.0                     # joint value (rad or m) of the calibration pose
    zero_ticks = 2047                # present ticks at that pose (after homing_offset)
    range_ticks = [1100, 3010]       # swept travel, unwrapped, same frame as zero_ticks
    homing_offset = -612             # value for the servo's homing offset register (ticks)
    homing_offset_written = true     # was it written to EEPROM?
    wrapped = false                  # did the raw travel cross the encoder seam?

Written atomically (temporary file in the same folder, fsync, rename), so a crash never
leaves half a file.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from armctl.errors import ConfigError

if TYPE_CHECKING:  # servos sits below config: the type only, never the import
    from armctl.config_types import ArmConfig
    from armctl.servos.calibration import JointCalibration

T = TypeVar("T")  # the type a TOML value is checked to be

SCHEMA_VERSION = 1


@dataclass
class JointRecord:
    """What calibration measured for one joint (ticks are raw present-position ticks)."""

    servo_id: int
    model: str
    zero_ticks: int
    range_ticks: tuple[int, int]
    pose_q: float = 0.0
    homing_offset: int = 0
    homing_offset_written: bool = False
    wrapped: bool = False

    def apply(self, jc: JointCalibration, *, servo_id: int | None = None,
              path: str | None = None) -> None:
        """Set ``jc`` (a JointCalibration) from this record: encoder zero, window, limits."""
        key = f"joints.{jc.name}"
        if servo_id is not None and servo_id != self.servo_id:
            raise ConfigError(f"servo id {self.servo_id} in the calibration file, {servo_id} in "
                              "the config: recalibrate or fix the config", path=path, key=key)
        if self.model.lower() != str(jc.model.name).lower():
            raise ConfigError(f"model {self.model} in the calibration file, {jc.model.name} in the "
                              "config", path=path, key=key)
        if self.wrapped and not self.homing_offset_written:
            raise ConfigError("the joint's travel crosses the encoder seam (0/"
                              f"{jc.resolution - 1}) and the homing offset was not written to the "
                              "servo: a position-mode servo would take the long way round. Rerun "
                              "`armctl calibrate` and accept the EEPROM write", path=path, key=key)
        jc.offset = jc.offset_for(self.zero_ticks, self.pose_q)
        lo_t, hi_t = self.range_ticks
        jc.window_centre = (lo_t + hi_t) / 2.0
        q_a, q_b = sorted(self.travel_q(jc))
        lo, hi = max(jc.limits[0], q_a), min(jc.limits[1], q_b)
        if lo > hi:
            raise ConfigError(f"the calibrated range {q_a:.4f}..{q_b:.4f} does not overlap the "
                              f"config limits {jc.limits[0]:.4f}..{jc.limits[1]:.4f}",
                              path=path, key=key)
        jc.limits = (lo, hi)

    def travel_q(self, jc: JointCalibration) -> tuple[float, float]:
        """The joint values (SI) at the two ends of the recorded range ``range_ticks``, in
        its order (``jc`` already set from this record)."""
        return jc.to_q(self.range_ticks[0]), jc.to_q(self.range_ticks[1])

    def gripper_span(self, jc: JointCalibration, closed: float, opened: float
                     ) -> tuple[float, float]:
        """The gripper's (closed, open) joint values (SI) from this record: the recorded
        range, its end nearer the config's ``closed`` side first."""
        q_a, q_b = sorted(self.travel_q(jc))
        return (q_a, q_b) if opened >= closed else (q_b, q_a)


@dataclass
class CalibrationFile:
    """A whole arm's calibration record (see the module docstring for the layout)."""

    config: str
    arm_id: str
    joints: dict[str, JointRecord] = field(default_factory=dict)
    created: str = ""
    schema_version: int = SCHEMA_VERSION
    path: Path | None = None


def _require(table: Mapping[str, object], key: str, kind: type[T], path: str,
             where: str) -> T:
    """The TOML value ``table[key]`` when it is a ``kind`` (a bool is no number), else a
    ConfigError naming the file and the key."""
    if key not in table:
        raise ConfigError("missing", path=path, key=f"{where}{key}")
    value = table[key]
    if isinstance(value, bool) and kind is not bool:
        raise ConfigError(f"expected a number, got {value!r}", path=path, key=f"{where}{key}")
    if not isinstance(value, kind):
        raise ConfigError(f"wrong type {type(value).__name__}", path=path, key=f"{where}{key}")
    return value


def load_calibration(path: str | os.PathLike[str], cfg: ArmConfig | None = None) -> CalibrationFile:
    """Read and check a calibration file; every problem is a ConfigError naming file and key.

    A LeRobot calibration (JSON, told apart by its content) is read too; it needs the arm
    config ``cfg`` to map its motor names to joints (see
    :mod:`armctl.servos.lerobot_calibration`).
    """
    p = Path(path)
    sp = str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError("calibration file not found", path=sp) from None
    from armctl.servos import lerobot_calibration as lerobot

    if lerobot.is_lerobot_text(text):
        if cfg is None:
            raise ConfigError("a LeRobot calibration needs its arm config to name the joints",
                              path=sp)
        return lerobot.calibration_from_lerobot(lerobot.parse_lerobot_calibration(text, sp),
                                                cfg, path=p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", path=sp) from None
    version = data.get("schema_version")
    if version != SCHEMA_VERSION:
        raise ConfigError(f"unsupported schema_version {version!r} (this armctl reads "
                          f"{SCHEMA_VERSION})", path=sp, key="schema_version")
    config = _require(data, "config", str, sp, "")
    joints_t = _require(data, "joints", dict, sp, "")
    joints = {}
    for name, t in joints_t.items():
        where = f"joints.{name}."
        rng = _require(t, "range_ticks", list, sp, where)
        if len(rng) != 2 or not all(isinstance(v, int) for v in rng) or rng[0] > rng[1]:
            raise ConfigError("must be [min, max] integer ticks", path=sp,
                              key=where + "range_ticks")
        pose_q = float(t.get("pose_q", 0.0))
        if not math.isfinite(pose_q):
            raise ConfigError("must be finite", path=sp, key=where + "pose_q")
        joints[name] = JointRecord(
            servo_id=_require(t, "servo_id", int, sp, where),
            model=_require(t, "model", str, sp, where),
            zero_ticks=_require(t, "zero_ticks", int, sp, where),
            range_ticks=(rng[0], rng[1]),
            pose_q=pose_q,
            homing_offset=int(t.get("homing_offset", 0)),
            homing_offset_written=bool(t.get("homing_offset_written", False)),
            wrapped=bool(t.get("wrapped", False)),
        )
    return CalibrationFile(config=config, arm_id=str(data.get("arm_id", p.stem)), joints=joints,
                           created=str(data.get("created", "")), path=p)


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def dumps_calibration(cal: CalibrationFile) -> str:
    """The TOML text of ``cal`` (stable key order, so diffs stay small)."""
    lines = [
        "# armctl calibration file: written by `armctl calibrate`, "
        "read by Arm.open(calibration=...)",
        f"schema_version = {SCHEMA_VERSION}",
        f"config = {_toml_str(cal.config)}",
        f"arm_id = {_toml_str(cal.arm_id)}",
        f"created = {_toml_str(cal.created or _now())}",
    ]
    for name, r in cal.joints.items():
        key = name if name.replace("_", "").replace("-", "").isalnum() else _toml_str(name)
        lines += [
            "",
            f"[joints.{key}]",
            f"servo_id = {r.servo_id}",
            f"model = {_toml_str(r.model)}",
            f"pose_q = {float(r.pose_q)!r}",
            f"zero_ticks = {int(r.zero_ticks)}",
            f"range_ticks = [{int(r.range_ticks[0])}, {int(r.range_ticks[1])}]",
            f"homing_offset = {int(r.homing_offset)}",
            f"homing_offset_written = {'true' if r.homing_offset_written else 'false'}",
            f"wrapped = {'true' if r.wrapped else 'false'}",
        ]
    return "\n".join(lines) + "\n"


def save_calibration(cal: CalibrationFile, path: str | os.PathLike[str]) -> Path:
    """Write ``cal`` to ``path`` atomically (temp file + fsync + rename); returns the path."""
    p = write_text_atomically(path, dumps_calibration(cal))
    cal.path = p
    return p


def write_text_atomically(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` through a temp file in the same folder, fsync and rename,
    so a crash never leaves half a file; the folder is created when missing."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return p
