"""Shared helpers for the jog tests: an in-memory JoggedArm and small chains."""

from __future__ import annotations

import asyncio
import math
import threading
import time

import numpy as np

from armctl.jog.jogged_arm import JointHealth
from armctl.jog.params import JogParams
from armctl.kinematics.chain import Chain


class RecordingTarget:
    """A JoggedArm whose servos reach every goal at once; records every call."""

    label = "SIMULATED"

    def __init__(self, q0: np.ndarray) -> None:
        self.q = np.array(q0, dtype=float)
        self.goals: list[np.ndarray] = []
        self.calls: list[str] = []
        self.gripper: float | None = None
        self.torque = True
        self.exit_policy_runs = 0

    def read_joints(self) -> np.ndarray:
        return self.q.copy()

    def send_goal(self, q: np.ndarray) -> None:
        self.goals.append(np.array(q, dtype=float))
        self.q = np.array(q, dtype=float)

    def idle(self) -> None:
        """Nothing in flight: goals arrive at once."""

    def stop(self) -> None:
        self.calls.append("stop")

    def set_torque(self, on: bool) -> None:
        self.calls.append(f"torque {on}")
        self.torque = on

    def set_gripper(self, fraction: float) -> None:
        self.gripper = fraction

    def read_health(self) -> list[JointHealth]:
        return [JointHealth(30.0, 0.1, None) for _ in self.q]

    def run_exit_policy(self, abort: threading.Event) -> str:
        self.exit_policy_runs += 1
        self.calls.append("exit")
        return "hold"


def six_dof_chain() -> Chain:
    """A Puma-like 6-DOF arm with a spherical wrist (m, rad)."""
    rows = [(0.0, math.pi / 2, 0.2, 0.0), (0.25, 0.0, 0.0, 0.0), (0.0, math.pi / 2, 0.0, 0.0),
            (0.0, -math.pi / 2, 0.22, 0.0), (0.0, math.pi / 2, 0.0, 0.0), (0.0, 0.0, 0.06, 0.0)]
    lim = [(-math.pi, math.pi)] * 6
    return Chain.from_dh(rows, "dh-standard", limits=lim, name="six")


def params_for(chain: Chain, **kw) -> JogParams:
    base = dict(
        joint_names=chain.joint_names,
        soft_limits=np.array(chain.limits, dtype=float) * 0.95,
        max_velocity=np.full(chain.dof, math.radians(180)),
        poses={"home": np.zeros(chain.dof)},
    )
    base.update(kw)
    return JogParams(**base)




# ---------------------------------------------------------------- driving the Textual app
def send_key(pilot, key: str) -> None:
    """One key event through the app's driver, as a terminal delivers it.

    ``pilot.press`` waits for a screen refresh after every key; on a loaded machine that would
    space held-key events wider than any keyboard's autorepeat, so holds use this instead.
    """
    from textual import events

    char = key if len(key) == 1 else (" " if key == "space" else None)
    event = events.Key(key, char)
    event.set_sender(pilot.app)
    pilot.app._driver.send_message(event)


HANG_GUARD = 30.0  # s: a condition wait fails only after this long (it guards a hang, not speed)


async def until(condition, what: str, timeout: float = HANG_GUARD) -> None:
    """Wait (yielding to the app) until ``condition()`` is true; fail naming ``what`` if it is
    still false after ``timeout`` s. A hang guard, never a speed assertion."""
    t_end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < t_end, f"{what} (waited {timeout:g} s)"
        await asyncio.sleep(0.002)


class KeyFeed:
    """Key events into a JogApp on the stepped clock, each waited for until the app has queued
    it on the controller.

    With a stepped :class:`~armctl.jog.loop.JogLoop` nothing ticks by itself: after
    ``await keys.send(pilot, "q")`` the intent waits in the controller's queue, stamped with
    the clock's present time, and the next ``loop.run_for`` serves it. So the ticks each key
    lands on, and everything the loop does with it, cannot depend on how fast the machine is.
    """

    def __init__(self, controller) -> None:
        self.queued = 0  # jog keys and quit requests the controller has received
        press, request_exit = controller.press, controller.request_exit

        def pressed(action, t=None):
            press(action, t)
            self.queued += 1

        def exit_requested():
            request_exit()
            self.queued += 1

        controller.press = pressed  # the app's key handler calls this for every jog key
        controller.request_exit = exit_requested  # ... and this for Ctrl+C / Ctrl+Q

    async def send(self, pilot, key: str) -> None:
        """One key event through the app's input path, returned once the controller has it."""
        n = self.queued
        send_key(pilot, key)
        await until(lambda: self.queued > n, f"the app never handed {key!r} to the controller")

    async def hold(self, pilot, loop, key: str, seconds: float, every: float = 0.04) -> float:
        """Terminal autorepeat in stepped time: ``key`` every ``every`` s of the loop's clock
        for ``seconds``, the loop ticking in between. Returns the stepped time from the first
        event to the last."""
        t0 = loop.clock.now()
        t_last = t0
        for _ in range(max(1, round(seconds / every))):
            t_last = loop.clock.now()
            await self.send(pilot, key)
            loop.run_for(every)
        return t_last - t0


async def wait_closed(app, timeout: float = HANG_GUARD) -> bool:
    """Wait until the app has closed itself (after the exit policy); True if it did."""
    t_end = time.monotonic() + timeout
    while app.is_running and time.monotonic() < t_end:
        await asyncio.sleep(0.02)
    return not app.is_running


async def quit_app(pilot, app, key: str = "ctrl+q") -> bool:
    """The user quits (Ctrl+Q or Ctrl+C); True once the app has closed itself after the exit
    policy. On a stepped loop the key is waited for until the controller has it, then the one
    tick after it runs the exit policy, as the loop thread's next tick would."""
    loop = app.loop
    if loop.clock is None:
        send_key(pilot, key)
    else:
        await KeyFeed(app.controller).send(pilot, key)
        loop.run_for(loop.period)
    return await wait_closed(app)


def drive(app, script, size: tuple[int, int] = (130, 30)):
    """Run ``await script(pilot)`` inside ``app.run_test``; quit with Ctrl+Q if still open."""

    async def main():
        async with app.run_test(size=size) as pilot:
            out = await script(pilot)
            if app.is_running:
                await quit_app(pilot, app)
        return out

    return asyncio.run(main())


def screen_text(widget) -> str:
    return str(widget.render())


def screen_pose(app) -> tuple[float, ...]:
    """(x, y, z mm, roll, pitch, yaw deg) read from the pose line on screen."""
    from armctl.jog.view import parse_pose_line

    pose = parse_pose_line(screen_text(app._w_pose))
    assert pose is not None, screen_text(app._w_pose)
    return pose
