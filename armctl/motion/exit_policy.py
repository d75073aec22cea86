"""What the arm does when the program ends: ``hold``, ``release`` or ``park_then_release``.

* ``hold``: goal = present for every joint, torque stays on (the arm stays where it is).
* ``release``: torque off for every servo (the arm goes limp: only where it can rest!).
* ``park_then_release``: move to the config's ``park`` pose, bounded by ``park_timeout``,
  then torque off. A second Ctrl-C (or SIGTERM, SIGHUP) while parking holds immediately
  and skips the release; so does a park that cannot finish in time.

The policy runs on ``close()``, on leaving a ``with`` block normally or by an exception,
on Ctrl-C, SIGTERM and SIGHUP (see :mod:`armctl.endings`: they unwind ``with`` blocks) and
at interpreter exit for an arm that was never closed. A signal while the policy runs never
cuts its writes: it makes a park hold at once and ends nothing else.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

import numpy as np

from armctl.config_types import ON_EXIT
from armctl.endings import deferred
from armctl.errors import ArgumentError, HeldShortError
from armctl.motion.core import is_raised

if TYPE_CHECKING:  # pragma: no cover
    from armctl.motion.core import MotionCore

PARK_SPEED = 0.5  # fraction of the limits for the park move (full speed if that is too slow)


def run_exit_policy(core: MotionCore, abort: threading.Event | None = None, *,
                    policy: str = "hold") -> str:
    """Run ``policy`` on the arm of ``core`` now; bounded by ``safety.park_timeout``.

    ``abort`` (or a Ctrl-C, SIGTERM or SIGHUP meanwhile) makes it hold where it is at once;
    such a signal is absorbed (it never cuts a write half-way). Returns a short description
    of what was done. The bus stays open.
    """
    if policy not in ON_EXIT:
        raise ArgumentError(f"exit policy must be one of {ON_EXIT}, got {policy!r}",
                            key="policy")
    abort = abort or threading.Event()
    with deferred(abort):
        return _run(core, abort, policy)


def _run(core: MotionCore, abort: threading.Event, policy: str) -> str:
    core.cancel()
    if not core.torque_on:
        return "nothing (torque was off)"
    if policy == "hold":
        core.hold()
        return "hold: goal = present, torque on"
    if policy == "release":
        core.hold()
        core.torque_off()
        return "release: torque off"
    park = core.cfg.poses.get("park") if core.cfg.poses else None
    if park is None:
        core.hold()
        return "hold: no park pose in the config"
    timeout = float(core.cfg.safety.park_timeout)
    stop = threading.Event()  # set by a second signal (abort) or by the deadline
    late = threading.Event()

    ran = [0.0]  # s into the park when it ended

    def watch(t: float) -> None:
        ran[0] = t
        if t > timeout:
            late.set()
        if abort.is_set() or late.is_set():
            stop.set()

    try:
        traj = core.plan_joints(np.asarray(park, float), speed=PARK_SPEED)
        if traj.duration > timeout:
            traj = core.plan_joints(np.asarray(park, float), speed=1.0)
        # settling past the planned end: as long as any motion may (safety.settle_timeout),
        # within what the park's deadline leaves
        settle = min(float(core.cfg.safety.settle_timeout), max(0.1, timeout - traj.duration))
        stats = core.run(traj, cancel=stop, each_tick=watch, settle_timeout=settle)
    except KeyboardInterrupt:  # a program's own SIGINT handler, not armctl's, raised it
        core.hold()
        return "hold: interrupted while parking"
    except HeldShortError as exc:  # the executor holds where it stopped
        return f"hold: park stopped short ({exc.rule} held {exc.joint})"
    if abort.is_set():
        return "hold: parking interrupted (second Ctrl-C or signal)"
    moved = ran[0] >= traj.duration  # the park's path was run to its end
    if (late.is_set() and not moved) or (stats.cancelled and not late.is_set()):
        return f"hold: park did not finish within park_timeout ({timeout:g} s)"
    if not stats.settled:
        # the park ran its path, but a real arm sags under its own weight and may never
        # settle on park within the tolerance: released if it no longer would fall
        if is_raised(core.cfg, core.fk, core.read_q()):
            return "hold: park ended short of park, still raised"
        core.torque_off()
        return (f"park_then_release: lowered to park ({stats.final_error * 1000:.0f} "
                "mrad short, no longer raised), torque off")
    core.torque_off()
    return "park_then_release: parked, torque off"
