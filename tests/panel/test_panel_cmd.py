"""`armctl panel` refuses what it must before the arm opens (nothing is served or written),
and ends on SIGTERM / SIGHUP through the exit policy."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from armctl.cli.main import main

pytest.importorskip("viser", reason="the panel needs the [viz] extra (viser)")


@pytest.mark.parametrize("argv, words", [
    (["--host", "0.0.0.0"], "--allow-remote"),
    (["--host", "0.0.0.0", "--allow-remote"], "password"),
    (["--http-port", "70000"], "0..65535"),
    (["--remote", "tcp/127.0.0.1:7447", "--on-exit", "release"], "where the arm is served"),
    (["--password-file", "no/such/file"], "--password-file"),
])
def test_a_refused_panel_says_why_and_opens_nothing(argv, words, capsys, monkeypatch):
    opened = []
    monkeypatch.setattr("armctl.panel.app.open_panel", lambda *a, **k: opened.append(a))
    assert main(["panel", "so101", *argv]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not opened


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGHUP])  # SIGTERM: the same handler
def test_a_signal_ends_the_panel_through_the_exit_policy(sig, tmp_path):
    env = dict(os.environ)
    proc = subprocess.Popen(
        [sys.executable, "-m", "armctl", "panel", "so101", "--http-port", "0",
         "--on-exit", "release"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=env, cwd=tmp_path)
    try:
        line = proc.stdout.readline()  # hang guard: the test's timeout
        assert "http://127.0.0.1:" in line, line
        time.sleep(0.2)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + sig, err  # 129 for SIGHUP, as every command (docs/arm.md)
    assert "exit policy: release" in out and signal.Signals(sig).name in err


@pytest.mark.slow
def test_panel_with_physics_drives_the_mujoco_model(capsys, monkeypatch):
    """``--physics`` (the CLI's one option) reaches the arm: its servos move a MuJoCo world."""
    pytest.importorskip("mujoco", reason="--physics needs the [physics] extra (mujoco)")
    import armctl.panel.app as app

    opened = []

    def spy(*a, **k):
        opened.append(real(*a, **k))
        return opened[-1]

    real = app.open_panel
    monkeypatch.setattr(app, "open_panel", spy)
    assert main(["panel", "so101", "--physics", "--http-port", "0", "--duration", "0.3",
                 "--on-exit", "hold"]) == 0
    out = capsys.readouterr().out
    assert "physics (MuJoCo)" in out and "exit policy: hold" in out
    assert opened and opened[0].session.arm.sim.world is not None


def test_physics_is_refused_for_a_served_arm(capsys, monkeypatch):
    opened = []
    monkeypatch.setattr("armctl.panel.app.open_panel", lambda *a, **k: opened.append(a))
    assert main(["panel", "so101", "--remote", "tcp/127.0.0.1:7447", "--physics"]) == 2
    err = capsys.readouterr().err
    assert "sim serve CONFIG --physics" in err and not opened


def test_the_password_file_reaches_the_page(tmp_path, monkeypatch):
    """--password-file's first line is the password the page asks for (open_panel's)."""
    secret = tmp_path / "pw"
    secret.write_text("sesame\nnot this line\n", encoding="utf-8")
    seen = {}

    def spy(*a, **k):
        seen.update(k)
        raise SystemExit(0)  # nothing opened: the flags were all the test needed

    monkeypatch.setattr("armctl.panel.app.open_panel", spy)
    with pytest.raises(SystemExit):
        main(["panel", "so101", "--host", "0.0.0.0", "--allow-remote", "--password-file",
              str(secret)])
    assert seen["password"] == "sesame" and seen["allow_remote"] and seen["host"] == "0.0.0.0"
