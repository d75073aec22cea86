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
  time from its last message to the hold packet, against the stated watchdog time.

    python3 tools/bench_remote.py                       # so101, 50 and 100 Hz
    python3 tools/bench_remote.py --rates 100 --moves 50 --silences 10

Goal (issue 14): remote adds under 2 ms median to a command and holds the loop rate; the
watchdog holds the arm within its stated time (plus at most one control period).
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import time
from pathlib import Path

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
    with Arm.open(_config(config, rate), port="sim", sim_setup=tap.attach) as arm, \
            ArmServer(arm, listen=endpoint) as server:
        print(json.dumps({"ready": True, "watchdog": server.watchdog}), flush=True)
        for line in sys.stdin:
            if line.strip() == "dump":
                print(json.dumps({"times": tap.times[-5000:]}), flush=True)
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

    def times(self) -> list[float]:
        self.proc.stdin.write("dump\n")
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


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--child", nargs=3, metavar=("CONFIG", "RATE", "ENDPOINT"),
                   help=argparse.SUPPRESS)
    p.add_argument("--arm", default="so101")
    p.add_argument("--rates", type=float, nargs="+", default=[50.0, 100.0])
    p.add_argument("--moves", type=int, default=30)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--silences", type=int, default=5)
    a = p.parse_args(argv)
    if a.child:
        child(a.child[0], float(a.child[1]), a.child[2])
        return 0
    ms = 1000.0
    print(f"{a.arm} on the real-time simulator; server in a child process on loopback "
          f"(tcp/127.0.0.1, scouting off)")
    for rate in a.rates:
        print(f"\n== {rate:g} Hz ==")
        local, remote = command_latency(a.arm, rate, a.moves)
        lm, lp, _ = _stats(local)
        rm, rp, _ = _stats(remote)
        print(f"command -> first goal packet ({a.moves} moves)   local  median {lm * ms:6.2f} ms "
              f"p99 {lp * ms:6.2f} ms | remote median {rm * ms:6.2f} ms p99 {rp * ms:6.2f} ms | "
              f"remote adds {(rm - lm) * ms:+.2f} ms median")
        ticks, states = state_rate(a.arm, rate, a.seconds)
        for label, gaps in (("local control ticks", ticks), ("remote state messages", states)):
            m, p99, mx = _stats(gaps)
            print(f"{label:<22} {1.0 / m:6.1f} Hz (nominal {rate:g})  interval p50 "
                  f"{m * ms:5.1f} ms p99 {p99 * ms:5.1f} ms max {mx * ms:5.1f} ms")
        wd, reactions = watchdog_reaction(a.arm, rate, a.silences)
        m, _, mx = _stats(reactions)
        print(f"watchdog {wd * ms:.0f} ms stated: silence -> hold packet median {m * ms:.1f} ms, "
              f"max {mx * ms:.1f} ms over {len(reactions)} silences (stated + one period = "
              f"{(wd + 1.0 / rate) * ms:.0f} ms); local: no link, nothing to watch")
    return 0


if __name__ == "__main__":
    sys.exit(main())
