"""The Textual jog app: keys in, the jog snapshot out. No control logic lives here.

Key events are turned into :class:`~armctl.jog.keymap.KeyAction` and queued on the controller
(``press`` only appends to a queue, so the UI never waits on the bus); the control loop runs in
its own thread at a fixed rate; the screen redraws from the latest snapshot at ``REFRESH_HZ``
(only the widgets whose content changed).
Ctrl+C / Ctrl+Q ask the controller for the exit policy and the app closes once it has run
(a second Ctrl+C while parking holds the arm where it is).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import ClassVar

from rich.text import Text
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.events import Key
from textual.widgets import Static

from armctl.jog import view
from armctl.jog.controller import JogController
from armctl.jog.keymap import HELP_TEXT, action_for
from armctl.jog.loop import JogLoop
from armctl.jog.terminal import guarded_driver

REFRESH_HZ = 10.0
GIL_SWITCH_INTERVAL = 0.001  # s


class JogApp(App[int]):
    """Full-screen jog UI for one controller + loop (the loop is started on mount)."""

    CSS = """
    Screen { overflow: hidden; layers: base overlay; }
    #help { display: none; layer: overlay; dock: top; offset: 2 1; width: auto;
            border: round $accent; padding: 0 1; background: $panel; }
    #help.shown { display: block; }
    #status { margin-top: 1; }
    """
    # priority: Textual would otherwise use Tab for focus and Ctrl+Q / Ctrl+C for itself
    BINDINGS: ClassVar = [
        Binding("ctrl+c", "safe_quit", "quit", priority=True, show=False),
        Binding("ctrl+q", "safe_quit", "quit", priority=True, show=False),
        Binding("tab", "jog_key('tab')", "mode", priority=True, show=False),
    ]
    ENABLE_COMMAND_PALETTE = False

    def __init__(self, controller: JogController, loop: JogLoop, *, name: str = "arm",
                 on_terminal_gone: Callable[[], None] | None = None) -> None:
        super().__init__()
        if on_terminal_gone is not None:  # a failed write says so instead of killing the UI
            self.driver_class = guarded_driver(self.driver_class, on_terminal_gone)
        self.controller = controller
        self.loop = loop
        self.arm_name = name
        self._types = tuple(controller.chain.joint_types)

    def compose(self) -> ComposeResult:
        self._w_header = Static(id="header")
        self._w_settings = Static(id="settings")
        self._w_pose = Static(id="pose")
        self._w_joints = Static(id="joints")
        self._w_status = Static(id="status")
        self._w_keys = Static(view.help_line(), id="keys")
        self._w_help = Static(HELP_TEXT, id="help")
        yield self._w_header
        yield self._w_settings
        yield self._w_pose
        yield self._w_joints
        yield self._w_status
        yield self._w_keys
        yield self._w_help

    def on_mount(self) -> None:
        # the control thread must get the GIL quickly while this thread renders: ask the
        # interpreter to switch threads after 1 ms instead of 5 (restored on unmount)
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, GIL_SWITCH_INTERVAL))
        if not self.loop.alive and not self.controller.finished:
            self.loop.start()
        self._last: dict[str, Text | str] = {}
        self._next_header = 0.0
        self.refresh_view()
        self.set_interval(1.0 / REFRESH_HZ, self.refresh_view)

    def on_unmount(self) -> None:
        sys.setswitchinterval(self._switch)

    def _show(self, widget: Static, content: Text | str) -> None:
        """Update ``widget`` only when its content changed (each update costs a re-render)."""
        key = widget.id or ""
        if self._last.get(key) != content:
            self._last[key] = content
            widget.update(content)

    def refresh_view(self) -> None:
        """Redraw from the latest snapshot; close the app once the exit policy has run."""
        s = self.controller.snapshot
        try:
            now = time.monotonic()
            if now >= self._next_header:  # loop statistics: twice a second is plenty
                self._next_header = now + 0.5
                st = self.loop.stats
                self._show(self._w_header, view.header(
                    s, self.arm_name, st.rate_hz, st.percentile(99) * 1000.0, self.loop.rate_hz))
            self._show(self._w_settings, view.settings_line(s))
            self._show(self._w_pose, view.pose_text(s))
            self._show(self._w_joints, view.joint_table(s, self._types))
            self._show(self._w_status, view.status_text(s))
        except Exception:  # a redraw racing teardown must not take the app (and terminal) down
            if self.is_running:
                raise
        if s.exit_done or self.loop.error is not None or (
                not self.loop.alive and self.controller.snapshot.exiting):
            self.exit(0 if self.loop.error is None else 1)

    def on_key(self, event: Key) -> None:
        action = action_for(event.key)
        if action is None:
            return
        event.stop()
        event.prevent_default()
        if action.kind == "help":
            self._w_help.toggle_class("shown")
        elif action.kind == "quit":
            self.action_safe_quit()
        else:
            self.controller.press(action)

    def action_jog_key(self, key: str) -> None:
        action = action_for(key)
        if action is not None:
            self.controller.press(action)

    def action_safe_quit(self) -> None:
        """Stop and run the exit policy (first press); hold at once and quit (second press)."""
        self.controller.request_exit()
        # no loop to run it: leave it to the caller's safety net (a stepped loop runs it on the
        # tick its caller runs next, and the app closes then, as with the loop thread)
        if not self.loop.alive and self.loop.clock is None:
            self.exit(0)
