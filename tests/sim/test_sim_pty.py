"""The pty bridge: unmodified SDK PortHandlers open a plain device path (POSIX)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import dynamixel_sdk as dxl
import pytest
import scservo_sdk as scs

from armctl.protocol.tables import get_model
from armctl.sim import RealTimeClock, SimBus

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")

MODELS = ["XL330-M288", "XC330-M288", "XL430-W250", "XM430-W350", "AX-12A", "MX-28",
          "STS3215", "SCS0009"]


def _sdk(table):
    if table.protocol in ("dxl1", "dxl2"):
        return dxl, dxl.PacketHandler(1.0 if table.protocol == "dxl1" else 2.0)
    return scs, scs.PacketHandler(0 if table.protocol == "sts" else 1)


@pytest.mark.parametrize("model", MODELS)
def test_real_sdk_over_the_pty(model, tmp_path):
    from armctl.sim.pty import PtyBridge

    t = get_model(model)
    bus = SimBus(t.protocol, clock=RealTimeClock())
    for i in (1, 2):
        bus.add_servo(i, model, position=t.centre + i)
    link = tmp_path / "ttyARM"
    sdk, ph = _sdk(t)
    with PtyBridge(bus, link=link):
        port = sdk.PortHandler(str(link))  # the SDK's own class, opening a device path
        assert port.openPort() and port.setBaudRate(1_000_000)
        assert ph.ping(port, 1)[:2] == (t.model_number, 0)
        pos, goal = t.register("present_position"), t.register("goal_position")
        value, result, _ = ph.readTxRx(port, 2, pos.addr, pos.size)
        assert result == 0
        assert int.from_bytes(bytes(value), "big" if t.byte_order == "big" else "little") \
            == t.centre + 2
        assert ph.write1ByteTxRx(port, 1, t.register("torque_enable").addr, 1)[0] == 0
        sw = sdk.GroupSyncWrite(port, ph, goal.addr, goal.size)
        for i in (1, 2):
            raw = (t.centre + 40).to_bytes(goal.size, "big" if t.byte_order == "big" else "little")
            sw.addParam(i, list(raw))
        assert sw.txPacket() == 0
        time.sleep(0.05)
        assert bus.servo(2).get("goal_position") == t.centre + 40
        if t.protocol in ("dxl2", "sts"):
            sr = sdk.GroupSyncRead(port, ph, pos.addr, pos.size)
            sr.addParam(1)
            sr.addParam(2)
            assert sr.txRxPacket() == 0
            assert sr.getData(2, pos.addr, pos.size) == t.centre + 2  # torque off: stayed
        if t.protocol == "dxl2":
            br = sdk.GroupBulkRead(port, ph)
            temp = t.register("present_temperature")
            assert br.addParam(1, temp.addr, 1) and br.addParam(2, pos.addr, 4)
            assert br.txRxPacket() == 0
            assert br.getData(2, pos.addr, 4) == t.centre + 2
        port.closePort()
    assert not link.exists()


def test_the_line_baud_rate_comes_from_the_terminal(tmp_path):
    from armctl.sim.pty import PtyBridge

    bus = SimBus("dxl2", clock=RealTimeClock())
    bus.add_servo(1, "XL430-W250")
    with PtyBridge(bus) as bridge:
        port = dxl.PortHandler(bridge.path)
        ph = dxl.PacketHandler(2.0)
        assert port.openPort() and port.setBaudRate(57600)
        assert bridge.line_baudrate() == 57600
        assert ph.ping(port, 1)[1] == dxl.COMM_RX_TIMEOUT  # the servo is at 1 Mbps
        assert port.setBaudRate(1_000_000)
        assert ph.ping(port, 1)[1] == dxl.COMM_SUCCESS
        port.closePort()


def _ping_raw(path: str, rate: int) -> bytes:
    """A plain pyserial client at ``rate``: one Feetech PING to id 1, what comes back."""
    import serial

    from armctl.protocol.framing import frame_v1

    with serial.Serial(path, rate, timeout=0.05) as port:
        port.write(frame_v1(1, 0x01))
        return port.read(64)


_CUSTOM = pytest.mark.skipif(not sys.platform.startswith("linux"),
                             reason="custom rates on a pty need Linux termios2")


@pytest.mark.parametrize("rate", [4800, 9600, pytest.param(14400, marks=_CUSTOM), 57600, 115200,
                                  pytest.param(128000, marks=_CUSTOM),
                                  pytest.param(250000, marks=_CUSTOM), 500000])
def test_a_client_at_another_rate_than_the_bus_hears_nothing(rate):
    from armctl.sim.pty import PtyBridge

    bus = SimBus("sts", clock=RealTimeClock())
    bus.add_servo(1, "STS3215")  # listens at 1 Mbps
    with PtyBridge(bus) as bridge:
        assert _ping_raw(bridge.path, rate) == b""
        assert bridge.line_baudrate() == rate  # custom rates too (termios2 on Linux)
        assert _ping_raw(bridge.path, 1_000_000)[:3] == b"\xff\xff\x01"


def test_armctl_scan_finds_each_servo_once_at_its_rate(tmp_path):
    from armctl.sim.pty import PtyBridge

    bus = SimBus("sts", clock=RealTimeClock())
    for i in (1, 2):
        bus.add_servo(i, "STS3215")
    bus.add_servo(3, "STS3215", baudrate=500_000)
    with PtyBridge(bus) as bridge:
        done = subprocess.run([sys.executable, "-m", "armctl", "scan", "--port", bridge.path,
                               "--protocol", "sts", "--ids", "1-4"],
                              capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    rows = [line.split() for line in done.stdout.splitlines() if line.split()[:1] in
            (["1"], ["2"], ["3"], ["4"])]
    assert sorted((int(r[0]), int(r[4])) for r in rows) == \
        [(1, 1_000_000), (2, 1_000_000), (3, 500_000)]


def test_armctl_sim_serve_end_to_end(tmp_path):
    link = tmp_path / "so101"
    proc = subprocess.Popen([sys.executable, "-m", "armctl", "sim", "serve", "so101",
                             "--link", str(link)], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        first = proc.stdout.readline().strip()
        assert first.startswith("/dev/") and os.path.realpath(link) == first
        assert "serving" in proc.stdout.readline()
        port = scs.PortHandler(str(link))
        ph = scs.PacketHandler(0)
        assert port.openPort() and port.setBaudRate(1_000_000)
        found = [i for i in range(1, 8) if ph.ping(port, i)[1] == scs.COMM_SUCCESS]
        assert found == [1, 2, 3, 4, 5, 6]  # five joints and the gripper
        assert ph.ping(port, 1)[0] == 777
        sr = scs.GroupSyncRead(port, ph, 56, 2)
        for i in found:
            sr.addParam(i)
        assert sr.txRxPacket() == scs.COMM_SUCCESS
        assert all(0 <= sr.getData(i, 56, 2) < 4096 for i in found)
        port.closePort()
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=10) == 0
    assert not link.exists()
