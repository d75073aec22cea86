"""``armctl serve CONFIG --listen ENDPOINT [--name NAME]``: serve an arm on Zenoh, and
``armctl arms ENDPOINT...``: list the arms served there.

``serve`` opens the arm as the other commands do (``--port sim`` by default, a real
device only when named), checks every flag before the first byte goes to a servo, prints
one ``serving ...`` line with the endpoint and the name when ready, and serves until
Ctrl-C (exit 0), SIGTERM (143) or SIGHUP (129); then the arm's exit policy runs.
Listening beyond loopback needs ``--allow-remote`` (see docs/remote.md). Needs the
``[remote]`` extra.
"""

from __future__ import annotations

import argparse
import logging
import sys

from armctl.config_types import ON_EXIT


def run_serve(args: argparse.Namespace) -> int:
    from armctl.cli import units
    from armctl.cli.arm_cmds import _check_outputs, _finish, _open
    from armctl.config import load_config
    from armctl.endings import serve_until_stopped
    from armctl.jog.session import _with_rate  # the one --rate rule (5..500 Hz)
    from armctl.remote import keys
    from armctl.remote.link import check_listen, split_endpoint, zenoh_module

    # every flag is checked before the arm is opened (nothing is written to a refused serve)
    zenoh_module()
    split_endpoint(args.listen)
    check_listen(args.listen, allow_remote=args.allow_remote)
    for ep in args.connect:
        split_endpoint(ep)
    cfg = _with_rate(load_config(args.config), args.rate)
    units.check_watchdog(args.watchdog, cfg.safety.control_rate_hz)
    name = keys.check_name(args.name or cfg.name)
    _check_outputs(args)

    from armctl.remote import ArmServer

    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("armctl serve: %(message)s"))
    logging.getLogger("armctl.remote").addHandler(handler)
    arm = _open(args, cfg, torque=not args.no_torque)
    try:
        server = ArmServer(arm, name=name, listen=args.listen, allow_remote=args.allow_remote,
                           watchdog=args.watchdog, zenoh_config=args.zenoh_config,
                           scout=args.scout, connect=tuple(args.connect))
        server.start()
        try:
            for warning in server.warnings:
                print(f"warning: {warning}", file=sys.stderr)
            print(server.ready_line(), flush=True)
            why, code = serve_until_stopped(lambda: None, poll_s=0.5)
            print(f"armctl serve: stopping ({why})", file=sys.stderr, flush=True)
        finally:
            server.close()
    finally:
        _finish(arm)
    return code


def run_arms(args: argparse.Namespace) -> int:
    from armctl.remote import list_arms

    arms = list_arms(args.endpoint, timeout=args.timeout, zenoh_config=args.zenoh_config)
    if not arms:
        print(f"no arm answered at {', '.join(args.endpoint)} within {args.timeout:g} s",
              file=sys.stderr)
        return 1
    for a in arms:
        where = "SIMULATED" if a.get("simulated") else a.get("port")
        driver = a.get("driver") or "nobody"
        print(f"{a['name']}: {a['config']} ({where}) at {a['endpoint']}, loop {a['rate_hz']:g} Hz, "
              f"watchdog {a['watchdog_s']:.2f} s, driven by {driver}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    from armctl.cli.arm_cmds import _add_port_args
    from armctl.remote.link import DEFAULT_ENDPOINT

    p = subparsers.add_parser(
        "serve", help="serve an arm on Zenoh so other machines drive it (Arm.remote, jog "
        "--remote)",
        description="Open the arm (the simulator unless --port names a device) and serve it on "
        "Zenoh at --listen under armctl/NAME/...: state at the loop rate, commands as queries, "
        "streaming targets. One client drives at a time; the watchdog holds the arm when that "
        "client goes silent. Runs until Ctrl-C (exit 0), SIGTERM (143) or SIGHUP (129), then the "
        "exit policy runs.")
    p.add_argument("config", metavar="CONFIG", help="arm config: a path or a bundled name")
    _add_port_args(p)
    p.add_argument("--listen", default=DEFAULT_ENDPOINT, metavar="ENDPOINT",
                   help=f"Zenoh endpoint to listen on (default {DEFAULT_ENDPOINT}, loopback)")
    p.add_argument("--name", default=None, help="name to serve the arm as (default: the "
                   "config's arm name)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --listen address other machines can reach (use TLS and a "
                   "user/password: --zenoh-config)")
    p.add_argument("--zenoh-config", default=None, metavar="FILE",
                   help="Zenoh config file (JSON5): TLS certificates, user/password")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="also connect to this Zenoh endpoint (a router); repeatable")
    p.add_argument("--scout", action="store_true",
                   help="enable Zenoh multicast scouting (off by default)")
    p.add_argument("--watchdog", type=float, default=None, metavar="S",
                   help="hold the arm when its driving client is silent this long (default "
                   "5 control periods: 0.1 s at 50 Hz)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="control loop and state rate (default: the config's "
                   "safety.control_rate_hz)")
    p.add_argument("--no-torque", action="store_true",
                   help="leave torque off: a leader arm moved by hand (`follow --leader-remote`)")
    p.add_argument("--on-exit", choices=ON_EXIT, default=None,
                   help="what the arm does when serve ends (default: the config's "
                   "safety.on_exit)")
    p.add_argument("--trace", default=None, metavar="FILE",
                   help="record every exchange on the wire to this JSONL file")
    p.set_defaults(func=run_serve)

    a = subparsers.add_parser(
        "arms", help="list the arms served at Zenoh endpoints",
        description="Ask the given endpoints which arms they serve (name, config, rate, "
        "watchdog, which client drives).")
    a.add_argument("endpoint", nargs="+", metavar="ENDPOINT",
                   help="Zenoh endpoint of a served arm, e.g. tcp/127.0.0.1:7447")
    a.add_argument("--timeout", type=float, default=5.0, metavar="S",
                   help="how long to wait for every endpoint to answer (default 5 s; it "
                   "returns as soon as all did)")
    a.add_argument("--zenoh-config", default=None, metavar="FILE",
                   help="Zenoh config file (JSON5): TLS certificates, user/password")
    a.set_defaults(func=run_arms)
