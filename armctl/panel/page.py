"""The panel's page (viser): the arm in 3D, a handle on the tool, and the controls.

Every control calls one :class:`~armctl.panel.driver.PanelDriver` request with the page
that sent it (``page N``); a refusal or a dropped message is told to that page (a
notification) and shown to every page in the status. The scene and the status follow the
jog's snapshot, published by a thread at :data:`PUBLISH_HZ` (never the control loop's), paced
by :class:`armctl.clock.Rate` on the arm's clock (see :func:`publish_rate`).

The 3D view is :class:`armctl.viz.live.LiveView` (links, joint frames coloured by limit
status, the tool frame, the goal ghost, the table). World frame, metres; the page shows
joints in degrees (mm for prismatic joints) and speeds and the gripper in percent.
"""

from __future__ import annotations

import html
import math
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any  # Any: viser's clients, events and handles (untyped)

import numpy as np

from armctl.clock import Rate, WallClock, as_clock
from armctl.errors import ArmctlError, PageInputError
from armctl.jog import view as jog_view
from armctl.jog.solver import served_axes
from armctl.motion.safety import collision_bodies
from armctl.panel import inputs
from armctl.panel.calibration import CalibrationSweep
from armctl.panel.driver import PanelDriver
from armctl.panel.recording import HandRecording, Playback
from armctl.viz.live import LiveView, _wxyz

if TYPE_CHECKING:  # pragma: no cover
    from armctl.clock import Clock
    from armctl.jog.loop import JogLoop
    from armctl.jog.state import JogSnapshot

PUBLISH_HZ = 30.0  # state frames per second to the pages
TEXT_HZ = 10.0  # the status text's and sliders' refreshes per second (they change every frame;
# each change re-lays out the page's control panel, which costs a software renderer dearly)
SLIDER_QUIET_S = 1.0  # sliders follow the arm once nobody has moved them for this long
PLOT_EVERY_S = 0.5  # the recording's plot is redrawn this often
HANDLE_REACHES = 0.3  # the tool handle's arrows are this many reaches long


def publish_rate(arm_clock: Clock | None) -> tuple[Rate, float]:
    """The page publisher's pacing: a :class:`~armctl.clock.Rate` on the arm's clock giving
    :data:`PUBLISH_HZ` frames per wall second, and that clock's seconds per wall second.

    A simulator run faster or slower (a ``RealTimeClock`` with a ``speed``) keeps the pages'
    frame rate: the rate (per second of that clock) is divided by the speed. A stepped clock
    belongs to whoever advances it (the jog's loop): the page must not advance it, so it
    publishes on the wall clock."""
    clock = as_clock(arm_clock)
    if clock.stepped:
        clock = WallClock()
    speed = float(getattr(clock, "speed", 1.0))
    # clock seconds pass `speed` times as fast as wall seconds: PUBLISH_HZ / speed per clock
    # second is PUBLISH_HZ per wall second
    return Rate(PUBLISH_HZ / speed, clock), speed


def _unit(jtype: str) -> tuple[float, str]:
    """(page units per SI unit, unit) of a joint: degrees, or mm for a prismatic joint."""
    return (1000.0, "mm") if jtype == "prismatic" else (180.0 / math.pi, "°")


def free_rotation_note(dof: int) -> str:
    """What the handle's rotation means on an arm with ``dof`` joints (which is free)."""
    served = served_axes(dof)
    if all(served):
        return "the handle sets the tool's position and orientation"
    if not any(served[3:]):
        return f"a {dof}-DOF arm places the tool's position only: the handle's rotation is free"
    free = [n for n, ok in zip(("roll", "pitch", "yaw"), served[3:]) if not ok]
    return (f"a {dof}-DOF arm follows the handle's position, approach pitch"
            f"{' and wrist roll' if served[3] else ''}; its {' and '.join(free)} is free "
            "(it follows from the base angle)")


