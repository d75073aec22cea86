"""The door of the link: every message is checked here before it touches any state.

Checks run cheapest first: the size (before a byte is parsed), then JSON, then the shape
(an object with the fields of its kind), then types and finite values. A message that fails
raises :class:`DroppedMessage` (a ConfigError saying what is wrong); the server counts it,
answers it with that error when it is a query, and changes nothing. The client builds what
it sends through the same checks (:func:`target`), so a bad streaming target is refused
where it is made, and reads the server's state through :func:`state`.

Client tokens: the ``lease`` field (or, the old form, ``client``) is a client's secret
(see :mod:`armctl.remote.watchdog`): 1-64 printable ASCII characters.
"""

from __future__ import annotations

import functools
import json
import math
import re
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypedDict, TypeVar, cast

import numpy as np

from armctl.errors import ConfigError, DroppedMessage, RemoteError
from armctl.motion.core import finite_number
from armctl.remote import codec

if TYPE_CHECKING:  # zenoh (an optional extra) ships its types
    from zenoh import ZBytes

    from armctl.kinematics.ik.tasks import IKTargetLike

MAX_MESSAGE = 64 * 1024  # bytes: the largest message a served arm reads (a command is < 1 KB)
MAX_UPLOAD = 1024 * 1024  # bytes: a command that sends a file's text (a 2-minute recording)
MAX_REPLY = 4 * 1024 * 1024  # bytes: the largest reply or state a client reads (config text)
MAX_TOKEN = 64  # characters of a client token
MAX_TEXT = 300  # characters of a refusal kept in the state or a log line
_TOKEN = re.compile(rf"^[\x21-\x7e]{{1,{MAX_TOKEN}}}$")  # printable ASCII, no space
_POSE_TOL = 1e-6  # how far a pose's rotation may be from orthonormal, its last row from 0 0 0 1


_Msg = TypeVar("_Msg", bound=Mapping[str, object])  # a checker hands back what it was given


