"""Cartesian streaming targets are solved here, off the control thread: the newest wins.

A served arm's control tick must keep its rate whatever a client streams. Solving a target
the arm cannot reach costs a whole IK search (tens of ms, far more than a control period),
so the tick never solves: it streams toward the last goal solved. This one thread takes
the newest target handed to it (older ones that were not started yet are dropped), solves
it once and reports the joints or the refusal; a target equal to the last one is never
handed over again (the server checks), so an unreachable target is searched once, refused
once and reported, not searched every tick. After a refusal the thread rests
:data:`REFUSED_PAUSE` before the next search: a client streaming ever new unreachable
targets costs at most one search per pause (a search holds Python's lock in turns with the
control thread, and slows it).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from armctl.errors import ArmctlError

if TYPE_CHECKING:  # pragma: no cover
    from armctl.kinematics.ik.tasks import IKTargetLike
    from armctl.remote.door import Target

log = logging.getLogger("armctl.remote")

REFUSED_PAUSE = 0.25  # s the solver rests after a refused target (newer ones wait, the newest wins)


@dataclass(frozen=True)
class Job:
    """One target to solve: whose (``token``), which (``n``, increasing), what, the seed."""

    token: str
    n: int
    target: Target
    seed: np.ndarray | None


class TargetSolver:
    """Solves :class:`Job` s with ``solve(ik_target, seed)`` on a daemon thread and calls
    ``done(job, q, error)`` with the joints or the exception it raised."""

    def __init__(self, solve: Callable[[IKTargetLike, np.ndarray | None], np.ndarray],
                 done: Callable[[Job, np.ndarray | None, Exception | None], None]) -> None:
        self._solve = solve
        self._done = done
        self._job: Job | None = None
        self._wake = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="armctl-remote-ik", daemon=True)
        self._thread.start()

    def submit(self, job: Job) -> None:
        """Solve ``job`` next (a job not yet started is replaced: the newest wins)."""
        with self._wake:
            self._job = job
            self._wake.notify()

    def close(self) -> None:
        with self._wake:
            self._closed = True
            self._wake.notify()
        self._thread.join(5.0)

    def _run(self) -> None:
        while True:
            with self._wake:
                while self._job is None and not self._closed:
                    self._wake.wait()
                job = self._job
                if self._closed or job is None:  # woken by close()
                    return
                self._job = None
            try:
                q = self._solve(job.target.ik_target(), job.seed)
            except Exception as exc:  # a refusal, or a bug (logged): both reach the client
                if not isinstance(exc, ArmctlError):
                    log.error("armctl serve: solving a streaming target failed: %s: %s",
                              type(exc).__name__, exc)
                self._done(job, None, exc)
                with self._wake:
                    self._wake.wait_for(lambda: self._closed, REFUSED_PAUSE)
            else:
                self._done(job, np.asarray(q, dtype=float), None)

