#!/usr/bin/env python3
"""Benchmark the browser panel on the real-time simulator, through headless Chromium.

* drag to first goal packet: the mouse presses on the tool handle's arrow and moves past the
  drag threshold; the time from that pointer move (sent by Playwright) to the first goal
  packet that reaches the simulated servos (tapped on the device side of the wire:
  armctl.jog.wiretap), ``--drags`` times, each after the last drag's motion stopped;
* state while dragging: for ``--seconds`` the pointer keeps dragging; reported are the state
  frames the panel published per second, the websocket messages the page received per
  second, and the control loop's tick period p50 / p99 against its nominal period.

    python3 tools/bench_panel.py                    # so101, 20 drags, 3 s of dragging
    python3 tools/bench_panel.py --arm wx250s --drags 40 --seconds 5

Goals (issue 24): drag to first goal packet p99 <= 50 ms on loopback; 30 frames per second
of state on 2 cores while the control loop's p99 period stays within 1.5x nominal.
Needs viser, playwright and Debian's chromium (``--chromium`` to point elsewhere).
"""

from __future__ import annotations

import argparse
import shutil
import time

import numpy as np

W, H = 800, 560  # as the browser tests: Chromium renders in software here


def bench(arm: str, drags: int, seconds: float, chromium: str) -> dict:
    from playwright.sync_api import sync_playwright

    from armctl.jog.keymap import KeyAction
    from armctl.jog.wiretap import GoalTap
    from armctl.panel import open_panel
    from armctl.panel.pointer import START_PX, grab_handle

    tap = GoalTap()
    panel = open_panel(arm, http_port=0, sim_setup=tap.attach)
    d, c = panel.driver, panel.driver.controller
    c.press(KeyAction("set_speed", value=(1.0,)))
    arrived: list[float] = []  # when each drag message reached the panel (perf_counter s)
    drag = d.drag

    def timed_drag(*args, **kw):
        arrived.append(time.perf_counter())
        return drag(*args, **kw)

    d.drag = timed_drag
    out: dict = {"arm": arm, "rate": c.p.rate}
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=[
                "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
            page = browser.new_page(viewport={"width": W, "height": H})
            received: list[float] = []
            page.on("websocket", lambda ws: ws.on(
                "framereceived", lambda _f: received.append(time.perf_counter())))
            t_load = time.perf_counter()
            page.goto(panel.url)
            page.get_by_role("button", name="STOP").wait_for(timeout=120_000)
            out["load_s"] = time.perf_counter() - t_load
            time.sleep(1.0)
            camera = next(iter(panel.page.server.get_clients().values())).camera
            lat, server = [], []
            for i in range(drags):
                time.sleep(0.4 + 0.007 * (i % 3))  # the last drag's motion over; de-phase
                count = d.received["drag"]
                at, dirn = grab_handle(page, camera, panel.page.handle, panel.page.handle_size,
                                       (W, H), lambda n=count: d.received["drag"] > n)
                # the drag is on: one more pointer move, timed to its first goal packet
                time.sleep(0.3)  # the glide of the grab itself stopped (deadman)
                t0 = time.perf_counter()
                page.mouse.move(*(at + dirn * START_PX * (4 if i % 2 else -4)))
                t_end = t0 + 2.0
                while time.perf_counter() < t_end:
                    t = tap.first_after(t0)
                    if t is not None:
                        lat.append(t - t0)
                        msg = next((m for m in arrived if m >= t0), None)
                        if msg is not None and msg <= t:
                            server.append(t - msg)
                        break
                    time.sleep(0.0005)
                page.mouse.up()
            out["lat"], out["server"] = lat, server
            out["missed"] = drags - len(lat)
            # a sustained drag: frames out, messages in, the loop's period
            time.sleep(0.5)
            count = d.received["drag"]
            at, dirn = grab_handle(page, camera, panel.page.handle, panel.page.handle_size,
                                   (W, H), lambda: d.received["drag"] > count)
            stats = panel.loop.stats
            stats.periods.clear()
            stats.busy.clear()
            frames0, n_rx = panel.page.frames, len(received)
            t0 = time.perf_counter()
            k = 0
            while time.perf_counter() - t0 < seconds:
                k += 1
                page.mouse.move(*(at + dirn * 3.0 * np.sin(k / 10.0)))
                time.sleep(0.015)
            elapsed = time.perf_counter() - t0
            page.mouse.up()
            out["fps"] = (panel.page.frames - frames0) / elapsed
            out["rx_per_s"] = (len(received) - n_rx) / elapsed
            out["p50"] = stats.percentile(50) * 1e3
            out["p99"] = stats.percentile(99) * 1e3
            out["drags_per_s"] = (d.received["drag"] - count) / elapsed
            browser.close()
    finally:
        panel.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--arm", default="so101")
    ap.add_argument("--drags", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=3.0, help="sustained drag (s)")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    a = ap.parse_args()
    r = bench(a.arm, a.drags, a.seconds, a.chromium)
    lat = np.asarray(r["lat"], dtype=float) * 1e3
    nominal = 1e3 / r["rate"]
    print(f"panel of {r['arm']} on the real-time simulator, headless Chromium "
          f"(page loaded in {r['load_s']:.1f} s)")
    if lat.size:
        print(f"drag → first goal packet: p50 {np.percentile(lat, 50):.1f} ms  p99 "
              f"{np.percentile(lat, 99):.1f} ms  max {lat.max():.1f} ms  (n {lat.size}, missed "
              f"{r['missed']}; goal p99 <= 50 ms; the jog's key → packet: tools/bench_jog.py)")
    else:
        print(f"drag → first goal packet: no packet within 2 s ({r['missed']} drags)")
    srv = np.asarray(r["server"], dtype=float) * 1e3
    if srv.size:
        print(f"  of which armctl (drag message at the panel → packet): p50 "
              f"{np.percentile(srv, 50):.1f} ms  p99 {np.percentile(srv, 99):.1f} ms; the rest "
              "is Playwright → Chromium → websocket")
    print(f"while dragging ({r['drags_per_s']:.0f} drag messages/s): {r['fps']:.1f} state "
          f"frames/s published, {r['rx_per_s']:.0f} websocket messages/s received "
          f"(goal 30 frames/s); loop period p50 {r['p50']:.2f} ms  p99 {r['p99']:.2f} ms = "
          f"{r['p99'] / nominal:.2f}x of {nominal:.0f} ms (goal <= 1.5x)")


if __name__ == "__main__":
    main()
