"""The live view serves its page on localhost, and a headless websocket client (speaking
viser's wire format) receives a scene holding the arm where fk says."""

from __future__ import annotations

import asyncio
import urllib.request

import numpy as np
import pytest
from viz_helpers import desk_arm

viser = pytest.importorskip("viser", reason="the live view is the [viz] extra (viser)")
websockets = pytest.importorskip("websockets")
zstandard = pytest.importorskip("zstandard")
msgspec = pytest.importorskip("msgspec")

from armctl.viz.live import LiveView  # noqa: E402


def _scene_messages(url: str) -> list[dict]:
    """Connect like the browser client does and decode what the server sends."""

    async def receive() -> list[bytes]:
        got: list[bytes] = []
        proto = [f"viser-v{viser.__version__}"]
        async with websockets.connect(url.replace("http", "ws"), subprotocols=proto,
                                      proxy=None) as ws:  # localhost: never via a proxy
            try:
                while True:
                    got.append(await asyncio.wait_for(ws.recv(), 1.0))
            except asyncio.TimeoutError:
                pass
        return got

    out: list[dict] = []
    for raw in asyncio.run(receive()):
        size = int.from_bytes(raw[:8], "little")
        n = int.from_bytes(raw[8:16], "little")
        inner = zstandard.ZstdDecompressor().decompress(raw[16 : 16 + n], max_output_size=size)
        out.extend(msgspec.msgpack.decode(inner)["messages"])
    return out


def test_live_view_serves_the_page_and_the_scene():
    chain = desk_arm()
    view = LiveView(chain, port=0)
    try:
        assert view.url.startswith("http://127.0.0.1:")
        assert view.server.get_host() == "127.0.0.1"
        direct = urllib.request.build_opener(urllib.request.ProxyHandler({}))
        html = direct.open(view.url + "/", timeout=5).read().decode()
        assert "<html" in html.lower()
        q = np.array([0.3, 0.5, -0.5, 0.2, 0.0])
        view.update(q, target=[0.2, 0.0, 0.1])
        msgs = _scene_messages(view.url)
    finally:
        view.close()
    names = {m.get("name") for m in msgs}
    for joint in chain.joint_names:
        assert f"/arm/{joint}" in names
    assert {"/arm/tool", "/table", "/target"} <= names
    # a revolute arm's links hang under the frame before each (moved with it, not resent)
    for node in ("/arm/base", *(f"/arm/{j}" for j in chain.joint_names)):
        assert f"{node}/link" in names
    tool_positions = [m["position"] for m in msgs
                      if m.get("name") == "/arm/tool" and m.get("type") == "SetPositionMessage"]
    np.testing.assert_allclose(tool_positions[-1], chain.fk(q)[:3, 3], atol=1e-9)


def test_live_view_follows_the_simulated_arm():
    from armctl.arm import Arm
    from armctl.clock import SimClock
    from armctl.viz.live import mirror

    arm = Arm.open("so101", "sim", clock=SimClock())
    view = LiveView(arm.chain, port=0)
    try:
        goal = arm.joints() + np.radians([15, -10, 10, 5, 0])
        arm.move_joints(goal, wait=True)
        q = mirror(view, arm, show_goal=True)
        np.testing.assert_allclose(q, goal, atol=np.radians(1.0))
        np.testing.assert_allclose(view.q, q)
        assert view._goal.visible
        np.testing.assert_allclose(view._tool.position, arm.chain.fk(q)[:3, 3], atol=1e-9)
    finally:
        view.close()
        arm.close()


def test_live_view_shows_a_jog_tick():
    from types import SimpleNamespace

    chain = desk_arm()
    view = LiveView(chain, port=0)
    try:
        q = np.array([0.1, 0.6, -0.8, 0.2, 0.0])
        goal = q + np.array([0.05, 0.0, 0.02, 0.0, 0.0])
        view.show_jog(SimpleNamespace(q=q, q_goal=goal))
        np.testing.assert_allclose(view.q, q)
        assert view._goal.visible and view._target.visible
        np.testing.assert_allclose(view._target.position, chain.fk(goal)[:3, 3], atol=1e-9)
        np.testing.assert_allclose(view._tool.position, chain.fk(q)[:3, 3], atol=1e-9)
    finally:
        view.close()
