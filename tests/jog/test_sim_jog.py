"""`armctl jog` end to end inside the process: Textual (Pilot) → loop thread → Arm → sim bus.

The bundled SO-101 on the simulator, in real time. Goal packets are counted on the device side
of the wire (armctl.jog.wiretap); goals in SI come from the Arm's own tick observer.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from jog_helpers import (
    HANG_GUARD,
    KeyFeed,
    drive,
    quit_app,
    screen_pose,
    screen_text,
    until,
    wait_closed,
)

pytest.importorskip("textual")

from armctl.clock import SimClock
from armctl.jog.app import JogApp
from armctl.jog.session import open_session
from armctl.jog.wiretap import GoalTap


def run_on_sim(script, clock=None, **open_kw):
    """Open so101 on the sim, run ``script(pilot, app, session)``, close; (result, tap, goals).

    With a stepped ``clock`` (a SimClock) the loop ticks only when the script says so
    (``session.loop.run_for``) and the tap stamps packets with that clock's time."""
    tap = GoalTap() if clock is None else GoalTap(clock=clock.now)
    if clock is not None:
        open_kw["clock"] = clock
    s = open_session("so101", port="sim", sim_setup=tap.attach, **open_kw)
    goals: list[np.ndarray] = []
    s.arm.executor.on_tick = lambda tick: goals.append(np.array(tick.goal))
    app = JogApp(s.controller, s.loop, name="so101")
    try:
        out = drive(app, lambda pilot: script(pilot, app, s))
    finally:
        s.close()
    return out, tap, goals, s


def test_hold_q_moves_the_simulated_tool_along_plus_x_only():
    # On the stepped clock: 0.6 s of autorepeat in simulated time, whatever the machine's speed
    async def script(pilot, app, s):
        keys = KeyFeed(s.controller)
        s.loop.run_for(0.2)
        app.refresh_view()
        header = screen_text(app._w_header)
        before = screen_pose(app)
        held = await keys.hold(pilot, s.loop, "q", 0.6)
        s.loop.run_for(0.6)  # deadman, servos settle
        app.refresh_view()
        return header, before, screen_pose(app), held, s.controller.speed * 50.0

    (header, before, after, held, speed), tap, goals, _s = run_on_sim(script, SimClock())
    assert "SIMULATED" in header
    # 25 % of so101's 50 mm/s while held (less the 0.1 s ramp), at most 150 ms (the deadman)
    # and a tick more
    assert speed * (held - 0.1) < after[0] - before[0] < speed * (held + 0.17) + 0.5  # mm, +X
    # Y, Z hold within a few servo ticks (STS3215: 0.088° per tick ≈ 0.4 mm at this reach)
    assert abs(after[1] - before[1]) < 1.5 and abs(after[2] - before[2]) < 1.5
    # roll, pitch, yaw within a degree (a couple of servo ticks at the wrist)
    assert all(abs((a - b + 180.0) % 360.0 - 180.0) < 1.0 for a, b in zip(after[3:], before[3:]))
    assert len(goals) > 10 and tap.count() >= len(goals)


def test_space_stops_within_one_tick_on_the_wire():
    # On the stepped clock: the loop ticks only between key events, and the tap stamps each
    # packet with that clock, so "the next tick" is exact whatever the machine's speed.
    clock = SimClock()

    async def script(pilot, app, s):
        keys = KeyFeed(s.controller)
        s.loop.run_for(0.1)
        await keys.hold(pilot, s.loop, "q", 0.3)  # gliding: a goal packet every tick
        await keys.send(pilot, "space")
        t_stop = clock.now()
        await keys.hold(pilot, s.loop, "q", 0.3)  # still holding q: refused while stopped
        s.loop.run_for(0.1)
        app.refresh_view()
        return t_stop, clock.now(), screen_text(app._w_status)

    (t_stop, t_quit, status), tap, _goals, s = run_on_sim(script, clock)
    period = 1.0 / s.loop.rate_hz
    assert [t for t in tap.times if t_stop - 2 * period < t < t_stop], "it was not moving"
    # the stop's hold packet goes out on the first tick after Space; after it not one goal
    # packet until the user quits, although q is still being held
    holds = [t for t in tap.times if t_stop <= t < t_stop + period]
    assert holds, "no hold packet on the tick after Space"
    late = [t for t in tap.times if holds[-1] < t < t_quit]  # t_quit: the exit policy's hold
    assert late == [], [round(t - t_stop, 3) for t in late]
    assert "STOP" in status


