"""`armctl jog` as a user runs it: with no terminal (a clear error) and in a real one (tmux)."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from armctl.jog.view import parse_pose_line

REPO = Path(__file__).resolve().parents[2]
HANG_GUARD = 60.0  # s: a wait fails only after this long (it guards a hang, not the speed)


def _armctl(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "armctl", *args], capture_output=True, text=True,
                          timeout=60, cwd=REPO, **kw)


def test_jog_without_a_tty_is_one_clear_line_and_exit_2():
    r = _armctl("jog", stdin=subprocess.DEVNULL)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "interactive terminal" in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == ""


def test_jog_help_names_the_options():
    r = _armctl("jog", "--help")
    assert r.returncode == 0
    for word in ("--port", "--rate", "CONFIG".lower(), "so101"):
        assert word in r.stdout.lower()


class Tmux:
    """A detached tmux session running one command in a real pseudo-terminal."""

    def __init__(self, command: str, width: int = 140, height: int = 32) -> None:
        self.name = f"armctl-jog-{uuid.uuid4().hex[:8]}"
        subprocess.run(["tmux", "new-session", "-d", "-s", self.name, "-x", str(width),
                        "-y", str(height), command], check=True, cwd=REPO,
                       env={**os.environ, "TERM": "xterm-256color"})

    def keys(self, *keys: str) -> None:
        subprocess.run(["tmux", "send-keys", "-t", self.name, *keys], check=True)

    def screen(self) -> str:
        return subprocess.run(["tmux", "capture-pane", "-p", "-t", self.name],
                              capture_output=True, text=True, check=True).stdout

    def wait_for(self, predicate, timeout: float = HANG_GUARD) -> str:
        t_end = time.monotonic() + timeout
        text = ""
        while time.monotonic() < t_end:
            text = self.screen()
            if predicate(text):
                return text
            time.sleep(0.1)
        raise AssertionError(f"timed out; screen was:\n{text}")

    def kill(self) -> None:
        subprocess.run(["tmux", "kill-session", "-t", self.name], capture_output=True)


@pytest.mark.tmux
@pytest.mark.slow
@pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux (apt-get install tmux)")
def test_jog_in_a_real_terminal_moves_on_keys_and_restores_the_terminal(tmp_path):
    before, after, rc = tmp_path / "stty_before", tmp_path / "stty_after", tmp_path / "rc"
    py = shlex.quote(sys.executable)
    cmd = (f"stty -g > {before}; {py} -m armctl jog; echo $? > {rc}; stty -g > {after}; "
           "echo TERMINAL-OK; sleep 30")
    t = Tmux(f"sh -c {shlex.quote(cmd)}")
    try:
        screen = t.wait_for(lambda s: parse_pose_line(s) is not None)
        assert "SIMULATED" in screen
        x0 = parse_pose_line(screen)
        # a held key (autorepeat every 30 ms) until the screen shows the tool 3 mm along +X: how
        # many events that takes depends on the machine's load, the outcome does not
        t_end = time.monotonic() + HANG_GUARD
        while (x1 := parse_pose_line(t.screen())) is None or x1[0] <= x0[0] + 3:
            assert time.monotonic() < t_end, f"q never moved the tool; screen:\n{t.screen()}"
            for _ in range(5):
                t.keys("q")
                time.sleep(0.03)
        assert abs(x1[2] - x0[2]) < 2.0  # Z held (mm)
        t.keys("C-q")
        screen = t.wait_for(lambda s: "TERMINAL-OK" in s)
        assert "exit policy" in screen
        assert rc.read_text().strip() == "0"
        assert before.read_text() == after.read_text()  # raw mode undone, echo back on
    finally:
        t.kill()
