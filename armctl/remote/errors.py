"""Errors of the link itself (the arm's own errors cross the wire as they are).

Defined with every other armctl error in :mod:`armctl.errors`; named here too."""

from __future__ import annotations

from armctl.errors import LinkLostError, RemoteError

__all__ = ["LinkLostError", "RemoteError"]
