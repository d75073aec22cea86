"""The panel in a real browser: headless Chromium (Debian's), driven by Playwright.

One Chromium for the module; one panel (so101 on the simulator, on a stepped clock: the
control loop ticks only when a test says so, so every timing below is exact whatever the
machine's speed) and one page, shared by the tests: drag, STOP, screenshot, calibration
sweep, the password gate, and last (it closes the page), closing the page in the middle of
a drag. Each test first brings the arm to a known state, so any of them runs alone.
Real-time waits are hang guards only, on conditions (never a fixed sleep). Everything
talks to 127.0.0.1.

The pages render with ``?fixedDpr=0.5`` (half the pixels: Chromium renders WebGL in software
here; the tests look at the page's behaviour, and the screenshot only at its not being blank).
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import time

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
_MISSING = [why for found, why in (
    (importlib.util.find_spec("viser") is not None, "the [viz] extra (viser)"),
    (importlib.util.find_spec("playwright") is not None, "playwright (the test extra)"),
    (CHROMIUM is not None, "Debian's chromium (apt-get install chromium)")) if not found]
if _MISSING:
    # CI installs all three (.ci/run: the test extra, and chromium with tmux): there a missing
    # one is a failure, not a skip that would leave the panel untested; elsewhere the tests
    # say what to install
    if os.environ.get("CI"):
        pytest.fail(f"CI must install {', '.join(_MISSING)} for the panel's browser tests",
                    pytrace=False)
    pytest.skip(f"browser tests need {', '.join(_MISSING)}", allow_module_level=True)
from playwright import sync_api  # noqa: E402

from armctl.cli.sim_cmds import control_joints  # noqa: E402
from armctl.clock import SimClock  # noqa: E402
from armctl.jog.keymap import KeyAction  # noqa: E402
from armctl.panel import open_panel  # noqa: E402
from armctl.panel.pointer import grab_handle  # noqa: E402
from armctl.sim.control import SimControl  # noqa: E402

pytestmark = pytest.mark.slow
HANG_GUARD = 60.0  # s of real time: a page on a loaded 2-core machine loads slowly
W, H = 800, 560  # small: the browser renders in software


def until(cond, what: str, timeout: float = HANG_GUARD) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"hang guard: {what} not within {timeout:g} s")
        time.sleep(0.01)


QUERY = "?fixedDpr=0.5"  # see the module doc


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
        yield b
        b.close()


def _open_page(browser, panel):
    """A page on ``panel``, loaded and connected."""
    seen = set(panel.page.server.get_clients())
    pg = browser.new_page(viewport={"width": W, "height": H})
    pg.goto(panel.url + QUERY)
    pg.get_by_role("button", name="STOP").wait_for(timeout=HANG_GUARD * 1000)
    until(lambda: set(panel.page.server.get_clients()) - seen, "the page connected")
    return pg


@pytest.fixture(scope="module")
def panel(tmp_path_factory):
    p = open_panel("so101", http_port=0, clock=SimClock())
    p.tmp = tmp_path_factory.mktemp("panel")
    yield p
    p.close()


@pytest.fixture(scope="module")
def page(browser, panel):
    pg = _open_page(browser, panel)
    yield pg
    if not pg.is_closed():
        pg.close()


def _ready(panel) -> None:
    """A known start: no activity, not stopped, torque on, nobody driving, standing still."""
    d, c = panel.driver, panel.driver.controller
    if d.activity is not None:
        d.activity.stop()
        _tick(panel, 0.04)
    if d.lease.owner is not None:
        d.lease.release(d.lease.owner)
    c.press(KeyAction("halt"))
    if c.stopped:
        c.press(KeyAction("resume"))
    if not c.torque_on:
        c.press(KeyAction("torque"))
    panel.page.holding.value = False  # "I am holding the arm" unticked
    _tick(panel, 0.1)
    assert not c.stopped and c.torque_on and c.busy is None, c.status_message


def _camera(panel):
    client = max(panel.page.server.get_clients().values(), key=lambda c: c.client_id)
    return client.camera


def _tick(panel, seconds: float = 0.04) -> None:
    panel.loop.run_for(seconds)


def ticking_until(panel, cond, what: str) -> None:
    """Tick the loop (20 ms at a time) until ``cond()``: a page request arrives whenever the
    browser sends it, and takes effect at the next tick."""
    until(lambda: _tick(panel, 0.02) is None and cond(), what)


def _grab(panel, pg):
    """Press on one of the handle's arrows and start dragging it (by pointer events)."""
    before = panel.driver.received["drag"]
    return grab_handle(pg, _camera(panel), panel.page.handle, panel.page.handle_size, (W, H),
                       lambda: panel.driver.received["drag"] > before)


