"""SIGHUP (the terminal or SSH link gone) to every long-running command while it holds the
arm: each ends as on SIGTERM. The exit policy's packets are the last on the wire (``--on-exit
release``: every servo's torque off), the port lock is gone, the exit code is 129 and no
traceback is printed.

The commands of different shapes run as subprocesses side by side (one Python start each
costs most of the time); each is sent its signal once its own trace shows it holding the arm
and moving (or, for those that hold no torque, once it says it is waiting). The other
commands that plan, then move (park, run, teach play: the same path as move) get a real
SIGHUP in this process, which saves their Python starts.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from endings_helpers import REPO, WireTap, assert_no_lock, assert_released_at_the_end

HANG_GUARD = 60.0  # s: a wait fails only after this long (it guards a hang, not the speed)
HUP = 128 + signal.SIGHUP


class Command:
    """One ``armctl`` subprocess: its output lines collected as they come."""

    def __init__(self, name: str, args: list[str], env: dict[str, str], *,
                 trace: Path | None = None, says: str | None = None) -> None:
        self.name, self.trace, self.says = name, trace, says
        self.moving = says is None  # else it waits (a server idles holding the arm)
        self.proc = subprocess.Popen([sys.executable, "-m", "armctl", *args], cwd=REPO,
                                     # stdin open and silent: a prompt waits, as for a user
                                     env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def ready(self) -> bool:
        """Saying what it waits for, and holding the arm (its trace shows torque on) and
        moving (then a goal) where it has a trace."""
        if self.proc.poll() is not None:
            raise AssertionError(f"{self.name} ended early ({self.proc.returncode}):\n"
                                 f"{self.output}")
        if self.says is not None and self.says not in self.output:
            return False
        return self.trace is None or _held(self.trace, moving=self.moving)

    def finish(self) -> int:
        code = self.proc.wait(HANG_GUARD)
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self._reader.join(HANG_GUARD)
        return code


def _held(trace: Path, *, moving: bool) -> bool:
    if not trace.exists():
        return False
    text = trace.read_text()
    complete = text[:text.rfind("\n") + 1]  # the line being written may be half there
    if complete.count("\n") < 2:
        return False
    part = trace.with_suffix(".part")
    part.write_text(complete)
    tap = WireTap.from_trace(part)
    on = [t for t, v in tap.torque_writes("STS3215") if v and all(v.values())]
    goals = tap.register_writes("goal_position", "STS3215")
    return bool(on) and (not moving or any(t > on[0] for t, _ in goals))


def _free_endpoint() -> str:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def _files(tmp: Path) -> dict[str, Path]:
    seq = tmp / "slow.toml"
    seq.write_text("[[keyframe]]\njoints = [40, 0, 0, 0, 0]\ntime = 30.0\n")
    rec = tmp / "slow.jsonl"
    from armctl.teach_files import RecordingWriter

    with RecordingWriter(rec, arm="so101", joints=["shoulder_pan", "shoulder_lift",
                                                   "elbow_flex", "wrist_flex", "wrist_roll"],
                         rate_hz=10.0) as w:
        for k in range(301):  # 30 s: 0.6 rad of the first joint, slowly
            w.add(k / 10.0, [0.6 * k / 300.0, 0.0, 0.0, 0.0, 0.0])
    return {"seq": seq, "rec": rec}


@pytest.mark.slow
def test_sighup_ends_every_long_running_command_through_its_exit_policy(tmp_path):
    locks = tmp_path / "locks"
    locks.mkdir()
    env = dict(os.environ, ARMCTL_LOCK_DIR=str(locks), PYTHONUNBUFFERED="1")
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    release = ["--on-exit", "release"]
    held = {  # command -> arguments after `armctl` (each with its own --trace)
        "move": ["move", "so101", "--joints", "0.6", "0", "0", "0", "0", "--duration", "30"],
        "follow": ["follow", "so101", "so101", "--duration", "60"],
    }
    zenoh = True
    try:
        import zenoh as _zenoh  # noqa: F401
    except ImportError:
        zenoh = False
    if zenoh:
        held["serve"] = ["serve", "so101", "--listen", _free_endpoint()]
    commands = []
    for name, args in held.items():
        trace = tmp_path / f"{name.replace(' ', '-')}.jsonl"
        commands.append(Command(name, [*args, *release, "--trace", str(trace)], env,
                                trace=trace, says="serving" if name == "serve" else None))
    # holding no torque: they end, release their port and say why all the same
    unheld = {
        "teach record": (["teach", "record", "so101", "--out", str(tmp_path / "rec.jsonl"),
                          "--duration", "60", "--yes"], "samples"),
        "calibrate": (["calibrate", "so101", "--port", "sim", "--output",
                       str(tmp_path / "cal.toml")], "Torque is off"),
        "sim serve": (["sim", "serve", "so101", "--link", str(tmp_path / "link")], "serving"),
    }
    for name, (args, says) in unheld.items():
        commands.append(Command(name, args, env, says=says))
    try:
        waiting = list(commands)
        t_end = time.monotonic() + HANG_GUARD
        while waiting:
            assert time.monotonic() < t_end, f"never ready: {[c.name for c in waiting]}"
            for c in [c for c in waiting if c.ready()]:
                c.proc.send_signal(signal.SIGHUP)
                waiting.remove(c)
            time.sleep(0.05)
        for c in commands:
            code = c.finish()
            assert code == HUP, f"{c.name}: exit {code}\n{c.output}"
            assert "Traceback" not in c.output, f"{c.name}:\n{c.output}"
            if c.trace is not None:
                assert_released_at_the_end(c.trace)
        assert_no_lock(locks)
        assert not (tmp_path / "link").exists()  # sim serve removed its link
        head = json.loads((tmp_path / "rec.jsonl").read_text().splitlines()[0])
        assert head["arm"] == "so101"  # the recording so far is kept, readable
    finally:
        for c in commands:
            if c.proc.poll() is None:
                c.proc.kill()
                c.proc.wait(10)
            if c.proc.stdin is not None and not c.proc.stdin.closed:
                c.proc.stdin.close()


@pytest.mark.parametrize("command", ["park", "run", "teach play"])
def test_sighup_in_process_ends_a_planned_command_through_its_exit_policy(tmp_path, monkeypatch,
                                                                         command):
    from armctl.cli.main import main

    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path / "locks"))
    (tmp_path / "locks").mkdir()
    f = _files(tmp_path)
    trace = tmp_path / "wire.jsonl"
    args = {"park": ["park", "so101", "--speed", "0.02"], "run": ["run", "so101", str(f["seq"])],
            "teach play": ["teach", "play", "so101", str(f["rec"])]}[command]
    done = threading.Event()

    def hang_up_once_moving() -> None:
        t_end = time.monotonic() + HANG_GUARD
        while not done.is_set() and time.monotonic() < t_end:
            if _held(trace, moving=True):
                os.kill(os.getpid(), signal.SIGHUP)  # lands on the main thread, as from outside
                return
            time.sleep(0.02)

    watcher = threading.Thread(target=hang_up_once_moving, daemon=True)
    watcher.start()
    try:
        code = main([*args, "--on-exit", "release", "--trace", str(trace)])
    finally:
        done.set()
        watcher.join(HANG_GUARD)
    assert code == HUP
    assert_released_at_the_end(trace)
    assert_no_lock(tmp_path / "locks")
