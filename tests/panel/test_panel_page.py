"""The panel's page as the server builds it (no browser: the viser scene and the status the
pages are sent): collision shapes drawn on their frames, the nearest pair in the status."""

from __future__ import annotations

import re
import time

import pytest

pytest.importorskip("viser", reason="the panel needs the [viz] extra (viser)")

from armctl.clock import SimClock
from armctl.panel import open_panel


@pytest.fixture(scope="module")
def so101():
    p = open_panel("so101", http_port=0, clock=SimClock())
    p.loop.run_for(0.1)
    yield p
    p.close()


def _nodes(panel) -> list[str]:
    return [h.name for h in panel.page.view.shapes]


def test_the_collision_shapes_are_drawn_on_the_frames_that_carry_them(so101):
    cfg = so101.session.cfg
    assert cfg.collision.links  # so101 ships [[link]] shapes
    names = _nodes(so101)
    for n, link in enumerate(cfg.collision.links):
        parent = "/arm/base" if link.joint == "base" else f"/arm/{link.joint}"
        for k, _shape in enumerate(link.shapes):
            # under the frame's node: the page moves it with the joint, nothing sent per shape
            assert any(name.startswith(f"{parent}/collision{n}_{k}") for name in names), \
                (link.name, names)


def _status(panel, words: str, *, pattern: str | None = None) -> str:
    """The status text once it has ``words`` (or matches the regular expression ``pattern``;
    the page refreshes it a few times a second)."""
    end = time.monotonic() + 30.0  # hang guard

    def shown(text: str) -> bool:
        return words in text if pattern is None else re.search(pattern, text) is not None

    while not shown(panel.page.status.content) and time.monotonic() < end:
        time.sleep(0.02)
    return panel.page.status.content


def test_the_status_names_the_nearest_pair_and_its_distance(so101):
    text = _status(so101, "nearest")
    a, b, d = so101.driver.controller.snapshot.nearest
    m = re.search(r"nearest (.+?) / (.+?) (-?[\d.]+) mm", text)
    assert m, text
    assert (m.group(1), m.group(2)) == (a, b)
    assert float(m.group(3)) == pytest.approx(d * 1000.0, abs=0.1)


def _without_shapes(name: str, folder) -> str:
    """A shipped config with its [[link]] shapes and [collision] table left out (m)."""
    from armctl.config import load_config

    kept, skip = [], False
    for line in load_config(name).path.read_text().splitlines():
        if line.startswith("["):
            skip = line.strip() in ("[[link]]", "[collision]")
        if not skip:
            kept.append(line)
    path = folder / f"{name}_no_shapes.toml"
    path.write_text("\n".join(kept) + "\n")
    return str(path)


def test_an_arm_without_shapes_draws_none_and_names_no_pair(tmp_path):
    with open_panel(_without_shapes("koch", tmp_path), http_port=0, clock=SimClock()) as p:
        assert not p.session.cfg.collision.links
        p.loop.run_for(0.05)
        text = _status(p, " Hz of ")  # the status is up (its loop rate) ...
        assert not p.page.view.shapes
        assert " Hz of " in text and "nearest" not in text  # ... and names no pair


def test_the_status_line_shows_the_loop_the_joints_health_and_the_last_refusal(so101):
    c, d = so101.driver.controller, so101.driver
    # the first refresh may predate the loop's first periods ("loop -- Hz"): the next has them
    loop = r"loop \d+ Hz of 50 \(p99 [\d.]+ ms\)"
    text = _status(so101, "", pattern=loop)
    assert re.search(loop, text), text
    assert "°C" in text and "load" in text and "error" in text  # the joint table's columns
    assert so101.session.cfg.safety.table_z is not None
    assert re.search(r"table [\d.]+ mm below|AT TABLE", text), text  # the table distance
    for name in so101.session.cfg.joint_names:
        assert name in text
    d.stop("page 1")  # STOP, then a move: refused, and the page says why
    so101.loop.run_for(0.04)
    d.go("page 1", "park")
    so101.loop.run_for(0.04)
    assert c.last_refusal is not None and c.last_refusal.code == "STOPPED"
    text = _status(so101, "STOPPED (")
    assert f"STOPPED ({c.last_refusal.message})" in text
    d.resume("page 1")
    so101.loop.run_for(0.04)


def test_sliders_gripper_and_speed_drive_through_the_jog(so101):
    c, d = so101.driver.controller, so101.driver
    q0 = c.snapshot.q.copy()
    goal = q0.copy()
    goal[0] += 0.2  # rad: the base turns
    d.speed("page 1", 0.5)
    d.joints("page 1", goal)
    so101.loop.run_for(4.0)
    assert c.speed == pytest.approx(0.5)
    assert c.snapshot.q[0] == pytest.approx(goal[0], abs=0.01)
    d.gripper("page 1", 0.0)
    so101.loop.run_for(2.0)
    g = so101.session.cfg.gripper
    with so101.session.arm.motion.lock:  # the loop owns the bus: read between its ticks
        present = so101.session.arm.driver.read_gripper()
    assert present == pytest.approx(g.closed, abs=0.05 * abs(g.open - g.closed))


