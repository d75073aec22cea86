"""What the arm does when the program ends: ``hold``, ``release`` or ``park_then_release``.

* ``hold``: goal = present for every joint, torque stays on (the arm stays where it is).
* ``release``: torque off for every servo (the arm goes limp: only where it can rest!).
* ``park_then_release``: move to the config's ``park`` pose, bounded by ``park_timeout``,
  then torque off. A second Ctrl-C (SIGINT) while parking holds immediately and skips
  the release; so does a park that cannot finish in time.

The policy runs on ``close()``, on leaving a ``with`` block normally or by an exception,
on Ctrl-C, on SIGTERM (turned into ``SystemExit`` so ``with`` blocks unwind) and at
interpreter exit for an arm that was never closed.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np

from armctl.config_types import ON_EXIT
from armctl.errors import ConfigError, HeldShortError

if TYPE_CHECKING:  # pragma: no cover
    from armctl.motion.core import MotionCore

POLICIES = ON_EXIT  # the exit policies, named once in the config types
PARK_SPEED = 0.5  # fraction of the limits for the park move (full speed if that is too slow)


@contextlib.contextmanager
def second_interrupt_sets(event: threading.Event) -> Iterator[None]:
    """While inside, SIGINT sets ``event`` instead of raising (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        event.set()

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not the main interpreter thread after all
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class SigtermGuard:
    """Turns SIGTERM into SystemExit(143) so ``with Arm.open(...)`` runs its exit policy.

    Installed from the main thread only, over the default handler only (a program with
    its own SIGTERM handler keeps it), and shared by every open arm: the handler goes
    away when the last arm that installed it closes.
    """

    _users = 0
    _previous: object = None
    _lock = threading.Lock()

    def __init__(self) -> None:
        self._counted = False

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        cls = type(self)
        with cls._lock:
            try:
                if cls._users == 0:
                    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
                        return
                    cls._previous = signal.signal(signal.SIGTERM, _raise_exit)
            except ValueError:
                return
            cls._users += 1
            self._counted = True

    def remove(self) -> None:
        if not self._counted:
            return
        cls = type(self)
        with cls._lock:
            self._counted = False
            cls._users -= 1
            if cls._users == 0 and threading.current_thread() is threading.main_thread():
                with contextlib.suppress(ValueError, TypeError):
                    signal.signal(signal.SIGTERM, cls._previous)  # type: ignore[arg-type]


def _raise_exit(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)


def run_exit_policy(core: MotionCore, abort: threading.Event | None = None, *,
                    policy: str = "hold") -> str:
    """Run ``policy`` on the arm of ``core`` now; bounded by ``safety.park_timeout``.

    ``abort`` (or a second Ctrl-C while parking) makes it hold where it is at once.
    Returns a short description of what was done. The bus stays open.
    """
    if policy not in POLICIES:
        raise ConfigError(f"exit policy must be one of {POLICIES}, got {policy!r}")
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
    abort = abort or threading.Event()
    park = core.cfg.poses.get("park") if core.cfg.poses else None
    if park is None:
        core.hold()
        return "hold: no park pose in the config"
    timeout = float(core.cfg.safety.park_timeout)
    stop = threading.Event()  # set by a second Ctrl-C (abort) or by the deadline
    late = threading.Event()

    def watch(t: float) -> None:
        if t > timeout:
            late.set()
        if abort.is_set() or late.is_set():
            stop.set()

    with second_interrupt_sets(abort):
        try:
            traj = core.plan_joints(np.asarray(park, float), speed=PARK_SPEED)
            if traj.duration > timeout:
                traj = core.plan_joints(np.asarray(park, float), speed=1.0)
            stats = core.run(traj, cancel=stop, each_tick=watch,
                             settle_timeout=max(0.1, timeout - traj.duration))
        except KeyboardInterrupt:
            core.hold()
            return "hold: interrupted while parking"
        except HeldShortError as exc:  # the executor holds where it stopped
            return f"hold: park stopped short ({exc.rule} held {exc.joint})"
    if abort.is_set():
        return "hold: parking interrupted (second Ctrl-C)"
    if late.is_set() or stats.cancelled or not stats.settled:
        return f"hold: park did not finish within park_timeout ({timeout:g} s)"
    core.torque_off()
    return "park_then_release: parked, torque off"
