"""Fixtures for the simulator tests: a registered bus per test, cleaned up afterwards."""

from __future__ import annotations

import itertools

import pytest

from armctl.sim import SimBus, register_bus, unregister_bus

_names = itertools.count()


@pytest.fixture
def sim_url():
    """Register buses under unique names: ``url = sim_url(bus)``; unregistered at teardown."""
    names: list[str] = []

    def register(bus: SimBus) -> str:
        name = f"test{next(_names)}"
        names.append(name)
        return register_bus(name, bus)

    yield register
    for name in names:
        unregister_bus(name)


@pytest.fixture
def sdk_reply_budget(monkeypatch):
    """Set how long the vendor SDKs wait for a reply, in s: ``sdk_reply_budget(5.0)``.

    The SDKs wait twice their LATENCY_TIMER (ms, a USB adapter's 16 ms) plus 2 ms, about
    34 ms: a loaded machine can miss that by far when the other end is a thread or another
    process. A reply that comes returns at once, so a long budget costs only silence."""
    import dynamixel_sdk.port_handler as dxl_port
    import scservo_sdk.port_handler as scs_port

    def set_budget(seconds: float) -> None:
        monkeypatch.setattr(dxl_port, "LATENCY_TIMER", seconds * 500.0)
        monkeypatch.setattr(scs_port, "LATENCY_TIMER", seconds * 500.0)

    return set_budget