def _drag(panel, pg, at, d, steps: int, px: float = 24.0):
    """Keep dragging: one pointer move, then 120 ms of control ticks (within the deadman's
    150 ms, as a pointer moving on and on keeps it alive) per step."""
    for k in range(1, steps + 1):
        before = panel.driver.received["drag"]
        pg.mouse.move(*(at + d * px * k))
        until(lambda b=before: panel.driver.received["drag"] > b, "the next drag message")
        _tick(panel, 0.12)
    return at + d * px * steps


def test_dragging_the_handle_moves_the_simulated_arm_after_it(panel, page):
    _ready(panel)
    c = panel.driver.controller
    c.press(KeyAction("set_speed", value=(1.0,)))  # the config's cap
    _tick(panel, 0.1)
    start = c.snapshot.pose[:3, 3].copy()
    at, d = _grab(panel, page)
    _drag(panel, page, at, d, 3)
    aimed = np.asarray(c._aim, dtype=float)[:3, 3]
    page.mouse.up()
    _tick(panel, 2.0)
    end = c.snapshot.pose[:3, 3]
    assert np.linalg.norm(end - start) > 0.005  # it moved (at least 5 mm) ...
    # ... toward where the handle was let go, along the dragged arrow
    assert np.linalg.norm(aimed - end) < np.linalg.norm(aimed - start) - 0.004
    assert panel.driver.dropped.total == 0 and c.last_refusal is None, c.last_refusal


def test_stop_on_the_page_ends_motion_and_latches_until_resume(panel, page):
    _ready(panel)
    c = panel.driver.controller
    page.get_by_role("button", name="park").click()
    ticking_until(panel, lambda: c.busy is not None, "the park move started")
    _tick(panel, 0.2)
    assert c.busy is not None  # still on its way
    page.get_by_role("button", name="STOP").click()
    ticking_until(panel, lambda: c.stopped, "the STOP arrived")
    sent = c.goals_sent
    _tick(panel, 0.2)
    q = c.snapshot.q.copy()
    _tick(panel, 0.5)
    assert c.goals_sent == sent and c.busy is None
    assert np.allclose(c.snapshot.q, q, atol=1e-3)  # standing still
    page.get_by_role("button", name="park").click()  # latched: refused until resume
    ticking_until(panel, lambda: c.last_refusal is not None
          and c.last_refusal.code == "STOPPED", "the refusal")
    assert c.goals_sent == sent
    page.get_by_role("button", name="resume").click()
    ticking_until(panel, lambda: not c.stopped, "resume")


def _scene_pixels(page, path) -> tuple[float, float]:
    """(grey-level spread, share of dark pixels) of the 3D view in a screenshot."""
    from PIL import Image

    page.screenshot(path=str(path))
    img = np.asarray(Image.open(path).convert("L"), dtype=float)
    scene = img[:, : int(W * 0.6)]  # left of the control panel: the 3D view
    return float(scene.std()), float(np.mean(scene < 128))


def test_a_screenshot_of_the_page_shows_the_arm(panel, page):
    until(lambda: panel.page.frames > 3, "published frames")
    _tick(panel, 0.1)
    shot = panel.tmp / "panel.png"
    shown = []

    def drawn() -> bool:  # the scene fades in: look until it shows (hang guard)
        shown.append(_scene_pixels(page, shot))
        return shown[-1][0] > 10.0 and shown[-1][1] > 0.002  # lines drawn, not blank

    until(drawn, f"a screenshot that is not blank (last: spread, dark = {shown[-1:]})")


