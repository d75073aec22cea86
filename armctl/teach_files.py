"""Teach and replay files: hand-guided recordings (JSONL) and keyframe sequences (TOML).

Recording (``*.jsonl``), one JSON object per line, written incrementally and flushed after
every sample so nothing recorded is lost if the program dies::

    {"format": "armctl-recording", "version": 1, "arm": "so101", "joints": [...],
     "joint_types": [...], "rate_hz": 50, "started": "2026-...Z",
     "units": {"t": "s", "q": "rad (m for prismatic)", "xyz": "m", "rpy": "rad"}}
    {"t": 0.0, "q": [...], "xyz": [x, y, z], "rpy": [r, p, y], "gripper": 0.5}
    ...

``t`` is seconds since the start; ``gripper`` (fraction open) is absent or null when the
arm has no gripper. A last line cut short by a crash is ignored when loading (reported in
``Recording.truncated``).

Keyframe sequence (``*.toml``)::

    units = { length = "mm", angle = "deg" }   # optional: these are the defaults
    repeat = 1                                  # optional

    [[keyframe]]
    pose = "home"          # a named pose of the arm config
    time = 2.0             # seconds from the previous keyframe (optional)

    [[keyframe]]
    joints = [0, -30, 60, 20, 0]
    time = 1.5

    [[keyframe]]
    xyz = [200, 0, 120]    # tool position, base frame
    rpy = [0, 90, 0]       # or pitch = 90, or neither (position only)
    path = "line"          # "joint" (default), a straight "line" (speed = fraction), or
                           # "spline": consecutive "spline" keyframes are one smooth tool
                           # path through them (C2 position, smooth orientation)

    [[keyframe]]
    gripper = 1.0          # fraction open (0 closed .. 1 open)

    [[keyframe]]
    wait = 0.5             # seconds

Consecutive joint-space keyframes that all give ``time`` are run as one smooth spline
through them (no stop at each keyframe); anything else is run as its own move.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import IO

import numpy as np

from armctl.errors import ConfigError
from armctl.units import FILE_ANGLES, FILE_LENGTHS, METRES, RADIANS, pick

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

FORMAT = "armctl-recording"
VERSION = 1
_FSYNC_PERIOD_S = 1.0  # fsync at most once a second: flush() every sample already


# --------------------------------------------------------------------------- recordings


@dataclass
class Recording:
    """A loaded recording: header fields plus samples as arrays (SI). ``header`` is the
    file's JSON header as read (any keys; ``joints`` checked to be names): the typed
    properties below read its known fields."""

    header: dict[str, object]
    t: np.ndarray  # (N,) s
    q: np.ndarray  # (N, dof) rad / m
    xyz: np.ndarray | None = None  # (N, 3) m
    rpy: np.ndarray | None = None  # (N, 3) rad
    gripper: np.ndarray | None = None  # (N,) fraction open, NaN where absent
    path: Path | None = None
    truncated: bool = False

    @property
    def joint_names(self) -> tuple[str, ...]:
        return _names(self.header.get("joints"))

    @property
    def joint_types(self) -> tuple[str, ...]:
        """Each joint's type as the header says ("revolute" for all when it says none)."""
        return _names(self.header.get("joint_types")) or ("revolute",) * len(self.joint_names)

    @property
    def arm(self) -> str:
        """The arm the header names ("" when none)."""
        arm = self.header.get("arm")
        return arm if isinstance(arm, str) else ""

    @property
    def planned(self) -> bool:
        """Whether this is a plan sampled as a recording (not motion recorded on an arm)."""
        return self.header.get("planned") is True

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def __len__(self) -> int:
        return int(self.t.size)


def _names(value: object) -> tuple[str, ...]:
    """A header's list of names (joints, joint types), () when it holds no such list."""
    if not isinstance(value, (list, tuple)) or not all(isinstance(n, str) for n in value):
        return ()
    return tuple(value)


