"""``armctl panel CONFIG [--port P [--physics] | --remote ENDPOINT]``: the arm in the browser.

Checks every flag before the arm is opened, serves one page on 127.0.0.1 (another address
only with ``--allow-remote`` and ``--password-file``), prints its URL and serves until
Ctrl-C, SIGTERM or SIGHUP (a closed terminal); then the exit policy runs through the
panel's control loop. Needs the ``[viz]`` extra (viser). See docs/panel.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from armctl.config_types import ON_EXIT
from armctl.errors import ArgumentError

PASSWORD_ENV = "ARMCTL_PANEL_PASSWORD"


def _password(args: argparse.Namespace) -> str | None:
    """The panel's password: the first line of ``--password-file``, else the environment."""
    if args.password_file:
        try:
            text = Path(args.password_file).read_text(encoding="utf-8")
        except OSError as exc:
            raise ArgumentError(f"--password-file {args.password_file}: {exc.strerror}") from None
        first = text.splitlines()[0].strip() if text.strip() else ""
        if not first:
            raise ArgumentError(f"--password-file {args.password_file} is empty")
        return first
    return os.environ.get(PASSWORD_ENV) or None


def run(args: argparse.Namespace) -> int:
    from armctl.endings import serve_until_stopped
    from armctl.panel.app import check_host, open_panel
    from armctl.viz.live import require_viser

    # everything is checked before the arm is opened: a refused panel writes nothing
    require_viser()
    password = _password(args)
    check_host(args.host, allow_remote=args.allow_remote, password=password)
    if not 0 <= args.http_port <= 65535:
        raise ArgumentError(f"--http-port must be 0..65535, got {args.http_port}")
    if args.duration is not None and not args.duration > 0:
        raise ArgumentError(f"--duration must be > 0 s, got {args.duration:g}")
    if args.remote and (args.on_exit or args.calibration or args.physics):
        raise ArgumentError("--on-exit, --calibration and --physics belong where the arm is "
                            "served (`armctl serve ... --on-exit ... --calibration ...`; "
                            "`armctl sim serve CONFIG --physics`), not --remote")
    kwargs = {} if args.remote else {"on_exit": args.on_exit, "physics": args.physics}
    # Ctrl-C, SIGTERM and SIGHUP (a closed terminal) come as armctl's one handler raises them
    # (armctl.endings): they unwind to panel.close(), so the exit policy runs
    panel = open_panel(args.config, port=args.port, remote=args.remote, host=args.host,
                       http_port=args.http_port, allow_remote=args.allow_remote,
                       password=password, zenoh_config=args.zenoh_config,
                       calibration=args.calibration, **kwargs)
    try:
        for warning in panel.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        physics = ", physics (MuJoCo)" if args.physics else ""
        print(f"panel of {panel.session.cfg.name} ({panel.driver.controller.snapshot.label}"
              f"{physics}) on {panel.url}; Ctrl-C to stop", flush=True)
        end = None if args.duration is None else time.monotonic() + args.duration

        def done() -> str | None:
            if not panel.loop.alive:
                return "the loop ended"
            return "--duration" if end is not None and time.monotonic() >= end else None

        why, code = serve_until_stopped(done)
        print(f"armctl panel: stopping ({why})", file=sys.stderr, flush=True)
    finally:
        message = panel.close()
    if panel.loop.error is not None:
        print(f"armctl: error: panel control loop stopped: {panel.loop.error}", file=sys.stderr)
        return 1
    print(f"exit policy: {message}")
    return code


def register(subparsers: argparse._SubParsersAction) -> None:
    from armctl.cli.arm_cmds import _add_port_args, add_physics_arg
    from armctl.cli.jog_cmd import add_remote_args

    p = subparsers.add_parser(
        "panel", help="the arm in the browser: drag the tool, joints, STOP, calibrate, record "
        "(needs the [viz] extra: viser)",
        description="Serve one page that shows the arm in 3D and drives it: drag the tool's "
        "handle, joint sliders, gripper, home/park, speed, STOP (latched until resume), "
        "torque, the calibration sweep, recordings. Dragging goes through the jog's IK, limits "
        "and deadman. One page drives at a time; any page may STOP. Runs until Ctrl-C, SIGTERM "
        "or SIGHUP, then the exit policy runs.")
    p.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
    _add_port_args(p)  # --port (default sim), --calibration
    add_physics_arg(p)
    add_remote_args(p, "drive")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to serve the page on (default 127.0.0.1: this machine only)")
    p.add_argument("--http-port", type=int, default=8080, metavar="N",
                   help="web port (default 8080; 0 = any free port; the next free one is "
                   "taken when it is busy: the printed URL says which)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --host other machines can reach (needs --password-file)")
    p.add_argument("--password-file", default=None, metavar="FILE",
                   help=f"pages must enter this password (the file's first line; or set "
                   f"{PASSWORD_ENV}) before they drive")
    p.add_argument("--on-exit", choices=ON_EXIT, default=None,
                   help="what the arm does when the panel ends (default: the config's "
                   "safety.on_exit)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after this many seconds (default: until Ctrl-C)")
    p.set_defaults(func=run)
