"""The file's schema version and shape (the pydantic schema of :mod:`armctl.config_schema`),
each failure told in config-file words: the key path and the rule."""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence, Sized
from typing import TYPE_CHECKING

from pydantic import ValidationError

from armctl import config_schema as S
from armctl.config.reader import Keys

if TYPE_CHECKING:  # pragma: no cover
    from pydantic_core import ErrorDetails

SCHEMA_VERSION = 1

_EXPECTED = {
    "float_type": "a number", "int_type": "an integer", "string_type": "a string",
    "bool_type": "true or false", "list_type": "an array", "dict_type": "a table",
    "model_type": "a table", "int_from_float": "an integer",
}


def validated(keys: Keys, data: Mapping[str, object]) -> S.ConfigRaw:
    """The parsed TOML ``data`` as the raw schema (file units), or the first problem."""
    version = data.get("schema_version")
    if version is None:
        raise keys.fail("schema_version", f"missing required key (this armctl reads "
                        f"schema_version = {SCHEMA_VERSION})")
    if version != SCHEMA_VERSION or isinstance(version, bool):
        raise keys.fail("schema_version", f"unsupported version {version!r} (this armctl "
                        f"reads schema_version = {SCHEMA_VERSION})")
    try:
        return S.ConfigRaw.model_validate(data)
    except ValidationError as exc:
        # an unknown key first: a typo also shows up as the "missing" key it was meant to be
        errors = sorted(exc.errors(), key=lambda e: e.get("type") != "extra_forbidden")
        key, rule = _pydantic_message(errors[0])
        more = f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""
        raise keys.fail(key, rule + more) from None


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
