#!/usr/bin/env python3
"""Benchmark the remote link on loopback, side by side with the same work on a local Arm.

The served arm runs in a child process (`ArmServer` on the real-time simulator, listening on
127.0.0.1 with scouting off); this process is the client. Goal packets are timestamped on
the device side of the simulated wire (armctl.jog.wiretap) with ``time.perf_counter`` (the
system's monotonic clock, the same in both processes on Linux). It prints:

* command -> first goal packet: ``move_joints(..., wait=False)`` called here until the
  first goal packet reaches the simulated servos (median, p99 over ``--moves`` moves);
* state rate: how many state messages per second arrive here while the served arm is
  idle, and their interval (p50, p99, max), at 50 and 100 Hz; locally, the control loop's
  tick rate during a move (there is nothing to send);
* watchdog reaction: the client streams, then goes silent (heartbeat and targets stop);
  time from its last message to the hold packet, against the stated watchdog time;
* load: one driver streams while ``--watchers`` clients (another process) watch the state
  and read the joints, and then while a hostile process sends malformed messages on every
  key as fast as it can: the server's own control periods (time between its ticks,
  p50 / p99 / max) and how often its publishing thread put a state on the link (with the
  states it dropped for a newer one), side by side with the driver alone, and the machine's
  load average (it is shared: a figure measured under load says so).

    python3 tools/bench_remote.py                       # so101, 50 and 100 Hz
    python3 tools/bench_remote.py --rates 100 --moves 50 --silences 10
    python3 tools/bench_remote.py --rates 50 --only load --watching 20

Goals: remote adds under 2 ms median to a command and holds the loop rate (issue 14); the
watchdog holds the arm at its stated time, at most one control period late; with 20
watchers, or under a flood of malformed messages, the control period's p99 stays within
1.5x the period (issue 26).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def _config(name: str, rate: float):
    from armctl.config import load_config
    from armctl.jog.session import _with_rate

    return _with_rate(load_config(name), rate)


# --------------------------------------------------------------------------- the served side
def child(config: str, rate: float, endpoint: str) -> None:
    """Serve the arm with a goal tap; on "dump" print the tap's times as JSON; "quit" ends."""
    import logging

    from armctl.arm import Arm
    from armctl.jog.wiretap import GoalTap
    from armctl.remote import ArmServer

    logging.getLogger("armctl.remote").setLevel(logging.ERROR)  # the silences are on purpose
    tap = GoalTap()
    published: list[float] = []
    with Arm.open(_config(config, rate), port="sim", sim_setup=tap.attach) as arm, \
            ArmServer(arm, listen=endpoint) as server:
        # when the control loop ran each period, and its thread's CPU time then (it hands
        # the state to the publishing thread, see outbox; an armctl without one has tick())
        name = "_tick" if hasattr(server, "_tick") else "tick"
        tick = getattr(server, name)
        ticked: list[tuple[float, float]] = []

        def timed() -> Any:
            ticked.append((time.perf_counter(), time.thread_time()))
            return tick()

        setattr(server, name, timed)
        put = server._publisher.put

        def sent(message: bytes) -> None:  # when the publishing thread put each state
            published.append(time.perf_counter())
            put(message)

        server._publisher = type("Timed", (), {"put": staticmethod(sent),
                                               "undeclare": server._publisher.undeclare})()
        print(json.dumps({"ready": True, "watchdog": server.watchdog}), flush=True)
        for line in sys.stdin:
            if line.strip() == "dump":
                print(json.dumps({"times": tap.times[-5000:]}), flush=True)
            elif line.strip() == "published":
                print(json.dumps({"times": published[-20000:]}), flush=True)
            elif line.strip() == "ticked":
                print(json.dumps({"times": ticked[-20000:]}), flush=True)
            elif line.strip() == "stale":  # states the publisher dropped for a newer one
                outbox = getattr(server, "_outbox", None)
                print(json.dumps({"times": [0 if outbox is None else outbox.stale]}), flush=True)
            elif line.strip() == "cpu":  # this process's CPU time (s): a figure load cannot skew
                print(json.dumps({"times": [time.process_time()]}), flush=True)
            elif line.strip() == "quit":
                break


class Child:
    def __init__(self, config: str, rate: float) -> None:
        self.endpoint = _free_endpoint()
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--child", config, str(rate), self.endpoint],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=ROOT)
        hello = json.loads(self.proc.stdout.readline())
        self.watchdog = float(hello["watchdog"])

    def times(self, what: str = "dump") -> list[float]:
        self.proc.stdin.write(what + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())["times"]

    def close(self) -> None:
        self.proc.stdin.write("quit\n")
        self.proc.stdin.flush()
        self.proc.wait(30)