def test_a_5dof_arm_says_its_yaw_is_free_and_keeps_the_rotation_handle(so101):
    from armctl.panel.page import free_rotation_note

    assert so101.session.arm.chain.dof == 5
    assert "yaw is free" in free_rotation_note(5)
    assert "position only" in free_rotation_note(3)
    assert "position and orientation" in free_rotation_note(6)
    assert not so101.page.handle.disable_rotations  # pitch and roll are served


def test_the_calibration_view_marks_a_sweep_across_the_encoder_seam():
    """Each joint's live range over one turn; a range past either end of the turn (the
    0 / 4095 seam, unwrapped) is marked in red and in words."""
    from types import SimpleNamespace

    from armctl.panel.page import calibration_html

    act = SimpleNamespace(status="sweeping", rows=lambda: [
        ("shoulder_pan", 10.0, 4100, 3900, 4200, 4096),  # crossed the seam
        ("elbow_flex", -5.0, 2000, 1800, 2300, 4096)])   # did not
    html = calibration_html(act)
    pan, elbow = html.split("elbow_flex")
    assert "seam crossed" in pan and "#d62728" in pan
    assert "seam crossed" not in elbow and "#d62728" not in elbow
    assert "[3900 .. 4200] of 4096" in pan and "[1800 .. 2300] of 4096" in elbow


def test_a_panel_opened_with_a_password_asks_pages_for_it():
    with open_panel("so101", http_port=0, clock=SimClock(), password="sesame") as p:
        assert p.page.password == "sesame" and not p.page._authed


def test_the_publisher_is_paced_on_the_arms_clock_at_the_pages_frame_rate():
    """A Rate on the arm's clock, scaled by a simulator's speed (the pages get PUBLISH_HZ
    frames per wall second either way); a stepped clock is the jog loop's to advance."""
    from armctl.clock import RealTimeClock, WallClock
    from armctl.panel.page import PUBLISH_HZ, publish_rate

    fast = RealTimeClock(speed=4.0)
    rate, speed = publish_rate(fast)
    # 4 clock seconds a wall second: PUBLISH_HZ / 4 per clock second is PUBLISH_HZ per wall one
    assert rate.clock is fast and speed == 4.0 and rate.hz == pytest.approx(PUBLISH_HZ / 4.0)
    assert rate.hz * speed == pytest.approx(PUBLISH_HZ)
    for stepped_or_none in (SimClock(), None):
        rate, speed = publish_rate(stepped_or_none)
        assert isinstance(rate.clock, WallClock) and speed == 1.0 and rate.hz == PUBLISH_HZ


def test_the_publisher_never_advances_a_stepped_arm_clock(so101):
    clock = so101.session.arm.clock
    t0, frames = clock.now(), so101.page.frames
    end = time.monotonic() + 30.0  # hang guard
    while so101.page.frames < frames + 3 and time.monotonic() < end:
        time.sleep(0.02)
    assert so101.page.frames >= frames + 3  # the pages were sent frames ...
    assert clock.now() == t0  # ... and the arm's time stood still


def test_the_sweep_rows_turn_ticks_into_degrees_from_the_zero_pose():
    """The servo's degrees from the zero pose come from JointCalibration (the one ticks <->
    joint value scale), ticks shown as sampled (unwrapped past the seam)."""
    import math
    from types import SimpleNamespace

    from armctl.panel.calibration import CalibrationSweep
    from armctl.protocol.tables import get_model

    table = get_model("sts3215")
    step = math.degrees(table.radians_per_tick)
    sweep = object.__new__(CalibrationSweep)  # no arm: only what rows() reads
    sweep.session = SimpleNamespace(sweeps=[
        SimpleNamespace(spec=SimpleNamespace(name="pan"), table=table, zero_raw=4000),
        SimpleNamespace(spec=SimpleNamespace(name="lift"), table=table, zero_raw=2048),
        SimpleNamespace(spec=SimpleNamespace(name="not sampled"), table=table, zero_raw=0)])
    sweep.live = {"pan": (4100, 3900, 4200), "lift": (1948, 1900, 2300)}
    rows = sweep.rows()
    assert [r[0] for r in rows] == ["pan", "lift"]
    (_n, pan, *pan_ticks), (_m, lift, *lift_ticks) = rows
    assert pan == pytest.approx(100 * step) and pan_ticks == [4100, 3900, 4200, 4096]
    assert lift == pytest.approx(-100 * step) and lift_ticks == [1948, 1900, 2300, 4096]
