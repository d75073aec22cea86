"""The armctl dora node: targets in, joint state and tool pose out, at the loop rate.

Inputs (all optional but ``tick``):

* ``tick`` (``dora/timer/millis/20`` for 50 Hz): one control cycle per tick;
* ``joints``: a joint target (float64, one value per joint, rad / m);
* ``position``: a Cartesian target, x y z (m, world) with an optional fourth value, the
  approach pitch (rad); ``pose``: 16 values, a 4x4 world pose row by row.

Outputs on every tick: ``joints`` (float64, present), ``pose`` (16 float64, tool pose in
the world frame, row-major) and ``status`` (a JSON string: ``held``, ``refused``, ``tick``).

Every target goes through :meth:`armctl.arm.Arm.stream_goal`, the Arm's own safety chain
(soft limits, rate limiter, step limit, workspace), and through the same watchdog as a
served arm: when no target arrived for the watchdog time the arm holds (goal = present),
says so in ``status``, and restarts from rest with the next target. dora drops the oldest
events of an input whose queue is full: give target inputs ``queue_size: 1`` (every target
is absolute, so the newest is the only one that matters) and the node also keeps only the
newest target it has read. ``--role leader`` opens the arm with torque off and only
reports it (a leader moved by hand).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from armctl.config_types import ON_EXIT
from armctl.errors import ArgumentError, ArmctlError, MotionRefusedError
from armctl.remote.watchdog import Lease, default_timeout

if TYPE_CHECKING:
    from armctl.arm import Arm

SOURCE = "dataflow"  # the one upstream a node's lease knows


class ArmNode:
    """The node's logic on an open ``arm``, without dora (see module doc)."""

    def __init__(self, arm: Arm, *, role: str = "follower", watchdog: float | None = None,
                 now: Callable[[], float] = time.monotonic) -> None:
        if role not in ("follower", "leader"):
            raise ArgumentError(f"--role must be 'follower' or 'leader', got {role!r}")
        self.arm = arm
        self.role = role
        rate = float(arm.cfg.safety.control_rate_hz)
        self.lease = Lease(watchdog if watchdog is not None else default_timeout(rate), now=now)
        self.target: np.ndarray | None = None
        self.refused: str | None = None
        self.ticks = 0

    def on_input(self, input_id: str, values: Sequence[float] | np.ndarray) -> None:
        """A target arrived (``joints``, ``position`` or ``pose``); the newest one wins."""
        if self.role == "leader":
            return
        v = np.asarray(values, dtype=float).reshape(-1)
        try:
            q = self._joints_of(input_id, v)
        except MotionRefusedError as exc:  # unreachable: keep the last good target
            self.refused = str(exc)
            self.lease.seen(SOURCE)
            return
        self.refused = None
        self.lease.claim(SOURCE)
        self.target = q

    def _joints_of(self, input_id: str, v: np.ndarray) -> np.ndarray:
        from armctl.kinematics.ik import IKTarget

        if input_id == "joints":
            if v.shape != (self.arm.dof,) or not np.all(np.isfinite(v)):
                raise MotionRefusedError(f"a joint target needs {self.arm.dof} finite values, "
                                         f"got {v.size}")
            return v
        seed = self.target
        if input_id == "pose" and v.size == 16:
            return self.arm.solve(v.reshape(4, 4), seed=seed)
        if input_id == "position" and v.size in (3, 4):
            target = v[:3] if v.size == 3 else IKTarget(position=v[:3], pitch=float(v[3]))
            return self.arm.solve(target, seed=seed)
        raise MotionRefusedError(f"input {input_id!r} with {v.size} values: expected joints "
                                 f"({self.arm.dof}), position (3 or 4) or pose (16)")

    def tick(self) -> dict[str, np.ndarray | str]:
        """One control cycle: watchdog, stream the target, report. Returns the outputs."""
        self.ticks += 1
        if self.lease.expired() is not None:
            self.target = None
            self.arm.stop()  # goal = present; the next target starts from rest
        q = None
        if self.target is not None and self.lease.owner == SOURCE:
            try:
                q = np.asarray(self.arm.stream_goal(self.target).present, dtype=float)
            except ArmctlError as exc:  # a fault or a refusal: hold, say why, wait for a target
                self.refused = str(exc)
                self.target = None
                self.lease.release(SOURCE)
                self.arm.stop()
        if q is None:
            q = np.asarray(self.arm.joints(), dtype=float)
        status = {"held": self.lease.tripped, "refused": self.refused, "tick": self.ticks}
        return {"joints": q, "pose": np.asarray(self.arm.fk(q)).reshape(16),
                "status": json.dumps(status)}


def _parse_q(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise ArgumentError(f"--sim-start: comma-separated joint values (rad), got {text!r}") \
            from None


def main(argv: Sequence[str] | None = None) -> int:
    """Run as a dora node (``path:`` a script that calls this)."""
    p = argparse.ArgumentParser(prog="armctl-dora-node", description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="so101", help="arm config (path or bundled name)")
    p.add_argument("--port", default="sim", help="'sim' (default) or a serial device")
    p.add_argument("--calibration", default=None)
    p.add_argument("--role", choices=("follower", "leader"), default="follower")
    p.add_argument("--watchdog", type=float, default=None, metavar="S",
                   help="hold when no target came for this long (default 5 control periods)")
    p.add_argument("--sim-start", default=None, metavar="Q",
                   help="start joints of the simulated arm, comma-separated rad")
    p.add_argument("--on-exit", choices=ON_EXIT, default=None)
    a = p.parse_args(argv)
    import pyarrow as pa
    from dora import Node  # the [dora] extra

    from armctl.arm import Arm

    arm = Arm.open(a.config, port=a.port, calibration=a.calibration,
                   torque=a.role == "follower", sim_start=_parse_q(a.sim_start),
                   on_exit=a.on_exit)
    logic = ArmNode(arm, role=a.role, watchdog=a.watchdog)
    node = Node()
    try:
        for event in node:
            kind = event["type"]
            if kind == "STOP":
                break
            if kind != "INPUT":
                continue
            if event["id"] == "tick":
                out = logic.tick()
                node.send_output("joints", pa.array(out["joints"], type=pa.float64()))
                node.send_output("pose", pa.array(out["pose"], type=pa.float64()))
                if a.role == "follower":
                    node.send_output("status", pa.array([out["status"]]))
            else:
                logic.on_input(event["id"], event["value"].to_numpy(zero_copy_only=False))
    finally:
        q = arm.joints()
        done = arm.close()
        deg = ", ".join(f"{math.degrees(v):.1f}" for v in q)
        print(f"armctl dora {a.role}: {arm.cfg.name} final joints [{deg}] deg after "
              f"{logic.ticks} ticks; exit policy: {done}", flush=True)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
