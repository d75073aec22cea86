"""Served arms for the remote tests: `armctl serve` subprocesses on 127.0.0.1 only, each on a
free port with an explicit endpoint (multicast scouting is off by default)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

pytest.importorskip("zenoh", reason="the remote link needs eclipse-zenoh (the [remote] extra)")

ROOT = Path(__file__).resolve().parents[2]
READY_TIMEOUT = 60.0  # s: generous, a loaded 2-core machine starts Python slowly


def free_endpoint() -> str:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def env() -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = os.pathsep.join([str(ROOT), e.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return e


class Served:
    """A running `armctl serve`: its endpoint, process and collected output."""

    def __init__(self, proc: subprocess.Popen, endpoint: str, name: str) -> None:
        self.proc = proc
        self.endpoint = endpoint
        self.name = name
        self.lines: list[str] = []
        self.ready = threading.Event()
        self.args: tuple[str, ...] = ()
        self.kwargs: dict = {}
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))
            if line.startswith("serving "):
                self.ready.set()
        self.ready.set()  # ended: wait() returns, the caller sees the output

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait(10)


def start(*extra: str, config: str = "so101", name: str | None = None,
          watchdog: float = 1.0) -> Served:
    """Start `armctl serve CONFIG --listen tcp/127.0.0.1:<free>` (not yet waited for). The
    watchdog is generous (1 s) unless a test is about the watchdog."""
    endpoint = free_endpoint()
    cmd = [sys.executable, "-m", "armctl.cli.main", "serve", config, "--listen", endpoint,
           "--watchdog", str(watchdog), *extra]
    if name:
        cmd += ["--name", name]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env(), cwd=ROOT)
    served = Served(proc, endpoint, name or config)
    served.args, served.kwargs = extra, {"config": config, "name": name, "watchdog": watchdog}
    return served


def wait_ready(served: Served) -> Served:
    """``served`` once it printed its ready line; a serve that ended (a free port taken by
    another process in between, say) is started once more on a new port."""
    assert served.ready.wait(READY_TIMEOUT), f"serve did not get ready:\n{served.output}"
    if served.proc.poll() is not None:
        again = start(*served.args, **served.kwargs)
        assert again.ready.wait(READY_TIMEOUT), f"serve did not get ready:\n{again.output}"
        assert again.proc.poll() is None, f"serve ended early:\n{served.output}\n{again.output}"
        return again
    return served


@contextmanager
def serve(*extra: str, **kw) -> Iterator[Served]:
    """A served arm (see :func:`start`) until the block ends (SIGTERM)."""
    served = start(*extra, **kw)
    try:
        served = wait_ready(served)
        yield served
    finally:
        served.stop()


# Served arms are shared by the tests of this package and started together: each `serve` costs a
# Python start and an Arm.
@pytest.fixture(scope="package")
def servers() -> Iterator[dict[str, Served]]:
    started = {"so101": start(), "watched": start(watchdog=0.3),
               "leader": start("--no-torque", name="leader"), "follower": start(name="follower")}
    try:
        for k, s in started.items():
            started[k] = wait_ready(s)
        yield started
    finally:
        for s in started.values():
            s.stop()


@pytest.fixture(scope="package")
def served(servers: dict[str, Served]) -> Served:
    """so101 served as 'so101', watchdog 1 s."""
    return servers["so101"]


@pytest.fixture(scope="package")
def watched(servers: dict[str, Served]) -> Served:
    """so101 served with a short watchdog (0.3 s), for the tests about it."""
    return servers["watched"]


@pytest.fixture(scope="package")
def pair(servers: dict[str, Served]) -> tuple[Served, Served]:
    """Two arms on two endpoints: 'leader' (torque off) and 'follower'."""
    return servers["leader"], servers["follower"]
