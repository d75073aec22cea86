"""Servo setup commands: ``ports``, ``scan``, ``servo read|write|set-id|set-baud``,
``doctor`` and ``calibrate``.

No command ever guesses a device: ``--port`` is always given (a device path, a
``sim://NAME`` URL, or ``sim`` = the simulator of the CONFIG where a CONFIG is taken).
EEPROM writes ask for confirmation unless ``--yes``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from contextlib import ExitStack
from typing import TYPE_CHECKING

from armctl.errors import ArgumentError, ArmctlError, BusError, ConfigError
from armctl.protocol.families import PROTOCOLS as PROTOCOL_CHOICES
from armctl.protocol.families import SCAN_ORDER
from armctl.protocol.instructions import BROADCAST_ID

if TYPE_CHECKING:  # pragma: no cover
    from armctl.config_types import ArmConfig
    from armctl.servos.bus import ServoBus
    from armctl.servos.calibrate import CalibrationSession
    from armctl.servos.calibration import Calibration


# -- terminal I/O (tests replace these two) --------------------------------------------------
def prompt(text: str) -> str:
    """Ask the user; EOF (no terminal) counts as an empty answer."""
    try:
        return input(text)
    except EOFError:
        return ""


def poll_enter(timeout: float) -> bool:
    """True when the user pressed Enter within ``timeout`` seconds (POSIX: select on stdin)."""
    try:
        import select

        ready, _, _ = select.select([sys.stdin], [], [], timeout)
    except (OSError, ValueError, ImportError):  # no selectable stdin (Windows, pytest)
        time.sleep(timeout)
        return False
    if ready:
        sys.stdin.readline()
        return True
    return False


def confirm(question: str, yes: bool) -> bool:
    if yes:
        return True
    return prompt(f"{question} [y/N] ").strip().lower() in ("y", "yes")


def out(text: str = "") -> None:
    print(text, flush=True)


# -- argument helpers -------------------------------------------------------------------
def _id_range(text: str) -> list[int]:
    ids: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-", 1)
            ids += list(range(int(a), int(b) + 1))
        elif part:
            ids.append(int(part))
    if not ids or min(ids) < 0 or max(ids) > 253:
        raise argparse.ArgumentTypeError(f"ids must lie in 0..253, got {text!r}")
    return ids


def _add_port(p: argparse.ArgumentParser, *, sim_ok: bool = False) -> None:
    extra = " or `sim` (the simulator of CONFIG)" if sim_ok else ""
    p.add_argument("--port", required=True,
                   help=f"serial device (/dev/ttyUSB0, COM3), a sim:// URL{extra}; "
                        "never guessed: `armctl ports` lists the devices")


def _add_bus_opts(p: argparse.ArgumentParser) -> None:
    _add_port(p)
    p.add_argument("--protocol", choices=("auto", *PROTOCOL_CHOICES), default="auto",
                   help="bus protocol (default: try each)")
    p.add_argument("--baud", type=int, default=1_000_000, help="baud rate (default 1000000)")
    p.add_argument("--id", type=int, required=True, dest="servo_id", help="servo id")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("ports", help="list serial ports (VID:PID, adapter, latency, "
                              "permission)")
    p.set_defaults(func=run_ports)

    p = subparsers.add_parser("scan", help="find servos: every protocol, baud rate and id")
    _add_port(p)
    p.add_argument("--protocol", default="all", choices=("all", *PROTOCOL_CHOICES))
    p.add_argument("--baud", default="all",
                   help="`all` (every rate of the protocol) or RATE[,RATE...]")
    p.add_argument("--ids", type=_id_range, default=None,
                   help="ids to try, e.g. 1-20 (default all)")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="seconds to wait for each reply (default: the packet's wire time plus "
                        "the adapter's latency); raise it for a slow adapter or a busy machine")
    p.set_defaults(func=run_scan)

    p = subparsers.add_parser("servo", help="read/write one servo's registers, change id or baud")
    sub = p.add_subparsers(dest="servo_command", metavar="ACTION", required=True)
    r = sub.add_parser("read", help="read a register by name")
    _add_bus_opts(r)
    r.add_argument("register", help="register name, e.g. present_position")
    r.set_defaults(func=run_servo_read)
    w = sub.add_parser("write", help="write a register (EEPROM: torque off, confirmation)")
    _add_bus_opts(w)
    w.add_argument("register")
    w.add_argument("value", type=int)
    w.add_argument("--yes", action="store_true", help="do not ask for confirmation")
    w.set_defaults(func=run_servo_write)
    s = sub.add_parser("set-id", help="give the servo a new id (EEPROM)")
    _add_bus_opts(s)
    s.add_argument("new_id", type=int)
    s.add_argument("--yes", action="store_true")
    s.set_defaults(func=run_set_id)
    b = sub.add_parser("set-baud", help="set the servo's baud rate (EEPROM)")
    _add_bus_opts(b)
    b.add_argument("new_baud", type=int)
    b.add_argument("--yes", action="store_true")
    b.set_defaults(func=run_set_baud)

    p = subparsers.add_parser("doctor", help="check port, latency, ids, models, baud, "
                              "voltage, temperature; print what to fix")
    p.add_argument("config", nargs="?", help="arm config (path or bundled name)")
    _add_port(p, sim_ok=True)
    p.add_argument("--protocol", choices=PROTOCOL_CHOICES, help="without CONFIG: bus protocol")
    p.add_argument("--baud", type=int, default=None, help="without CONFIG: baud rate")
    p.set_defaults(func=run_doctor)

    p = subparsers.add_parser("calibrate", help="record encoder zero and joint ranges into a "
                              "calibration file (torque off, hand-guided)")
    p.add_argument("config", help="arm config (path or bundled name)")
    _add_port(p, sim_ok=True)
    p.add_argument("--arm-id", default=None, help="name of this physical arm (default: config)")
    p.add_argument("--output", default=None,
                   help="calibration file (default calibration/<arm-id>.toml)")
    p.add_argument("--pose", default="zero", help="calibration pose: `zero` or a config pose")
    p.add_argument("--yes", action="store_true", help="write homing offsets without asking")
    p.add_argument("--no-eeprom", action="store_true", help="never write servo EEPROM")
    p.add_argument("--export-lerobot", nargs="?", const="", default=None, metavar="JSON",
                   help="also write the calibration as a LeRobot calibration file (default: "
                   "the output path with .json)")
    p.set_defaults(func=run_calibrate)


# -- ports --------------------------------------------------------------------------------
def run_ports(args: argparse.Namespace) -> int:
    from armctl.servos.ports import list_ports

    ports = list_ports()
    if not ports:
        out("no serial ports found (is the adapter plugged in? On Linux: `dmesg | tail`)")
        return 0
    for p in ports:
        extra = []
        if p.serial_number:
            extra.append(f"serial {p.serial_number}")
        if p.latency_timer_ms is not None:
            extra.append(f"latency {p.latency_timer_ms} ms")
        if p.readable_writable is not None:
            extra.append("rw ok" if p.readable_writable else "NO PERMISSION")
        out(f"{p.device}  {p.vid_pid}  {p.adapter or p.description or '-'}"
            + (f"  ({', '.join(extra)})" if extra else ""))
        for problem in p.problems:
            out(f"    fix: {problem}")
    return 0


# -- scan ---------------------------------------------------------------------------------
def run_scan(args: argparse.Namespace) -> int:
    from armctl.protocol.families import SCAN_ORDER
    from armctl.servos.scan import scan_port

    protocols = SCAN_ORDER if args.protocol == "all" else (args.protocol,)
    try:
        bauds = None if args.baud == "all" else [int(b) for b in args.baud.split(",")]
    except ValueError:
        raise ArgumentError(f"--baud: expected `all` or numbers, got {args.baud!r}") from None

    def progress(protocol: str, baud: int, sid: int | None, found: int) -> None:
        if sid is None:
            sys.stderr.write(f"\r{protocol}: done, {found} found so far{' ' * 20}\n")
        elif sid == BROADCAST_ID or sid % 16 == 0:
            what = "broadcast ping" if sid == BROADCAST_ID else f"id {sid}"
            sys.stderr.write(f"\r{protocol} @ {baud} bit/s: {what} ... {found} found   ")
        sys.stderr.flush()

    if args.timeout is not None and not 0.0 < args.timeout <= 10.0:
        raise ArgumentError(f"--timeout: expected seconds in (0, 10], got {args.timeout:g} s")
    found = scan_port(args.port, protocols, bauds, args.ids, progress, timeout=args.timeout)
    if not found:
        out("no servos found: check power (servos need their own supply), cable, and try "
            "--protocol all --baud all")
        return 3
    out(f"{'id':>3}  {'model':<12} {'number':>6}  {'firmware':>8}  {'baud':>8}  protocol")
    for f in found:
        fw = "-" if f.firmware is None else str(f.firmware)
        out(f"{f.servo_id:>3}  {f.model or 'unknown':<12} {f.model_number:>6}  {fw:>8}  "
            f"{f.baudrate:>8}  {f.protocol}")
    return 0


# -- servo read/write/set-id/set-baud --------------------------------------------------------
def _open_one(args: argparse.Namespace, stack: ExitStack) -> ServoBus:
    """Open the bus and declare ``--id`` as the model it answers with."""
    from armctl.protocol.tables import model_by_number
    from armctl.servos import make_bus

    protocols = PROTOCOL_CHOICES if args.protocol == "auto" else (args.protocol,)
    order = [p for p in SCAN_ORDER if p in protocols]
    last: Exception | None = None
    for protocol in order:
        bus = stack.enter_context(make_bus(protocol, args.port, args.baud, {}))
        try:
            info = bus.identify_unknown(args.servo_id)
            model = model_by_number(protocol, info.model_number)
        except (BusError, ArmctlError) as exc:
            last = exc
            bus.close()
            continue
        bus.add_servo(args.servo_id, model)
        return bus
    raise BusError(f"servo {args.servo_id} does not answer on {args.port} at {args.baud} bit/s "
                   f"({', '.join(order)}): `armctl scan --port {args.port}` finds it"
                   + (f" (last: {last})" if last else ""), servo_id=args.servo_id,
                   result="no status packet")


def run_servo_read(args: argparse.Namespace) -> int:
    with ExitStack() as stack:
        bus = _open_one(args, stack)
        reg = bus.register(args.servo_id, args.register)
        value = bus.read(args.servo_id, args.register)
        unit = f" ({reg.unit})" if reg.unit else ""
        out(f"{args.register} = {value}{unit}")
    return 0


def _eeprom_guard(bus: ServoBus, sid: int, name: str, what: str, yes: bool) -> bool:
    reg = bus.register(sid, name)
    if not reg.eeprom:
        return True
    return confirm(f"{what}: {name} is in EEPROM; torque of servo {sid} will be switched off. "
                   "Continue?", yes)


def run_servo_write(args: argparse.Namespace) -> int:
    with ExitStack() as stack:
        bus = _open_one(args, stack)
        sid, name = args.servo_id, args.register
        if not _eeprom_guard(bus, sid, name, f"write {name} = {args.value}", args.yes):
            out("nothing written")
            return 1
        if bus.register(sid, name).eeprom:
            bus.write_eeprom(sid, name, args.value, torque_off=True)
        else:
            bus.write(sid, name, args.value)
        out(f"{name} = {bus.read(sid, name)}")
    return 0


def run_set_id(args: argparse.Namespace) -> int:
    with ExitStack() as stack:
        bus = _open_one(args, stack)
        try:
            bus.identify_unknown(args.new_id)
        except BusError:
            pass
        else:
            raise BusError(f"id {args.new_id} is already taken on this bus: two servos with one "
                           "id cannot be told apart", servo_id=args.new_id, result="id in use")
        if not confirm(f"change servo {args.servo_id} to id {args.new_id} (EEPROM, torque "
                       "off)?", args.yes):
            out("nothing written")
            return 1
        bus.change_id(args.servo_id, args.new_id)
        out(f"servo {args.servo_id} is now id {args.new_id}")
    return 0


def run_set_baud(args: argparse.Namespace) -> int:
    with ExitStack() as stack:
        bus = _open_one(args, stack)
        if not confirm(f"set servo {args.servo_id} to {args.new_baud} bit/s (EEPROM, torque "
                       "off)? Every other program must then use that rate", args.yes):
            out("nothing written")
            return 1
        bus.change_baudrate(args.servo_id, args.new_baud)
        out(f"servo {args.servo_id} now answers at {args.new_baud} bit/s")
    return 0


# -- config-based commands -------------------------------------------------------------------
def _config_bus(cfg: ArmConfig, port: str, stack: ExitStack
                ) -> tuple[Calibration, ServoBus, str]:
    """(calibration, open bus, url) for a config; ``port == "sim"`` builds its simulator."""
    from armctl.servos import open_bus
    from armctl.servos.calibration import Calibration

    cal = Calibration.from_config(cfg)
    url = port
    if port == "sim":
        from armctl.clock import RealTimeClock
        from armctl.motion.sim_factory import build_sim_arm

        sim = build_sim_arm(cfg, cal, RealTimeClock())
        stack.callback(sim.close)
        url = sim.url
    bus = stack.enter_context(open_bus(cfg.bus.protocol, url, cfg.bus.baudrate,
                                       cal.servo_models(), joints=cal.joint_names_by_id()))
    return cal, bus, url


def run_doctor(args: argparse.Namespace) -> int:
    from armctl.servos.doctor import run_doctor as doctor

    if args.config:
        from armctl.config import load_config

        cfg = load_config(args.config)
        from armctl.servos.calibration import Calibration

        cal = Calibration.from_config(cfg)
        expected, names = cal.servo_models(), cal.joint_names_by_id()
        protocol, baud, safety = cfg.bus.protocol, cfg.bus.baudrate, cfg.safety
        with ExitStack() as stack:
            port = args.port
            if port == "sim":
                from armctl.clock import RealTimeClock
                from armctl.motion.sim_factory import build_sim_arm

                sim = build_sim_arm(cfg, cal, RealTimeClock())
                stack.callback(sim.close)
                port = sim.url
            findings = doctor(port, protocol, baud, expected, names, safety)
    else:
        if not args.protocol:
            raise ArgumentError("without a CONFIG, give --protocol (and --baud) so doctor knows "
                                "what to look for, or run `armctl scan`")
        from armctl.servos.scan import scan_port

        baud = args.baud or 1_000_000
        found = scan_port(args.port, [args.protocol], [baud])
        expected = {f.servo_id: f.model for f in found if f.model}
        findings = doctor(args.port, args.protocol, baud, expected)
    marks = {"ok": "ok  ", "warn": "WARN", "fail": "FAIL"}
    for f in findings:
        out(f"{marks[f.level]}  {f.message}")
        if f.fix:
            out(f"      fix: {f.fix}")
    fails = sum(f.level == "fail" for f in findings)
    warns = sum(f.level == "warn" for f in findings)
    out(f"{fails} problem(s), {warns} warning(s)")
    return 4 if fails else 0


def _sweep(session: CalibrationSession, poll: Callable[[float], bool]) -> None:
    """Sample until Enter, showing live present/min/max per joint on one line."""
    last = 0.0
    while True:
        live = session.sample()
        now = time.monotonic()
        if now - last > 0.2:
            last = now
            text = "  ".join(f"{n}: {p} [{lo}..{hi}]" for n, (p, lo, hi) in live.items())
            sys.stdout.write("\r" + text[:200])
            sys.stdout.flush()
        if poll(0.02):
            sys.stdout.write("\n")
            return


def run_calibrate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from armctl.config import load_config
    from armctl.servos.calibrate import CalibrationSession, calibration_file, specs_from_config
    from armctl.servos.calibration_file import save_calibration

    cfg = load_config(args.config)
    arm_id = args.arm_id or cfg.name
    path = Path(args.output) if args.output else Path("calibration") / f"{arm_id}.toml"
    specs = specs_from_config(cfg, args.pose)
    with ExitStack() as stack:
        _cal, bus, _url = _config_bus(cfg, args.port, stack)
        bus.verify([s.servo_id for s in specs])
        session = CalibrationSession(bus, specs)
        session.begin()
        pose = "zero pose (every joint at 0)" if args.pose == "zero" else f"pose {args.pose!r}"
        out(f"Torque is off. Move the arm to its {pose} and press Enter.")
        prompt("")
        session.capture_zero()
        out("Now move every joint slowly through its whole range, then press Enter.")
        _sweep(session, poll_enter)
        results = session.result()
        out(f"{'joint':<16} {'zero':>6} {'range (ticks)':>15} {'deg':>7}  seam  offset")
        for r in results:
            deg = math.degrees(r.span * bus.model(r.spec.servo_id).radians_per_tick)
            off = "-" if r.homing_offset is None else str(r.homing_offset)
            out(f"{r.spec.name:<16} {r.zero_raw:>6} {r.range_raw[0]:>7}..{r.range_raw[1]:<6} "
                f"{deg:>7.1f}  {'yes' if r.wrapped else 'no ':<4}  {off}")
            for problem in r.problems:
                out(f"    problem: {problem}")
        if any(r.problems for r in results):
            raise ConfigError("calibration not written: " + "; ".join(
                f"{r.spec.name}: {p}" for r in results for p in r.problems))
        save_calibration(calibration_file(cfg.name, arm_id, results, set()), path)
        out(f"wrote {path}")
        wanted = [r for r in results if r.homing_offset is not None]
        if wanted and not args.no_eeprom and confirm(
                f"write homing offsets to the EEPROM of servo(s) "
                f"{', '.join(str(r.spec.servo_id) for r in wanted)}?", args.yes):
            written = set(session.write_offsets(results))
            save_calibration(calibration_file(cfg.name, arm_id, results, written), path)
            out(f"homing offsets written to servo(s) {sorted(written)}; updated {path}")
        elif wanted:
            seam = [r.spec.name for r in wanted if r.wrapped]
            out("EEPROM left unchanged" + (f"; joints {seam} cross the encoder seam and need the "
                                          "offset: the file cannot be used until it is written"
                                          if seam else ""))
        if args.export_lerobot is not None:
            from armctl.servos.calibration_file import load_calibration
            from armctl.servos.lerobot_calibration import export_for_lerobot

            target = Path(args.export_lerobot or path.with_suffix(".json"))
            export_for_lerobot(bus, load_calibration(path), cfg, target)
            out(f"wrote {target} (LeRobot calibration)")
    return 0
