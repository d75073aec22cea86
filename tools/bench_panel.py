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

* state while the arm moves: for about ``--seconds`` the arm goes park ↔ home (so it moves
  whatever rate the browser delivers drags at); reported are the scene frames the panel
  sent per second, those that reached the page's scene (message batches that move the
  tool's frame), the frames the page rendered and their render time, and the control
  loop's tick period p50 / p99 against its nominal period.

    python3 tools/bench_panel.py                    # so101, 10 drags, ~3 s of motion
    python3 tools/bench_panel.py --arm wx250s --drags 20 --seconds 5 --dpr 1
    python3 tools/bench_panel.py --gpu gpu          # composited as a browser with a GPU

Chromium here has no GPU: it draws on SwiftShader (a CPU implementation of one), and a frame
of the page costs it 100 ms of CPU and more (the renderer's JavaScript a few ms of that),
so the page's frame rate and the input events that wait for a frame follow the CPU it gets.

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
# how Chromium draws (no GPU here: SwiftShader, Chromium's CPU implementation of one, either way)
GPU_FLAGS = {
    # as the browser tests: WebGL on SwiftShader, the page composited in software (each
    # frame's canvas read back from the GPU process, the whole page drawn again on the CPU)
    "software": ["--use-gl=swiftshader", "--enable-unsafe-swiftshader"],
    # as a browser with a GPU: WebGL, raster and compositing all on the (SwiftShader) GPU
    "gpu": ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"],
}

# in the page, before viser's code: when input events are created and handled, when a drag
# message leaves for the websocket worker, and how long each animation frame's work takes
PAGE_PROBE = """
window.__armctl = {created: [], handled: [], posted: [], frames: [], states: 0};
// a state frame reached the page: a message batch moving the tool's frame
const onmsg = Object.getOwnPropertyDescriptor(Worker.prototype, 'onmessage');
Object.defineProperty(Worker.prototype, 'onmessage', {
  configurable: true,
  get() { return onmsg.get.call(this); },
  set(fn) {
    onmsg.set.call(this, (e) => {
      const d = e.data;
      if (d && d.type === 'message_batch' && d.messages.some(
        (m) => m.type === 'SetPositionMessage' && m.name === '/arm/tool')) __armctl.states += 1;
      return fn(e);
    });
  },
});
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


def _browser_cpu_s() -> float:
    """CPU seconds used so far by this process's Chromium GPU process and renderers (Linux
    /proc; 0 elsewhere): where a page's frame costs, since without a GPU it draws on the CPU."""
    if not os.path.isdir("/proc"):
        return 0.0
    parent = {}  # pid → the fields of its /proc stat after the name (ppid first)
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as f:
                parent[int(pid)] = f.read().rsplit(")", 1)[1].split()
        except OSError:  # gone meanwhile
            continue
    mine, total = {os.getpid()}, 0.0
    for _ in range(4):  # python → Playwright's driver → Chromium → its children
        mine |= {pid for pid, st in parent.items() if int(st[1]) in mine}
    for pid in mine - {os.getpid()}:
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read()
        except OSError:
            continue
        if b"--type=gpu-process" in cmd or b"--type=renderer" in cmd:
            st = parent[pid]  # utime, stime: fields 14 and 15 of the stat line
            total += (int(st[11]) + int(st[12])) / os.sysconf("SC_CLK_TCK")
    return total


def _first_after(times_ms: list[float], t0_s: float) -> float | None:
    """The first page time (ms since the epoch) at or after ``t0_s`` (s), in seconds."""
    return next((t / 1e3 for t in times_ms if t / 1e3 >= t0_s - 0.0005), None)


