"""`armctl panel --remote`: the panel on this machine drives the arm `armctl serve` serves
(the served simulator there); a drag moves it, and a calibration is refused here."""

from __future__ import annotations

import time

import numpy as np
import pytest

from armctl import Arm
from armctl.errors import MotionRefusedError
from tests.remote.conftest import Served

pytest.importorskip("viser", reason="the panel needs the [viz] extra (viser)")
WAIT = 30.0  # s: hang guard


def test_a_drag_on_the_panel_moves_the_served_arm(served: Served, tmp_path) -> None:
    from armctl.panel import open_panel
    from armctl.panel.calibration import CalibrationSweep
    from armctl.viz.live import _wxyz

    with Arm.remote(served.endpoint, arm="so101") as watcher:
        z0 = watcher.last_state().pose[2, 3]
        panel = open_panel("so101", remote=served.endpoint, http_port=0)
        try:
            d = panel.driver
            assert d.controller.snapshot.label.startswith("REMOTE so101@")
            T = np.asarray(d.arm.chain.fk(d.controller.snapshot.q), dtype=float)
            deadline = time.monotonic() + WAIT
            while watcher.last_state().pose[2, 3] - z0 < 0.003:  # 3 mm up
                assert time.monotonic() < deadline, "the drag never moved the served arm"
                d.drag("page 1", T[:3, 3] + [0.0, 0.0, 0.01], _wxyz(T[:3, :3]))
                time.sleep(0.03)
            with pytest.raises(MotionRefusedError, match="on this machine"):
                CalibrationSweep(d.arm, d.cfg, tmp_path / "c.toml")
        finally:
            done = panel.close()
        assert "stays served" in done  # closing the panel leaves the served arm holding
        watcher.home(speed=1.0)
