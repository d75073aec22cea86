"""Fixtures for servo-layer tests: golden packet cases, scripted ports, simulated buses."""

from __future__ import annotations

import itertools

import pytest
from servo_helpers import ScriptedPort

from armctl.servos import open_bus
from armctl.sim import SimBus, register_bus, unregister_bus

_names = itertools.count()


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


@pytest.fixture
def sim():
    """``sim(protocol, {id: model}) -> (SimBus, url)``; unregistered afterwards."""
    made = []

    def make(protocol, servos, **kw):
        sb = SimBus(protocol, **kw)
        for sid, model in servos.items():
            sb.add_servo(sid, model)
        name = f"servos-test-{next(_names)}"
        made.append(name)
        return sb, register_bus(name, sb)

    yield make
    for name in made:
        unregister_bus(name)
