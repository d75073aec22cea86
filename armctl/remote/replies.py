"""What a client reads in a server's replies, narrowed from ``object`` to what it uses.

A reply is untrusted JSON (a server of another armctl version, anyone on the network): the
codec rebuilds its arrays and armctl dataclasses, and every reader here checks the shape and
the type of each field it hands on, or raises :class:`~armctl.remote.errors.RemoteError`
saying what the server sent instead. No reply's value reaches the client's callers unchecked.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, TypedDict, TypeVar, cast

import numpy as np

from armctl.errors import DroppedMessage
from armctl.remote import door
from armctl.remote.errors import RemoteError

if TYPE_CHECKING:  # pragma: no cover
    from armctl.config_types import Obstacle
    from armctl.kinematics.geometry import Shape
    from armctl.motion.executor import MotionStats
    from armctl.motion.plan import PlanChange

T = TypeVar("T")


class ServedInfo(TypedDict, total=False):
    """What a served arm says of itself (``info``; :func:`armctl.remote.list_arms`): the
    remote ``protocol`` version, its served ``name``, its ``config`` (name, text and path),
    joint ``names``, loop ``rate_hz`` (Hz), ``watchdog_s`` (s), whether it is ``simulated``,
    its ``port`` and ``endpoint``, ``torque``, its ``driver`` (a client's public label or
    None) and the largest message it reads (``max_message``, bytes). A field a server leaves
    out is absent (an older or newer server)."""

    protocol: int
    name: str
    config: str
    config_text: str | None
    config_path: str | None
    names: list[str]
    rate_hz: float
    watchdog_s: float
    simulated: bool
    port: str
    endpoint: str
    torque: bool
    driver: str | None
    max_message: int


def _object(value: object, what: str) -> dict[str, object]:
    if not isinstance(value, dict):
        raise RemoteError(f"the server's reply to {what} is a {type(value).__name__}, not an "
                          "object: are client and server the same armctl version?")
    return value


def _refused(what: str, exc: DroppedMessage) -> RemoteError:
    return RemoteError(f"the server's reply to {what}: {exc} (are client and server the same "
                       "armctl version?)")


def info(value: object) -> ServedInfo:
    """A served arm's ``info`` reply: each field it has of its type."""
    msg = _object(value, "info")
    try:
        door.check_typed(msg, ServedInfo, "its info")
    except DroppedMessage as exc:
        raise _refused("info", exc) from None
    return cast("ServedInfo", msg)  # narrowed: every field it has was checked above


def require(info: ServedInfo, *keys: str) -> None:
    """A RemoteError naming the first of ``keys`` the served arm's info left out."""
    for key in keys:
        if key not in info:
            raise RemoteError(f"the served arm's info has no {key}: are client and server "
                              "the same armctl version?")


def instance(value: object, cls: type[T], what: str) -> T:
    """``value`` when it is a ``cls`` (the codec rebuilt it), else a RemoteError."""
    if not isinstance(value, cls):
        raise RemoteError(f"the server answered {what} with a {type(value).__name__}, not a "
                          f"{cls.__name__}: are client and server the same armctl version?")
    return value


def number(value: object, what: str) -> float:
    """A JSON number (not a bool) as a float, else a RemoteError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RemoteError(f"the server answered {what} with {str(value)[:60]!r}, not a number")
    return float(value)


def integer(value: object, what: str) -> int:
    """A JSON integer (not a bool), else a RemoteError."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise RemoteError(f"the server answered {what} with {str(value)[:60]!r}, not an "
                          "integer")
    return value


def text(value: object, what: str) -> str:
    if not isinstance(value, str):
        raise RemoteError(f"the server answered {what} with a {type(value).__name__}, not text")
    return value


def items(value: object, what: str) -> list[object]:
    """A JSON list (None: empty), else a RemoteError."""
    if value is None:
        return []
    if not isinstance(value, (list, tuple)):
        raise RemoteError(f"the server answered {what} with a {type(value).__name__}, not a "
                          "list")
    return list(value)


def array(value: object, what: str) -> np.ndarray:
    """Numbers (a list, or an array the codec rebuilt) as a float array, else a RemoteError."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise RemoteError(f"the server answered {what} with {str(value)[:60]!r}, not "
                          "numbers") from None


class PlanReply(TypedDict):
    """A plan made and kept on the server (``plan_*``): its id, ``end`` (rad/m),
    ``duration`` (s), the planner's ``changes``, ``warnings`` and ``steps`` (kind, note)."""

    plan: int
    end: np.ndarray
    duration: float
    changes: tuple[PlanChange, ...]
    warnings: list[str]
    steps: list[tuple[str, str]]


