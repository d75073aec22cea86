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
from armctl.sim import RealTimeClock, SimBus, SimClock

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")
termios = pytest.importorskip("termios")

@pytest.fixture(autouse=True)
def patient_sdks(sdk_reply_budget):
    """Replies get 5 s (conftest: sdk_reply_budget); a test that expects silence from a
    servo sets a shorter budget around it."""
    sdk_reply_budget(5.0)


MODELS = ["XL330-M288", "XC330-M288", "XL430-W250", "XM430-W350", "AX-12A", "MX-28",
          "STS3215", "SCS0009"]


def _sdk(table):
    if table.protocol in ("dxl1", "dxl2"):
        return dxl, dxl.PacketHandler(1.0 if table.protocol == "dxl1" else 2.0)
    return scs, scs.PacketHandler(0 if table.protocol == "sts" else 1)


def _until(condition, timeout: float = 10.0) -> None:
    """Wait for the bridge thread to have done something (however loaded the machine)."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "the bridge never got there"
        time.sleep(0.005)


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
        _until(lambda: bus.servo(2).get("goal_position") == t.centre + 40)  # no reply to wait for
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


def test_the_line_baud_rate_comes_from_the_terminal(tmp_path, sdk_reply_budget):
    from armctl.sim.pty import PtyBridge

    sdk_reply_budget(0.5)  # one ping here is meant to time out

    bus = SimBus("dxl2", clock=RealTimeClock())
    bus.add_servo(1, "XL430-W250")
    with PtyBridge(bus) as bridge:
        port = dxl.PortHandler(bridge.path)
        ph = dxl.PacketHandler(2.0)
        assert port.openPort() and port.setBaudRate(57600)
        assert bridge.line_baudrate() == 57600
        assert ph.ping(port, 1)[1] == dxl.COMM_RX_TIMEOUT  # the servo is at 1 Mbps
        sdk_reply_budget(5.0)
        assert port.setBaudRate(1_000_000)
        assert ph.ping(port, 1)[1] == dxl.COMM_SUCCESS
        port.closePort()


def _ping_raw(path: str, rate: int, *, wait: float = 0.05, size: int = 64) -> bytes:
    """A plain pyserial client at ``rate``: one Feetech PING to id 1, what comes back within
    ``wait`` s (at most ``size`` bytes: a reply awaited is read to its length, at once)."""
    import serial

    from armctl.protocol.framing import frame_v1

    with serial.Serial(path, rate, timeout=wait) as port:
        port.write(frame_v1(1, 0x01))
        return port.read(size)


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
        # the 6-byte status reply, however long a loaded machine takes to send it (up to 5 s)
        assert _ping_raw(bridge.path, 1_000_000, wait=5.0, size=6)[:3] == b"\xff\xff\x01"


def test_armctl_scan_finds_each_servo_once_at_its_rate(tmp_path):
    from armctl.sim.pty import PtyBridge

    bus = SimBus("sts", clock=RealTimeClock())
    for i in (1, 2):
        bus.add_servo(i, "STS3215")
    bus.add_servo(3, "STS3215", baudrate=500_000)
    with PtyBridge(bus) as bridge:
        done = subprocess.run([sys.executable, "-m", "armctl", "scan", "--port", bridge.path,
                               "--protocol", "sts", "--ids", "1-4", "--timeout", "0.5"],
                              capture_output=True, text=True, timeout=120)
    # each reply is waited for up to 0.5 s: a loaded machine may take that long to relay it
    assert done.returncode == 0, done.stderr
    rows = [line.split() for line in done.stdout.splitlines() if line.split()[:1] in
            (["1"], ["2"], ["3"], ["4"])]
    assert sorted((int(r[0]), int(r[4])) for r in rows) == \
        [(1, 1_000_000), (2, 1_000_000), (3, 500_000)]


def test_armctl_sim_serve_end_to_end(tmp_path, sdk_reply_budget):
    link = tmp_path / "so101"
    proc = subprocess.Popen([sys.executable, "-m", "armctl", "sim", "serve", "so101",
                             "--link", str(link)], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"},
                            # Ctrl-C stops it: undo an ignored SIGINT inherited from a shell
                            # without job control (Python keeps an ignored SIGINT ignored)
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        first = proc.stdout.readline().strip()
        assert first.startswith("/dev/") and os.path.realpath(link) == first
        assert "serving" in proc.stdout.readline()
        port = scs.PortHandler(str(link))
        ph = scs.PacketHandler(0)
        assert port.openPort() and port.setBaudRate(1_000_000)
        found = [i for i in range(1, 7) if ph.ping(port, i)[1] == scs.COMM_SUCCESS]
        assert found == [1, 2, 3, 4, 5, 6]  # five joints and the gripper
        sdk_reply_budget(0.5)
        assert ph.ping(port, 7)[1] != scs.COMM_SUCCESS  # and nothing else
        sdk_reply_budget(5.0)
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


# ---------------------------------------------------------------------------------------
# wire time: the line is busy while bytes are on it, in both directions


def _cycle_packets():
    """A control cycle for six XL430 at one go: sync write of 6 goals + sync read of 6."""
    from armctl.protocol.framing import frame_v2

    ids = range(1, 7)
    goals = b"".join(bytes([i]) + (2048 + 10 * i).to_bytes(4, "little") for i in ids)
    write = frame_v2(0xFE, 0x83, bytes([116, 0, 4, 0]) + goals)
    read = frame_v2(0xFE, 0x82, bytes([132, 0, 4, 0, *ids]))
    return write, read


def _timed_bus(clock, baud: int) -> SimBus:
    bus = SimBus("dxl2", clock=clock, baudrate=baud, wire_timing=True)
    for i in range(1, 7):
        bus.add_servo(i, "XL430-W250", return_delay_time=0)
    return bus


def _run_cycle(bridge, baud: int, replies: int = 6) -> tuple[bytes, float]:
    """Write both packets back to back (no waiting between), read every status."""
    import serial

    write, read = _cycle_packets()
    status_len = 15  # 2.0 status with 4 data bytes
    clock = bridge.bus.clock
    with serial.Serial(bridge.path, baud, timeout=2.0) as port:
        t0 = clock.now()
        port.write(write)
        port.write(read)
        got = port.read(replies * status_len)
        t1 = clock.now()
    return got, t1 - t0


def test_stepped_clock_cycle_takes_its_bytes_time_on_the_line():
    from armctl.sim.pty import PtyBridge

    baud = 1_000_000
    bus = _timed_bus(SimClock(), baud)
    write, read = _cycle_packets()
    with PtyBridge(bus) as bridge:
        got, took = _run_cycle(bridge, baud)
    assert len(got) == 6 * 15
    wire_bytes = len(write) + len(read) + len(got)
    assert took >= wire_bytes * 10 / baud - 1e-9  # never faster than the bytes
    assert bus.servo(6).get("goal_position") == 2108  # the write did reach the servos


def test_real_time_cycle_is_never_faster_than_its_bytes():
    from armctl.sim.pty import PtyBridge

    baud = 57_600  # slow line: the bytes take 29 ms, far above any bridge overhead
    bus = _timed_bus(RealTimeClock(), baud)
    for s in bus.all_servos():
        s.set("baud_rate", 1)  # 57600 on the X series
    write, read = _cycle_packets()
    with PtyBridge(bus) as bridge:
        got, took = _run_cycle(bridge, baud)
    assert len(got) == 6 * 15
    assert took >= (len(write) + len(read) + len(got)) * 10 / baud


# ---------------------------------------------------------------------------------------
# clients that discard their output buffer before each packet (pypot does)


def _sync_writes(path: str, n: int, before, until) -> None:
    """Send ``n`` sync writes, ``before(port)`` each; keep the port open until ``until()``."""
    import serial

    write, _read = _cycle_packets()
    with serial.Serial(path, 1_000_000, timeout=0.05) as port:
        for _ in range(n):
            before(port)
            port.write(write)
        port.flush()
        _until(until)


@pytest.mark.skipif(not hasattr(termios, "TIOCPKT"), reason="no pty packet mode on this OS")
def test_the_bridge_counts_a_clients_output_flushes():
    from armctl.sim.pty import PtyBridge

    bus = _timed_bus(RealTimeClock(), 1_000_000)
    bus.wire_timing = False
    seen = []
    with PtyBridge(bus) as bridge:
        assert bridge.packet_mode
        bridge.on_output_flush = seen.append
        _sync_writes(bridge.path, 50, lambda port: port.reset_output_buffer(),
                     until=lambda: bridge.output_flushes >= 1)
    assert bridge.output_flushes >= 1 and seen[-1] == bridge.output_flushes


def _draining_reset(self) -> None:
    """docs/sim.md's DrainingSerial.reset_output_buffer."""
    termios.tcdrain(self.fd)


def test_the_documented_workaround_loses_no_packet():
    """docs/sim.md: on the pty, let reset_output_buffer wait for the bytes (tcdrain)."""
    import serial

    from armctl.sim.pty import PtyBridge

    bus = _timed_bus(RealTimeClock(), 1_000_000)
    bus.wire_timing = False
    received = []
    original = bus._group_write

    def count(pkt, kind, servos):
        received.append(kind)
        return original(pkt, kind, servos)

    bus._group_write = count
    n = 300
    with PtyBridge(bus) as bridge, pytest.MonkeyPatch.context() as mp:
        mp.setattr(serial.Serial, "reset_output_buffer", _draining_reset)
        _sync_writes(bridge.path, n, lambda port: port.reset_output_buffer(),
                     until=lambda: len(received) >= n)
        assert bridge.output_flushes == 0
    assert len(received) == n
