"""``armctl sim serve`` and ``armctl trace record|show``.

* ``armctl sim serve CONFIG [--link PATH] [--control SOCKET|-]``: the simulated arm of
  CONFIG on a pseudo-terminal (POSIX). The first output line is the device path; any
  program that opens a serial device (the SDKs' example scripts, another library) can talk
  to it. ``--control`` takes hand commands (``armctl.sim.control``) on a unix socket or on
  stdin while serving. Serves until interrupted (Ctrl-C or SIGTERM).
* ``armctl sim control SOCKET COMMAND...``: send one hand command to a serving simulator.
* ``armctl trace record OUT --port P --protocol X``: on real hardware (or any port),
  ping the given IDs and read their identity and present-value registers through the
  official SDK, recording every exchange to OUT (JSON Lines). Read-only: nothing is
  written to the servos. Tests replay the file with ``replay://OUT``.
* ``armctl trace show FILE``: every exchange of a trace (or fixture case), decoded.

Any other command records too when given ``--port "record://OUT.jsonl?port=DEVICE"``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from urllib.parse import quote

from armctl.errors import ArgumentError, ArmctlError, ConfigError
from armctl.protocol.families import PROTOCOLS, family

_READ_REGISTERS = ("model_number", "firmware_version", "firmware_major_version",
                   "firmware_minor_version", "id", "baud_rate", "return_delay_time",
                   "status_return_level", "operating_mode", "torque_enable",
                   "hardware_error_status", "status", "present_position", "present_velocity",
                   "present_speed", "present_load", "present_current", "present_input_voltage",
                   "present_voltage", "present_temperature", "moving")


def register(subparsers) -> None:
    sim = subparsers.add_parser("sim", help="the simulated bus (pty bridge)",
                                description="Run the simulated arm of a config.")
    sim_sub = sim.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", required=True)
    serve = sim_sub.add_parser(
        "serve", help="serve the simulated arm on a pseudo-terminal",
        description="Expose the simulated arm of CONFIG on a pseudo-terminal (POSIX). "
        "Prints the device path on the first line, serves until interrupted.")
    serve.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
    serve.add_argument("--link", metavar="PATH", help="also make PATH a symlink to the device")
    serve.add_argument("--speed", type=float, default=1.0,
                       help="simulated time per real second (default 1.0)")
    serve.add_argument("--physics", action="store_true",
                       help="the servos move a MuJoCo model of the arm (mass, gravity, table, "
                       "contact, heat; needs the [physics] extra)")
    serve.add_argument("--wire-timing", action="store_true",
                       help="keep wire time: the line is busy while bytes are on it")
    serve.add_argument("--control", metavar="SOCKET|-", action="append", default=[],
                       help="take hand commands (move a joint by hand, push, unplug, faults; "
                       "see docs/sim.md) on this unix socket, or on stdin for '-' "
                       "(may be given twice)")
    serve.set_defaults(func=run_serve)
    ctl = sim_sub.add_parser(
        "control", help="send a hand command to `armctl sim serve --control SOCKET`",
        description="Send one hand command (e.g. `hand elbow_flex 30deg`, `unplug 3`, "
        "`status`) to a serving simulator; prints its answer. Exit 1 when it says error.")
    ctl.add_argument("socket", metavar="SOCKET", help="the --control socket of `sim serve`")
    ctl.add_argument("words", nargs="+", metavar="COMMAND", help="the command and its words")
    ctl.set_defaults(func=run_control)

    trace = subparsers.add_parser("trace", help="record and inspect packet traces",
                                  description="Record and inspect packet traces (JSONL).")
    trace_sub = trace.add_subparsers(dest="trace_command", metavar="SUBCOMMAND", required=True)
    rec = trace_sub.add_parser(
        "record", help="record a read-only probe of a bus to a trace file",
        description="Ping IDS on PORT and read their identity and present values through the "
        "official SDK, recording every exchange to OUT. Nothing is written to the servos.")
    rec.add_argument("out", metavar="OUT", help="trace file to write (.jsonl)")
    rec.add_argument("--port", required=True, help="device path or URL (/dev/ttyUSB0, sim://...)")
    rec.add_argument("--protocol", required=True, choices=PROTOCOLS)
    rec.add_argument("--baud", type=int, default=1_000_000, help="bit/s (default 1000000)")
    rec.add_argument("--ids", default="1-6", help="IDs to probe, e.g. 1-6 or 1,3,7 (default 1-6)")
    rec.add_argument("--read", nargs="*", metavar="REGISTER", default=None,
                     help="registers to read from every servo found (default: identity and "
                     "present values)")
    rec.set_defaults(func=run_record)
    show = trace_sub.add_parser("show", help="print a trace decoded",
                                description="Print every exchange of a trace, decoded.")
    show.add_argument("path", metavar="FILE", help="a .jsonl trace or a fixture .json")
    show.add_argument("--case", help="fixture case name (for fixture .json files)")
    show.set_defaults(func=run_show)


# ---------------------------------------------------------------------------------------
# sim serve


def build_sim(cfg, *, speed: float = 1.0, wire_timing: bool = False, physics: bool = False):
    """The SimBus of a config, exactly as ``Arm.open(port="sim")`` builds it."""
    from armctl.motion.sim_factory import build_sim_arm
    from armctl.servos.calibration import Calibration
    from armctl.sim import RealTimeClock

    cal = Calibration.from_config(cfg)
    return build_sim_arm(cfg, cal, RealTimeClock(speed), wire_timing=wire_timing,
                         physics=physics)


def control_joints(cfg, sim) -> list:
    """The servos of a served config as the hand names them (joint names, calibrations)."""
    from armctl.servos.calibration import Calibration
    from armctl.sim.control import ControlJoint

    cal = Calibration.from_config(cfg)
    types = {j.name: j.type for j in cfg.joints}
    out = []
    for name, sid in sim.ids.items():
        entry = cal[name] if name in cal.names else None
        out.append(ControlJoint(name.replace(" (shadow)", "_shadow"), sid,
                                entry.calibration if entry is not None else None,
                                prismatic=types.get(name) == "prismatic"))
    return out


_FLUSH_NOTE = ("note: the client discards its output buffer (tcflush TCOFLUSH, pyserial "
               "reset_output_buffer); on a pseudo-terminal the OS then drops bytes it has not "
               "yet passed on, so some packets may never reach the simulated servos. See "
               "docs/sim.md, 'Clients that flush their output'.")


def run_serve(args: argparse.Namespace) -> int:
    from armctl.config import load_config

    if sys.platform == "win32":
        raise ConfigError("armctl sim serve needs a POSIX pseudo-terminal; on Windows use "
                          "sim:// URLs from Python instead")
    from armctl.sim.pty import PtyBridge

    if args.speed <= 0:
        raise ArgumentError(f"--speed must be > 0, got {args.speed}")
    sockets = [c for c in args.control if c != "-"]
    if len(sockets) > 1 or args.control.count("-") > 1:
        raise ArgumentError("--control: give at most one socket path and '-' once")
    cfg = load_config(args.config)
    sim = build_sim(cfg, speed=args.speed, wire_timing=args.wire_timing,
                    physics=args.physics)
    hand = None
    if args.control:
        from armctl.sim.control import SimControl

        hand = SimControl(sim.bus, control_joints(cfg, sim))
    server = None
    try:
        if hand is not None and sockets:
            from armctl.sim.control_server import ControlServer

            server = ControlServer(hand, sockets[0]).start()
        bridge = PtyBridge(sim.bus, link=args.link)
    except BaseException:
        if server is not None:
            server.stop()
        sim.close()
        raise

    def flushed(n: int) -> None:  # said once: the first flush
        if n == 1:
            print(_FLUSH_NOTE, file=sys.stderr, flush=True)

    bridge.on_output_flush = flushed
    print(bridge.path, flush=True)
    servos = ", ".join(f"{s.id}:{s.model}" for s in sim.bus.all_servos())
    print(f"serving {cfg.name} ({sim.bus.protocol} at {sim.bus.baudrate} bit/s; servos "
          f"{servos})" + (f", link {args.link}" if args.link else "")
          + (f", control {', '.join(args.control)}" if args.control else "")
          + (", physics (MuJoCo)" if args.physics else "") + "; Ctrl-C stops",
          flush=True)

    # Ctrl-C stops it (exit 0); SIGTERM and SIGHUP too, through the same cleanup (the
    # command's signal handler, armctl.endings: exit 143, 129)
    try:
        if hand is not None and "-" in args.control:
            from armctl.sim.control_server import serve_lines

            bridge.start()
            serve_lines(hand, sys.stdin, sys.stdout)  # until stdin closes
            while True:
                bridge.join(1.0)
        else:
            bridge.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        bridge.stop()
        if server is not None:
            server.stop()
        sim.close()
    return 0


def run_control(args: argparse.Namespace) -> int:
    import shlex

    from armctl.sim.control_server import ask

    try:
        reply = ask(args.socket, shlex.join(args.words))
    except OSError as exc:
        from armctl.errors import CommError

        raise CommError(f"cannot reach the simulator's control socket {args.socket}: "
                        f"{exc.strerror or exc} (is `armctl sim serve --control "
                        f"{args.socket}` running?)", result="no control socket") from None
    print(reply)
    return 0 if reply.startswith("ok") else 1


# ---------------------------------------------------------------------------------------
# trace record / show


def parse_ids(text: str) -> list[int]:
    """"1-6" / "1,3,7" / "1-3,9" -> sorted unique IDs (ArgumentError naming the bad part)."""
    ids: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                ids.update(range(lo, hi + 1))
            else:
                ids.add(int(part))
        except ValueError:
            raise ArgumentError(f"--ids: {part!r} is not an ID or a range like 1-6") from None
    bad = [i for i in ids if not 0 <= i <= 253]
    if bad or not ids:
        raise ArgumentError(f"--ids: IDs must be 0..253, got {text!r}")
    return sorted(ids)


def _sdk(protocol: str):
    """The vendor SDK module of ``protocol`` and its packet handler."""
    fam = family(protocol)
    sdk = importlib.import_module(fam.sdk_module)
    return sdk, sdk.PacketHandler(fam.sdk_protocol)


def run_record(args: argparse.Namespace) -> int:
    import serial

    from armctl.protocol.tables import ModelTable, UnknownModelError, model_by_number
    from armctl.sim import sdk_port_handler
    from armctl.sim.trace import load_exchanges

    ids = parse_ids(args.ids)
    sdk, ph = _sdk(args.protocol)
    url = f"record://{args.out}?port={quote(args.port, safe='/:')}&protocol={args.protocol}"
    try:
        port = sdk_port_handler(sdk, url, args.baud)
    except (serial.SerialException, ValueError) as exc:
        from armctl.errors import CommError

        raise CommError(f"cannot open {args.port}: {exc}", result="port open failed") from None
    found: dict[int, ModelTable] = {}
    try:
        for sid in ids:
            number, result, _err = ph.ping(port, sid)
            if result != 0:
                continue
            try:
                found[sid] = model_by_number(args.protocol, number)
            except UnknownModelError:
                print(f"id {sid}: model number {number} (not in armctl's tables)")
                continue
        for sid, table in found.items():
            _read_all(ph, port, sid, table, args.read)
        _sync_read_positions(sdk, ph, port, found, args.protocol)
    finally:
        port.closePort()
    count = len(load_exchanges(args.out).exchanges)
    names = ", ".join(f"{i}:{t.name}" for i, t in found.items()) or "none"
    print(f"recorded {count} exchange(s) to {args.out}; servos found: {names}")
    print(f"replay in a test with: replay://{args.out}")
    return 0


def _read_all(ph, port, sid: int, table, names) -> None:
    wanted = names if names else [n for n in _READ_REGISTERS if table.has(n)]
    for name in wanted:
        try:
            reg = table.register(name)
        except ArmctlError as exc:
            raise ArgumentError(f"--read: {exc}") from None
        data, result, error = ph.readTxRx(port, sid, reg.addr, reg.size)
        shown = int.from_bytes(bytes(data), "big" if table.byte_order == "big" else "little") \
            if result == 0 and len(data) == reg.size else f"no answer ({result})"
        print(f"id {sid} {name}: {shown}" + (f" (error 0x{error:02X})" if error else ""))


def _sync_read_positions(sdk, ph, port, found: dict, protocol: str) -> None:
    if not family(protocol).sync_read or len(found) < 2:
        return
    reg = next(iter(found.values())).register("present_position")
    group = sdk.GroupSyncRead(port, ph, reg.addr, reg.size)
    for sid in found:
        group.addParam(sid)
    result = group.txRxPacket()
    print(f"sync read present_position: {'ok' if result == 0 else f'failed ({result})'}")


def run_show(args: argparse.Namespace) -> int:
    from armctl.sim.decode import describe
    from armctl.sim.trace import load_exchanges

    trace = load_exchanges(args.path, args.case)
    v = trace.version
    print(f"{trace.source}: protocol {trace.protocol or '?'}, baud {trace.baudrate or '?'}, "
          f"port {trace.port or '?'}, {len(trace.exchanges)} exchange(s)")
    for n, ex in enumerate(trace.exchanges, start=1):
        print(f"{n:4d} t={ex.t:9.6f}  tx: {describe(ex.tx, v)}")
        rx = "nothing (timeout)" if ex.rx is None else describe(ex.rx, v, status=True)
        print(f"{'':20}rx: {rx}")
    return 0