def test_the_calibration_sweep_with_the_simulators_hand(panel, page):
    _ready(panel)
    c, arm = panel.driver.controller, panel.session.arm
    hand = SimControl(arm.sim.bus, control_joints(panel.session.cfg, arm.sim))
    out = panel.tmp / "so101-cal.toml"
    page.get_by_text("calibrate", exact=True).click()  # open the folder
    panel.page.cal_path.value = str(out)  # the page's fields, as a user fills them
    panel.page.cal_lerobot.value = True
    panel.page.holding.value = True  # so101 starts raised: unticked, torque off is refused
    page.get_by_role("button", name="start calibration (torque OFF)").click()
    page.get_by_role("button", name="I hold the arm: torque off").click()  # the warning
    ticking_until(panel, lambda: getattr(panel.driver.activity,
                                                                "stage", "") == "zero",
          "calibration waiting for the zero pose")
    assert not c.torque_on
    names = [j.name for j in panel.session.cfg.joints]
    for n in names:  # a hand can turn a servo only with its torque off
        assert hand.execute(f"hand {n} 0deg").startswith("ok")
    page.get_by_role("button", name="zero pose here").click()
    ticking_until(panel, lambda: panel.driver.activity.stage == "sweep",
          "the sweep")
    grip = panel.session.cfg.gripper
    for k, deg in enumerate((-30, -60, -30, 0, 30, 60, 30, 0)):
        for n in names:
            assert hand.execute(f"hand {n} {deg}deg").startswith("ok")
        hand.execute(f"hand {grip.name} {grip.limits[k % 2]}")
        _tick(panel, 0.06)
    until(lambda: "seam" in panel.page.cal_view.content or "ticks" in
          panel.page.cal_view.content, "the live ranges drawn")
    assert all(n in panel.page.cal_view.content for n in names)
    page.get_by_role("button", name="finish and write").click()
    ticking_until(panel, lambda: panel.driver.activity is None,
          "the calibration written")
    text = out.read_text(encoding="utf-8")
    assert all(f"[joints.{n}]" in text for n in names), text
    lerobot = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
    assert set(names) <= set(lerobot)
    # the sweep was 120 degrees wide on every joint: the ranges say so (STS3215: 4096/turn)
    ranges = [lerobot[n]["range_max"] - lerobot[n]["range_min"] for n in names]
    assert all(abs(r - 4096 / 3) < 20 for r in ranges), ranges
    assert "calibration written" in panel.driver.activity_done
    # EEPROM not ticked: the servos' homing offsets are untouched (and the arm may move on)
    assert all(arm.sim.bus.servo(i).get("homing_offset") == 0
               for i in panel.session.cfg.servo_ids())
    assert not panel.driver.locked


def test_the_password_gate_lets_nothing_drive_without_the_password(panel, page):
    """A panel with a password (``--allow-remote --password-file``; the module's panel is
    given one here, and its page is asked for it as a page is when it connects, which saves
    a second page load): a page that has not entered it drives nothing, even when it gets
    past the password box; a wrong one is refused; the right one lets it drive."""
    _ready(panel)
    d, c, pp = panel.driver, panel.driver.controller, panel.page
    client = max(pp.server.get_clients().values(), key=lambda k: k.client_id)
    pp.password = "sesame"
    try:
        pp._connected(client)  # the password box, as on connecting
        page.get_by_text("armctl panel: password").wait_for(timeout=HANG_GUARD * 1000)
        _tick(panel, 0.1)
        sent, refused = c.goals_sent, d.dropped.by_kind["unauthorised"]
        # past the box: the page's own park button, clicked under it
        page.locator("button", has_text="park").first.dispatch_event("click")
        ticking_until(panel, lambda: d.dropped.by_kind["unauthorised"] > refused,
                      "the unauthorised click refused")
        _tick(panel, 0.3)
        assert c.goals_sent == sent and c.busy is None and d.lease.owner is None
        box = page.get_by_role("dialog").get_by_role("textbox")
        box.fill("open up", timeout=HANG_GUARD * 1000)
        page.get_by_role("dialog").get_by_role("button", name="enter").click()
        ticking_until(panel, lambda: d.dropped.by_kind["unauthorised"] > refused + 1,
                      "the wrong password refused")
        assert "wrong password" in d.dropped.last and not pp._authed
        assert page.get_by_text("armctl panel: password").is_visible()  # still asked
        box.fill("sesame", timeout=HANG_GUARD * 1000)
        page.get_by_role("dialog").get_by_role("button", name="enter").click()
        until(lambda: pp._authed, "the password accepted")
        page.get_by_role("button", name="park").click()
        ticking_until(panel, lambda: c.busy is not None, "the park move started")
        assert d.lease.owner is not None and c.goals_sent > sent
    finally:
        pp.password = None
        pp._authed.clear()


def test_closing_the_page_mid_drag_leaves_the_arm_holding(panel, page):
    """Last: it closes the module's page."""
    _ready(panel)
    c = panel.driver.controller
    c.press(KeyAction("home"))
    c.press(KeyAction("confirm"))
    _tick(panel, 4.0)  # home, where the handle is easy to grab
    at, d = _grab(panel, page)
    _drag(panel, page, at, d, 2)
    assert panel.driver.lease.owner is not None
    page.close()  # mid-drag: the pointer is still down
    until(lambda: panel.driver.lease.owner is None, "the page's disconnect")
    _tick(panel, c.p.period + c.p.safety.command_timeout)  # one tick + 150 ms
    sent = c.goals_sent
    _tick(panel, 0.3)
    q = c.snapshot.q.copy()
    _tick(panel, 0.5)
    assert c.goals_sent == sent
    assert np.allclose(c.snapshot.q, q, atol=1e-3) and c.torque_on  # holding
