"""The key expressions of a served arm: every name on the wire is spelled here, once.

Under ``armctl/<name>/``:

* ``state``        published by the server at the arm's loop rate (see :mod:`.codec`)
* ``info``         queryable: what the arm is (config text, joint names, rate, watchdog)
* ``cmd/<method>`` queryables: one per Arm method (``move_joints``, ``stop``, ...), each
  answering one reply (a value or an error)
* ``target``       streaming targets (jog, follow, dora): the latest one wins
* ``alive``        heartbeats of the clients (the watchdog listens to them)
"""

from __future__ import annotations

import re

from armctl.errors import ArgumentError

ROOT = "armctl"
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")


def check_name(name: str) -> str:
    """An arm name usable in a key expression (letters, digits, ``_ . -``), or ConfigError."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ArgumentError(f"arm name {name!r}: use 1-64 letters, digits, '_', '.' or '-' "
                            "(it becomes part of the Zenoh key expression armctl/<name>/...)",
                            key="name")
    return name


def state(name: str) -> str:
    return f"{ROOT}/{name}/state"


def info(name: str) -> str:
    return f"{ROOT}/{name}/info"


def command(name: str, method: str) -> str:
    return f"{ROOT}/{name}/cmd/{method}"


def commands(name: str) -> str:
    return f"{ROOT}/{name}/cmd/*"


def target(name: str) -> str:
    return f"{ROOT}/{name}/target"


def alive(name: str) -> str:
    return f"{ROOT}/{name}/alive"


ALL_INFO = f"{ROOT}/*/info"


def method_of(key_expr: str) -> str:
    """The method name at the end of a ``cmd/<method>`` key."""
    return str(key_expr).rsplit("/", 1)[-1]