def _first_after(times: list[float], t: float) -> float | None:
    return next((x for x in times if x >= t), None)


def _stats(xs: list[float]) -> tuple[float, float, float]:
    a = np.asarray(xs, dtype=float)
    return float(np.median(a)), float(np.percentile(a, 99)), float(np.max(a))


# --------------------------------------------------------------------------- measurements
def _move_once(arm, q0: np.ndarray, k: int) -> float:
    q = q0.copy()
    q[0] += 0.01 if k % 2 == 0 else 0.0
    time.sleep(0.05)  # idle between moves: the command finds the arm at rest
    t = time.perf_counter()
    arm.move_joints(q, speed=1.0, wait=False).wait()
    return t


def command_latency(config: str, rate: float, n: int) -> tuple[list[float], list[float]]:
    """Local and remote moves interleaved, so both see the same load on the machine."""
    from armctl.arm import Arm
    from armctl.jog.wiretap import GoalTap
    from armctl.remote import connect

    tap = GoalTap()
    local_starts: list[float] = []
    remote_starts: list[float] = []
    served = Child(config, rate)
    try:
        with Arm.open(_config(config, rate), port="sim", sim_setup=tap.attach) as local, \
                connect(served.endpoint, arm=config) as remote:
            q_local, q_remote = local.joints(), remote.joints()
            local.move_joints(q_local, speed=1.0)  # warm up (first planning imports)
            remote.move_joints(q_remote, speed=1.0)
            for k in range(n):
                local_starts.append(_move_once(local, q_local, k))
                remote_starts.append(_move_once(remote, q_remote, k))
            local_times = list(tap.times)
        remote_times = served.times()
    finally:
        served.close()
    return ([_first_after(local_times, t) - t for t in local_starts],
            [_first_after(remote_times, t) - t for t in remote_starts])


def state_rate(config: str, rate: float, seconds: float) -> tuple[list[float], list[float]]:
    from armctl.arm import Arm
    from armctl.remote import connect

    ticks: list[float] = []
    with Arm.open(_config(config, rate), port="sim") as arm:
        arm.on_tick = lambda _r: ticks.append(time.perf_counter())
        q = arm.joints().copy()
        q[0] += 0.2
        arm.move_joints(q, duration=seconds)
    served = Child(config, rate)
    arrivals: list[float] = []
    try:
        with connect(served.endpoint, arm=config) as arm:
            arm.last_state()
            seen = arm.last_state().seq
            t_end = time.perf_counter() + seconds
            while time.perf_counter() < t_end:  # poll the latest state: one arrival per seq
                arm._state_event.clear()
                arm._state_event.wait(0.1)
                st = arm._latest
                if st is not None and st["seq"] != seen:
                    seen = st["seq"]
                    arrivals.append(arm._latest_at)
    finally:
        served.close()
    return list(np.diff(ticks)), list(np.diff(arrivals))


def watchdog_reaction(config: str, rate: float, n: int) -> tuple[float, list[float]]:
    from armctl.remote import connect

    served = Child(config, rate)
    reactions = []
    try:
        for _ in range(n):
            arm = connect(served.endpoint, arm=config)
            target = np.asarray(arm.joints(), dtype=float)
            target[0] += 0.5
            t_end = time.perf_counter() + 0.3
            while time.perf_counter() < t_end:
                arm.stream_goal(target, speed=0.2)
                time.sleep(1.0 / rate)
            arm._beat_stop.set()  # the client goes silent: no heartbeat, no target
            arm._beat.join()
            arm.stream_goal(target, speed=0.2)
            t_last = time.perf_counter()
            time.sleep(served.watchdog + 0.5)
            hold = [t for t in served.times() if t > t_last]
            reactions.append(hold[-1] - t_last)  # the last goal packet is the hold
            arm.close()
            arm2 = connect(served.endpoint, arm=config)
            arm2.move_joints(target - [0.5, 0, 0, 0, 0], speed=1.0)
            arm2.close()
    finally:
        served.close()
    return served.watchdog, reactions


# --------------------------------------------------------------------------- load
def watchers(config: str, endpoint: str, n: int, seconds: float) -> None:
    """``n`` clients that watch: the latest state at 10 Hz each, the joints once a second."""
    from armctl.remote import connect

    arms = [connect(endpoint, arm=config, timeout=10.0) for _ in range(n)]
    print("watching", flush=True)
    t0, cpu0 = time.monotonic(), time.process_time()
    t_end = t0 + seconds
    k = 0
    while time.monotonic() < t_end:
        for arm in arms:
            arm.last_state()
            if k % 10 == 0:
                arm.joints()
        k += 1
        time.sleep(0.1)
    print(json.dumps({"cpu": (time.process_time() - cpu0) / (time.monotonic() - t0)}),
          flush=True)
    for arm in arms:
        arm.close()