def bench(arm: str, drags: int, seconds: float, chromium: str, dpr: float | None,
          gpu: str = "software") -> dict:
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
    out: dict = {"arm": arm, "rate": c.p.rate, "parts": [[] for _ in PARTS], "lat": [],
                 "from_event": []}
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium,
                                         args=["--no-sandbox", *GPU_FLAGS[gpu]])
            page = browser.new_page(viewport={"width": W, "height": H})
            page.add_init_script(PAGE_PROBE)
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
                    out["from_event"].append(marks[-1] - marks[1])
            out["missed"] = drags - len(out["lat"])
            # a sustained move (park, then home: the arm moves whatever the browser sends):
            # scene frames out, state frames into the page, the page's frames, the loop
            time.sleep(0.5)
            stats = panel.loop.stats
            page.evaluate("() => { __armctl.frames = []; __armctl.states = 0; }")
            moving = 0.0
            sent = states = rendered = 0
            cpu = 0.0
            periods: list[float] = []
            for pose in ("park", "home") * 4:
                if moving >= seconds:
                    break
                c.press(KeyAction(pose))  # as the page's button (past the page's lease)
                c.press(KeyAction("confirm"))
                end = time.perf_counter() + 15.0  # hang guard
                while c.busy is None and time.perf_counter() < end:
                    time.sleep(0.005)
                stats.periods.clear()
                f0, t0, cpu0 = panel.page.scene_frames, time.perf_counter(), _browser_cpu_s()
                page.evaluate("() => { __armctl.frames = []; __armctl.states = 0; }")
                while c.busy is not None and time.perf_counter() < end:
                    time.sleep(0.01)
                probe = page.evaluate("() => [__armctl.states, __armctl.frames]")
                moving += time.perf_counter() - t0
                cpu += _browser_cpu_s() - cpu0
                sent += panel.page.scene_frames - f0
                states += probe[0]
                rendered += len(probe[1])
                out.setdefault("render_ms", []).extend(f[1] for f in probe[1])
                periods.extend(stats.periods)
            out["moving_s"] = moving
            out["fps"] = sent / moving
            out["page_states"] = states / moving
            out["page_fps"] = rendered / moving
            out["frame_cpu_ms"] = 1e3 * cpu / max(rendered, 1)
            p = np.asarray(periods, dtype=float) * 1e3
            out["p50"], out["p99"] = np.percentile(p, 50), np.percentile(p, 99)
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
    ap.add_argument("--seconds", type=float, default=3.0, help="motion watched (s, about)")
    ap.add_argument("--dpr", type=float, default=None,
                    help="render the page at this device pixel ratio (viser's ?fixedDpr=)")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    ap.add_argument("--gpu", choices=sorted(GPU_FLAGS), default="software",
                    help="how Chromium draws (see GPU_FLAGS; default: as the browser tests)")
    a = ap.parse_args()
    r = bench(a.arm, a.drags, a.seconds, a.chromium, a.dpr, a.gpu)
    lat = np.asarray(r["lat"], dtype=float) * 1e3
    nominal = 1e3 / r["rate"]
    load = os.getloadavg()[0]
    print(f"panel of {r['arm']} on the real-time simulator, headless Chromium (--gpu {a.gpu}, "
          f"dpr {a.dpr if a.dpr is not None else 'default'}), load average {load:.1f} on "
          f"{os.cpu_count()} cores; page loaded in {r['load_s']:.1f} s")
    print(f"drag → first goal packet:      {_pct(lat)}  (n {lat.size}, missed {r['missed']}; "
          "goal p99 <= 50 ms)")
    for name, part in zip(PARTS, r["parts"]):
        print(f"  {name:<29} {_pct(np.asarray(part, dtype=float) * 1e3)}")
    print("  (reference, no browser: the jog's key → goal packet, tools/bench_jog.py)")
    ev = np.asarray(r["from_event"], dtype=float) * 1e3
    print(f"the page's input event → goal packet: {_pct(ev)}  (parts 2-5: what a user meets "
          "without the test driver's part 1; the goal above counts part 1)")
    render = np.asarray(r.get("render_ms", []), dtype=float)
    print(f"while the arm moves (park ↔ home, {r['moving_s']:.1f} s): {r['fps']:.1f} scene "
          f"frames/s sent, {r['page_states']:.1f} reached the page's scene (goal 30 frames/s); "
          f"the page rendered {r['page_fps']:.1f} frames/s, each {_pct(render)} of JavaScript "
          f"and {r['frame_cpu_ms']:.0f} ms of CPU in Chromium's GPU process and renderer")
    print(f"control loop period p50 {r['p50']:.2f} ms  p99 {r['p99']:.2f} ms = "
          f"{r['p99'] / nominal:.2f}x of {nominal:.0f} ms (goal <= 1.5x)")


if __name__ == "__main__":
    main()