class PanelPage:
    """Serve the page of ``driver``'s arm on ``host:port`` (``port=0``: a free one).

    ``password``: pages must enter it before they may do anything but STOP.
    ``calibration_path`` / ``recording_path``: the files the page offers to write.
    """

    def __init__(self, driver: PanelDriver, loop: JogLoop, *, host: str = "127.0.0.1",
                 port: int = 8080, title: str = "armctl panel", password: str | None = None,
                 calibration_path: str = "calibration.toml",
                 recording_path: str = "recording.jsonl") -> None:
        self.driver = driver
        self.loop = loop
        # a fresh reading for every frame: the present joints read each tick while the arm
        # moves (the jog's screen reads at 25 Hz: a 30 Hz publisher showed ~20 frames/s)
        c = driver.controller
        c.state_read_hz = max(float(c.state_read_hz), float(driver.p.rate))
        cfg = driver.cfg
        chain = driver.arm.chain
        soft = np.array([j.soft_limits for j in cfg.joints], dtype=float)
        table_z = cfg.safety.table_z if cfg.safety.table_z is not None else 0.0
        scene_ = getattr(driver.arm, "scene", None)
        obstacles = scene_.obstacles if scene_ is not None else cfg.collision.obstacles
        self.view = LiveView(chain, host=host, port=port, title=title, table_z=table_z,
                             soft_limits=soft, bodies=collision_bodies(cfg, obstacles),
                             joint_table=False)
        self.server = self.view.server
        self.chain = chain
        self.types = tuple(chain.joint_types)
        self.password = password
        self._authed: set[int] = set()
        self._dragging: int | None = None  # the page id dragging the handle now
        self._slider_moved = -math.inf
        self._plotted = -math.inf
        self._texted = -math.inf  # when the status text was last refreshed (monotonic s)
        self._texts: dict[str, str] = {}
        self._drawn: tuple[bytes, bytes | None] | None = None
        self._stop = threading.Event()
        self._build(soft, calibration_path, recording_path)
        self.server.on_client_connect(self._connected)
        self.server.on_client_disconnect(self._disconnected)
        self.frames = 0  # publish rounds
        self.scene_frames = 0  # of which the arm had moved: the scene was sent
        self._thread = threading.Thread(target=self._publish_loop, name="armctl-panel-publish",
                                        daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return self.view.url

    # ------------------------------------------------------------------ building
    def _build(self, soft: np.ndarray, calibration_path: str, recording_path: str) -> None:
        gui, scene, d = self.server.gui, self.server.scene, self.driver
        dof = self.chain.dof
        L = self.handle_size = HANDLE_REACHES * d.reach  # m
        served = served_axes(dof)
        self.handle = scene.add_transform_controls(
            "/handle", scale=L, disable_rotations=not any(served[3:]), depth_test=False)
        self.handle.on_update(self._on_handle)
        if not all(served):
            scene.add_label("/handle/free", "yaw free" if any(served[3:]) else "rotation free",
                            position=(0.0, 0.0, 0.3 * L))
        self.head = gui.add_markdown("**armctl panel**")
        self.stop_button = gui.add_button("STOP", color="red", icon="hand-stop",
                                          hint="stop now (latched until resume); any page")
        self.stop_button.on_click(self._wrap(lambda who, _e: d.stop(who), stop=True))
        resume = gui.add_button("resume", color="green")
        resume.on_click(self._wrap(lambda who, _e: d.resume(who)))
        gui.add_markdown(f"*{free_rotation_note(dof)}*")
        with gui.add_folder("drive"):
            cap = float(d.p.jog.speed_cap)
            self.speed = gui.add_slider("speed %", min=5.0, max=cap * 100.0, step=5.0,
                                        initial_value=min(d.controller.speed, cap) * 100.0)
            self.speed.on_update(self._wrap(lambda who, e: d.speed(who, e.target.value / 100)))
            self.gripper = None
            if d.p.has_gripper:
                self.gripper = gui.add_slider("gripper % open", min=0.0, max=100.0, step=5.0,
                                              initial_value=100.0)
                self.gripper.on_update(self._wrap(
                    lambda who, e: d.gripper(who, e.target.value / 100)))
            for name in ("home", "park"):  # named poses (joint vectors) of the config
                if name in d.p.poses:
                    gui.add_button(name).on_click(self._wrap(self._go_to(name)))
            self.holding = gui.add_checkbox("I am holding the arm", False,
                                            hint="allows torque off while the arm is raised "
                                                 "(the button, a recording, a calibration)")
            on = gui.add_button("torque on")
            on.on_click(self._wrap(lambda who, _e: d.torque(who, True)))
            off = gui.add_button("torque off", color="orange")
            off.on_click(self._wrap(
                lambda who, _e: d.torque(who, False, supported=self.holding.value)))
        with gui.add_folder("joints"):
            self.sliders = []
            for i, name in enumerate(self.chain.joint_names):
                k, unit = _unit(self.types[i])
                lo, hi = soft[i] * k
                s = gui.add_slider(f"{name} {unit}", min=float(lo), max=float(hi), step=0.5,
                                   initial_value=float(np.clip(d.controller.q_present[i] * k,
                                                               lo, hi)))
                s.on_update(self._wrap(self._on_slider))
                self.sliders.append((s, k))
        with gui.add_folder("status"):
            self.status = gui.add_markdown("")
        self._build_calibration(calibration_path)
        self._build_recording(recording_path)

    def _build_calibration(self, path: str) -> None:
        gui = self.server.gui
        with gui.add_folder("calibrate", expand_by_default=False):
            self.cal_path = gui.add_text("calibration file", path)
            self.cal_lerobot = gui.add_checkbox("also LeRobot JSON", False)
            self.cal_eeprom = gui.add_checkbox("write homing offsets (EEPROM)", False)
            start = gui.add_button("start calibration (torque OFF)", color="orange")
            start.on_click(self._wrap(lambda who, e: self._confirm_torque_off(
                e.client, "calibration", self._start_calibration)))
            zero = gui.add_button("zero pose here")
            zero.on_click(self._wrap(lambda who, _e: self._calibration("zero_here")))
            finish = gui.add_button("finish and write")
            finish.on_click(self._wrap(lambda who, _e: self._calibration("finish")))
            self.cal_view = gui.add_html("")

    def _build_recording(self, path: str) -> None:
        gui = self.server.gui
        with gui.add_folder("recordings", expand_by_default=False):
            self.rec_path = gui.add_text("recording file", path)
            rec = gui.add_button("record by hand (torque OFF)", color="orange")
            rec.on_click(self._wrap(lambda who, e: self._confirm_torque_off(
                e.client, "recording", self._start_recording)))
            end = gui.add_button("stop recording")
            end.on_click(self._wrap(lambda who, _e: self._end_recording()))
            self.play_speed = gui.add_number("playback speed x", 1.0, min=0.1, max=2.0,
                                             step=0.1)
            play = gui.add_button("play back")
            play.on_click(self._wrap(lambda who, _e: self._start_playback(who)))
            self.plot_box = gui.add_markdown("")
            self.plot: Any = None

    # ------------------------------------------------------------------ events
    def _who(self, client: Any) -> str:
        return f"page {client.client_id}"

    def _wrap(self, fn: Callable[[str, Any], None], *, stop: bool = False
              ) -> Callable[[Any], Any]:
        """A page callback: who sent it, the password gate, and refusals told back."""

        async def handler(event: Any) -> None:
            client = getattr(event, "client", None)
            if client is None:  # a change made by the panel itself
                return
            who = self._who(client)
            if self.password is not None and client.client_id not in self._authed and not stop:
                self.driver.dropped.add("unauthorised", f"{who}: no password")
                self._tell(client, "not allowed", "enter the panel's password first")
                return
            try:
                fn(who, event)
            except PageInputError as exc:
                self._tell(client, "dropped", str(exc))
            except ArmctlError as exc:
                self.driver.notice = f"{who}: {exc}"
                self._tell(client, "refused", str(exc))

        return handler

    def _tell(self, client: Any, title: str, body: str) -> None:
        client.add_notification(title, body, auto_close_seconds=6.0, color="red")

    async def _on_handle(self, event: Any) -> None:
        client = event.client
        if client is None:
            return
        if event.phase == "end":
            if self._dragging == client.client_id:
                self._dragging = None
            self.driver.drag_end(self._who(client))
            return
        self._dragging = client.client_id
        h = event.target

        def drag(who: str, _e: Any) -> None:
            try:
                self.driver.drag(who, h.position, h.wxyz)
            except ArmctlError:
                self._dragging = None  # not this page's to drag: the handle goes back
                raise

        await self._wrap(drag)(event)

    def _go_to(self, pose: str) -> Callable[[str, Any], None]:
        """The click of the ``pose`` button (home, park)."""
        return lambda who, _e: self.driver.go(who, pose)

    def _on_slider(self, who: str, _event: Any) -> None:
        self._slider_moved = time.monotonic()
        self.driver.joints(who, [s.value / k for s, k in self.sliders])

    def _connected(self, client: Any) -> None:
        self.driver.seen(self._who(client))
        if self.password is None:
            return
        with client.gui.add_modal("armctl panel: password") as modal:
            field = client.gui.add_text("password", "")
            ok = client.gui.add_button("enter")

            @ok.on_click
            def _(_e: Any) -> None:
                if field.value == self.password:
                    self._authed.add(client.client_id)
                    modal.close()
                else:
                    self.driver.dropped.add("unauthorised", "wrong password")
                    self._tell(client, "wrong password", "try again")

    def _disconnected(self, client: Any) -> None:
        self._authed.discard(client.client_id)
        if self._dragging == client.client_id:
            self._dragging = None
        self.driver.disconnected(self._who(client))

    # ------------------------------------------------------------------ activities
    def _confirm_torque_off(self, client: Any, what: str, start: Callable[[str], None]
                            ) -> None:
        """The warning before torque goes off for ``what``; ``start`` runs on "yes"."""
        who = self._who(client)
        self.driver.claim(who)  # refused at once when another page drives
        with client.gui.add_modal(f"{what}: torque goes OFF") as modal:
            client.gui.add_markdown("Every servo goes limp: **support the arm** (it falls "
                                    "where it is raised) before you go on.")
            yes = client.gui.add_button("I hold the arm: torque off", color="orange")
            no = client.gui.add_button("cancel")

            @yes.on_click
            def _(_e: Any) -> None:
                modal.close()
                try:
                    start(who)
                except ArmctlError as exc:
                    self.driver.notice = f"{who}: {exc}"
                    self._tell(client, "refused", str(exc))

            @no.on_click
            def _(_e: Any) -> None:
                modal.close()

    def _start_calibration(self, who: str) -> None:
        d = self.driver
        path = self.cal_path.value
        lerobot = str(Path(path).with_suffix(".json")) if self.cal_lerobot.value else None
        eeprom = bool(self.cal_eeprom.value)
        d.start(who, lambda: CalibrationSweep(d.arm, d.cfg, path, lerobot=lerobot,
                                              eeprom=eeprom),
                torque_off=True, supported=bool(self.holding.value))

    def _calibration(self, step: str) -> None:
        act = self.driver.activity
        if not isinstance(act, CalibrationSweep):
            raise PageInputError("no calibration is running: start one first")
        getattr(act, step)()

    def _start_recording(self, who: str) -> None:
        d = self.driver
        path = self.rec_path.value
        d.start(who, lambda: HandRecording(d.arm, path), torque_off=True,
                supported=bool(self.holding.value))

    def _end_recording(self) -> None:
        act = self.driver.activity
        if isinstance(act, HandRecording):
            act.stop()

    def _start_playback(self, who: str) -> None:
        d = self.driver
        path, speed = self.rec_path.value, inputs.fraction(self.play_speed.value / 2.0,
                                                            "playback speed / 2") * 2.0
        d.start(who, lambda: Playback(d.arm, path, speed=speed))

    # ------------------------------------------------------------------ publishing
    def _publish_loop(self) -> None:
        rate, speed = publish_rate(getattr(self.driver.arm, "clock", None))

        def wait(seconds: float) -> bool:  # seconds of the rate's clock; True: closing
            return self._stop.wait(seconds / speed)

        while not self._stop.is_set():
            try:
                self.publish()
            except Exception as exc:  # the page must keep updating: show it, go on
                self.driver.notice = f"panel: page update failed: {type(exc).__name__}: {exc}"
            rate.sleep(wait)

    def present(self) -> np.ndarray:
        """The joints to draw: the activity's reading while one runs, else the jog's."""
        act = self.driver.activity
        q = getattr(act, "present", None) if act is not None else None
        return np.asarray(q if q is not None else self.driver.controller.snapshot.q)

    def publish(self) -> None:
        """One frame to every page: the arm, the handle, sliders, status, activity. One
        message batch: viser wakes its sender once per frame, not once per change."""
        with self.server.atomic():
            self._publish()
        self.frames += 1

    def _publish(self) -> None:
        snap = self.driver.controller.snapshot
        q = self.present()
        goal = snap.q_goal if self._dragging is not None else None
        drawn = (q.tobytes(), None if goal is None else goal.tobytes())
        if drawn != self._drawn:  # a still arm sends nothing
            self._drawn = drawn
            self.scene_frames += 1
            self.view.update(q, goal=goal)
            if self._dragging is None:
                T = np.asarray(self.chain.fk(q), dtype=float)
                self.handle.position = T[:3, 3]
                self.handle.wxyz = _wxyz(T[:3, :3])
        now = time.monotonic()
        # the controls follow at TEXT_HZ (each change re-lays out the page's control panel);
        # the 3D scene carries the state at PUBLISH_HZ
        if now - self._texted >= 1.0 / TEXT_HZ:
            self._texted = now
            if now - self._slider_moved > SLIDER_QUIET_S:
                for (s, k), v in zip(self.sliders, q):
                    value = float(np.clip(v * k, s.min, s.max))
                    if abs(value - s.value) >= 0.5:
                        s.value = round(value * 2.0) / 2.0
            self._set("head", self.head, self._head_text(snap))
            self._set("status", self.status, self._status_text(snap))
        act = self.driver.activity
        if isinstance(act, CalibrationSweep):
            self._set("cal", self.cal_view, calibration_html(act))
        if isinstance(act, HandRecording):
            self._plot(act)

    def _set(self, key: str, handle: Any, text: str) -> None:
        if self._texts.get(key) != text:
            self._texts[key] = text
            handle.content = text

    def _head_text(self, snap: JogSnapshot) -> str:
        d = self.driver
        driver = d.lease.owner or "nobody"
        state = " · **STOPPED** (resume to move)" if snap.stopped else ""
        return (f"**armctl panel** · {d.cfg.name} · `{snap.label}` · driven by {driver}"
                f"{state}")

    def _status_text(self, snap: JogSnapshot) -> str:
        d, stats = self.driver, self.loop.stats
        lines = [jog_view.header(snap, d.cfg.name, stats.rate_hz, stats.percentile(99) * 1e3,
                                 d.p.rate).plain,
                 jog_view.pose_text(snap),
                 jog_view.joint_table(snap, self.types).plain.rstrip("\n"),
                 jog_view.status_text(snap).plain]
        act = d.activity
        if act is not None:
            lines.append(f" {act.name.upper()} {act.status}")
        elif d.activity_done:
            lines.append(f" last activity: {d.activity_done}")
        if d.notice:
            lines.append(f" panel: {d.notice}")
        if d.dropped.total:
            lines.append(f" dropped page messages: {d.dropped.total} (last: {d.dropped.last})")
        return "```\n" + "\n".join(lines) + "\n```"

    def _plot(self, act: HandRecording) -> None:
        now = time.monotonic()
        if now - self._plotted < PLOT_EVERY_S or len(act.t) < 2:
            return
        self._plotted = now
        t = np.asarray(act.t, dtype=float)
        q = np.degrees(np.asarray(act.q, dtype=float))
        data = (t, *(q[:, i] for i in range(q.shape[1])))
        if self.plot is None:
            from viser import uplot

            series = (uplot.Series(label="t (s)"), *(uplot.Series(label=f"{n} (°)", stroke=c)
                      for n, c in zip(self.chain.joint_names, _COLOURS)))
            with self.server.gui.add_folder("recordings"):
                self.plot = self.server.gui.add_uplot(data, series, title="joints (°) vs s",
                                                      aspect=1.6)
        else:
            self.plot.data = data

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.view.close()


_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
            "#7f7f7f")