def hostile(config: str, endpoint: str, seconds: float) -> None:
    """Malformed messages on every key as fast as one process sends them (seeded)."""
    import zenoh

    from armctl.remote import keys
    from armctl.remote.link import open_session

    rng = np.random.default_rng(26)
    session = open_session(connect=[endpoint])
    junk = [b"not json", b"[1, 2]", b'{"client": "x", "joints": [NaN, 0, 0, 0, 0]}',
            b'{"client": "x", "position": [0.2, 0, 0.1], "pitch": NaN}',
            b'{"client": "x", "pose": [1, 2, 3]}', b'{"client": 5}', b'{"kwargs": [1, 2]}',
            b"[" * 5000, b"x" * 100_000]
    where = [keys.target(config), keys.alive(config), keys.state(config),
             keys.command(config, "move_joints"), keys.command(config, "joints"),
             keys.command(config, "stop"), keys.info(config)]
    print("sending", flush=True)
    sent = 0
    t0, cpu0 = time.monotonic(), time.process_time()
    t_end = t0 + seconds
    while time.monotonic() < t_end:
        key = where[int(rng.integers(len(where)))]
        payload = junk[int(rng.integers(len(junk)))]
        if "/cmd/" in key or key.endswith("/info"):
            session.get(key, payload=payload, timeout=1.0, handler=lambda _r: None)
        else:
            session.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)
        sent += 1
        time.sleep(0.0005)
    print(json.dumps({"cpu": (time.process_time() - cpu0) / (time.monotonic() - t0),
                      "sent": sent / (time.monotonic() - t0)}), flush=True)
    session.close()


@dataclass
class Load:
    """One load run: the server's control periods and state intervals (s), the states its
    publishing thread dropped for a newer one, and the share of one core it used."""

    periods: list[float]
    sent: list[float]
    stale: int
    cpu: float
    tick_cpu: list[float]  # the control thread's CPU time per period (s): load skews it little


