"""What crosses the wire, as JSON: values, errors, the published state.

Values: numpy arrays travel as ``{"__nd__": [...]}`` and come back as float arrays;
armctl's result dataclasses (MotionStats and its PlanChange, ArmState, TickResult, Clamp,
IKResult and its Diagnosis) as
``{"__dc__": name, ...fields}`` and come back as the same class. Errors travel with their
type, message and structured fields (``joint``, ``servo_id``, ``result`` ...) and are
raised again on the client as the same armctl type (:func:`raise_error`).
"""

from __future__ import annotations

import dataclasses
import importlib
import json
from collections.abc import Mapping
from typing import TypeAlias

import numpy as np

from armctl import errors as arm_errors
from armctl.remote import errors as link_errors
from armctl.remote.errors import RemoteError

# A JSON value, as :func:`dumps` writes one (what ``_to_wire`` makes of a value).
JSON: TypeAlias = "bool | int | float | str | list[JSON] | dict[str, JSON] | None"
# A value read back (:func:`loads`, :func:`from_wire`): JSON with its arrays and armctl
# dataclasses rebuilt, of no one shape: ``object``, which its reader narrows (remote/door.py
# for what a server reads, remote/replies.py for what a client reads).

# dataclass name -> module: the only classes a reply may rebuild
_DATACLASSES = {
    "MotionStats": "armctl.motion.executor",
    "TickResult": "armctl.motion.executor",
    "ArmState": "armctl.arm",
    "Clamp": "armctl.motion.safety",
    "IKResult": "armctl.kinematics.ik.solve",
    "Diagnosis": "armctl.kinematics.ik.diagnose",
    "FollowStatus": "armctl.motion.teach_ops",
    "PlanChange": "armctl.motion.plan",
}
# builtin errors an Arm method may raise for a wrong call
_BUILTIN_ERRORS = {e.__name__: e for e in (ValueError, TypeError, TimeoutError, KeyError)}


def _to_wire(obj: object) -> JSON:
    if isinstance(obj, np.ndarray):
        return {"__nd__": obj.tolist()}
    if isinstance(obj, np.generic):
        return _to_wire(obj.item())  # numpy's scalar as Python's (numpy types it Any)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        name = type(obj).__name__
        if name not in _DATACLASSES:
            raise TypeError(f"cannot send a {name} over the link")
        out: dict[str, JSON] = {"__dc__": name}
        out.update({f.name: _to_wire(getattr(obj, f.name)) for f in dataclasses.fields(obj)})
        return out
    if isinstance(obj, dict):
        return {str(k): _to_wire(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_wire(v) for v in obj]
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    raise TypeError(f"cannot send a {type(obj).__name__} over the link")


def from_wire(obj: object) -> object:
    """Inverse of the tagging in :func:`dumps` on a decoded JSON value."""
    if isinstance(obj, list):
        return [from_wire(v) for v in obj]
    if not isinstance(obj, dict):
        return obj
    if "__nd__" in obj:
        return np.asarray(obj["__nd__"], dtype=float)
    if "__dc__" in obj:
        name = obj["__dc__"]
        module = _DATACLASSES.get(name) if isinstance(name, str) else None
        if module is None:
            raise RemoteError(f"the server sent an unknown type {name!r}: are client and "
                              "server the same armctl version?")
        cls = getattr(importlib.import_module(module), name)
        names = {f.name for f in dataclasses.fields(cls)}
        kwargs = {k: from_wire(v) for k, v in obj.items() if k in names}
        if name == "MotionStats" and "changes" in kwargs:
            kwargs["changes"] = _tuple(kwargs["changes"])
        if name == "IKResult" and "solutions" in kwargs:
            kwargs["solutions"] = _tuple(kwargs["solutions"])
        if name == "Diagnosis":  # JSON lists back to the tuples it holds
            kwargs["pitches"] = tuple(_tuple(r) for r in _tuple(kwargs.get("pitches") or ()))
            if kwargs.get("joint_limits") is not None:
                kwargs["joint_limits"] = _tuple(kwargs["joint_limits"])
        # a field of the wrong type is the class's TypeError (the readers count it dropped)
        built: object = cls(**kwargs)
        return built
    return {k: from_wire(v) for k, v in obj.items()}


def _tuple(value: object) -> tuple[object, ...]:
    """A JSON list (or tuple) as a tuple, else a TypeError saying what came instead."""
    if not isinstance(value, (list, tuple)):
        raise TypeError(f"expected a list, got a {type(value).__name__}")
    return tuple(value)


def dumps(obj: object) -> bytes:
    """``obj`` as UTF-8 JSON bytes (arrays and armctl dataclasses tagged)."""
    return json.dumps(_to_wire(obj), separators=(",", ":"), allow_nan=True).encode()


def loads(data: bytes | bytearray | memoryview | None) -> object:
    """Inverse of :func:`dumps` (empty payload -> ``{}``)."""
    if not data:
        return {}
    try:
        return from_wire(json.loads(bytes(data)))
    except ValueError as exc:
        raise RemoteError(f"unreadable message on the link: {exc}") from None


# --------------------------------------------------------------------------- errors
def error_to_wire(exc: BaseException) -> dict[str, JSON]:
    """Type name, message and every field of ``exc`` that can travel."""
    fields: dict[str, JSON] = {}
    for key, value in vars(exc).items():
        try:
            fields[key] = _to_wire(value)
        except TypeError:
            continue  # a field that cannot travel stays on the server (it is in the message)
    return {"type": type(exc).__name__, "message": str(exc), "fields": fields}


def _error_class(name: str) -> type[BaseException] | None:
    for module in (arm_errors, link_errors):
        cls = getattr(module, name, None)
        if isinstance(cls, type) and issubclass(cls, arm_errors.ArmctlError):
            return cls
    return _BUILTIN_ERRORS.get(name)


def error_from_wire(data: Mapping[str, object]) -> BaseException:
    """The exception described by :func:`error_to_wire`, as its own armctl type (a
    :class:`RemoteError` naming the type when it is not one of armctl's)."""
    name = str(data.get("type", "Exception"))
    message = str(data.get("message", ""))
    cls = _error_class(name)
    if cls is None:
        return RemoteError(f"{name} on the server: {message}", remote_type=name)
    exc = cls.__new__(cls)
    Exception.__init__(exc, message)  # the message as the server wrote it, prefixes included
    fields = data.get("fields")
    for key, value in (fields.items() if isinstance(fields, dict) else ()):
        setattr(exc, str(key), from_wire(value))
    return exc


def reply_ok(value: object) -> bytes:
    return dumps({"ok": value})


def reply_error(exc: BaseException) -> bytes:
    return json.dumps({"error": error_to_wire(exc)}, separators=(",", ":")).encode()


def unwrap(reply: Mapping[str, object]) -> object:
    """The value of a reply, or raise the error it carries."""
    error = reply.get("error")
    if isinstance(error, dict):
        raise error_from_wire(error)
    if "error" in reply:
        raise RemoteError(f"the server's reply has an error that is no object: "
                          f"{str(error)[:80]!r}")
    if "ok" not in reply:
        raise RemoteError("the server's reply has neither a value nor an error")
    return reply["ok"]
