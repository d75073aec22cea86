"""What every ending must leave behind, read from outside the process: the exit policy's
packets on the wire (a ``--trace`` file) and no port lock left."""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests" / "arm"))

from simtap import WireTap  # noqa: E402  (the wire tap of the arm tests)

SO101_SERVOS = {1, 2, 3, 4, 5, 6}  # five joints and the gripper, all STS3215


def assert_released_at_the_end(trace: Path, model: str = "STS3215",
                               ids: set[int] = SO101_SERVOS) -> None:
    """The ``release`` exit policy ran: the last torque write switches every servo off and
    no goal follows it."""
    tap = WireTap.from_trace(trace)
    torque = tap.torque_writes(model)
    assert torque, f"no torque write in {trace}"
    t_off, last = torque[-1]
    assert set(last) == ids and not any(last.values()), f"last torque write: {last}"
    goals = tap.register_writes("goal_position", model)
    assert not goals or goals[-1][0] <= t_off, "a goal was written after the release"


def assert_no_lock(lock_dir: Path) -> None:
    left = sorted(p.name for p in lock_dir.glob("*.lock"))
    assert not left, f"port lock(s) left behind: {left}"