def calibration_html(act: CalibrationSweep) -> str:
    """Each joint's live range as a bar over one encoder turn (0 .. resolution - 1 ticks):
    the swept span in blue, the present position as a black line, and the seam (the turn's
    ends) red once the sweep has crossed it."""
    rows = [f"<div style='font:12px monospace'>{html.escape(act.status)}</div>"]
    for name, deg, present, lo, hi, turn in act.rows():
        def x(v: float, turn: int = turn) -> float:
            return 100.0 * min(max(v, 0.0), turn) / turn

        seam = lo < 0 or hi >= turn
        edge = "#d62728" if seam else "#999"
        rows.append(
            f"<div style='font:12px monospace'>{html.escape(name)}: {deg:.1f}° from zero, "
            f"ticks {present} [{lo} .. {hi}] of {turn}"
            f"{' · seam crossed' if seam else ''}</div>"
            "<svg width='100%' height='14' viewBox='0 0 100 14' preserveAspectRatio='none'>"
            "<rect x='0' y='3' width='100' height='8' fill='#eee'/>"
            f"<rect x='{x(lo):.2f}' y='3' width='{max(x(hi) - x(lo), 0.3):.2f}' height='8' "
            "fill='#1f77b4'/>"
            f"<rect x='{x(present % turn):.2f}' y='0' width='0.6' height='14' fill='#000'/>"
            f"<rect x='0' y='0' width='0.6' height='14' fill='{edge}'/>"
            f"<rect x='99.4' y='0' width='0.6' height='14' fill='{edge}'/></svg>")
    return "\n".join(rows)
