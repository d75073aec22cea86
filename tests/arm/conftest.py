"""Fixtures: arms on a stepped simulator with a wire tap, checked after every test."""

from __future__ import annotations

import pytest

from armctl.arm import Arm
from armctl.clock import SimClock

from .simtap import WireTap, assert_goals_safe


@pytest.fixture(autouse=True)
def _private_lock_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path / "locks"))


@pytest.fixture
def open_sim():
    """``open_sim(config, **kw) -> (arm, tap)``: a stepped-clock sim arm with its wire tapped.

    After the test every goal the tap saw is checked against the soft and step limits.
    """
    opened = []

    def _open(config="so101", *, setup=None, **kw):
        box = {}

        def sim_setup(sim):
            box["tap"] = WireTap(sim)
            if setup is not None:
                setup(sim)

        kw.setdefault("clock", SimClock())
        arm = Arm.open(config, port="sim", sim_setup=sim_setup, **kw)
        opened.append((arm, box["tap"]))
        return arm, box["tap"]

    yield _open
    for arm, tap in opened:
        arm.close()
        assert_goals_safe(arm, tap)
