"""The Textual jog app, headless (Textual's Pilot), with the real loop thread and real IK.

Keys go through Textual's input path; the control loop runs in its own thread at 50 Hz; the
target is an ideal in-memory arm, so these tests check the UI wiring and timing, not servos
(test_sim_jog.py does that on the simulated bus).
"""

from __future__ import annotations

import numpy as np
import pytest
from jog_helpers import (
    HANG_GUARD,
    KeyFeed,
    RecordingTarget,
    drive,
    params_for,
    screen_pose,
    screen_text,
    send_key,
    six_dof_chain,
    until,
    wait_closed,
)

pytest.importorskip("textual")

from armctl.clock import SimClock
from armctl.jog.app import JogApp
from armctl.jog.controller import JogController
from armctl.jog.loop import JogLoop

Q0 = np.array([0.0, 0.5, 0.3, 0.0, 0.6, 0.0])


def make_app(clock=None, **kw):
    """The app on the six-axis arm; with a stepped ``clock`` the loop ticks only in run_for."""
    chain = six_dof_chain()
    target = RecordingTarget(Q0)
    controller = JogController(chain, target, params_for(chain, **kw), clock=clock)
    loop = JogLoop(controller, clock=clock)
    return JogApp(controller, loop, name="six"), controller, loop, target


def test_hold_q_moves_plus_x_and_nothing_else():
    # On the stepped clock: key events 40 ms apart in loop time, the loop ticking in between,
    # so the distance travelled is the same on a loaded machine as on an idle one.
    app, controller, loop, target = make_app(clock=SimClock())
    keys = KeyFeed(controller)
    speed = controller.speed * controller.p.jog.linear_speed * 1000.0  # mm/s: 25 % of 80

    async def script(pilot):
        loop.run_for(0.1)
        app.refresh_view()
        before = screen_pose(app)
        n0 = len(target.goals)
        held = await keys.hold(pilot, loop, "q", 0.5)
        loop.run_for(0.3)  # the deadman ends the glide
        app.refresh_view()
        return before, screen_pose(app), held, len(target.goals) - n0

    before, after, held, goals = drive(app, script)
    dx = after[0] - before[0]
    timeout = controller.p.safety.command_timeout
    # the set speed while held (less the 0.1 s ramp), at most the deadman's 150 ms (+ a tick)
    # after the last key; the display rounds to 0.1 mm
    assert speed * (held - 0.1) - 0.2 < dx <= speed * (held + timeout + 0.02) + 0.2
    assert all(abs(a - b) <= 0.15 for a, b in zip(after[1:3], before[1:3]))  # Y, Z in mm
    assert all(abs((a - b + 180.0) % 360.0 - 180.0) <= 0.15  # roll/pitch/yaw, deg
               for a, b in zip(after[3:], before[3:]))
    # one goal per tick while the key was held, none once the deadman stopped the glide
    ticks_held = round((held + timeout) * loop.rate_hz)
    assert ticks_held - 2 <= goals <= ticks_held + 2


def test_space_stops_within_one_tick_and_status_says_so():
    app, controller, loop, target = make_app(clock=SimClock())
    keys = KeyFeed(controller)

    async def script(pilot):
        await keys.hold(pilot, loop, "q", 0.3)
        n_before = len(target.goals)
        await keys.send(pilot, "space")
        loop.run_for(1.0 / loop.rate_hz)  # the next tick
        await keys.hold(pilot, loop, "q", 0.3)  # q still held: refused while stopped
        loop.run_for(0.1)
        app.refresh_view()
        return n_before, len(target.goals) - n_before, screen_text(app._w_status)

    n_before, goals_after, status = drive(app, script)
    assert n_before > 5  # it was gliding
    assert goals_after == 0  # the tick after Space sends no goal, nor any tick after it
    assert "STOP" in status and controller.stopped
    assert target.calls == ["stop", "exit"]  # held where the arm is, once; then quit


def test_ctrl_c_runs_the_exit_policy_and_closes():
    # On the stepped clock: Ctrl+C while gliding; the app stays open until the next tick has
    # run the exit policy, then closes itself
    app, controller, loop, target = make_app(clock=SimClock())
    keys = KeyFeed(controller)

    async def script(pilot):
        await keys.hold(pilot, loop, "q", 0.2)
        await keys.send(pilot, "ctrl+c")
        open_until_the_tick = app.return_value is None and target.exit_policy_runs == 0
        goals = len(target.goals)
        loop.run_for(1.0 / loop.rate_hz)  # the next tick
        return open_until_the_tick, await wait_closed(app), len(target.goals) - goals

    open_until_the_tick, closed, goals_after = drive(app, script)
    assert open_until_the_tick and closed and app.return_value == 0
    assert controller.finished and target.exit_policy_runs == 1
    assert goals_after == 0  # the glide ends with Ctrl+C: the exit policy holds


def test_the_loop_thread_ends_once_the_exit_policy_has_run():
    chain = six_dof_chain()
    target = RecordingTarget(Q0)
    controller = JogController(chain, target, params_for(chain))
    loop = JogLoop(controller).start()
    try:
        assert loop.alive
        controller.request_exit()
        loop.join(HANG_GUARD)  # a hang guard: the loop ends at its next tick
    finally:
        loop.stop()
    assert not loop.alive and controller.finished and target.exit_policy_runs == 1


def test_help_toggles_and_tab_switches_to_joint_mode():
    app, controller, loop, _target = make_app(clock=SimClock())
    keys = KeyFeed(controller)

    async def script(pilot):
        send_key(pilot, "question_mark")
        await until(lambda: app._w_help.has_class("shown"), "? never showed the help")
        await keys.send(pilot, "tab")  # a priority binding: Textual's focus key is ours
        loop.run_for(1.0 / loop.rate_hz)
        app.refresh_view()
        return screen_text(app._w_settings)

    settings = drive(app, script, size=(130, 40))
    assert "MODE Joint" in settings
