"""The panel's side of the control loop: page requests in, jog intents and activities out.

:class:`PanelDriver` is what the jog's fixed-rate loop (:class:`armctl.jog.loop.JogLoop`)
ticks instead of the bare controller. Page callbacks (viser's threads) call its request
methods; each one is checked (:mod:`armctl.panel.inputs`) and passed through the driving
lease before it becomes a jog intent (:class:`armctl.jog.keymap.KeyAction`) or a job for the
loop thread. So everything that reaches the bus happens on the loop thread, through the
jog's IK, its one safety policy, its rate limits and its deadman.

One page drives at a time (the *driver*, as ``serve`` has one mover): the first that asks
for motion while nobody drives, or after the driver has been silent for ``lease_s``. STOP
is anyone's. A page that disconnects while it drives leaves the arm holding at once.

Activities (a calibration sweep, a hand recording, a playback) take the loop's ticks
while they run; the jog controller is held, and resynchronised from the present after.
"""

from __future__ import annotations

import threading
from collections import Counter, deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np

from armctl.errors import ArmctlError, MotionRefusedError, PageInputError
from armctl.jog.keymap import KeyAction
from armctl.panel import inputs
from armctl.remote.watchdog import Lease

if TYPE_CHECKING:  # pragma: no cover
    from armctl.jog.params import JogParams
    from armctl.jog.session import JogSession
    from armctl.jog.state import JogSnapshot

LEASE_S = 2.0  # s of silence after which another page may take over driving


class Activity(Protocol):
    """Something that takes the loop's ticks for a while (calibration, recording, playback)."""

    name: str
    status: str  # one line for the page

    def tick(self, now: float) -> bool:
        """One loop tick (loop thread); False once finished."""

    def stop(self) -> None:
        """STOP or exit: end as soon as possible, leaving the arm in a known state."""


