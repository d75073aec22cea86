"""Entry point of the ``armctl`` console script.

Each subcommand lives in its own module under ``armctl.cli`` and exposes
``register(subparsers)``, which adds its parser(s) and sets ``func=run`` (a callable
taking the parsed ``argparse.Namespace`` and returning an exit code). Heavy optional
imports (Textual, matplotlib) happen inside ``run`` so ``armctl --help`` stays fast and
works without the extras.

Errors: an :class:`armctl.errors.ArmctlError` becomes one line on stderr and its
``exit_code``; a file or device the system refuses (``OSError``) one line and exit 2.
Signals (:mod:`armctl.endings`, for the whole command): Ctrl-C exits 130, SIGTERM 143,
SIGHUP (the terminal closed) 129, each after the arm's exit policy ran. Anything else
is a bug in armctl: one line saying so and where to report it, exit 1 (``--debug`` or
``ARMCTL_DEBUG=1`` shows the traceback).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from armctl._version import __version__
from armctl.endings import EndedBySignal, ending_on_signals, signal_name
from armctl.errors import ArmctlError

log = logging.getLogger("armctl.cli")
REPORT_TO = "the armctl issue tracker (include the command and `armctl --debug ...` output)"

# Subcommand modules, in the order their commands appear in --help.
COMMAND_MODULES: list[str] = [
    "armctl.cli.kinematics_cmds",  # info, fk, urdf
    "armctl.cli.ik_cmd",  # ik
    "armctl.cli.check_cmd",  # check (collisions)
    "armctl.cli.shapes_cmd",  # shapes (URDF collision geometry -> [[link]])
    "armctl.cli.sim_cmds",  # sim serve, trace record
    "armctl.cli.servo_cmds",  # ports, scan, servo, doctor, calibrate
    "armctl.cli.arm_cmds",  # move, home, teach, follow, run
    "armctl.cli.jog_cmd",  # jog
    "armctl.cli.serve_cmd",  # serve, arms
    "armctl.cli.plot_cmds",  # plot, workspace, teach plot, view
    "armctl.cli.panel_cmd",  # panel
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="armctl",
        description="Drive serial-bus-servo robot arms (Dynamixel, Feetech): kinematics, "
        "simulated bus, servo tools, jog.",
    )
    parser.add_argument("--version", action="version", version=f"armctl {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks for errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:  # a module it imports: a bug or a missing dependency
                raise
            # a command module missing (a broken install) must not break the other commands
            log.warning("armctl: %s is missing, its commands are left out (reinstall armctl)",
                        name)
            continue
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 0
    debug = args.debug or bool(os.environ.get("ARMCTL_DEBUG"))
    try:
        with ending_on_signals():
            return int(func(args) or 0)
    except EndedBySignal as ended:
        print(f"armctl: ended by {signal_name(ended.signum)}", file=sys.stderr)
        return EndedBySignal.code_of(ended.signum)
    except ArmctlError as exc:
        if debug:
            raise
        print(f"armctl: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("armctl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:  # a file, folder or device the system refused: the user can fix it
        if debug:
            raise
        where = f": {exc.filename}" if exc.filename else ""
        print(f"armctl: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug: say so in one line, never a wall of traceback
        if debug:
            raise
        print(f"armctl: internal error ({type(exc).__name__}: {exc}). This is a bug in armctl, "
              f"not your mistake: please report it to {REPORT_TO}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