def plan(value: object, what: str) -> PlanReply:
    from armctl.motion.plan import PlanChange

    msg = _object(value, what)
    steps = []
    for step in items(msg.get("steps"), f"{what} (its steps)"):
        pair = items(step, f"{what} (a step)")
        if len(pair) != 2:
            raise RemoteError(f"the server answered {what} with a step that is no (kind, note)")
        steps.append((str(pair[0]), str(pair[1])))
    return PlanReply(
        plan=integer(msg.get("plan"), f"{what} (the plan's id)"),
        end=array(msg.get("end"), f"{what} (where it ends)"),
        duration=number(msg.get("duration"), f"{what} (its duration)"),
        changes=tuple(instance(c, PlanChange, f"{what} (a change)")
                      for c in items(msg.get("changes"), f"{what} (its changes)")),
        warnings=[str(w) for w in items(msg.get("warnings"), f"{what} (its warnings)")],
        steps=steps)


def started(value: object, what: str) -> int:
    """The id of the move a server started (``{"move": id}``)."""
    return integer(_object(value, what).get("move"), f"{what} (the move's id)")


class WaitReply(TypedDict, total=False):
    """A ``wait`` on a running move: its new ``notes`` (steps run, samples recorded); once
    it ended, ``done`` (its result, read by the move's own reader) and the state number
    ``seq`` then (None: a server that does not say)."""

    running: bool
    notes: list[object]
    done: object
    seq: int | None


def waited(value: object) -> WaitReply:
    msg = _object(value, "wait")
    out = WaitReply(notes=items(msg.get("notes"), "wait (its notes)"))
    if "done" in msg:
        seq = msg.get("seq")
        out["done"] = msg["done"]
        out["seq"] = seq if isinstance(seq, int) and not isinstance(seq, bool) else None
    return out


def motion_stats(value: object) -> MotionStats:
    """A finished move's result: the server's MotionStats."""
    from armctl.motion.executor import MotionStats

    return instance(value, MotionStats, "a move")


def goal(value: object) -> float | None:
    """A gripper move's result: the goal it ended at (SI), None when it has none."""
    return None if value is None else number(value, "a gripper move")


def recovered(value: object) -> dict[int, str]:
    """``recover``'s reply: what was done, by servo id (JSON keys are text)."""
    out = {}
    for key, done in _object(value, "recover").items():
        try:
            out[int(key)] = text(done, "recover")
        except ValueError:
            raise RemoteError(f"the server answered recover for a servo {key!r}, not an "
                              "id") from None
    return out


def recording(value: object) -> str:
    """A finished ``record``: the recording's text (JSON lines)."""
    return text(_object(value, "record").get("text"), "record (the recording)")


def sample(note: object) -> tuple[int, float, np.ndarray]:
    """One recorded sample a ``record`` told (``[k, t, q]``: index, s, joints rad/m)."""
    k, t, q = (items(note, "record (a sample)") + [None] * 3)[:3]
    return integer(k, "record (a sample's index)"), number(t, "record (a sample's time)"), \
        array(q, "record (a sample's joints)")


class SceneReply(TypedDict):
    """The served scene: its ``obstacles`` (name, shape kind and fields, m, base frame) and
    whether it is ``active``."""

    obstacles: list[dict[str, object]]
    active: bool


def scene(value: object) -> SceneReply:
    msg = _object(value, "scene")
    return SceneReply(obstacles=[_object(o, "scene (an obstacle)")
                                 for o in items(msg.get("obstacles"), "scene (its obstacles)")],
                      active=bool(msg.get("active")))


def _tuples(value: object) -> object:
    """JSON lists as (nested) tuples, as the shapes hold their vectors."""
    return tuple(_tuples(x) for x in value) if isinstance(value, list) else value


def obstacle(entry: Mapping[str, object]) -> Obstacle:
    """One obstacle of ``scene``'s reply (name, shape kind and its fields, m, base frame)."""
    from armctl.config_types import Obstacle
    from armctl.kinematics import geometry

    # each kind's class, called with the fields the server sent (checked by the class)
    shapes: dict[str, Callable[..., Shape]] = {
        "box": geometry.Box, "cylinder": geometry.Cylinder, "sphere": geometry.Sphere,
        "capsule": geometry.Capsule}
    fields = dict(entry)
    name = text(fields.pop("name", None), "scene (an obstacle's name)")
    kind = fields.pop("kind", None)
    make = shapes.get(kind) if isinstance(kind, str) else None
    if make is None:
        raise RemoteError(f"the server's scene has an obstacle of kind {str(kind)[:40]!r}: "
                          f"this client knows {', '.join(shapes)}")
    try:
        shape = make(**{k: _tuples(v) for k, v in fields.items()})
    except TypeError as exc:
        raise RemoteError(f"the server's scene has an obstacle {name!r} this client cannot "
                          f"read ({exc})") from None
    return Obstacle(name, shape)