class PanelDriver:
    """Ticks ``session``'s jog controller, or the running activity (see module doc).

    ``session``: a :class:`armctl.jog.session.JogSession`. ``lease_s``: see :data:`LEASE_S`.
    """

    def __init__(self, session: JogSession, *, lease_s: float = LEASE_S) -> None:
        self.session = session
        self.controller = session.controller
        self.arm = session.arm
        self.cfg = session.cfg
        chain = self.arm.chain
        self.base = np.asarray(chain.base, dtype=float)
        self.reach = float(chain.reach())  # m, the one reach figure
        self.hard_limits = np.asarray(chain.limits, dtype=float)
        self.lease = Lease(lease_s)
        self.dropped = inputs.Dropped()
        self.received: Counter[str] = Counter()  # requests passed on, by kind
        self.activity: Activity | None = None
        self.activity_done = ""  # what the last activity ended with, for the page
        self.notice = ""  # the panel's own last refusal (the jog's are in its snapshot)
        self.locked = ""  # set when the arm must be reopened before it moves again
        self._jobs: deque[Callable[[], None]] = deque()
        self._lock = threading.Lock()

    # ----------------------------------------------------- what the jog loop needs
    @property
    def p(self) -> JogParams:
        return self.controller.p

    @property
    def wake(self) -> Callable[[], None] | None:
        return self.controller.wake

    @wake.setter
    def wake(self, fn: Callable[[], None] | None) -> None:
        self.controller.wake = fn

    @property
    def finished(self) -> bool:
        return bool(self.controller.finished)

    @property
    def wants_tick_now(self) -> bool:
        with self._lock:
            if self._jobs:
                return True
        return bool(self.controller.wants_tick_now)

    def request_exit(self) -> None:
        """End any activity and run the exit policy at the next tick (any thread)."""
        act = self.activity
        if act is not None:
            act.stop()
        self.controller.request_exit()

    def tick(self) -> JogSnapshot:
        """One loop tick (loop thread): queued jobs, then the activity or the jog."""
        with self._lock:
            jobs = list(self._jobs)
            self._jobs.clear()
        for job in jobs:
            try:
                job()
            except ArmctlError as exc:  # a refusal or a fault: say it, keep serving
                self.notice = str(exc)
        act = self.activity
        if act is not None:
            try:
                running = act.tick(self.controller.clock.now())
            except ArmctlError as exc:  # refused or failed: it ends, saying why
                act.stop()
                running, self.notice = False, f"{act.name}: {exc}"
                act.status = self.notice
            if running:
                return self.controller.snapshot
            self.activity = None
            self.activity_done = act.status
            if getattr(act, "reopen", False):  # offsets in EEPROM: the open calibration is stale
                self.locked = (f"{act.status}. The servos' homing offsets changed: restart "
                               "the panel with that --calibration before the arm moves again")
            self.controller.press(KeyAction("halt"))  # goal := present, from wherever it is
        return self.controller.tick()

    def run_on_loop(self, job: Callable[[], None]) -> None:
        """Run ``job`` on the loop thread at the next tick (it may use the bus)."""
        with self._lock:
            self._jobs.append(job)
        if self.controller.wake is not None:
            self.controller.wake()

    # ------------------------------------------------------------------ the lease
    def claim(self, client: str) -> None:
        """``client`` drives from now on, or MotionRefusedError naming who drives."""
        if self.locked:
            raise MotionRefusedError(self.locked)
        if self.activity is not None:
            raise MotionRefusedError(f"{self.activity.name} is running: stop it first")
        with self._lock:
            self.lease.claim(client)

    def seen(self, client: str) -> None:
        self.lease.seen(client)

    def disconnected(self, client: str) -> None:
        """A page closed: if it drove, nothing it started keeps moving."""
        with self._lock:
            was_driver = self.lease.release(client)
        if was_driver:
            self.controller.press(KeyAction("aim_end"))
            self.controller.press(KeyAction("halt"))

    # ------------------------------------------------------------------ requests
    def _drop(self, kind: str, exc: PageInputError) -> None:
        self.dropped.add(kind, str(exc))
        raise exc

    def drag(self, client: str, position: object, wxyz: object) -> None:
        """The tool handle was dragged to this world pose (m, quaternion w x y z)."""
        try:
            T = inputs.world_pose(position, wxyz, self.base, self.reach)
        except PageInputError as exc:
            self._drop("drag", exc)
        self.claim(client)
        self.controller.press(KeyAction("aim", value=tuple(T.ravel())))
        self.received["drag"] += 1

    def drag_end(self, client: str) -> None:
        if self.lease.owner == client:
            self.controller.press(KeyAction("aim_end"))

    def joints(self, client: str, q: object) -> None:
        """Move to joint goal ``q`` (rad / m, chain order) at the set speed."""
        try:
            goal = inputs.joint_goal(q, self.hard_limits, self.arm.chain.joint_names)
        except PageInputError as exc:
            self._drop("joints", exc)
        self.claim(client)
        self.controller.press(KeyAction("joints", value=tuple(goal)))

    def speed(self, client: str, value: object) -> None:
        try:
            f = inputs.fraction(value, "speed")
        except PageInputError as exc:
            self._drop("speed", exc)
        self.claim(client)
        self.controller.press(KeyAction("set_speed", value=(f,)))

    def gripper(self, client: str, value: object) -> None:
        try:
            f = inputs.fraction(value, "gripper")
        except PageInputError as exc:
            self._drop("gripper", exc)
        self.claim(client)
        self.controller.press(KeyAction("set_gripper", value=(f,)))

    def go(self, client: str, pose: str) -> None:
        """Home or park (the page's button is the confirmation)."""
        if pose not in ("home", "park"):
            self._drop("go", PageInputError(f"no button {pose!r}"))
        self.claim(client)
        self.controller.press(KeyAction(pose))
        self.controller.press(KeyAction("confirm"))

    def stop(self, client: str) -> None:
        """STOP (anyone's): latched until resume; an activity ends too."""
        self.seen(client)
        act = self.activity
        if act is not None:
            act.stop()
        self.controller.press(KeyAction("stop"))

    def resume(self, client: str) -> None:
        self.claim(client)
        self.controller.press(KeyAction("resume"))

    def torque(self, client: str, on: bool, *, supported: bool = False) -> None:
        """Torque on, or off: refused while the arm is raised (it would fall) unless the
        user says they support it (``supported``)."""
        self.claim(client)
        c = self.controller
        if on:
            if not c.torque_on:
                c.press(KeyAction("torque"))
            return

        def off() -> None:
            self._may_go_limp("torque off", supported)
            self.torque_off_now()

        self.run_on_loop(off)

    def _may_go_limp(self, what: str, supported: bool) -> None:
        """Refuse ``what`` (it turns torque off; loop thread) while the arm is raised, where
        it would fall, unless the user says they support it (``supported``)."""
        if self.controller.torque_on and not supported and self.arm.is_raised():
            raise MotionRefusedError(
                f"{what} refused: the arm is raised and would fall. Park it first, or "
                "support it and tick 'I am holding the arm'")

    def torque_off_now(self) -> None:
        """Torque off through the jog (loop thread, after the user's confirmation)."""
        c = self.controller
        if c.torque_on:
            c.press(KeyAction("torque"))
            c.press(KeyAction("confirm"))

    def start(self, client: str, make: Callable[[], Activity], *,
              torque_off: bool = False, supported: bool = False) -> None:
        """Start an activity built on the loop thread by ``make`` (which may refuse).
        ``torque_off``: the activity moves by hand; the user has been warned and confirmed,
        so torque goes off through the jog first (the jog then knows it is off), refused as
        the torque-off button is while the arm is raised, unless ``supported`` (the user
        ticked 'I am holding the arm')."""
        self.claim(client)

        def begin() -> None:
            if self.activity is not None:
                raise MotionRefusedError(f"{self.activity.name} is running: stop it first")
            self.notice = ""
            activity = make()  # may refuse: then nothing changed
            if torque_off:
                self._may_go_limp(activity.name, supported)  # refused: nothing changed
                self.torque_off_now()
                self.controller.tick()  # applied now, before the activity takes the ticks
            self.activity = activity

        self.run_on_loop(begin)
