"""Handles for motions running in the background (``wait=False``)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Generic, TypeVar

from armctl.errors import MotionTimeoutError

if TYPE_CHECKING:  # pragma: no cover
    from armctl.motion.plan import PlanChange

T = TypeVar("T")


class MoveHandle(Generic[T]):
    """A motion running in a background thread.

    ``wait(timeout=None)`` blocks until it ends and returns its
    :class:`armctl.motion.executor.MotionStats`, re-raising any error the motion hit
    (a fault, a following error); ``done`` says whether it has ended; ``cancel()``
    stops it where it is (hold) and returns at once. ``changes``: what the planner changed
    of what was asked (:class:`armctl.motion.plan.PlanChange`, as ``Plan.changes``).
    """

    _result: T  # set by the thread before it ends without an error: wait() reads it then

    def __init__(self, target: Callable[[threading.Event], T], name: str = "armctl-move", *,
                 changes: tuple[PlanChange, ...] = ()):
        self.changes = tuple(changes)
        self._cancel = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(target,), name=name, daemon=True)
        self._thread.start()

    def _run(self, target: Callable[[threading.Event], T]) -> None:
        try:
            self._result = target(self._cancel)
        except BaseException as exc:  # handed to wait(): never lost in the thread
            self._error = exc

    @property
    def done(self) -> bool:
        return not self._thread.is_alive()

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    def cancel(self) -> None:
        """Ask the motion to stop now (it holds where it is); does not wait."""
        self._cancel.set()

    def wait(self, timeout: float | None = None) -> T:
        """Wait for the end; returns the motion's stats, raises its error. ``timeout`` in s."""
        self._thread.join(timeout)
        if self._thread.is_alive():
            raise MotionTimeoutError(f"motion still running after {timeout} s: wait longer, or "
                                     "cancel() it")
        if self._error is not None:
            raise self._error
        return self._result

    def __repr__(self) -> str:
        state = "done" if self.done else "running"
        return f"<MoveHandle {state}{' cancelled' if self.cancelled else ''}>"