def test_shoulder_pan_limit_is_shown_and_never_crossed():
    hi_cfg = math.radians(108.0)  # so101 shoulder_pan soft limit (110° − 2° margin)

    async def script(pilot, app, s):
        keys = KeyFeed(s.controller)
        await keys.hold(pilot, s.loop, "W", 1.2)  # +Y, coarse: swings the base into its limit
        app.refresh_view()
        status = screen_text(app._w_status)
        await keys.hold(pilot, s.loop, "s", 0.3)  # away from the limit: allowed
        s.loop.run_for(0.2)
        return status, s.params.soft_limits[0, 1]

    (status, hi), _tap, goals, _s = run_on_sim(
        script, SimClock(), sim_start=[hi_cfg - math.radians(2.0), -1.0, 1.0, 0.8, 0.0])
    assert hi == pytest.approx(hi_cfg, abs=1e-3)
    assert "JOINT_BOUND" in status and "shoulder_pan" in status
    assert max(g[0] for g in goals) <= hi + 1e-9
    assert goals[-1][0] < max(g[0] for g in goals)  # it moved back


def test_ctrl_c_runs_the_exit_policy_release():
    # On the stepped clock: Ctrl+C while gliding up; the tick after it releases every servo
    async def script(pilot, app, s):
        await KeyFeed(s.controller).hold(pilot, s.loop, "e", 0.2)
        closed = await quit_app(pilot, app, "ctrl+c")
        torque = [servo.torque for servo in s.arm.sim.bus.servos.values()]
        return closed, torque, s.controller.exit_message

    (closed, torque, message), _tap, _goals, _s = run_on_sim(script, SimClock(),
                                                              on_exit="release")
    assert closed
    assert "release" in message
    assert not any(torque)


def test_second_ctrl_c_while_parking_holds_where_the_arm_is():
    # The park runs in the loop thread in real time: it waits on its 10th tick until the
    # second Ctrl+C has been handed over, or a quick (or a starved) UI could let it arrive.
    parking, second_sent = threading.Event(), threading.Event()
    park_ticks = []

    def park_tick(tick):
        park_ticks.append(tick)
        if len(park_ticks) == 10:
            parking.set()
            second_sent.wait(HANG_GUARD)

    async def script(pilot, app, s):
        keys = KeyFeed(s.controller)
        s.arm.executor.on_tick = park_tick  # no jog key is pressed: only the park ticks
        await keys.send(pilot, "ctrl+c")  # park_then_release starts (seconds to the park pose)
        await until(parking.is_set, "the park never started")
        await keys.send(pilot, "ctrl+c")  # second: hold now
        second_sent.set()
        closed = await wait_closed(app)
        torque = [servo.torque for servo in s.arm.sim.bus.servos.values()]
        return closed, torque, s.controller.exit_message, s.arm.joints()

    (closed, torque, message, q), _tap, _goals, s = run_on_sim(script,
                                                              on_exit="park_then_release")
    assert closed
    assert message.startswith("hold") and "interrupted" in message
    assert all(torque)  # held, not released
    park = np.asarray(s.cfg.poses["park"])
    assert np.max(np.abs(q - park)) > 0.05  # stopped on the way, not at the park pose


def test_joint_mode_moves_only_the_selected_joint():
    # On the stepped clock: the loop ticks only when the script says so, and the key events
    # come 40 ms apart in simulated time, so a loaded machine cannot change the outcome.
    async def script(pilot, app, s):
        s.loop.run_for(0.2)
        q0 = s.arm.joints()
        keys = KeyFeed(s.controller)
        await keys.send(pilot, "3")  # elbow_flex, and joint mode
        await keys.hold(pilot, s.loop, "right", 0.4)  # autorepeat
        s.loop.run_for(0.5)  # deadman, servos settle
        app.refresh_view()
        return q0, s.arm.joints(), screen_text(app._w_settings)

    (q0, q1, settings), _tap, _goals, _s = run_on_sim(script, SimClock())
    assert "Joint (elbow_flex)" in settings
    dq = np.degrees(q1 - q0)
    assert dq[2] > 2.0
    assert np.all(np.abs(np.delete(dq, 2)) < 0.3)


def test_gripper_keys_drive_the_gripper_servo():
    async def script(pilot, app, s):
        keys = KeyFeed(s.controller)
        servo = s.arm.sim.servo(s.cfg.gripper.name)
        before = servo.get("goal_position")
        for _ in range(3):
            await keys.send(pilot, "z")  # close by 10 % each
        s.loop.run_for(0.1)
        # the gripper runs as its own (background) motion: wait for its first goal packet
        await until(lambda: servo.get("goal_position") != before, "no gripper goal was written")
        return before, servo.get("goal_position"), s.controller.gripper

    (before, after, fraction), _tap, _goals, s = run_on_sim(script, SimClock())
    assert fraction == pytest.approx(0.7)
    closed, opened = (s.arm.driver.cal[s.cfg.gripper.name].calibration.to_ticks(v)
                      for v in (s.cfg.gripper.closed, s.cfg.gripper.open))
    assert (after - before) * (closed - opened) > 0  # toward closed
