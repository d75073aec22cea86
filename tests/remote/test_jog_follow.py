"""`armctl jog NAME --remote` and `armctl follow --leader-remote/--follower-remote`: the jog
and the follow loop on this side, the arms served by `armctl serve` subprocesses."""

from __future__ import annotations

import time

import numpy as np
import pytest

from armctl import Arm, ConfigError
from armctl.cli.main import main
from tests.remote.conftest import Served

WAIT = 30.0


def test_jog_remote_moves_the_served_tool_along_plus_x(served: Served) -> None:
    from armctl.jog import view
    from armctl.jog.keymap import action_for
    from armctl.remote.jog import open_remote_session

    with Arm.remote(served.endpoint, arm="so101") as watcher:
        x0 = watcher.last_state().pose[0, 3]
        session = open_remote_session("so101", served.endpoint)
        # the screen says the truth: an arm served elsewhere (there, the simulator)
        assert session.jogged.label == f"REMOTE so101@{served.endpoint} (simulator there)"
        assert session.controller.snapshot.label == session.jogged.label
        # and the header the jog draws (JogApp.refresh_view) names it so
        header = view.header(session.controller.snapshot, session.cfg.name, 50.0, 20.0, 50.0)
        assert f"REMOTE so101@{served.endpoint}" in header.plain
        assert "SIMULATED" not in header.plain
        session.loop.start()
        try:
            deadline = time.monotonic() + WAIT
            while watcher.last_state().pose[0, 3] - x0 < 0.003:  # 3 mm along +X
                assert time.monotonic() < deadline, "the jog never moved the served arm"
                session.controller.press(action_for("q"))  # a held key: autorepeat
                time.sleep(0.03)
            assert watcher.last_state().driver == session.arm.client_id
        finally:
            done = session.close()
        assert "released" in done
        deadline = time.monotonic() + WAIT
        while watcher.last_state().driver is not None:  # the next state says it left
            assert time.monotonic() < deadline, "the jog did not release the arm"
            time.sleep(0.02)
        assert abs(watcher.last_state().pose[1, 3]) < 0.002  # Y held while X moved
        watcher.home(speed=1.0)


def test_jog_remote_refuses_a_rate_of_its_own(served: Served) -> None:
    from armctl.remote.jog import open_remote_session

    with pytest.raises(ConfigError, match=r"armctl serve \.\.\. --rate"):
        open_remote_session("so101", served.endpoint, rate_hz=100.0)


def test_follow_with_both_arms_served_elsewhere(pair: tuple[Served, Served],
                                                capsys: pytest.CaptureFixture[str]) -> None:
    lead, fol = pair
    with Arm.remote(fol.endpoint, arm="follower") as f:
        f.move_joints(f.joints() + np.array([0.15, 0.0, 0.0, 0.0, 0.0]), speed=1.0)
    code = main(["follow", "leader", "follower", "--leader-remote", lead.endpoint,
                 "--follower-remote", fol.endpoint, "--duration", "0.5"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "followed for" in out and "Hz" in out
    with Arm.remote(lead.endpoint, arm="leader") as ld, \
            Arm.remote(fol.endpoint, arm="follower") as f:
        assert not ld.torque_enabled
        np.testing.assert_allclose(f.joints(), ld.joints(), atol=0.02)  # it came over


def test_a_local_follower_follows_a_served_leader(pair: tuple[Served, Served],
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    lead, _ = pair
    code = main(["follow", "leader", "so101", "--leader-remote", lead.endpoint,
                 "--duration", "0.3"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "followed for" in out and "exit policy" in out

