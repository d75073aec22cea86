#!/usr/bin/env python3
"""Benchmark the browser panel on the real-time simulator, through headless Chromium.

* drag to first goal packet: the mouse presses on the tool handle's arrow and moves past the
  drag threshold; then one more pointer move is timed to the first goal packet that reaches
  the simulated servos (tapped on the device side of the wire: armctl.jog.wiretap),
  ``--drags`` times, each after the last drag's motion stopped. The path is measured in parts
  (every time on the wall clock, which the page and this process share on one machine):

  1. Playwright's call → Chromium creates the input event (the test driver and the browser
     process: ``event.timeStamp``);
  2. event created → the page handles it (the renderer's main thread, busy rendering);
  3. handled → the drag message is posted to viser's websocket worker (the page's own code);
  4. posted → the panel has it (the worker, the websocket, viser's server);
  5. the panel has it → goal packet on the wire (armctl: the jog's IK, checks, the bus).

* state while dragging: for ``--seconds`` the pointer keeps dragging; reported are the state
  frames the panel published per second, the websocket messages the page received per
  second, the frames the page rendered and their render time, and the control loop's tick
  period p50 / p99 against its nominal period.

    python3 tools/bench_panel.py                    # so101, 10 drags, 3 s of dragging
    python3 tools/bench_panel.py --arm wx250s --drags 20 --seconds 5 --dpr 1

Goals (issue 24): drag to first goal packet p99 <= 50 ms on loopback; 30 frames per second
of state on 2 cores while the control loop's p99 period stays within 1.5x nominal.
Needs viser, playwright and Debian's chromium (``--chromium`` to point elsewhere).
"""

from __future__ import annotations

import argparse
import os
import shutil
import time

import numpy as np

W, H = 800, 560  # as the browser tests: Chromium renders in software here

# in the page, before viser's code: when input events are created and handled, when a drag
# message leaves for the websocket worker, and how long each animation frame's work takes
PAGE_PROBE = """
window.__armctl = {created: [], handled: [], posted: [], frames: []};
addEventListener('pointermove', (e) => {
  __armctl.created.push(performance.timeOrigin + e.timeStamp);
  __armctl.handled.push(performance.timeOrigin + performance.now());
}, {capture: true});
const post = Worker.prototype.postMessage;
Worker.prototype.postMessage = function (m, ...rest) {
  if (m && m.message && m.message.type === 'TransformControlsUpdateMessage')
    __armctl.posted.push(performance.timeOrigin + performance.now());
  return post.call(this, m, ...rest);
};
const raf = window.requestAnimationFrame.bind(window);
window.requestAnimationFrame = (cb) => raf((t) => {
  const s = performance.now(); cb(t); __armctl.frames.push([s, performance.now() - s]);
});
"""
PARTS = ("Playwright → input event", "event → page handler", "handler → websocket post",
         "post → panel (viser)", "panel → goal packet (armctl)")


def _first_after(times_ms: list[float], t0_s: float) -> float | None:
    """The first page time (ms since the epoch) at or after ``t0_s`` (s), in seconds."""
    return next((t / 1e3 for t in times_ms if t / 1e3 >= t0_s - 0.0005), None)


