"""Test helpers: open arms on a stepped simulator and tap every packet on the wire.

:class:`WireTap` wraps the SimBus's ``exchange`` so it sees every instruction packet the
host sends (the handshake included). :meth:`WireTap.goal_writes` decodes every sync
write / write of ``goal_position`` back to joint values, so tests can check what reached
the servos, not what the Arm meant to send.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from armctl.protocol.tables import get_model
from armctl.sim import wire

_WRITES = (wire.WRITE, wire.SYNC_WRITE, wire.REG_WRITE, wire.BULK_WRITE)


@dataclass
class WireTap:
    """Every instruction packet the host sent to a SimBus, with the sim time it was sent."""

    sim: object
    packets: list[tuple[float, wire.Packet]] = field(default_factory=list)
    # device-side present ticks of every servo when each packet arrived (before it acted)
    present: list[dict[int, float]] = field(default_factory=list)
    version: int = 0

    @classmethod
    def from_trace(cls, path) -> WireTap:
        """The host's packets of a recorded trace file (present positions unknown)."""
        from armctl.sim.trace import load_exchanges

        trace = load_exchanges(path)
        tap = cls(None, version=trace.version)
        reader = wire.PacketReader(trace.version)
        for ex in trace.exchanges:
            for pkt in reader.feed(ex.tx):
                tap.packets.append((ex.t, pkt))
                tap.present.append({})
        return tap

    def __post_init__(self) -> None:
        if self.sim is None:
            return
        bus = self.sim.bus
        self.version = bus.version
        reader = wire.PacketReader(bus.version)
        original = bus.exchange

        def tapped(data, **kw):
            for pkt in reader.feed(bytes(data)):
                self.packets.append((bus.clock.now(), pkt))
                self.present.append({s.id: float(s.position) for s in bus.all_servos()})
            return original(data, **kw)

        bus.exchange = tapped

    # -- decoding -------------------------------------------------------------------------
    def writes(self) -> list[wire.Packet]:
        return [p for _, p in self.packets if p.code in _WRITES]

    def _addr(self, v2: bool, params: bytes) -> tuple[int, int, int]:
        """(address, data length, header size) of a sync write's parameters."""
        if v2:
            return params[0] | params[1] << 8, params[2] | params[3] << 8, 4
        return params[0], params[1], 2

    def register_writes(self, register: str, model: str) -> list[tuple[float, dict[int, int]]]:
        """Every value written to ``register`` as (time, {id: raw}) in wire order."""
        table = get_model(model)
        reg = table.registers[register]
        order = "little" if table.byte_order == "little" else "big"
        v2 = self.version == 2
        out = []
        self._last_present = []
        for (t, p), present in zip(self.packets, self.present):
            n_before = len(out)
            if p.code == wire.SYNC_WRITE:
                addr, n, head = self._addr(v2, p.params)
                if not addr <= reg.addr < addr + n:
                    continue
                off = reg.addr - addr
                body = p.params[head:]
                vals = {}
                for k in range(0, len(body), n + 1):
                    sid = body[k]
                    raw = body[k + 1 + off:k + 1 + off + reg.size]
                    vals[sid] = int.from_bytes(raw, order)
                out.append((t, vals))
            elif p.code in (wire.WRITE, wire.REG_WRITE):
                addr = (p.params[0] | p.params[1] << 8) if v2 else p.params[0]
                data = p.params[2:] if v2 else p.params[1:]
                if addr <= reg.addr < addr + len(data):
                    off = reg.addr - addr
                    out.append((t, {p.id: int.from_bytes(data[off:off + reg.size], order)}))
            if len(out) > n_before:
                self._last_present.append(present)
        return out

    def goal_joints(self, arm, *, with_present: bool = False):
        """Every goal_position sync write to the arm's joints, as joint vectors (SI).

        ``with_present=True`` also returns the servos' present joints when each arrived.
        """
        entries = [arm.driver.cal[n] for n in arm.names]
        model = entries[0].model
        rows, here = [], []
        writes = self.register_writes("goal_position", model)
        for (_, vals), present in zip(writes, self._last_present):
            if all(e.servo_id in vals for e in entries):
                rows.append([e.calibration.to_q(_signed(vals[e.servo_id], e.model))
                             for e in entries])
                here.append([e.calibration.to_q(present[e.servo_id]) if e.servo_id in present
                             else np.nan for e in entries])
        goals = np.array(rows).reshape(-1, arm.dof)
        if with_present:
            return goals, np.array(here).reshape(-1, arm.dof)
        return goals

    def torque_writes(self, model: str) -> list[tuple[float, dict[int, int]]]:
        return self.register_writes("torque_enable", model)


def _signed(raw: int, model: str) -> int:
    from armctl.protocol.tables import decode_value

    return decode_value(get_model(model).registers["goal_position"], raw)


def assert_goals_safe(arm, tap: WireTap, *, tol_ticks: float = 1.0) -> int:
    """No goal on the wire outside the soft limits; no step bigger than the step limit.

    A step is measured from the previous goal, or - for a stop (goal = present) - from
    where the servo really was: holding a blocked joint where it is moves nothing.
    Returns how many goal vectors were checked.
    """
    goals, present = tap.goal_joints(arm, with_present=True)
    tick = max(arm.driver.cal[n].calibration.radians_per_tick for n in arm.names)
    tol = tol_ticks * tick + 1e-9
    lo, hi = arm.soft_lower - tol, arm.soft_upper + tol
    for k, g in enumerate(goals):
        bad = np.flatnonzero((g < lo) | (g > hi))
        assert not bad.size, (f"goal {k} outside soft limits: joint {arm.names[bad[0]]} = "
                              f"{math.degrees(g[bad[0]]):.2f} deg")
    if len(goals) > 1:
        from_present = np.abs(goals[1:] - present[1:])
        steps = np.abs(np.diff(goals, axis=0))
        steps = np.where(np.isnan(from_present), steps, np.minimum(steps, from_present))
        limit = arm.executor.step_limit + tol
        worst = np.max(steps / limit)
        assert worst <= 1.0, f"goal step {worst:.2f}x the per-tick limit"
    return len(goals)


def home_plus(arm, delta) -> np.ndarray:
    """The config's home joints plus ``delta`` (rad/m)."""
    return np.asarray(arm.cfg.poses["home"], dtype=float) + np.asarray(delta, dtype=float)


def at_tick(arm, n: int, action) -> None:
    """Run ``action()`` once, on control tick ``n`` of the next motion."""
    count = {"k": 0}

    def hook(res):
        count["k"] += 1
        if count["k"] == n:
            action()

    arm.executor.on_tick = hook


def guarded_config(tmp_path) -> str:
    """so101 with a table plane 2 cm up and a workspace box that ends at x = 0.25 m."""
    import re

    from armctl.config import load_config

    text = re.sub(r"(?m)^table_z = .*$", "table_z = 0.02", load_config("so101").path.read_text())
    text = text.replace("[safety]\n", "[safety]\n"
                        "workspace = { min = [-0.5, -0.5, -0.2], max = [0.25, 0.5, 0.6] }\n")
    path = tmp_path / "so101_guarded.toml"
    path.write_text(text)
    return str(path)
