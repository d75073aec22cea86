"""Serve an arm on Eclipse Zenoh and drive it from anywhere with the Arm's API.

    armctl serve so101 --listen tcp/127.0.0.1:7447        # on the machine with the arm
    arm = armctl.Arm.remote("tcp/127.0.0.1:7447", arm="so101")   # anywhere else

The server (:class:`ArmServer`) owns the arm and runs every motion through the Arm's own
safety pipeline; the client (:class:`RemoteArm`) has the same methods, arguments,
results and errors. Key expressions: :mod:`armctl.remote.keys`. One client drives an arm
at a time; the watchdog (:mod:`armctl.remote.watchdog`) holds it when that client goes
silent. Needs the ``[remote]`` extra (``pip install 'armctl-servos[remote]'``). See
docs/remote.md.
"""

from __future__ import annotations

from armctl.remote.client import RemoteArm, RemoteMoveHandle, ServedState, connect, list_arms
from armctl.remote.errors import LinkLostError, RemoteError
from armctl.remote.link import DEFAULT_ENDPOINT
from armctl.remote.server import ArmServer

__all__ = ["DEFAULT_ENDPOINT", "ArmServer", "LinkLostError", "RemoteArm", "RemoteError",
           "RemoteMoveHandle", "ServedState", "connect", "list_arms"]
