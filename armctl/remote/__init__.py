"""Serve an arm on Eclipse Zenoh and drive it from anywhere with the Arm's API.

    armctl serve so101 --listen tcp/127.0.0.1:7447        # on the machine with the arm
    arm = armctl.Arm.remote("tcp/127.0.0.1:7447", arm="so101")   # anywhere else

The server (:class:`ArmServer`) owns the arm and runs every motion through the Arm's own
safety pipeline; the client (:class:`RemoteArm`) has the same methods, arguments,
results and errors. Key expressions: :mod:`armctl.remote.keys`. One client drives an arm
at a time; the watchdog (:mod:`armctl.remote.watchdog`) holds it when that client goes
silent. Needs the ``[remote]`` extra (``pip install 'armctl-servos[remote]'``). See
docs/remote.md.

The names are imported lazily: a command that only needs :mod:`armctl.remote.link` or
:mod:`armctl.remote.keys` (every CLI start registers ``serve``) does not import the client
and the server.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # what the lazy table gives, for the type checker (one name, one module)
    # (each "as" itself: a re-export, though the lazy table serves it)
    from armctl.remote.client import RemoteArm as RemoteArm
    from armctl.remote.client import RemoteMoveHandle as RemoteMoveHandle
    from armctl.remote.client import ServedState as ServedState
    from armctl.remote.client import connect as connect
    from armctl.remote.client import list_arms as list_arms
    from armctl.remote.errors import LinkLostError as LinkLostError
    from armctl.remote.errors import RemoteError as RemoteError
    from armctl.remote.link import DEFAULT_ENDPOINT as DEFAULT_ENDPOINT
    from armctl.remote.server import ArmServer as ArmServer

# public name -> module that defines it
_LAZY = {
    "RemoteArm": "armctl.remote.client",
    "RemoteMoveHandle": "armctl.remote.client",
    "ServedState": "armctl.remote.client",
    "connect": "armctl.remote.client",
    "list_arms": "armctl.remote.client",
    "LinkLostError": "armctl.remote.errors",
    "RemoteError": "armctl.remote.errors",
    "DEFAULT_ENDPOINT": "armctl.remote.link",
    "ArmServer": "armctl.remote.server",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'armctl.remote' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_LAZY))
