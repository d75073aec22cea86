"""Watch the goal-position packets a host writes to a simulated arm (tests and benchmarks).

    tap = GoalTap()
    Arm.open(cfg, port="sim", sim_setup=tap.attach)
    ... tap.times  # time.perf_counter() of every goal-position write that reached the servos

``GoalTap(clock=sim_clock.now)`` stamps the packets with a stepped clock's time instead, so a
test can say on which control tick a packet was written, whatever the machine's speed.

It wraps the SimBus's ``exchange`` (the device side of the wire), parses the bytes with the
sim's own packet reader and keeps the ``sync_write`` / ``write`` packets whose start address is
the servo model's ``goal_position`` register: the moment a goal is on the wire, not when some
Python call returned.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from armctl.motion.sim_factory import SimArm
    from armctl.sim.bus import Reply


class GoalTap:
    """Records when goal-position packets arrive at a simulated bus.

    ``clock``: what stamps each packet, seconds (default ``time.perf_counter``: real time, for
    benchmarks; a stepped clock's ``now`` for deterministic tests)."""

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self.clock = clock
        self.times: list[float] = []
        self._lock = threading.Lock()

    def attach(self, sim_arm: SimArm) -> None:
        """``sim_setup`` hook for :meth:`armctl.arm.Arm.open`: tap ``sim_arm.bus``."""
        from armctl.sim import wire

        bus = sim_arm.bus
        servo = next(iter(bus.servos.values()))
        addr = servo.table.registers["goal_position"].addr
        reader = wire.PacketReader(bus.version)
        inner = bus.exchange
        v2 = bus.version == 2

        def exchange(data: bytes, *, baudrate: int | None = None) -> list[Reply]:
            for pkt in reader.feed(bytes(data)):
                if pkt.name in ("sync_write", "write") and len(pkt.params) >= 2:
                    start = pkt.params[0] | (pkt.params[1] << 8) if v2 else pkt.params[0]
                    if start == addr:
                        with self._lock:
                            self.times.append(self.clock())
            return inner(data, baudrate=baudrate)

        vars(bus)["exchange"] = exchange  # the tap: an instance attribute over the method

    def count(self) -> int:
        with self._lock:
            return len(self.times)

    def first_after(self, t: float) -> float | None:
        """Time of the first goal packet at or after ``t`` (on :attr:`clock`), or None."""
        with self._lock:
            for x in self.times:
                if x >= t:
                    return x
        return None
