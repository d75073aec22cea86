"""``armctl jog [CONFIG] [--port P] [--rate HZ]``: drive the arm from the keyboard.

With no arguments it opens the bundled SO-101 config on the simulator (labelled SIMULATED on
screen); a real port is used only when given. Needs an interactive terminal and the ``[tui]``
extra (Textual). See docs/jog.md for the keys.
"""

from __future__ import annotations

import argparse
import signal
import sys

from armctl.config_types import ON_EXIT

NOT_A_TTY = ("armctl: error: jog needs an interactive terminal (stdin and stdout must be a TTY); "
             "for scripts use `armctl move` or the Python API")
NO_TEXTUAL = ("armctl: error: jog needs Textual: pip install 'armctl-servos[tui]'")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "jog", help="drive the arm from the keyboard (Cartesian or joint jog, TUI)",
        description="Jog the arm from the keyboard: q/a w/s e/d = ±X ±Y ±Z, u/j i/k o/l = "
        "±roll ±pitch ±yaw, Tab joint mode, Space STOP, ? help, Ctrl+Q quit (runs the "
        "config's exit policy). Without CONFIG: the bundled so101 on the simulator.")
    p.add_argument("config", nargs="?", default="so101",
                   help="arm config: a path or a bundled name (default: so101)")
    p.add_argument("--port", default="sim",
                   help="'sim' (default: the simulator of CONFIG), a serial device or a "
                   "pyserial URL")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="control loop rate (default: the config's safety.control_rate_hz)")
    p.add_argument("--calibration", default=None, metavar="FILE",
                   help="calibration file for this arm (`armctl calibrate`'s TOML or a "
                   "LeRobot calibration JSON)")
    p.add_argument("--on-exit", choices=ON_EXIT, default=None,
                   help="what the arm does when the jog ends (default: the config's "
                   "safety.on_exit)")
    p.add_argument("--trace", default=None, metavar="FILE",
                   help="record every exchange on the wire to this JSONL file")
    add_remote_args(p, "jog")
    p.set_defaults(func=run)


def add_remote_args(p: argparse.ArgumentParser, verb: str) -> None:
    """``--remote ENDPOINT`` and ``--zenoh-config FILE``: ``verb`` an arm served elsewhere."""
    p.add_argument("--remote", default=None, metavar="ENDPOINT",
                   help=f"{verb} the arm served as CONFIG (its name) by `armctl serve` at this "
                   "Zenoh endpoint, e.g. tcp/127.0.0.1:7447 (the [remote] extra)")
    p.add_argument("--zenoh-config", default=None, metavar="FILE",
                   help="with --remote: Zenoh config file (TLS, user/password)")


def run(args: argparse.Namespace) -> int:
    # a TUI without a terminal would hang or print escape codes into a pipe: refuse up front
    if not (sys.stdin.isatty() and sys.stdout.isatty()):
        print(NOT_A_TTY, file=sys.stderr)
        return 2
    try:
        from armctl.jog.app import JogApp
    except ImportError:
        print(NO_TEXTUAL, file=sys.stderr)
        return 2
    from armctl.endings import EndedBySignal, deferred, gone_to_null, signal_name
    from armctl.jog.session import open_session
    from armctl.jog.terminal import Once, TerminalWatch

    # opening the arm and drawing the first frame take a few seconds on a slow computer:
    # say so, rather than leave the terminal blank (the TUI then takes the screen)
    where = getattr(args, "remote", None) or args.port or "sim"
    print(f"armctl jog: opening {args.config} ({where}) ...", file=sys.stderr, flush=True)
    if getattr(args, "remote", None):
        from armctl.remote.jog import open_remote_session

        session = open_remote_session(args.config, args.remote, rate_hz=args.rate,
                                      zenoh_config=args.zenoh_config)
    else:
        if args.trace is not None:
            from armctl.teach_files import check_writable

            check_writable(args.trace)
        session = open_session(args.config, port=args.port, rate_hz=args.rate,
                               calibration=args.calibration, trace=args.trace,
                               on_exit=args.on_exit)
    code = 1
    ended: list[int] = []  # the signal that ended the jog (SIGHUP for a terminal gone)

    def quit_for(signum: int) -> None:
        """Ctrl-C, SIGTERM, SIGHUP or the terminal gone quit like Ctrl+Q: the exit policy
        runs in the control loop, then the UI closes; a second one holds a park at once."""
        ended.append(signum)
        gone_to_null()  # the last words cannot fail on a dead terminal
        session.controller.request_exit()

    terminal_gone = Once(lambda: quit_for(signal.SIGHUP))
    watch = TerminalWatch(terminal_gone).start()
    try:
        app = JogApp(session.controller, session.loop, name=session.cfg.name,
                     on_terminal_gone=terminal_gone)
        with deferred(quit_for):  # the UI's thread never unwinds mid-frame
            code = int(app.run() or 0)
    finally:
        watch.stop()
        done = session.close()
    if session.loop.error is not None:
        print(f"armctl: error: jog control loop stopped: {session.loop.error}", file=sys.stderr)
        code = 1
    print(f"armctl jog: {session.cfg.name} closed; exit policy: {done}")
    if ended and code == 0:
        print(f"armctl: ended by {signal_name(ended[0])}", file=sys.stderr)
        code = EndedBySignal.code_of(ended[0])
    return code
