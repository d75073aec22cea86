#!/usr/bin/env python3
"""Bus benchmarks: how fast the simulated bus is, and what one control cycle costs on the wire.

    python3 tools/bench_bus.py            # all benchmarks, a table
    python3 tools/bench_bus.py --json     # machine-readable
    python3 tools/bench_bus.py --only sim_exchanges --n 5000

Benchmarks (each a function ``name(n) -> dict`` listed in ``BENCHMARKS``; add yours there):

* ``sim_exchanges``: exchanges per second through the simulator with wire timing off:
  the bare ``SimBus.exchange``, the ``sim://`` pyserial port (write + read), and the
  official dynamixel_sdk calls (read, 6-servo sync read) on top of it.
* ``sim_control_cycle``: one control cycle, sync write of 6 goal positions + sync read of
  6 present positions (XL430-W250, Protocol 2.0, 1 Mbps) with wire timing on: the cycle
  time on a stepped clock (exact line time the simulator accounts) and in real time
  through the SDK (p50/p99 wall clock), beside the bytes-on-the-wire limit for those
  packets (10 bits per byte, no return delay) and the limit with the servos' return delay.

The servo HAL overhead benchmark (issue 5) plugs in as another entry of ``BENCHMARKS``.

* ``pty_control_cycle`` (POSIX): the SO-101's cycle (sync write of 6 goals + sync read of 6
  positions, STS3215, 1 Mbps) through ``armctl sim serve``'s pty bridge with wire timing on,
  via scservo_sdk, timed on the simulator's clock: never below the bytes-on-the-wire limit.
* ``pty_output_flush`` (POSIX): a pypot-like client (input and output flushed before each
  packet, a sync write then a read) on the pty: how many sync writes the servos never got,
  without and with docs/sim.md's workaround (the flush waits instead of discarding).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import dynamixel_sdk as dxl
import serial

from armctl.protocol.framing import frame_v2
from armctl.sim import RealTimeClock, SimBus, register_bus, sdk_port_handler, unregister_bus, wire

IDS = tuple(range(1, 7))
MODEL = "XL430-W250"
BAUD = 1_000_000
GOAL, PRESENT = 116, 132


def _u16(v: int) -> bytes:
    return v.to_bytes(2, "little")


def sync_write_packet(goals: dict[int, int]) -> bytes:
    body = b"".join(bytes((i,)) + v.to_bytes(4, "little") for i, v in goals.items())
    return frame_v2(0xFE, wire.SYNC_WRITE, _u16(GOAL) + _u16(4) + body)


def sync_read_packet(ids=IDS) -> bytes:
    return frame_v2(0xFE, wire.SYNC_READ, _u16(PRESENT) + _u16(4) + bytes(ids))


def make_bus(*, clock=None, wire_timing=False, return_delay: int = 0) -> SimBus:
    """Six XL430-W250 at 1 Mbps (return delay in 2 us units)."""
    bus = SimBus("dxl2", baudrate=BAUD, clock=clock, wire_timing=wire_timing)
    for i in IDS:
        bus.add_servo(i, MODEL, return_delay_time=return_delay)
    return bus


def _rate(fn: Callable[[], object], n: int) -> float:
    fn()  # warm up
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return n / (time.perf_counter() - t0)


def sim_exchanges(n: int = 3000) -> dict:
    """Exchanges per second with wire timing off (higher is better; target >= 5000)."""
    bus = make_bus()
    register_bus("bench-x", bus)
    try:
        read_pkt = frame_v2(1, wire.READ, _u16(PRESENT) + _u16(4))
        bare = _rate(lambda: bus.exchange(read_pkt), n)
        port = serial.serial_for_url("sim://bench-x", baudrate=BAUD, timeout=0)

        def port_read():
            port.write(read_pkt)
            return port.read(64)

        via_port = _rate(port_read, n)
        port.close()
        handler = sdk_port_handler(dxl, "sim://bench-x", BAUD)
        ph = dxl.PacketHandler(2.0)
        sdk_read = _rate(lambda: ph.read4ByteTxRx(handler, 1, PRESENT), n)
        group = dxl.GroupSyncRead(handler, ph, PRESENT, 4)
        for i in IDS:
            group.addParam(i)
        sdk_sync = _rate(group.txRxPacket, max(1, n // 3))
        handler.closePort()
    finally:
        unregister_bus("bench-x")
    return {
        "bus.exchange (read 4 B) /s": round(bare),
        "sim:// port write+read /s": round(via_port),
        "dynamixel_sdk read4ByteTxRx /s": round(sdk_read),
        "dynamixel_sdk 6-servo sync read /s": round(sdk_sync),
        "target exchanges/s (timing off)": 5000,
    }


def _cycle_bytes() -> tuple[bytes, bytes, int]:
    sw = sync_write_packet({i: 2048 for i in IDS})
    sr = sync_read_packet()
    status_len = 15  # FF FF FD 00 ID LEN LEN 55 ERR + 4 data + CRC
    return sw, sr, status_len * len(IDS)


def sim_control_cycle(n: int = 300) -> dict:
    """One control cycle (sync write 6 goals + sync read 6 positions) with wire timing on."""
    sw, sr, rx_len = _cycle_bytes()
    wire_limit = (len(sw) + len(sr) + rx_len) * 10 / BAUD
    out = {"packet bytes (tx + rx)": len(sw) + len(sr) + rx_len,
           "bytes-on-the-wire limit [ms]": round(wire_limit * 1e3, 3)}
    for delay_units in (0, 250):
        bus = make_bus(wire_timing=True, return_delay=delay_units)
        register_bus("bench-c", bus)
        port = serial.serial_for_url("sim://bench-c", baudrate=BAUD, timeout=0)
        t0 = bus.clock.now()
        port.write(sw)
        port.write(sr)
        got = port.read(1000)
        assert len(got) == rx_len, len(got)
        sim_t = bus.clock.now() - t0
        port.close()
        unregister_bus("bench-c")
        out[f"stepped clock, return delay {delay_units * 2} us [ms]"] = round(sim_t * 1e3, 3)
    out["limit with 500 us return delay x6 [ms]"] = round((wire_limit + 6 * 500e-6) * 1e3, 3)

    bus = make_bus(clock=RealTimeClock(), wire_timing=True, return_delay=0)
    register_bus("bench-r", bus)
    try:
        handler = sdk_port_handler(dxl, "sim://bench-r", BAUD)
        ph = dxl.PacketHandler(2.0)
        writer = dxl.GroupSyncWrite(handler, ph, GOAL, 4)
        reader = dxl.GroupSyncRead(handler, ph, PRESENT, 4)
        for i in IDS:
            writer.addParam(i, list((2048).to_bytes(4, "little")))
            reader.addParam(i)
        times = []
        for _ in range(n):
            t0 = time.perf_counter()
            assert writer.txPacket() == dxl.COMM_SUCCESS
            assert reader.txRxPacket() == dxl.COMM_SUCCESS
            times.append(time.perf_counter() - t0)
        handler.closePort()
    finally:
        unregister_bus("bench-r")
    times.sort()
    out["real time via dynamixel_sdk p50 [ms]"] = round(statistics.median(times) * 1e3, 3)
    out["real time via dynamixel_sdk p99 [ms]"] = round(times[int(0.99 * (len(times) - 1))]
                                                       * 1e3, 3)
    return out


def _timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def hal_overhead(n: int = 300) -> dict:
    """Issue 5: armctl ServoBus vs the raw dynamixel_sdk calls doing the same control cycle
    (sync write 6 goals + sync read 6 positions, 1 Mbps, sim wire timing on, real time),
    and what a lost reply costs with the SDK's 16 ms LATENCY_TIMER vs armctl's timeout."""
    from armctl.errors import CommError
    from armctl.servos import open_bus

    bus = make_bus(clock=RealTimeClock(), wire_timing=True, return_delay=0)
    register_bus("bench-hal", bus)
    goals = {i: 2048 for i in IDS}
    try:
        handler = sdk_port_handler(dxl, "sim://bench-hal", BAUD)
        ph = dxl.PacketHandler(2.0)
        writer = dxl.GroupSyncWrite(handler, ph, GOAL, 4)
        reader = dxl.GroupSyncRead(handler, ph, PRESENT, 4)
        for i in IDS:
            writer.addParam(i, list((2048).to_bytes(4, "little")))
            reader.addParam(i)

        def sdk_cycle():
            writer.txPacket()
            reader.txRxPacket()
            return {i: reader.getData(i, PRESENT, 4) for i in IDS}

        hal = open_bus("dxl2", "sim://bench-hal", BAUD, {i: MODEL for i in IDS})

        def hal_cycle():
            hal.sync_write("goal_position", goals)
            return hal.sync_read("present_position", IDS)

        sdk_t, hal_t = [], []
        for _ in range(n):  # interleaved, so both see the same machine load
            for fn, times in ((sdk_cycle, sdk_t), (hal_cycle, hal_t)):
                t0 = time.perf_counter()
                fn()
                times.append(time.perf_counter() - t0)
        # a lost reply: the time until each side gives up on one read (no retry)
        bus.servo(1).faults.drop("read")
        t0 = time.perf_counter()
        ph.read4ByteTxRx(handler, 1, PRESENT)
        sdk_lost = time.perf_counter() - t0
        hal.retry = type(hal.retry)(0, 0)
        t0 = time.perf_counter()
        with contextlib.suppress(CommError):  # the CommError is the point
            hal.read(1, "present_position")
        hal_lost = time.perf_counter() - t0
        bus.servo(1).faults.clear()
        # the same cycle with wire timing off: pure host CPU, where overhead shows most
        bus.wire_timing = False
        cpu_sdk = [_timed(sdk_cycle) for _ in range(n)]
        cpu_hal = [_timed(hal_cycle) for _ in range(n)]
        hal.close()
        handler.closePort()
    finally:
        unregister_bus("bench-hal")
    sw, sr, rx_len = _cycle_bytes()
    wire = (len(sw) + len(sr) + rx_len) * 10 / BAUD
    sdk_p50, hal_p50 = statistics.median(sdk_t), statistics.median(hal_t)
    return {
        "bytes-on-the-wire time [ms]": round(wire * 1e3, 3),
        "raw dynamixel_sdk cycle p50 [ms]": round(sdk_p50 * 1e3, 3),
        "armctl ServoBus cycle p50 [ms]": round(hal_p50 * 1e3, 3),
        "armctl overhead vs raw SDK [%] (target < 20)": round((hal_p50 / sdk_p50 - 1) * 100, 1),
        "armctl cycle / wire time (target < 2)": round(hal_p50 / wire, 2),
        "CPU only (timing off): raw SDK p50 [ms]": round(statistics.median(cpu_sdk) * 1e3, 3),
        "CPU only (timing off): armctl p50 [ms]": round(statistics.median(cpu_hal) * 1e3, 3),
        "lost reply detected, dynamixel_sdk [ms]": round(sdk_lost * 1e3, 1),
        "lost reply detected, armctl (sim URL) [ms]": round(hal_lost * 1e3, 1),
    }


def _sts_bus(**kwargs) -> SimBus:
    bus = SimBus("sts", baudrate=BAUD, clock=RealTimeClock(), **kwargs)
    for i in IDS:
        bus.add_servo(i, "STS3215", return_delay_time=0)
    return bus


def pty_control_cycle(n: int = 200) -> dict:
    """SO-101 control cycle through the pty bridge with wire timing (times on the sim clock)."""
    import scservo_sdk as scs

    from armctl.sim.pty import PtyBridge

    bus = _sts_bus(wire_timing=True)
    seen: list[int] = []
    exchange = bus.exchange

    def tap(data, *, baudrate=None):
        replies = exchange(data, baudrate=baudrate)
        seen.append(len(data) + sum(len(r.data) for r in replies))
        return replies

    bus.exchange = tap
    times = []
    with PtyBridge(bus) as bridge:
        port = scs.PortHandler(bridge.path)
        assert port.openPort() and port.setBaudRate(BAUD)
        ph = scs.PacketHandler(0)
        writer, reader = scs.GroupSyncWrite(port, ph, 42, 2), scs.GroupSyncRead(port, ph, 56, 2)
        for i in IDS:
            writer.addParam(i, [0x00, 0x08])
            reader.addParam(i)
        for _ in range(n):
            seen.clear()
            t0 = bus.clock.now()
            writer.txPacket()
            if reader.txRxPacket() != scs.COMM_SUCCESS:
                continue
            times.append(bus.clock.now() - t0)
        port.closePort()
    cycle_bytes = sum(seen)
    limit = cycle_bytes * 10 / BAUD
    times.sort()
    return {"cycle bytes (tx + rx)": cycle_bytes,
            "bytes-on-the-wire limit [ms]": round(limit * 1e3, 3),
            "pty, wire timing, min [ms]": round(times[0] * 1e3, 3),
            "pty, wire timing, p50 [ms]": round(statistics.median(times) * 1e3, 3),
            "cycles below the limit": sum(t < limit - 1e-9 for t in times),
            "cycles measured": len(times)}


def _pypot_like(path: str, n: int, bus: SimBus, drain: bool) -> int:
    """Flush in and out before each packet (as pypot does); sync writes the servos missed."""
    import termios

    from armctl.protocol.framing import frame_v1

    got = []
    original = bus._group_write
    bus._group_write = lambda pkt, kind, servos: (got.append(1), original(pkt, kind, servos))
    sync = frame_v1(0xFE, 0x83, bytes([42, 2]) + b"".join(bytes([i, 0, 8]) for i in IDS))
    read = frame_v1(1, 0x02, bytes([56, 2]))
    with serial.Serial(path, BAUD, timeout=0.05) as port:
        def flush() -> None:
            port.reset_input_buffer()
            if drain:
                termios.tcdrain(port.fd)  # docs/sim.md's DrainingSerial
            else:
                port.reset_output_buffer()
        for _ in range(n):
            flush()
            port.write(sync)
            flush()
            port.write(read)
            port.read(8)
        time.sleep(0.2)
    bus._group_write = original
    return n - len(got)


def pty_output_flush(n: int = 1000) -> dict:
    """Sync writes lost when a client discards its output before each packet (pypot)."""
    from armctl.sim.pty import PtyBridge

    out = {"sync writes sent": n}
    for drain in (False, True):
        bus = _sts_bus()
        with PtyBridge(bus) as bridge:
            lost = _pypot_like(bridge.path, n, bus, drain)
            what = "workaround (flush waits)" if drain else "reset_output_buffer"
            out[f"{what}: lost"] = lost
            out[f"{what}: lost [%]"] = round(100.0 * lost / n, 1)
            out[f"{what}: flushes the bridge noticed"] = bridge.output_flushes
    return out


# name -> (function, default n). The servos HAL overhead benchmark adds itself here.
BENCHMARKS: dict[str, tuple[Callable[[int], dict], int]] = {
    "sim_exchanges": (sim_exchanges, 3000),
    "sim_control_cycle": (sim_control_cycle, 300),
    "hal_overhead": (hal_overhead, 300),
}
if sys.platform != "win32":
    BENCHMARKS["pty_control_cycle"] = (pty_control_cycle, 200)
    BENCHMARKS["pty_output_flush"] = (pty_output_flush, 1000)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", choices=sorted(BENCHMARKS), action="append",
                        help="run only this benchmark (repeatable)")
    parser.add_argument("--n", type=int, default=None, help="iterations (default per benchmark)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    results = {}
    for name in args.only or list(BENCHMARKS):
        fn, default_n = BENCHMARKS[name]
        results[name] = fn(args.n or default_n)
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    for name, values in results.items():
        print(name)
        for key, value in values.items():
            print(f"  {key:<48} {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