def check_writable(path: str | os.PathLike[str]) -> Path:
    """``path`` as a file that can be created or overwritten (its folder exists and is
    writable, it is no folder itself), or a ConfigError saying why not and what to do.
    Creates nothing."""
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise ConfigError(f"folder {folder} does not exist: create it or choose another file",
                          path=str(p))
    if p.is_dir():
        raise ConfigError("is a folder: give a file name (e.g. take1.jsonl)", path=str(p))
    if not os.access(folder, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ConfigError("cannot write here (permission denied): choose a writable folder",
                          path=str(p))
    return p


def _open_for_writing(path: Path) -> IO[str]:
    """Create ``path`` for writing, or a ConfigError saying why not and what to do."""
    check_writable(path)
    try:
        return open(path, "w", encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot write here ({exc.strerror or exc}): choose a writable "
                          "folder", path=str(path)) from None


class RecordingWriter:
    """Writes a recording line by line; each sample is flushed to the OS immediately.

    Use as a context manager, or call :meth:`close`. ``path`` may be ``"-"`` for stdout.
    """

    def __init__(self, path: str | os.PathLike[str], *, arm: str, joints: Sequence[str],
                 joint_types: Sequence[str] | None = None, rate_hz: float | None = None,
                 extra: Mapping[str, object] | None = None):
        self.path = Path(path)
        self._fh: IO[str] = _open_for_writing(self.path)
        self._ndof = len(joints)
        self._last_sync = 0.0
        self.count = 0
        header = {
            "format": FORMAT,
            "version": VERSION,
            "arm": arm,
            "joints": list(joints),
            "joint_types": list(joint_types or ["revolute"] * len(joints)),
            "rate_hz": rate_hz,
            "started": datetime.now(timezone.utc).isoformat(timespec="seconds").replace(
                "+00:00", "Z"),
            "units": {"t": "s", "q": "rad (m for prismatic)", "xyz": "m", "rpy": "rad"},
        }
        if extra:
            header.update(extra)
        self.header = header
        self._write(header, sync=True)

    def _write(self, obj: Mapping[str, object], sync: bool = False) -> None:
        self._fh.write(json.dumps(obj, separators=(",", ":")) + "\n")
        self._fh.flush()
        if sync:
            os.fsync(self._fh.fileno())

    def add(self, t: float, q: Sequence[float] | np.ndarray, *, xyz: Sequence[float] | None = None,
            rpy: Sequence[float] | None = None, gripper: float | None = None) -> None:
        """Append a sample: ``t`` (s since start), ``q`` (rad/m), ``xyz`` (m), ``rpy`` (rad)."""
        q = [float(v) for v in np.asarray(q, dtype=float).reshape(-1)]
        if len(q) != self._ndof:
            raise ValueError(f"sample has {len(q)} joint values, recording has {self._ndof}")
        sample: dict[str, object] = {"t": round(float(t), 6), "q": [round(v, 7) for v in q]}
        if xyz is not None:
            sample["xyz"] = [round(float(v), 7) for v in xyz]
        if rpy is not None:
            sample["rpy"] = [round(float(v), 7) for v in rpy]
        if gripper is not None:
            sample["gripper"] = round(float(gripper), 5)
        sync = t - self._last_sync >= _FSYNC_PERIOD_S
        if sync:
            self._last_sync = t
        self._write(sample, sync=sync)
        self.count += 1

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _iter_lines(lines: Iterable[str]) -> Iterator[tuple[int, str]]:
    for n, line in enumerate(lines, start=1):
        if line.strip():
            yield n, line


def load_recording(path: str | os.PathLike[str]) -> Recording:
    """Load a recording; errors name the file and line. A cut-off last line is skipped."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("recording file not found", path=str(p))
    with open(p, encoding="utf-8") as fh:
        return _read_recording(list(_iter_lines(fh)), p)


def parse_recording(text: str) -> Recording:
    """A recording from the text of its file (a served arm gets it so); errors name the
    line; a cut-off last line is skipped."""
    return _read_recording(list(_iter_lines(text.splitlines(keepends=True))), None)


def _read_recording(lines: list[tuple[int, str]], p: Path | None) -> Recording:
    where = "<recording sent>" if p is None else str(p)
    if not lines:
        raise ConfigError("recording is empty (no header line)", path=where)
    try:
        header = json.loads(lines[0][1])
    except json.JSONDecodeError as exc:
        raise ConfigError(f"header is not JSON: {exc.msg}", path=where, key="line 1") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ConfigError(f"not an armctl recording (header needs \"format\": \"{FORMAT}\")",
                          path=where, key="line 1")
    if header.get("version") != VERSION:
        raise ConfigError(f"recording version {header.get('version')!r} is not supported "
                          f"(this armctl reads version {VERSION})", path=where, key="line 1")
    names = header.get("joints")  # the joint names, by the header's key
    if not isinstance(names, list) or not names:
        raise ConfigError("header has no \"joints\" list", path=where, key="line 1")
    if not all(isinstance(n, str) for n in names):
        raise ConfigError(f"header's \"joints\" must be joint names (strings), got {names!r}",
                          path=where, key="line 1")
    ndof = len(names)
    ts: list[float] = []
    qs: list[list[float]] = []
    xyzs: list[list[float] | None] = []
    rpys: list[list[float] | None] = []
    grips: list[float] = []
    truncated = False
    body = lines[1:]
    for k, (n, line) in enumerate(body):
        try:
            s = json.loads(line)
        except json.JSONDecodeError:
            if k == len(body) - 1 and not line.endswith("\n"):
                truncated = True  # the writer died mid-line: keep everything before it
                break
            raise ConfigError("sample is not JSON", path=where, key=f"line {n}") from None
        q = s.get("q") if isinstance(s, dict) else None
        if not isinstance(q, list) or len(q) != ndof or not isinstance(s.get("t"), (int, float)):
            raise ConfigError(f"sample needs \"t\" and \"q\" with {ndof} values", path=where,
                              key=f"line {n}")
        if ts and s["t"] < ts[-1]:
            raise ConfigError(f"time goes backwards ({s['t']} s after {ts[-1]} s)", path=where,
                              key=f"line {n}")
        ts.append(float(s["t"]))
        qs.append([float(v) for v in q])
        xyzs.append(s.get("xyz"))
        rpys.append(s.get("rpy"))
        g = s.get("gripper")
        grips.append(float(g) if g is not None else math.nan)
    if not ts:
        raise ConfigError("recording has no samples", path=where)
    xyz = np.array(xyzs, dtype=float) if all(x is not None for x in xyzs) else None
    rpy = np.array(rpys, dtype=float) if all(x is not None for x in rpys) else None
    g_arr = np.array(grips, dtype=float)
    return Recording(header, np.array(ts), np.array(qs, dtype=float), xyz, rpy,
                     None if np.all(np.isnan(g_arr)) else g_arr, p, truncated)


# --------------------------------------------------------------------------- keyframe sequences


@dataclass(frozen=True)
class Keyframe:
    """One step of a sequence, in SI units.

    ``kind`` is "pose" (named pose), "joints", "cartesian", "gripper" or "wait".
    ``pose`` names a named pose of the config (a joint vector, not a tool pose); ``path``
    is the motion kind ("joint", "line" or "spline"), by the file's key, not a file path.
    ``time`` (s) is how long to take from the previous keyframe (None: timed by limits
    at ``speed``); for "wait" it is the pause.
    """

    kind: str
    index: int
    pose: str | None = None
    joints: np.ndarray | None = None
    xyz: np.ndarray | None = None
    rpy: np.ndarray | None = None
    pitch: float | None = None
    path: str = "joint"
    gripper: float | None = None
    time: float | None = None
    speed: float | None = None


@dataclass(frozen=True)
class KeyframeSequence:
    """A parsed keyframe sequence file."""

    keyframes: tuple[Keyframe, ...]
    repeat: int = 1
    path: Path | None = None


_LENGTH = pick(METRES, FILE_LENGTHS)
_ANGLE = pick(RADIANS, FILE_ANGLES)
_KINDS = ("pose", "joints", "xyz", "gripper", "wait")


def load_sequence(path: str | os.PathLike[str], *, dof: int | None = None,
                  joint_types: Sequence[str] | None = None) -> KeyframeSequence:
    """Parse a keyframe sequence TOML (see module doc); every error names file and key."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("sequence file not found", path=str(p))
    return sequence_from_text(p.read_text(encoding="utf-8"), path=p, dof=dof,
                              joint_types=joint_types)


def sequence_from_text(text: str, *, path: Path | None = None, dof: int | None = None,
                       joint_types: Sequence[str] | None = None) -> KeyframeSequence:
    """A keyframe sequence from the TOML text of its file (``path``: where it came from, for
    the errors; a served arm gets the text without one)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", path=str(path or "<sequence sent>")) from None
    return parse_sequence(data, path=path, dof=dof, joint_types=joint_types)


def _num(v: object, where: str, p: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"expected a number, got {v!r}", path=p, key=where)
    return float(v)


def _vec(v: object, n: int | None, where: str, p: str) -> np.ndarray:
    if not isinstance(v, list) or (n is not None and len(v) != n):
        raise ConfigError(f"expected a list of {n if n is not None else 'N'} numbers, got {v!r}",
                          path=p, key=where)
    return np.array([_num(x, where, p) for x in v])


def parse_sequence(data: Mapping[str, object], *, path: Path | None = None, dof: int | None = None,
                   joint_types: Sequence[str] | None = None) -> KeyframeSequence:
    """Validate a parsed TOML mapping into a :class:`KeyframeSequence` (SI units)."""
    p = str(path) if path else "<sequence>"
    allowed_top = {"units", "repeat", "keyframe", "name", "description"}
    for key in data:
        if key not in allowed_top:
            raise ConfigError(f"unknown key (allowed: {sorted(allowed_top)})", path=p, key=key)
    units = data.get("units", {})
    if not isinstance(units, dict):
        raise ConfigError("units must be a table", path=p, key="units")
    lu, au = units.get("length", "mm"), units.get("angle", "deg")
    if lu not in _LENGTH:
        raise ConfigError(f"length unit must be one of {list(_LENGTH)}, got {lu!r}", path=p,
                          key="units.length")
    if au not in _ANGLE:
        raise ConfigError(f"angle unit must be one of {list(_ANGLE)}, got {au!r}", path=p,
                          key="units.angle")
    L, A = _LENGTH[lu], _ANGLE[au]
    repeat = data.get("repeat", 1)
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ConfigError(f"repeat must be an integer >= 1, got {repeat!r}", path=p, key="repeat")
    raw = data.get("keyframe")
    if not isinstance(raw, list) or not raw:
        raise ConfigError("no [[keyframe]] entries", path=p, key="keyframe")
    frames = []
    allowed = {"pose", "joints", "xyz", "rpy", "pitch", "path", "gripper", "wait", "time",
               "speed", "name"}
    for i, kf in enumerate(raw):
        where = f"keyframe[{i}]"
        if not isinstance(kf, dict):
            raise ConfigError("must be a table", path=p, key=where)
        for key in kf:
            if key not in allowed:
                raise ConfigError(f"unknown key (allowed: {sorted(allowed)})", path=p,
                                  key=f"{where}.{key}")
        kinds = [k for k in _KINDS if k in kf]
        if len(kinds) != 1:
            raise ConfigError(f"needs exactly one of {list(_KINDS)}, got {kinds or 'none'}",
                              path=p, key=where)
        kind = kinds[0]
        t = _num(kf["time"], f"{where}.time", p) if "time" in kf else None
        if t is not None and t <= 0:
            raise ConfigError(f"time must be > 0 s, got {t}", path=p, key=f"{where}.time")
        speed = _num(kf["speed"], f"{where}.speed", p) if "speed" in kf else None
        if speed is not None and not 0 < speed <= 1:
            raise ConfigError(f"speed is a fraction in (0, 1], got {speed}", path=p,
                              key=f"{where}.speed")
        motion_kind = kf.get("path", "joint")
        if motion_kind not in ("joint", "line", "spline"):
            raise ConfigError(f"path must be \"joint\", \"line\" or \"spline\", got "
                              f"{motion_kind!r}", path=p, key=f"{where}.path")
        if kind == "pose":
            if not isinstance(kf["pose"], str):
                raise ConfigError("pose must be the name of a pose of the config", path=p,
                                  key=f"{where}.pose")
            frames.append(Keyframe("pose", i, pose=kf["pose"], time=t, speed=speed))
        elif kind == "joints":
            q = _vec(kf["joints"], dof, f"{where}.joints", p)
            types = list(joint_types or ["revolute"] * q.size)
            scale = np.array([L if ty == "prismatic" else A for ty in types])
            frames.append(Keyframe("joints", i, joints=q * scale, time=t, speed=speed))
        elif kind == "xyz":
            xyz = _vec(kf["xyz"], 3, f"{where}.xyz", p) * L
            rpy = _vec(kf["rpy"], 3, f"{where}.rpy", p) * A if "rpy" in kf else None
            pitch = _num(kf["pitch"], f"{where}.pitch", p) * A if "pitch" in kf else None
            if rpy is not None and pitch is not None:
                raise ConfigError("give rpy or pitch, not both", path=p, key=where)
            frames.append(Keyframe("cartesian", i, xyz=xyz, rpy=rpy, pitch=pitch, path=motion_kind,
                                   time=t, speed=speed))
        elif kind == "gripper":
            g = _num(kf["gripper"], f"{where}.gripper", p)
            if not 0.0 <= g <= 1.0:
                raise ConfigError(f"gripper is a fraction open in [0, 1], got {g}", path=p,
                                  key=f"{where}.gripper")
            frames.append(Keyframe("gripper", i, gripper=g, time=t))
        else:
            w = _num(kf["wait"], f"{where}.wait", p)
            if w < 0:
                raise ConfigError(f"wait must be >= 0 s, got {w}", path=p, key=f"{where}.wait")
            frames.append(Keyframe("wait", i, time=w))
    return KeyframeSequence(tuple(frames), repeat, path)


def group_keyframes(seq: KeyframeSequence) -> list[list[Keyframe]]:
    """Split keyframes into runs: consecutive timed joint-space keyframes form one run
    (one spline through them), so do consecutive ``path = "spline"`` tool keyframes (one
    tool spline); every other keyframe is a run of its own."""
    runs: list[list[Keyframe]] = []
    for kf in seq.keyframes:
        prev = runs[-1][-1] if runs else None
        if prev is not None and ((blendable(kf) and blendable(prev))
                                 or (tool_spline(kf) and tool_spline(prev))):
            runs[-1].append(kf)
        else:
            runs.append([kf])
    return runs


def tool_spline(kf: Keyframe) -> bool:
    """Whether a keyframe is a knot of a tool-space spline (``path = "spline"``)."""
    return kf.kind == "cartesian" and kf.path == "spline"


def blendable(kf: Keyframe) -> bool:
    """Whether a keyframe can be one knot of a spline: a timed joint-space target."""
    return kf.time is not None and (
        kf.kind in ("pose", "joints") or (kf.kind == "cartesian" and kf.path == "joint"))