def bench(arm: str, drags: int, seconds: float, chromium: str, dpr: float | None) -> dict:
    from playwright.sync_api import sync_playwright

    from armctl.jog.keymap import KeyAction
    from armctl.jog.wiretap import GoalTap
    from armctl.panel import open_panel
    from armctl.panel.pointer import START_PX, grab_handle

    tap = GoalTap()
    panel = open_panel(arm, http_port=0, sim_setup=tap.attach)
    d, c = panel.driver, panel.driver.controller
    c.press(KeyAction("set_speed", value=(1.0,)))
    arrived: list[tuple[float, float]] = []  # (wall s, perf_counter s) of each drag message
    drag = d.drag

    def timed_drag(*args, **kw):
        arrived.append((time.time(), time.perf_counter()))
        return drag(*args, **kw)

    d.drag = timed_drag
    out: dict = {"arm": arm, "rate": c.p.rate, "parts": [[] for _ in PARTS], "lat": []}
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=[
                "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
            page = browser.new_page(viewport={"width": W, "height": H})
            page.add_init_script(PAGE_PROBE)
            received: list[float] = []
            page.on("websocket", lambda ws: ws.on(
                "framereceived", lambda _f: received.append(time.perf_counter())))
            t_load = time.perf_counter()
            page.goto(panel.url + ("" if dpr is None else f"?fixedDpr={dpr:g}"))
            page.get_by_role("button", name="STOP").wait_for(timeout=120_000)
            out["load_s"] = time.perf_counter() - t_load
            time.sleep(1.0)
            camera = next(iter(panel.page.server.get_clients().values())).camera
            for i in range(drags):
                time.sleep(0.4 + 0.007 * (i % 3))  # the last drag's motion over; de-phase
                count = d.received["drag"]
                at, dirn = grab_handle(page, camera, panel.page.handle, panel.page.handle_size,
                                       (W, H), lambda n=count: d.received["drag"] > n)
                time.sleep(0.3)  # the glide of the grab itself stopped (deadman)
                page.evaluate("() => { for (const k of ['created', 'handled', 'posted']) "
                              "__armctl[k] = []; }")
                w0, t0 = time.time(), time.perf_counter()
                page.mouse.move(*(at + dirn * START_PX * (4 if i % 2 else -4)))
                packet = None
                while time.perf_counter() < t0 + 5.0:  # hang guard
                    packet = tap.first_after(t0)
                    if packet is not None:
                        break
                    time.sleep(0.0005)
                probe = page.evaluate("() => __armctl")
                page.mouse.up()
                if packet is None:
                    continue
                out["lat"].append(packet - t0)
                msg = next((m for m in arrived if m[1] >= t0), None)
                marks = [w0, _first_after(probe["created"], w0),
                         _first_after(probe["handled"], w0), _first_after(probe["posted"], w0),
                         None if msg is None else msg[0],
                         None if msg is None else msg[0] + (packet - msg[1])]
                if None not in marks:
                    for k in range(len(PARTS)):
                        out["parts"][k].append(marks[k + 1] - marks[k])
            out["missed"] = drags - len(out["lat"])
            # a sustained drag: frames out, messages in, the page's frames, the loop's period
            time.sleep(0.5)
            count = d.received["drag"]
            at, dirn = grab_handle(page, camera, panel.page.handle, panel.page.handle_size,
                                   (W, H), lambda: d.received["drag"] > count)
            stats = panel.loop.stats
            stats.periods.clear()
            stats.busy.clear()
            page.evaluate("() => { __armctl.frames = []; }")
            frames0, n_rx, drags0 = panel.page.frames, len(received), d.received["drag"]
            t0 = time.perf_counter()
            k = 0
            while time.perf_counter() - t0 < seconds:
                k += 1
                page.mouse.move(*(at + dirn * 3.0 * np.sin(k / 10.0)))
                time.sleep(0.015)
            elapsed = time.perf_counter() - t0
            out["fps"] = (panel.page.frames - frames0) / elapsed
            out["rx_per_s"] = (len(received) - n_rx) / elapsed
            out["drags_per_s"] = (d.received["drag"] - drags0) / elapsed
            rendered = page.evaluate("() => __armctl.frames")
            page.mouse.up()
            out["page_fps"] = len(rendered) / elapsed
            out["render_ms"] = [f[1] for f in rendered]
            out["p50"] = stats.percentile(50) * 1e3
            out["p99"] = stats.percentile(99) * 1e3
            browser.close()
    finally:
        panel.close()
    return out


def _pct(ms: np.ndarray) -> str:
    return (f"p50 {np.percentile(ms, 50):7.1f} ms  p99 {np.percentile(ms, 99):7.1f} ms"
            if ms.size else "no sample")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--arm", default="so101")
    ap.add_argument("--drags", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=3.0, help="sustained drag (s)")
    ap.add_argument("--dpr", type=float, default=None,
                    help="render the page at this device pixel ratio (viser's ?fixedDpr=)")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    a = ap.parse_args()
    r = bench(a.arm, a.drags, a.seconds, a.chromium, a.dpr)
    lat = np.asarray(r["lat"], dtype=float) * 1e3
    nominal = 1e3 / r["rate"]
    load = os.getloadavg()[0]
    print(f"panel of {r['arm']} on the real-time simulator, headless Chromium (software WebGL, "
          f"dpr {a.dpr if a.dpr is not None else 'default'}), load average {load:.1f} on "
          f"{os.cpu_count()} cores; page loaded in {r['load_s']:.1f} s")
    print(f"drag → first goal packet:      {_pct(lat)}  (n {lat.size}, missed {r['missed']}; "
          "goal p99 <= 50 ms)")
    for name, part in zip(PARTS, r["parts"]):
        print(f"  {name:<29} {_pct(np.asarray(part, dtype=float) * 1e3)}")
    print("  (reference, no browser: the jog's key → goal packet, tools/bench_jog.py)")
    render = np.asarray(r["render_ms"], dtype=float)
    print(f"while dragging ({r['drags_per_s']:.1f} drag messages/s): {r['fps']:.1f} state frames/s "
          f"published, {r['rx_per_s']:.0f} websocket messages/s received (goal 30 frames/s); "
          f"the page rendered {r['page_fps']:.1f} frames/s, each {_pct(render)}")
    print(f"control loop period p50 {r['p50']:.2f} ms  p99 {r['p99']:.2f} ms = "
          f"{r['p99'] / nominal:.2f}x of {nominal:.0f} ms (goal <= 1.5x)")


if __name__ == "__main__":
    main()
