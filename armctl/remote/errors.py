"""Errors of the link itself (the arm's own errors cross the wire as they are)."""

from __future__ import annotations

from armctl.errors import ArmctlError


class RemoteError(ArmctlError):
    """An error on the server that is not one of armctl's own types (``remote_type`` names
    it), or a protocol mismatch between client and server."""

    def __init__(self, message: str, *, remote_type: str | None = None):
        self.remote_type = remote_type
        super().__init__(message)


class LinkLostError(RemoteError):
    """The served arm did not answer within the client's timeout: the server stopped, the
    network is down, or the credentials are wrong. The client never waits longer."""

    exit_code = 4