def short(text: str, limit: int = MAX_TEXT) -> str:
    """``text`` cut to ``limit`` characters (a refusal in the state or a log stays small)."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


# A message, decoded: a JSON object with its tagged arrays rebuilt (codec). Its values are
# ``object``: the readers below check each field they take before anyone uses it.
def read(payload: ZBytes | bytes | bytearray | memoryview | None, *, limit: int = MAX_MESSAGE
         ) -> dict[str, object]:
    """The JSON object in ``payload`` (Zenoh bytes, bytes or None; empty: ``{}``), tagged
    arrays decoded, or DroppedMessage. The size is checked before anything is read."""
    size = 0 if payload is None else len(payload)
    if size > limit:
        raise DroppedMessage(f"a message of {size} bytes: the limit is {limit} bytes")
    if payload is None or size == 0:
        return {}
    data = payload.to_bytes() if hasattr(payload, "to_bytes") else bytes(payload)
    try:
        raw = json.loads(data)
    except (ValueError, RecursionError) as exc:  # not UTF-8, not JSON, nested too deep
        raise DroppedMessage(short(f"not a JSON message: {exc}")) from None
    if not isinstance(raw, dict):
        raise DroppedMessage(f"a message is a JSON object, got a {type(raw).__name__}")
    if b'"__' not in data:  # no tagged value anywhere: nothing to decode
        return raw
    try:
        decoded = codec.from_wire(raw)
    except (TypeError, ValueError, RecursionError, RemoteError) as exc:
        raise DroppedMessage(short(f"unreadable values in the message: {exc}")) from None
    if not isinstance(decoded, dict):  # a tagged value where the object should be
        raise DroppedMessage(f"a message is a JSON object, got a {type(decoded).__name__}")
    return decoded


SIGNED = ("client", "lease")  # who sends: every message may carry them
QUERY_FIELDS = (*SIGNED, "args", "kwargs")
TARGET_FIELDS = (*SIGNED, "seq", "speed", "joints", "position", "pitch", "pose", "gripper")


def fields(msg: _Msg, allowed: tuple[str, ...], what: str) -> _Msg:
    """``msg`` if it has no field but ``allowed`` (a message of another kind, sent to the
    wrong key, is refused rather than half read), else DroppedMessage."""
    extra = [k for k in msg if k not in allowed]
    if extra:
        raise DroppedMessage(short(f"{what} has only the fields {', '.join(allowed)}; got "
                                   f"{', '.join(map(repr, extra[:5]))}"))
    return msg


def token(msg: Mapping[str, object], *, required: bool = False) -> str:
    """The client's token: ``lease``, else (the old form) ``client``; "" when neither (a
    reading client need not give one). DroppedMessage when it is not 1-64 printable
    ASCII characters, or missing where ``required``."""
    value = msg.get("lease", msg.get("client"))
    if value is None or value == "":
        if required:
            raise DroppedMessage("this message needs the client's token (use Arm.remote)")
        return ""
    if not isinstance(value, str) or not _TOKEN.match(value):
        raise DroppedMessage(f"a client token is 1-{MAX_TOKEN} printable ASCII characters "
                             "without spaces")
    return value


def call(msg: Mapping[str, object]) -> tuple[str, list[object], dict[str, object]]:
    """A query's ``(token, args, kwargs)``: ``args`` a list, ``kwargs`` an object (their
    values stay unchecked here: they go to an Arm method, which checks its own arguments)."""
    fields(msg, QUERY_FIELDS, "a command")
    args = msg.get("args") if msg.get("args") is not None else []
    kwargs = msg.get("kwargs") if msg.get("kwargs") is not None else {}
    if not isinstance(args, list):
        raise DroppedMessage(f"args is a list, got a {type(args).__name__}")
    if not isinstance(kwargs, dict):
        raise DroppedMessage(f"kwargs is an object, got a {type(kwargs).__name__}")
    return token(msg), args, kwargs


def integer(kwargs: Mapping[str, object], key: str) -> int:
    """``kwargs[key]`` as an int (a JSON integer, not a bool), or DroppedMessage."""
    value = kwargs.get(key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise DroppedMessage(f"{key} must be an integer, got {short(repr(value), 60)}")
    return value


def number(kwargs: Mapping[str, object], key: str, default: float) -> float:
    """``kwargs[key]`` (default ``default``) as a finite float, or DroppedMessage."""
    value = kwargs.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value):
        raise DroppedMessage(f"{key} must be a finite number, got {short(repr(value), 60)}")
    return float(value)


def text(kwargs: Mapping[str, object], key: str) -> str:
    """``kwargs[key]`` as the text of a file the client sent (a string), or DroppedMessage."""
    value = kwargs.get(key)
    if not isinstance(value, str) or not value.strip():
        raise DroppedMessage(f"{key} is the text of a file (a string), got "
                             f"{short(repr(value), 60)}")
    return value


# --------------------------------------------------------------------------- streaming targets
@dataclass(frozen=True)
class Target:
    """A checked streaming target: ``kind`` "joints" (``value``: one per joint, rad / m),
    "position" (``value``: x y z, m, world; optional approach ``pitch``, rad) or "pose"
    (``value``: a 4x4 world pose); ``speed`` a fraction of the limits in [0.001, 1];
    ``gripper`` where the gripper heads in the same cycles (its joint unit, rad or m), if
    given."""

    kind: str
    value: np.ndarray
    pitch: float | None = None
    speed: float = 1.0
    gripper: float | None = None

    def ik_target(self) -> IKTargetLike:
        """What :meth:`armctl.arm.Arm.solve` takes for a Cartesian target."""
        from armctl.kinematics.ik import IKTarget

        if self.kind == "pose" or self.pitch is None:
            return self.value
        return IKTarget(position=self.value, pitch=self.pitch)

    def same_as(self, other: Target | None) -> bool:
        """Whether ``other`` asks for the same goal (a repeated target is not solved twice)."""
        return (other is not None and other.kind == self.kind and other.pitch == self.pitch
                and np.array_equal(other.value, self.value))

    def wire(self) -> dict[str, object]:
        """The target as the client sends it."""
        body: dict[str, object] = {self.kind: self.value, "speed": self.speed}
        if self.kind == "position":
            body["pitch"] = self.pitch
        if self.gripper is not None:
            body["gripper"] = self.gripper
        return body


def _numbers(value: object, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``value`` as finite floats of ``shape``, or DroppedMessage saying what is wrong."""
    if isinstance(value, str) or value is None:
        raise DroppedMessage(f"{what}: expected {math.prod(shape)} numbers, got "
                             f"{short(repr(value), 60)}")
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DroppedMessage(f"{what}: expected {math.prod(shape)} numbers") from None
    if v.shape != shape:
        raise DroppedMessage(f"{what}: expected {math.prod(shape)} numbers "
                             f"({' x '.join(map(str, shape))}), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise DroppedMessage(f"{what}: every value must be a finite number")
    return v


def target(msg: Mapping[str, object], names: tuple[str, ...] | list[str]) -> Target:
    """The streaming target in ``msg`` for an arm with joints ``names``: exactly one of
    ``joints``, ``position`` (with an optional ``pitch``) or ``pose``; a finite ``speed``
    (default 1, kept within [0.001, 1]). DroppedMessage when anything is off."""
    fields(msg, TARGET_FIELDS, "a streaming target")
    kinds = [k for k in ("joints", "position", "pose") if k in msg]
    if len(kinds) != 1:
        raise DroppedMessage("a streaming target has one of joints, position or pose")
    kind = kinds[0]
    try:
        speed = finite_number(msg.get("speed", 1.0), "speed (a fraction of the limits)")
    except ConfigError as exc:
        raise DroppedMessage(short(str(exc))) from None
    speed = min(max(speed, 1e-3), 1.0)
    gripper = msg.get("gripper")
    if gripper is not None:
        try:  # the gripper's own limits apply on the server, as to a local stream_goal
            gripper = finite_number(gripper, "gripper (its joint unit, rad or m)")
        except ConfigError as exc:
            raise DroppedMessage(short(str(exc))) from None
    if kind == "joints":
        n = len(names)
        value = _numbers(msg["joints"], (n,), f"a joint target ({n} values: "
                         f"{', '.join(names)})")
        return Target("joints", value, speed=speed, gripper=gripper)
    if kind == "position":
        value = _numbers(msg["position"], (3,), "a position target (x y z, m)")
        pitch = msg.get("pitch")
        if pitch is not None:
            try:  # the rule move_to applies to its pitch
                pitch = finite_number(pitch, "pitch (rad)")
            except ConfigError as exc:
                raise DroppedMessage(short(str(exc))) from None
        return Target("position", value, pitch=pitch, speed=speed, gripper=gripper)
    value = _numbers(msg["pose"], (4, 4), "a pose target (4x4, world)")
    R = value[:3, :3]
    if not np.allclose(value[3], [0.0, 0.0, 0.0, 1.0], atol=_POSE_TOL) or \
            not np.allclose(R.T @ R, np.eye(3), atol=_POSE_TOL) or np.linalg.det(R) < 0:
        raise DroppedMessage("a pose target is a rigid transform: an orthonormal rotation "
                             "(determinant +1) and a last row of 0 0 0 1")
    return Target("pose", value, speed=speed, gripper=gripper)


# --------------------------------------------------------------------------- the state
class _StateRequired(TypedDict):
    name: str
    seq: int
    time: float
    stamp: float
    joints: object  # n finite numbers (a list, or an array when tagged): checked by state()
    pose: object  # 4x4 finite numbers
    torque: bool
    moving: bool
    streaming: bool
    driver: str | None
    watchdog_s: float
    held: str | None
    rate_hz: float


class StateMessage(_StateRequired, total=False):
    """A server's state as :func:`state` passed it (see :class:`armctl.remote.client.ServedState`
    for what each field means)."""

    goal: object  # None, or n finite numbers
    gripper: float | None
    tick: int
    notes: dict[str, str]
    stream_errors: dict[str, dict[str, object]]  # an error as codec.error_to_wire writes it
    temperatures: dict[str, float]
    loads: dict[str, float]
    voltages: dict[str, float]
    errors: dict[str, str]
    dropped: dict[str, int]
    stale: int


def _kinds(hint: object) -> tuple[type, ...] | None:
    """The JSON types a value typed ``hint`` may be (None: any, its reader checks it)."""
    if hint is object:
        return None
    if hint is float:
        return (int, float)  # JSON writes 1.0 as 1
    origin = typing.get_origin(hint)
    if origin is None and isinstance(hint, type):  # 3.10 calls dict[str, X] a type too
        return (hint,)
    if origin in (typing.Union, types.UnionType):
        kinds: tuple[type, ...] = ()
        for arg in typing.get_args(hint):
            more = _kinds(arg)
            if more is None:
                return None
            kinds += more
        return kinds
    if isinstance(origin, type):  # dict[str, X], list[X]
        return (origin,)
    raise TypeError(f"no JSON check for {hint!r}")


@dataclass(frozen=True)
class _Rule:
    """What one value is checked for: its JSON ``kinds`` (None: any, its reader checks it)
    and the rule of its ``entries`` (an object's values, a list's items; None: unchecked)."""

    kinds: tuple[type, ...] | None
    entries: _Rule | None

    @classmethod
    def of(cls, hint: object) -> _Rule:
        args = typing.get_args(hint)
        origin = typing.get_origin(hint)
        entries = args[1] if origin is dict else args[0] if origin is list else None
        inner = None if entries is None or entries is object else cls.of(entries)
        return cls(_kinds(hint), inner)

    def fits(self, value: object) -> bool:
        kinds = self.kinds
        return kinds is None or (isinstance(value, kinds)
                                 and not (isinstance(value, bool) and bool not in kinds))

    def check(self, value: object, where: str, key: str) -> None:
        """DroppedMessage naming ``where``'s ``key`` unless ``value`` fits (its text is
        made only then: a state is checked at the loop rate)."""
        if not self.fits(value):
            raise DroppedMessage(f"{where}'s {key} is a {self.told()}")
        inner = self.entries
        if inner is None:
            return
        entries = value.items() if isinstance(value, dict) else \
            enumerate(value) if isinstance(value, list) else ()
        for k, entry in entries:
            if not inner.fits(entry) or inner.entries is not None:
                inner.check(entry, f"{where}'s {key}", short(repr(k), 40))

    def told(self) -> str:
        return " or ".join(t.__name__ for t in self.kinds or (object,))


@functools.cache
def _rules(shape: type) -> tuple[tuple[str, _Rule, bool], ...]:
    """A TypedDict's fields: (name, rule, required)."""
    required: frozenset[str] = getattr(shape, "__required_keys__", frozenset())
    return tuple((k, _Rule.of(hint), k in required)
                 for k, hint in typing.get_type_hints(shape).items())


def check_typed(msg: Mapping[str, object], shape: type, what: str) -> None:
    """``msg`` has every required field of the TypedDict ``shape``, and each of its fields
    there the JSON types ``shape`` gives it (a bool is no number; an object's values and a
    list's items too); else DroppedMessage naming ``what`` and the field."""
    for key, rule, required in _rules(shape):
        if key not in msg:
            if required:
                raise DroppedMessage(f"{what} has a {key}")
            continue
        rule.check(msg[key], what, key)


def state(msg: Mapping[str, object], n: int) -> StateMessage:
    """A state message from a server, checked enough that reading it cannot fail: every
    field of its type (``seq`` an integer, flags booleans, the values of its objects of
    theirs, ...), ``joints`` (and ``goal`` unless null) ``n`` finite numbers, ``pose`` 4x4."""
    check_typed(msg, StateMessage, "a state")
    _numbers(msg.get("joints"), (n,), "a state's joints")
    if msg.get("goal") is not None:
        _numbers(msg["goal"], (n,), "a state's goal")
    _numbers(msg.get("pose"), (4, 4), "a state's pose")
    return cast("StateMessage", msg)  # narrowed: every field was checked above
