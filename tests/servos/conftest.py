"""Fixtures for servo-layer tests: golden packet cases, scripted ports (simulated buses:
``sim`` in tests/conftest.py)."""

from __future__ import annotations

import pytest
from servo_helpers import ScriptedPort

from armctl.servos import open_bus


@pytest.fixture
def scripted():
    """``scripted(protocol, exchanges, servos, **kw) -> (bus, port)``; checks the script ran."""
    made = []

    def make(protocol, exchanges, servos, stale=b"", **kw):
        port = ScriptedPort(exchanges, stale=stale)
        kw.setdefault("retries", 0)
        bus = open_bus(protocol, port, 1_000_000, servos, **kw)
        made.append((bus, port))
        return bus, port

    yield make
    for bus, _port in made:
        bus.close()