def load(config: str, rate: float, seconds: float, n_watchers: int) -> dict[str, Load]:
    """The server's control periods while one client streams, how often it put a state on
    the link, and the share of one core the server used: alone, with ``n_watchers``
    watching clients, and under a flood of malformed messages."""
    from armctl.remote import connect

    served = Child(config, rate)
    out: dict[str, Load] = {}
    try:
        with connect(served.endpoint, arm=config) as arm:
            q0 = np.asarray(arm.joints(), dtype=float)
            for label, helper in (("driver alone", None),
                                  (f"driver + {n_watchers} watchers", "--watchers"),
                                  ("driver + malformed flood", "--hostile")):
                proc = None
                if helper is not None:
                    proc = subprocess.Popen(
                        [sys.executable, __file__, helper, config, served.endpoint,
                         str(n_watchers), str(seconds + 2.0)],
                        stdout=subprocess.PIPE, text=True, cwd=ROOT)
                    proc.stdout.readline()  # connected
                cpu0 = served.times("cpu")[0]
                stale0 = served.times("stale")[0]
                t0 = time.perf_counter()
                while time.perf_counter() < t0 + seconds:
                    wave = 0.2 * np.sin(2.0 * (time.perf_counter() - t0))
                    arm.stream_goal(q0 + np.array([wave, 0, 0, 0, 0])[:arm.dof], speed=1.0)
                    time.sleep(1.0 / rate)
                t1 = time.perf_counter()
                cpu = (served.times("cpu")[0] - cpu0) / (t1 - t0)
                ran = [(t, c) for t, c in served.times("ticked") if t0 <= t <= t1]
                ticks = [t for t, _ in ran]
                sent = [t for t in served.times("published") if t0 <= t <= t1]
                stale = served.times("stale")[0] - stale0
                helper_says = ""
                if proc is not None:
                    said = json.loads(proc.communicate(timeout=60)[0].splitlines()[0])
                    helper_says = f"; the helper process: {100 * said['cpu']:.0f} % of a core" + (
                        f", {said['sent']:.0f} messages/s" if "sent" in said else "")
                out[label + helper_says] = Load(list(np.diff(ticks)), list(np.diff(sent)),
                                                stale, cpu, list(np.diff([c for _, c in ran])))
    finally:
        served.close()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--child", nargs=3, metavar=("CONFIG", "RATE", "ENDPOINT"),
                   help=argparse.SUPPRESS)
    p.add_argument("--watchers", nargs=4, help=argparse.SUPPRESS, dest="watchers_child")
    p.add_argument("--hostile", nargs=4, help=argparse.SUPPRESS)
    p.add_argument("--watching", type=int, default=20, metavar="N",
                   help="watching clients in the load run (default 20)")
    p.add_argument("--only", choices=("command", "state", "watchdog", "load"), nargs="+",
                   default=None, help="run only these measurements")
    p.add_argument("--arm", default="so101")
    p.add_argument("--rates", type=float, nargs="+", default=[50.0, 100.0])
    p.add_argument("--moves", type=int, default=30)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--silences", type=int, default=5)
    a = p.parse_args(argv)
    if a.child:
        child(a.child[0], float(a.child[1]), a.child[2])
        return 0
    if a.watchers_child:
        c, ep, n, secs = a.watchers_child
        watchers(c, ep, int(n), float(secs))
        return 0
    if a.hostile:
        c, ep, _n, secs = a.hostile
        hostile(c, ep, float(secs))
        return 0
    only = set(a.only or ("command", "state", "watchdog", "load"))
    print(f"{a.arm} on the real-time simulator; server in a child process on loopback "
          f"(tcp/127.0.0.1, scouting off)")
    for rate in a.rates:
        print(f"\n== {rate:g} Hz ==")
        if "command" in only:
            command_line(a.arm, rate, a.moves)
        if "state" in only:
            state_line(a.arm, rate, a.seconds)
        if "watchdog" in only:
            watchdog_line(a.arm, rate, a.silences)
        if "load" in only:
            print(f"load average before: {_load_average()}")
            for label, run in load(a.arm, rate, a.seconds, a.watching).items():
                m, p99, mx = _stats(run.periods)
                sm, sp99, _ = _stats(run.sent)
                cm, cp99, _ = _stats(run.tick_cpu)
                ok = "within" if p99 <= 1.5 / rate else "OVER"
                name, _, helper = label.partition("; ")
                print(f"control period, {name:<25} p50 {m * MS:5.1f} ms p99 {p99 * MS:5.1f} "
                      f"ms max {mx * MS:6.1f} ms ({ok} 1.5x the period: {1.5 * MS / rate:.0f} "
                      f"ms); control thread CPU per period p50 {cm * MS:4.2f} ms p99 "
                      f"{cp99 * MS:4.2f} ms; states sent p50 {sm * MS:5.1f} ms p99 "
                      f"{sp99 * MS:5.1f} ms, {run.stale} stale dropped; server "
                      f"{100 * run.cpu:3.0f} % of a core{'; ' + helper if helper else ''}")
            print(f"load average after: {_load_average()}")
    return 0


MS = 1000.0


def _load_average() -> str:
    """The machine's 1-minute load average (the bench shares its cores with others)."""
    return f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"


def command_line(config: str, rate: float, moves: int) -> None:
    local, remote = command_latency(config, rate, moves)
    lm, lp, _ = _stats(local)
    rm, rp, _ = _stats(remote)
    print(f"command -> first goal packet ({moves} moves)   local  median {lm * MS:6.2f} ms "
          f"p99 {lp * MS:6.2f} ms | remote median {rm * MS:6.2f} ms p99 {rp * MS:6.2f} ms | "
          f"remote adds {(rm - lm) * MS:+.2f} ms median")


def state_line(config: str, rate: float, seconds: float) -> None:
    ticks, states = state_rate(config, rate, seconds)
    for label, gaps in (("local control ticks", ticks), ("remote state messages", states)):
        m, p99, mx = _stats(gaps)
        print(f"{label:<22} {1.0 / m:6.1f} Hz (nominal {rate:g})  interval p50 "
              f"{m * MS:5.1f} ms p99 {p99 * MS:5.1f} ms max {mx * MS:5.1f} ms")


def watchdog_line(config: str, rate: float, silences: int) -> None:
    wd, reactions = watchdog_reaction(config, rate, silences)
    m, _, mx = _stats(reactions)
    late = max(reactions) - wd
    print(f"watchdog {wd * MS:.0f} ms stated: silence -> hold packet median {m * MS:.1f} ms, "
          f"max {mx * MS:.1f} ms over {len(reactions)} silences: at most {late * MS:.1f} ms late "
          f"(one period: {MS / rate:.0f} ms); local: no link, nothing to watch")


if __name__ == "__main__":
    sys.exit(main())
