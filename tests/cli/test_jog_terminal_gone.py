"""`armctl jog` in a real terminal (tmux) that goes away: it ends as on SIGHUP, the exit
policy's packets are the last on the wire, the port lock is gone and the exit code is 129.

Two jogs share one private tmux server: one gets the hang-up signal as usual, the other runs
with SIGHUP ignored (``nohup``), so only its terminal watch can notice the terminal is gone.
"""

from __future__ import annotations

import shlex
import shutil
import signal
import subprocess
import sys
import time
import uuid

import pytest
from endings_helpers import REPO, assert_no_lock, assert_released_at_the_end

HANG_GUARD = 60.0  # s: a wait fails only after this long (it guards a hang, not the speed)

# The pane's program: runs the jog as its child (SIGHUP as asked), writes the child's exit code
# to a file; it ignores SIGHUP itself so it outlives the terminal to write it.
WRAPPER = """
import signal, subprocess, sys
signal.signal(signal.SIGHUP, signal.SIG_IGN)
rc_file, hup, *cmd = sys.argv[1:]
child = signal.SIG_DFL if hup == "default" else signal.SIG_IGN
rc = subprocess.call(cmd, preexec_fn=lambda: signal.signal(signal.SIGHUP, child))
open(rc_file, "w").write(str(rc))
"""


class TmuxServer:
    """A private tmux server (its own socket): sessions started in it, killed at the end."""

    def __init__(self) -> None:
        self.socket = f"armctl-endings-{uuid.uuid4().hex[:8]}"

    def tmux(self, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["tmux", "-L", self.socket, *args], capture_output=True,
                              text=True)

    def start(self, name: str, command: str) -> None:
        r = self.tmux("new-session", "-d", "-s", name, "-x", "140", "-y", "32", command)
        assert r.returncode == 0, r.stderr

    def screen(self, name: str) -> str:
        return self.tmux("capture-pane", "-p", "-t", name).stdout

    def close(self) -> None:
        self.tmux("kill-server")


def _wait(predicate, what: str) -> None:
    t_end = time.monotonic() + HANG_GUARD
    while not predicate():
        assert time.monotonic() < t_end, f"timed out waiting for {what}"
        time.sleep(0.1)


@pytest.mark.tmux
@pytest.mark.slow
@pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux (apt-get install tmux)")
def test_a_killed_terminal_ends_the_jog_with_its_exit_policy(tmp_path):
    locks = tmp_path / "locks"
    locks.mkdir()
    server = TmuxServer()
    runs = {}
    try:
        for hup in ("default", "ignored"):
            rc, trace = tmp_path / f"rc-{hup}", tmp_path / f"wire-{hup}.jsonl"
            cmd = [sys.executable, "-c", WRAPPER, str(rc), hup, sys.executable, "-m", "armctl",
                   "jog", "--on-exit", "release", "--trace", str(trace)]
            env = f"cd {shlex.quote(str(REPO))} && ARMCTL_LOCK_DIR={shlex.quote(str(locks))} "
            server.start(hup, env + "TERM=xterm-256color exec " + shlex.join(cmd))
            runs[hup] = (rc, trace)
        for hup in runs:
            _wait(lambda h=hup: "TORQUE ON" in server.screen(h), f"the {hup} jog's screen")
        for hup in runs:
            server.tmux("kill-session", "-t", hup)  # the window closes: the terminal hangs up
        for hup, (rc, trace) in runs.items():
            _wait(rc.exists, f"the {hup} jog to end")
            assert rc.read_text() == str(128 + signal.SIGHUP), hup
            assert_released_at_the_end(trace)
        assert_no_lock(locks)
    finally:
        server.close()
