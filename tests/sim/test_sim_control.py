"""The hand on the simulated arm: SimControl commands, and ``armctl sim serve --control``."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
from sim_packets import v1

from armctl.sim import SimBus
from armctl.sim.control import ControlJoint, SimControl

HANG_GUARD = 30.0  # s: a condition wait fails only after this long (a hang, not the speed)


@pytest.fixture(autouse=True)
def patient_sdks(sdk_reply_budget):
    """Replies get 5 s (conftest: sdk_reply_budget); a test that expects silence from a
    servo sets a shorter budget around it."""
    sdk_reply_budget(5.0)


class _Cal:
    """A joint calibration stand-in: 4096 ticks per turn, centre 2048 at 0 rad."""

    q_per_tick = 2 * math.pi / 4096

    def ticks_unclamped(self, q: float) -> int:
        return round(2048 + q / self.q_per_tick)

    def to_q(self, ticks: float) -> float:
        return (ticks - 2048) * self.q_per_tick


@pytest.fixture
def hand():
    bus = SimBus("sts")
    for i in (1, 2):
        bus.add_servo(i, "STS3215", position=2048)
    return bus, SimControl(bus, [ControlJoint("elbow", 1, _Cal()), ControlJoint("wrist", 2)])


def test_a_hand_turns_a_joint_only_with_torque_off(hand):
    bus, ctl = hand
    assert ctl.execute("hand elbow 90deg").startswith("ok")
    assert bus.servo(1).position == 3072
    assert ctl.execute("hand elbow 0.5").startswith("ok")  # a bare number is rad
    assert bus.servo(1).position == round(2048 + 0.5 / _Cal.q_per_tick)
    assert ctl.execute("hand 2 1000ticks").startswith("ok")  # by ID, raw ticks
    assert bus.servo(2).position == 1000
    bus.servo(1).set("torque_enable", 1)
    reply = ctl.execute("hand elbow 0")
    assert reply.startswith("error") and "torque is on" in reply
    for bad in ("hand elbow", "hand nose 1", "hand elbow 3parsecs", "hand wrist 0.3"):
        assert ctl.execute(bad).startswith("error"), bad


def test_a_push_holds_the_horn_against_the_servo_until_released(hand):
    bus, ctl = hand
    s = bus.servo(1)
    s.set("torque_enable", 1)
    assert ctl.execute("push elbow 45deg").startswith("ok")
    bus.step(0.5)
    assert s.position == 2048 + 512  # held there, the servo stalls at full load
    assert abs(s.get("present_load")) >= 900
    bus.step(1.0)
    assert s.hardware_error  # overload latched after a second at full load
    assert ctl.execute("release elbow").startswith("ok")
    assert s.obstacle is None


def test_unplug_plug_and_fault_knobs(hand):
    bus, ctl = hand
    ping = v1(2, 0x01)
    assert ctl.execute("unplug wrist").startswith("ok")
    assert bus.transact(ping) is None
    bus.servo(2).set("torque_enable", 1)
    assert ctl.execute("plug wrist").startswith("ok")
    assert bus.transact(ping) is not None and not bus.servo(2).torque  # powered up fresh
    assert ctl.execute("fault wrist drop on=ping count=1").startswith("ok")
    assert bus.transact(ping) is None and bus.transact(ping) is not None
    assert ctl.execute("fault 2 noise 00ff").startswith("ok")
    assert bus.transact(ping)[:2] == b"\x00\xff"
    status = json.loads(ctl.execute("status wrist").removeprefix("ok: "))
    assert status["wrist"]["faults"] == ["noise"]
    assert ctl.execute("clear all").startswith("ok") and not bus.servo(2).faults.active
    assert ctl.execute("fault wrist melt").startswith("error")
    assert ctl.execute("fault wrist drop on=teleport").startswith("error")
    assert ctl.execute("voltage wrist 3").startswith("ok") and bus.servo(2).hardware_error
    assert ctl.execute("frobnicate").startswith("error")


# ---------------------------------------------------------------------------------------
# end to end: a serve process, an SDK client on the pty, commands on the control socket

posix = pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")


def _serve(tmp_path, *extra: str) -> tuple[subprocess.Popen, str]:
    link = tmp_path / "tty"
    proc = subprocess.Popen([sys.executable, "-m", "armctl", "sim", "serve", "so101",
                             "--link", str(link), *extra], stdout=subprocess.PIPE,
                            stdin=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"},
                            # Ctrl-C stops it: undo an ignored SIGINT inherited from a shell
                            # without job control (Python keeps an ignored SIGINT ignored)
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    path = proc.stdout.readline().strip()
    assert path.startswith("/dev/"), path
    assert "serving" in proc.stdout.readline()
    return proc, str(link)


def _stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=10) == 0


def _ask(sock_path: str, line: str) -> str:
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.connect(sock_path)
        s.sendall(line.encode() + b"\n")
        return s.makefile().readline().strip()


def _wait_for(path) -> None:
    deadline = time.monotonic() + HANG_GUARD  # a loaded machine starts the sim slowly
    while not os.path.exists(path):
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.02)


@posix
def test_serve_control_socket_end_to_end(tmp_path, sdk_reply_budget):
    import scservo_sdk as scs

    from armctl.config import load_config
    from armctl.servos.calibration import Calibration

    cal = Calibration.from_config(load_config("so101"))["elbow_flex"].calibration
    sock = str(tmp_path / "hand.sock")
    proc, link = _serve(tmp_path, "--control", sock)
    try:
        _wait_for(sock)
        port = scs.PortHandler(link)
        ph = scs.PacketHandler(0)
        assert port.openPort() and port.setBaudRate(1_000_000)
        elbow = 3
        assert ph.read1ByteTxRx(port, elbow, 40)[:2] == (0, scs.COMM_SUCCESS)  # torque off

        assert _ask(sock, "hand elbow_flex 30deg").startswith("ok")
        ticks, result, _ = ph.read2ByteTxRx(port, elbow, 56)
        assert result == scs.COMM_SUCCESS
        assert math.degrees(cal.to_q(ticks)) == pytest.approx(30.0, abs=0.2)

        assert ph.write1ByteTxRx(port, elbow, 40, 1)[0] == scs.COMM_SUCCESS  # torque on
        assert "torque is on" in _ask(sock, "hand elbow_flex 0")
        assert _ask(sock, "push elbow_flex 40deg").startswith("ok")
        deadline = time.monotonic() + HANG_GUARD  # the hand moves the joint in real time
        while True:
            ticks, _, _ = ph.read2ByteTxRx(port, elbow, 56)
            if abs(math.degrees(cal.to_q(ticks)) - 40.0) <= 0.2 or time.monotonic() > deadline:
                break
            time.sleep(0.02)
        assert math.degrees(cal.to_q(ticks)) == pytest.approx(40.0, abs=0.2)
        load, _, _ = ph.read2ByteTxRx(port, elbow, 60)
        assert load & 0x3FF >= 900  # fighting the hand at full load
        assert _ask(sock, "release elbow_flex").startswith("ok")

        assert _ask(sock, "unplug wrist_flex").startswith("ok")
        sdk_reply_budget(0.5)  # silence expected
        assert ph.ping(port, 4)[1] != scs.COMM_SUCCESS
        sdk_reply_budget(5.0)
        assert _ask(sock, "plug wrist_flex").startswith("ok")
        assert ph.ping(port, 4)[1] == scs.COMM_SUCCESS

        assert _ask(sock, "fault shoulder_pan drop on=read count=1").startswith("ok")
        sdk_reply_budget(0.5)  # silence expected
        assert ph.read2ByteTxRx(port, 1, 56)[1] != scs.COMM_SUCCESS
        sdk_reply_budget(5.0)
        assert ph.read2ByteTxRx(port, 1, 56)[1] == scs.COMM_SUCCESS

        done = subprocess.run([sys.executable, "-m", "armctl", "sim", "control", sock,
                               "status", "elbow_flex"], capture_output=True, text=True,
                              timeout=60)
        assert done.returncode == 0, done.stderr
        status = json.loads(done.stdout.removeprefix("ok: "))
        assert status["elbow_flex"]["torque"] is True
        bad = subprocess.run([sys.executable, "-m", "armctl", "sim", "control", sock,
                              "hand", "nose", "1"], capture_output=True, text=True, timeout=60)
        assert bad.returncode == 1 and "no joint 'nose'" in bad.stdout
        port.closePort()
    finally:
        _stop(proc)
    assert not os.path.exists(sock)


@posix
def test_serve_control_on_stdin(tmp_path):
    import scservo_sdk as scs

    proc, link = _serve(tmp_path, "--control", "-")
    try:
        proc.stdin.write("hand gripper 2000ticks\n")
        proc.stdin.flush()
        assert proc.stdout.readline().startswith("ok")
        port = scs.PortHandler(link)
        ph = scs.PacketHandler(0)
        assert port.openPort() and port.setBaudRate(1_000_000)
        assert ph.read2ByteTxRx(port, 6, 56)[:2] == (2000, scs.COMM_SUCCESS)
        port.closePort()
        proc.stdin.write("hand gripper\n")
        proc.stdin.flush()
        assert proc.stdout.readline().startswith("error: usage")
    finally:
        _stop(proc)
