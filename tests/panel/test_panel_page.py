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


def _status(panel, words: str) -> str:
    """The status text once it has ``words`` (the page refreshes it a few times a second)."""
    end = time.monotonic() + 30.0  # hang guard
    while words not in panel.page.status.content and time.monotonic() < end:
        time.sleep(0.02)
    return panel.page.status.content


def test_the_status_names_the_nearest_pair_and_its_distance(so101):
    text = _status(so101, "nearest")
    a, b, d = so101.driver.controller.snapshot.nearest
    m = re.search(r"nearest (.+?) / (.+?) (-?[\d.]+) mm", text)
    assert m, text
    assert (m.group(1), m.group(2)) == (a, b)
    assert float(m.group(3)) == pytest.approx(d * 1000.0, abs=0.1)


def test_an_arm_without_shapes_draws_none_and_names_no_pair():
    with open_panel("koch", http_port=0, clock=SimClock()) as p:
        if p.session.cfg.collision.links:
            pytest.skip("koch has collision shapes now: the so101 tests cover drawing them")
        p.loop.run_for(0.05)
        text = _status(p, " Hz of ")  # the status is up (its loop rate) ...
        assert not p.page.view.shapes
        assert " Hz of " in text and "nearest" not in text  # ... and names no pair
