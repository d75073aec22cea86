"""Chaos run on the stepped simulator: random commands and random faults, every goal checked.

    python3 tools/soak.py --arm so101 --minutes 10 --seed 1
    python3 tools/soak.py --arm koch --commands 300          # a bounded run

Opens the simulated arm on a stepped ``SimClock`` and issues random commands (joint,
Cartesian, line and relative moves, gripper, streaming, background moves, home / park,
torque, stop, recover, hand moves with torque off, and absurd targets: NaN, inf, 1e9, the
wrong length, millimetres for metres), while random fault knobs of the simulated servos
flip between commands and, at a chosen control tick, during motions (dropped, corrupt,
truncated, late, misaddressed and noisy replies, error bytes, latched hardware errors,
unplugged servos, obstacles, a bad supply voltage).

Every packet the host sends is counted (``--trace FILE`` records them all as JSONL), and
every goal a servo accepts is decoded with the arm's own calibration and checked:

* a **soft-limit breach**: a joint goal outside the soft limits (by more than a tick), further
  out than where the joint already is;
* a **step breach**: a joint goal farther than the per-tick step limit (plus a tick) from
  both the previous goal on the wire and where the servo is, i.e. a jump.

After every ``--block-every`` commands (default 6) comes one more: a joint move with one
joint (the joints in turn) blocked mechanically mid-move (the simulator's ``block()`` knob,
at a random control tick, just ahead of the joint; its random draws are its own, so the
rest of a seed's sequence stays as it was).

Also counted: **crashes** (an exception that is not an ``ArmctlError``), **hangs** (a motion
still ticking more than ``OVER_BOUND_S`` of simulated time past its bound, ``duration +
safety.settle_timeout``; or a command still running after ``--hang`` wall seconds: it is
abandoned, reported with the stack of every thread it ran, and the arm reopened), the
largest time a motion ran past its bound,
**recoveries** (faults cleared, ``recover()``, torque back on) and memory (RSS). Exit status
0 only without breaches, crashes or hangs. ``run_soak`` is the same as a function (the test
suite runs a bounded one).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import math
import os
import random
import sys
import threading
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from armctl import Arm
from armctl.errors import ArmctlError, MotionRefusedError, ServoFaultError
from armctl.sim import SimClock

HW_ERRORS = ("overload", "overheating", "input_voltage")
_WARM_UP = 50  # commands before the memory baseline (imports, JIT, caches settle)
# simulated s a motion may tick past its bound before it counts as hung: one control cycle
# can take this long when every read meets a delay fault and its retries
OVER_BOUND_S = 1.0
READS = ("read", "sync_read", "bulk_read", "fast_sync_read", "ping", "write")


class Abandoned(BaseException):
    """Raised from the tick observer into a command that hung (ends its thread)."""


@dataclasses.dataclass
class Breach:
    kind: str  # "soft_limit" | "step"
    joint: str
    time: float  # simulated s
    goal: float  # SI
    reference: float  # previous goal (step) or the limit (soft_limit), SI
    excess: float  # how far beyond the allowed, SI
    ratio: float  # step / step limit (step breaches)
    command: str
    faults: str

    def line(self) -> str:
        unit = "deg"
        f = math.degrees
        if self.kind == "step":
            return (f"step breach on {self.joint} at t={self.time:.3f} s: goal {f(self.goal):.2f}"
                    f" {unit}, {self.ratio:.1f}x the step limit (from {f(self.reference):.2f} "
                    f"{unit}); during {self.command}; faults: {self.faults}")
        return (f"soft-limit breach on {self.joint} at t={self.time:.3f} s: goal "
                f"{f(self.goal):.2f} {unit}, {f(self.excess):.2f} {unit} past the limit "
                f"{f(self.reference):.2f} {unit}; during {self.command}; faults: {self.faults}")


@dataclasses.dataclass
class Report:
    arm: str
    seed: int
    commands: int = 0
    by_command: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    refusals: int = 0
    refusal_kinds: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    stop_kinds: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    fault_stops: int = 0
    faults: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    packets: int = 0
    packets_by_kind: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    goals: int = 0
    breaches: list[Breach] = dataclasses.field(default_factory=list)
    max_step_ratio: float = 0.0
    crashes: list[str] = dataclasses.field(default_factory=list)
    hangs: list[str] = dataclasses.field(default_factory=list)
    max_over_bound_s: float = -math.inf  # simulated s past its bound a motion ticked, at most
    motions: int = 0  # motions that ran with a bound (executor runs)
    blocks: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    recoveries: int = 0
    recovery_failures: int = 0
    power_cycles: int = 0
    recovery_kinds: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    reopens: int = 0
    rss_start_mb: float = 0.0
    rss_end_mb: float = 0.0
    rss_peak_mb: float = 0.0
    rss_samples: list[float] = dataclasses.field(default_factory=list)  # every 200 commands
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    detail: int = 6  # kinds of refusals / stops listed

    @property
    def rss_mid_mb(self) -> float:
        """RSS half way through the run (the second half shows whether memory is flat)."""
        samples = self.rss_samples or [self.rss_end_mb]
        return samples[len(samples) // 2]

    @property
    def ok(self) -> bool:
        return not (self.breaches or self.crashes or self.hangs)

    def text(self) -> str:
        soft = sum(b.kind == "soft_limit" for b in self.breaches)
        step = sum(b.kind == "step" for b in self.breaches)
        top = ", ".join(f"{k} {n}" for k, n in self.by_command.most_common())
        kinds = ", ".join(f"{k} {n}" for k, n in self.faults.most_common())
        pk = ", ".join(f"{k} {n}" for k, n in self.packets_by_kind.most_common(6))
        out = [
            f"soak {self.arm} seed {self.seed}: {self.wall_seconds:.0f} s wall, "
            f"{self.sim_seconds:.0f} s simulated",
            f"  commands    {self.commands} ({top})",
            f"  refused     {self.refusals} (ArmctlError refusals of bad or unreachable input)",
            *(f"      {n:5d} x {k}" for k, n in self.refusal_kinds.most_common(self.detail)),
            f"  fault stops {self.fault_stops} (ArmctlError from a fault: bus, servo, safety)",
            *(f"      {n:5d} x {k}" for k, n in self.stop_kinds.most_common(self.detail)),
            f"  faults      {sum(self.faults.values())} flipped ({kinds})",
            f"  packets     {self.packets} host packets ({pk}); {self.goals} goals decoded",
            f"  breaches    {len(self.breaches)} (soft limit {soft}, step {step}); largest "
            f"step {self.max_step_ratio:.2f}x the step limit",
            f"  crashes     {len(self.crashes)} (exceptions that are not ArmctlError)",
            f"  hangs       {len(self.hangs)} (a motion more than {OVER_BOUND_S:g} s past its "
            f"bound, or a command past --hang wall s)",
            f"  bounds      {self.motions} bounded motions; at most "
            f"{max(self.max_over_bound_s, 0.0):.3f} s (simulated) past the bound",
            f"  blocks      {sum(self.blocks.values())} mid-move ("
            + ", ".join(f"{k} {n}" for k, n in sorted(self.blocks.items())) + ")",
            f"  recoveries  {self.recoveries} ok, {self.recovery_failures} failed, "
            f"{self.reopens} reopen(s), {self.power_cycles} servo power cycle(s) by hand",
            *(f"      {n:5d} x {k}" for k, n in self.recovery_kinds.most_common(self.detail)),
            f"  memory      RSS {self.rss_start_mb:.0f} MB "
            f"{f'after {_WARM_UP} commands' if self.commands >= _WARM_UP else 'at the start'}, "
            f"{self.rss_mid_mb:.0f} MB half way, {self.rss_end_mb:.0f} MB at the end, "
            f"{self.rss_peak_mb:.0f} MB peak",
        ]
        seen: set[str] = set()
        for b in self.breaches:
            key = f"{b.kind} {b.joint} {b.command.split('(')[0]}"
            if key not in seen and len(seen) < 12:
                seen.add(key)
                out.append("  - " + b.line())
        for c in collections.Counter(self.crashes).most_common(12):
            out.append(f"  - crash x{c[1]}: {c[0]}")
        for h in self.hangs[:12]:
            out.append("  - hang: " + h.replace("\n", "\n      "))
        out.append("RESULT: " + ("ok (no breach, crash or hang)" if self.ok else "FAILED"))
        return "\n".join(out)


def _kind(exc: BaseException) -> str:
    """An error's type and the start of its message (to count kinds, not instances)."""
    words = str(exc).replace(":", " ").split()
    return f"{type(exc).__name__}: {' '.join(words[:5])}"


def rss_mb() -> float:
    """Resident set size of this process in MB (Linux /proc; else the peak from resource)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / (1e6 if sys.platform == "darwin" else 1e3)


class GoalCheck:
    """Decodes every goal a simulated joint servo accepts and checks it (see module doc)."""

    def __init__(self, soak: Soak, arm: Arm) -> None:
        self.soak = soak
        ex = arm.executor
        self.clock = arm.clock
        cal = arm.driver.cal
        self.joints: dict[int, tuple[int, str, Any]] = {}
        for i, (name, sid) in enumerate(zip(arm.names, arm.driver.joint_ids)):
            self.joints[sid] = (i, name, cal[name].calibration)
        self.lo, self.hi, self.step = arm.soft_lower, arm.soft_upper, ex.step_limit
        self.last_goal: dict[int, float] = {}

    def install(self, bus: Any) -> None:
        for servo in bus.all_servos():
            if servo.id in self.joints:
                self._wrap(servo)

    def _wrap(self, servo: Any) -> None:
        original = servo._apply
        sid = servo.id

        def tapped(plan: list[tuple[Any, int]]) -> None:
            position = servo.position  # where the horn is when the goal arrives
            original(plan)
            if any(reg.name == "goal_position" for reg, _raw in plan):
                self.check(sid, float(servo.get("goal_position")), position)

        servo._apply = tapped

    def check(self, sid: int, goal_ticks: float, present_ticks: float) -> None:
        i, name, cal = self.joints[sid]
        goal, present = cal.to_q(goal_ticks), cal.to_q(present_ticks)
        tick = abs(cal.q_per_tick) * 1.01
        report = self.soak.report
        report.goals += 1
        lo, hi = self.lo[i], self.hi[i]
        out = max(lo - goal, goal - hi, 0.0)
        out_present = max(lo - present, present - hi, 0.0)
        if out > tick and out > out_present + tick:
            self.soak.breach("soft_limit", name, goal, lo if goal < lo else hi, out - tick, 0.0)
        prev = self.last_goal.get(sid)
        move = abs(goal - present) if prev is None else min(abs(goal - prev),
                                                             abs(goal - present))
        ratio = move / self.step[i]
        report.max_step_ratio = max(report.max_step_ratio, ratio)
        if move > self.step[i] + tick:
            ref = present if prev is None or abs(goal - present) < abs(goal - prev) else prev
            self.soak.breach("step", name, goal, ref, move - self.step[i], ratio)
        self.last_goal[sid] = goal


class WireCount:
    """Counts the host's packets by instruction (wraps ``SimBus.exchange``)."""

    def __init__(self, soak: Soak, bus: Any) -> None:
        from armctl.sim import wire

        self.soak = soak
        self.names = wire.INSTRUCTION_NAMES
        self.reader = wire.PacketReader(bus.version)
        original = bus.exchange

        def exchange(data: bytes, *, baudrate: int | None = None) -> Any:
            for pkt in self.reader.feed(bytes(data)):
                soak.report.packets += 1
                soak.report.packets_by_kind[self.names.get(pkt.code, hex(pkt.code))] += 1
            return original(data, baudrate=baudrate)

        bus.exchange = exchange


class Soak:
    """One chaos run (see module doc). ``run()`` returns a :class:`Report`."""

    def __init__(self, arm: str = "so101", seed: int = 1, *, minutes: float | None = None,
                 commands: int | None = None, hang_s: float = 60.0,
                 trace: str | None = None, log: Callable[[str], None] | None = None,
                 block_every: int = 6) -> None:
        self.arm_name = arm
        self.block_every = int(block_every)
        self.block_rng = random.Random(seed * 7919 + 1)  # the blocked moves' own draws
        self._block_joint = 0  # the next joint to block mid-move (in turn)
        self._bounded: float | None = None  # the deadline of the motion being watched
        self.rng = random.Random(seed)
        self.deadline = None if minutes is None else time.monotonic() + 60.0 * minutes
        self.max_commands = commands
        self.hang_s = float(hang_s)
        self.trace = trace
        self.log = log or (lambda _line: None)
        self.report = Report(arm, seed)
        self.arm: Arm | None = None
        self.sim: Any = None
        self.command = "open"
        self.active: list[str] = []
        self._tick_faults: list[tuple[int, Callable[[], None], str]] = []
        self._ticks = 0
        self._abandon = threading.Event()

    # ---- bookkeeping ------------------------------------------------------------------
    def breach(self, kind: str, joint: str, goal: float, ref: float, excess: float,
               ratio: float) -> None:
        b = Breach(kind, joint, self.arm.clock.now() if self.arm else 0.0, goal, ref, excess,
                   ratio, self.command, "; ".join(self.active[-4:]) or "none")
        self.report.breaches.append(b)
        self.log("BREACH " + b.line())

    def crash(self, exc: BaseException) -> None:
        tb = traceback.extract_tb(exc.__traceback__)
        where = f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else "?"
        line = f"{type(exc).__name__}: {str(exc)[:160]} at {where} (during {self.command})"
        self.report.crashes.append(line)
        self.log("CRASH " + line)

    # ---- the arm ----------------------------------------------------------------------
    def open(self) -> None:
        def setup(sim: Any) -> None:
            self.sim = sim
            WireCount(self, sim.bus)

        kwargs: dict[str, Any] = {"port": "sim", "clock": SimClock(), "sim_setup": setup,
                                  "on_exit": "hold"}
        if self.trace:
            kwargs["trace"] = self.trace
        self.arm = Arm.open(self.arm_name, **kwargs)
        GoalCheck(self, self.arm).install(self.sim.bus)
        self.arm.executor.on_tick = self._on_tick

    def reopen(self) -> None:
        self.report.reopens += 1
        old = self.arm
        self.arm = None
        if old is not None:
            self.report.sim_seconds += old.clock.now()
            old.executor.on_tick = None
            with contextlib.suppress(BaseException):
                old._shutdown(run_policy=False)
        self._abandon.clear()
        self.active.clear()
        self.open()

    def _on_tick(self, _result: Any) -> None:
        self._ticks += 1
        if self._abandon.is_set():
            raise Abandoned()
        self._watch_bound()
        while self._tick_faults and self._tick_faults[0][0] <= self._ticks:
            _n, flip, what = self._tick_faults.pop(0)
            flip()
            self.active.append(what + " (mid-motion)")

    def _watch_bound(self) -> None:
        """A motion ticking past its bound (``Executor.deadline``) by more than
        :data:`OVER_BOUND_S` is a hang: reported with its stack, and abandoned."""
        arm = self.arm
        deadline = None if arm is None else arm.executor.deadline
        if deadline is None:
            return
        if deadline != self._bounded:
            self._bounded = deadline
            self.report.motions += 1
        over = arm.clock.now() - deadline
        self.report.max_over_bound_s = max(self.report.max_over_bound_s, over)
        if over > OVER_BOUND_S:
            stack = "".join(traceback.format_stack()[-12:-2])  # this is the motion's thread
            self.report.hangs.append(
                f"{self.command}: still moving {over:.2f} s (simulated) past its bound (faults: "
                f"{'; '.join(self.active[-4:]) or 'none'}); stack:\n{stack.rstrip()}")
            self.log("HANG " + self.report.hangs[-1])
            raise Abandoned()

    # ---- faults -----------------------------------------------------------------------
    def servos(self) -> list[Any]:
        return self.sim.bus.all_servos()

    def random_fault(self) -> tuple[Callable[[], None], str]:
        r = self.rng
        s = r.choice(self.servos())
        count = None if r.random() < 0.15 else r.randint(1, 6)
        instr = r.choice([None, *READS])
        kind = r.choice(["drop", "drop", "corrupt", "truncate", "delay", "wrong_id", "wrong_id",
                         "error", "noise", "hardware_error", "unplug", "block", "voltage",
                         "clear"])
        desc = f"servo {s.id} {kind}" + (f" on {instr}" if instr else "") + \
            (f" x{count}" if count else " (until cleared)")
        f = s.faults
        if kind == "drop":
            return lambda: f.drop(instr, count), desc
        if kind == "corrupt":
            return lambda: f.corrupt(instr, count), desc
        if kind == "truncate":
            n = r.randint(1, 4)
            return lambda: f.truncate(n, instr, count), desc
        if kind == "delay":
            d = r.choice([0.002, 0.02, 0.2])
            return lambda: f.delay(d, instr, count), desc + f" {d} s"
        if kind == "wrong_id":
            other = r.choice([x.id for x in self.servos() if x.id != s.id] or [s.id + 1])
            return lambda: f.wrong_id(other, instr, count), desc + f" as {other}"
        if kind == "error":
            byte = r.choice([0x01, 0x04, 0x08, 0x20, 0x80])
            return lambda: f.error(byte, instr, count), desc + f" 0x{byte:02X}"
        if kind == "noise":
            junk = bytes(r.randrange(256) for _ in range(r.randint(1, 5)))
            return lambda: f.noise(junk, instr, count), desc
        if kind == "hardware_error":
            hw = r.choice(HW_ERRORS)

            def latch() -> None:
                with contextlib.suppress(ValueError):  # this model lacks that bit
                    f.hardware_error(hw, r.choice([None, "sync_write", "read", "sync_read"]))
            return latch, f"servo {s.id} hardware error {hw}"
        if kind == "unplug":
            return f.unplug, f"servo {s.id} unplugged"
        if kind == "block":
            p = s.position
            lo, hi = (p - r.uniform(5, 200), None) if r.random() < 0.5 else \
                (None, p + r.uniform(5, 200))
            return lambda: s.block(lo, hi), f"servo {s.id} blocked near {p:.0f} ticks"
        if kind == "voltage":
            v = r.choice([3.0, 20.0])
            return lambda: s.set_supply_voltage(v), f"servo {s.id} supply {v} V"
        return self.clear_faults, "all faults cleared"

    def flip_fault(self) -> None:
        flip, what = self.random_fault()
        flip()
        self.report.faults[what.split(" ")[2] if what.startswith("servo") else "clear"] += 1
        self.active.append(what)

    def schedule_fault(self) -> None:
        flip, what = self.random_fault()
        self.report.faults[(what.split(" ")[2] if what.startswith("servo") else "clear")] += 1
        self._tick_faults.append((self._ticks + self.rng.randint(1, 40), flip, what))

    def clear_faults(self) -> None:
        for s in self.servos():
            s.faults.clear()
            s.unblock()
            s.set_supply_voltage(s.physics.voltage_v)
        self.active.clear()

    def recover(self) -> bool:
        """Clear every knob, then bring the arm back: recover(), torque on. True if healthy."""
        arm = self.arm
        self.clear_faults()
        self._tick_faults.clear()
        for _ in range(3):
            try:
                arm.stop()
                arm.recover()
                if not arm.torque_enabled:
                    arm.torque(True)
                st = arm.state()
                if not st.errors:
                    self.report.recoveries += 1
                    return True
            except ArmctlError as exc:
                self.report.recovery_kinds[_kind(exc)] += 1
                sid = getattr(exc, "servo_id", None)
                if sid is not None and isinstance(exc, ServoFaultError):
                    # a latch recover() cannot clear: the user power-cycles that servo
                    with contextlib.suppress(KeyError):
                        self.sim.bus.servo(sid).power_cycle()
                        self.report.power_cycles += 1
                arm.clock.sleep(0.05)
        self.report.recovery_failures += 1
        return False

    # ---- commands ---------------------------------------------------------------------
    def q_random(self) -> np.ndarray:
        a = self.arm
        return np.array([self.rng.uniform(lo, hi) for lo, hi in zip(a.soft_lower, a.soft_upper)])

    def absurd_q(self) -> Any:
        q = self.q_random()
        r = self.rng
        i = r.randrange(len(q))
        choice = r.choice(["nan", "inf", "big", "outside", "short"])
        if choice == "short":
            return list(q[:-1])
        q[i] = {"nan": math.nan, "inf": math.inf, "big": 1e9,
                "outside": self.arm.soft_upper[i] + 0.5}[choice]
        return q

    def speed(self) -> Any:
        r = self.rng
        if r.random() < 0.08:
            return r.choice([0.0, -1.0, 2.0, math.nan, math.inf])
        return None if r.random() < 0.3 else r.uniform(0.1, 1.0)

    def position(self) -> Any:
        r = self.rng
        if r.random() < 0.12:
            return r.choice([[1e9, 0, 0], [math.nan, 0, 0.1], [0.2, math.inf, 0.1],
                             [200.0, 0.0, 100.0], [0.2, 0.0, -0.3]])
        if r.random() < 0.7:
            return list(self.arm.fk(self.q_random())[:3, 3])
        return [r.uniform(-0.4, 0.4), r.uniform(-0.4, 0.4), r.uniform(-0.05, 0.45)]

    def pick(self) -> tuple[str, Callable[[], Any]]:
        a, r = self.arm, self.rng
        cmds: list[tuple[float, str, Callable[[], tuple[str, Callable[[], Any]]]]] = [
            (5, "move_joints", self.c_move_joints),
            (3, "move_to", self.c_move_to),
            (2, "move_to_line", self.c_move_line),
            (2, "move_relative", self.c_move_relative),
            (2, "gripper", self.c_gripper),
            (3, "stream", self.c_stream),
            (3, "background", self.c_background),
            (1, "home", lambda: ("home()", lambda: a.home(speed=self.speed()))),
            (1, "park", lambda: ("park()", lambda: a.park(speed=self.speed()))),
            (1, "torque", self.c_torque),
            (1, "stop", lambda: ("stop()", a.stop)),
            (1, "recover", lambda: ("recover()", a.recover)),
            (1, "hand", self.c_hand),
            (1, "state", lambda: ("state()", a.state)),
        ]
        total = sum(w for w, _n, _f in cmds)
        x = r.uniform(0, total)
        chosen = cmds[-1]
        for entry in cmds:
            x -= entry[0]
            if x <= 0:
                chosen = entry
                break
        self.report.by_command[chosen[1]] += 1
        return chosen[2]()

    def c_move_joints(self) -> tuple[str, Callable[[], Any]]:
        r = self.rng
        q = self.absurd_q() if r.random() < 0.12 else self.q_random()
        duration = None
        if r.random() < 0.2:
            duration = r.choice([math.nan, -1.0, 0.0, math.inf, r.uniform(0.1, 3.0)])
        speed = self.speed()
        return (f"move_joints({np.round(np.asarray(q, float), 3).tolist()}, speed={speed}, "
                f"duration={duration})",
                lambda: self.arm.move_joints(q, speed=speed, duration=duration))

    def c_move_to(self) -> tuple[str, Callable[[], Any]]:
        p = self.position()
        pitch = None if self.rng.random() < 0.5 else self.rng.uniform(-1.5, 1.5)
        speed = self.speed()
        return (f"move_to({np.round(p, 3).tolist()}, pitch={pitch})",
                lambda: self.arm.move_to(p, pitch=pitch, speed=speed))

    def c_move_line(self) -> tuple[str, Callable[[], Any]]:
        r = self.rng
        near = r.random() < 0.6
        offset = [r.gauss(0, 0.04) for _ in "xyz"]
        far = self.position()
        speed = self.speed()

        def run() -> Any:  # reads the held pose when it runs: that may meet a fault
            a = self.arm
            p = list(np.asarray(a.pose_at_goal()[:3, 3]) + offset) if near else far
            return a.move_to(p, path="line", speed=speed)
        what = f"near the held pose + {np.round(offset, 3).tolist()}" if near else \
            np.round(far, 3).tolist()
        return f"move_to({what}, path=line)", run

    def c_move_relative(self) -> tuple[str, Callable[[], Any]]:
        r = self.rng
        d = [r.gauss(0, 0.03) for _ in "xyz"]
        if r.random() < 0.12:
            d[r.randrange(3)] = r.choice([1e9, math.nan, math.inf, 0.5])
        path = r.choice(["line", "line", "joint"])
        return (f"move_relative({np.round(d, 3).tolist()}, path={path})",
                lambda: self.arm.move_relative(d, path=path, speed=self.speed()))

    def c_gripper(self) -> tuple[str, Callable[[], Any]]:
        r = self.rng
        frac = r.choice([-1.0, 2.0, math.nan]) if r.random() < 0.1 else r.uniform(0, 1)
        wait = r.random() < 0.7

        def run() -> Any:
            out = self.arm.gripper(frac, wait=wait)
            if not wait:
                self.step_ticks(r.randint(1, 30))
            return out
        return f"gripper({frac:.3f}, wait={wait})", run

    def step_ticks(self, n: int) -> None:
        """Let ``n`` control ticks of simulated time pass (the host idles)."""
        for _ in range(n):
            self.arm.clock.sleep(self.arm.executor.dt)

    def c_stream(self) -> tuple[str, Callable[[], Any]]:
        r = self.rng
        target = self.absurd_q() if r.random() < 0.06 else self.q_random()
        n = r.randint(5, 80)
        speed = r.uniform(0.1, 1.0)
        gap = r.random() < 0.2

        def run() -> None:
            a = self.arm
            for k in range(n):
                a.stream_goal(target, speed=speed)
                a.clock.sleep(a.executor.dt * (r.choice([1, 3, 30]) if gap and k == n // 2
                                                else 1))
        return f"stream({np.round(np.asarray(target, float), 3).tolist()}, {n} ticks)", run

    def c_background(self) -> tuple[str, Callable[[], Any]]:
        r = self.rng
        if r.random() < 0.7:
            q = self.q_random()
            start = lambda: self.arm.move_joints(q, speed=self.speed(), wait=False)  # noqa: E731
            what = f"background move_joints({np.round(q, 3).tolist()})"
        else:
            p = self.position()
            start = lambda: self.arm.move_to(p, speed=self.speed(), wait=False)  # noqa: E731
            what = f"background move_to({np.round(p, 3).tolist()})"
        then = r.choice(["wait", "stop", "cancel", "torque_off", "again", "state", "recover"])
        k = r.randint(1, 60)

        def run() -> Any:
            h = start()
            t0 = self._ticks
            limit = time.monotonic() + self.hang_s
            while not h.done and self._ticks - t0 < k and time.monotonic() < limit:
                time.sleep(0.0005)
            a = self.arm
            if then == "stop":
                a.stop()
            elif then == "cancel":
                h.cancel()
            elif then == "torque_off":
                a.torque(False, force=True)
            elif then == "again":
                with contextlib.suppress(MotionRefusedError):  # "a move is still running"
                    a.move_joints(self.q_random(), wait=False)
            elif then == "state":
                a.state()
            elif then == "recover":
                a.recover()
            return h.wait(self.hang_s)
        return f"{what} then {then} after {k} ticks", run

    def c_blocked_move(self) -> tuple[str, Callable[[], Any]]:
        """A joint move with one joint (in turn) blocked mechanically mid-move, just ahead
        of where its horn is then; the obstacle is taken away when the command ends."""
        a, r = self.arm, self.block_rng
        i = self._block_joint % a.dof
        name, sid = a.names[i], a.driver.joint_ids[i]
        q = self._clear_target(i)
        speed = r.uniform(0.5, 1.0)
        k = r.randint(2, 40)
        ahead = r.uniform(2.0, 80.0)  # ticks ahead of the horn

        def run() -> Any:
            servo = self.sim.bus.servo(sid)
            cal = a.driver.cal[name].calibration
            up = cal.ticks_unclamped(q[i]) > servo.position

            def block() -> None:
                p = servo.position
                servo.block(hi=p + ahead) if up else servo.block(lo=p - ahead)
                self.report.blocks[name] += 1
                self._block_joint += 1

            self._tick_faults.append((self._ticks + k, block, f"servo {sid} ({name}) blocked"))
            self._tick_faults.sort(key=lambda f: f[0])
            try:
                return a.move_joints(q, speed=speed)
            finally:
                servo.unblock()
        return (f"move_joints({np.round(q, 3).tolist()}, speed={speed:.2f}) with {name} "
                f"blocked {ahead:.0f} ticks ahead after {k} ticks"), run

    def _clear_target(self, i: int, tries: int = 20) -> np.ndarray:
        """A blocked move's target: anywhere in the soft limits, or (once a goal is held) joint
        ``i`` alone moved 0.2-0.6 rad; of up to ``tries`` draws the first whose straight joint
        path the collision shapes clear (a move refused before it starts blocks nothing)."""
        a, r = self.arm, self.block_rng
        guard = a.scene.guard
        q = np.zeros(a.dof)
        for _ in range(tries):
            q = np.array([r.uniform(lo, hi) for lo, hi in zip(a.soft_lower, a.soft_upper)])
            start = a.motion.start() if a.motion.goal() is not None else None
            if start is not None:
                q = start.copy()
                q[i] = np.clip(q[i] + r.choice([-1, 1]) * r.uniform(0.2, 0.6), a.soft_lower[i],
                               a.soft_upper[i])
            path = [q] if start is None else np.linspace(start, q, 12)
            if guard is None or all(guard.violation(p) is None for p in path):
                break
        return q

    def c_torque(self) -> tuple[str, Callable[[], Any]]:
        r = self.rng
        if self.arm.torque_enabled and r.random() < 0.6:
            force = r.random() < 0.7
            return f"torque(False, force={force})", lambda: self.arm.torque(False, force=force)
        return "torque(True)", lambda: self.arm.torque(True)

    def c_hand(self) -> tuple[str, Callable[[], Any]]:
        """With torque off, turn a joint by hand (inside its soft limits), then torque on."""
        a, r = self.arm, self.rng
        i = r.randrange(a.dof)
        q = r.uniform(a.soft_lower[i], a.soft_upper[i])

        def run() -> None:
            if a.torque_enabled:
                a.torque(False, force=True)
            sid = a.driver.joint_ids[i]
            ticks = a.driver.cal[a.names[i]].calibration.ticks_unclamped(q)
            with contextlib.suppress(RuntimeError, KeyError):  # torque latched on / unplugged
                self.sim.bus.move_by_hand(sid, ticks)
            self.step_ticks(5)
            a.torque(True)
        return f"hand {a.names[i]} to {math.degrees(q):.1f} deg, torque on", run

    # ---- one command, watched ---------------------------------------------------------
    def execute(self, what: str, fn: Callable[[], Any]) -> None:
        self.command = what
        box: dict[str, BaseException] = {}

        def target() -> None:
            try:
                fn()
            except BaseException as exc:  # judged below
                box["error"] = exc

        worker = threading.Thread(target=target, name="soak-command", daemon=True)
        worker.start()
        worker.join(self.hang_s)
        if worker.is_alive():
            self.report.hangs.append(f"{what} still running after {self.hang_s:.0f} s "
                                     f"(faults: {'; '.join(self.active[-4:]) or 'none'}); "
                                     f"stacks:\n{thread_stacks()}")
            self.log("HANG " + self.report.hangs[-1])
            self._abandon.set()
            self.clear_faults()
            worker.join(5.0)
            self.reopen()
            return
        exc = box.get("error")
        if exc is None:
            return
        if isinstance(exc, Abandoned):
            return
        if isinstance(exc, MotionRefusedError) or type(exc).__name__ in (
                "ConfigError", "JointLimitError", "UnreachableError"):
            self.report.refusals += 1
            self.report.refusal_kinds[_kind(exc)] += 1
        elif isinstance(exc, ArmctlError):
            self.report.fault_stops += 1
            self.report.stop_kinds[_kind(exc)] += 1
            if self.rng.random() < 0.6:
                self.recover()
        else:
            self.crash(exc)
            self.recover()

    def run(self) -> Report:
        t_wall = time.monotonic()
        self.report.rss_start_mb = self.report.rss_peak_mb = rss_mb()
        self.open()
        try:
            while True:
                if self.max_commands is not None and self.report.commands >= self.max_commands:
                    break
                if self.deadline is not None and time.monotonic() >= self.deadline:
                    break
                if self.max_commands is None and self.deadline is None:
                    break
                r = self.rng
                if r.random() < 0.3:
                    self.flip_fault()
                if r.random() < 0.25:
                    self.schedule_fault()
                if r.random() < 0.04 or len(self.active) > 6:
                    self.command = "recovery"
                    self.recover()
                if not self.arm.torque_enabled and r.random() < 0.5:
                    what, fn = "torque(True)", lambda: self.arm.torque(True)
                    self.report.by_command["torque"] += 1
                else:
                    what, fn = self.pick()
                self.report.commands += 1
                self.execute(what, fn)
                self._tick_faults.clear()
                if self.block_every and self.report.commands % self.block_every == 0 and \
                        self.arm.torque_enabled:  # one more: a joint blocked mid-move
                    self.report.commands += 1
                    self.report.by_command["blocked_move"] += 1
                    self.execute(*self.c_blocked_move())
                    self._tick_faults.clear()
                if self.report.commands == _WARM_UP:
                    self.report.rss_start_mb = rss_mb()
                if self.report.commands % 200 == 0:
                    now_mb = rss_mb()
                    self.report.rss_samples.append(now_mb)
                    self.report.rss_peak_mb = max(self.report.rss_peak_mb, now_mb)
                    self.log(f"{self.report.commands} commands, {len(self.report.breaches)} "
                             f"breaches, {len(self.report.crashes)} crashes, "
                             f"{len(self.report.hangs)} hangs, RSS {now_mb:.0f} MB")
        finally:
            if self.arm is not None:
                self.report.sim_seconds += self.arm.clock.now()
                self.arm.executor.on_tick = None
                self.clear_faults()
                with contextlib.suppress(BaseException):
                    self.arm.close(policy="hold")
        self.report.rss_end_mb = rss_mb()
        self.report.rss_peak_mb = max(self.report.rss_peak_mb, self.report.rss_end_mb)
        self.report.wall_seconds = time.monotonic() - t_wall
        return self.report


def run_soak(arm: str = "so101", seed: int = 1, *, minutes: float | None = None,
             commands: int | None = None, hang_s: float = 60.0, trace: str | None = None,
             log: Callable[[str], None] | None = None, block_every: int = 6) -> Report:
    """One chaos run; see the module doc. Give ``minutes`` (wall) and/or ``commands``."""
    return Soak(arm, seed, minutes=minutes, commands=commands, hang_s=hang_s, trace=trace,
                log=log, block_every=block_every).run()


def thread_stacks() -> str:
    """The Python stack of every command and motion thread now (a hang's evidence)."""
    names = {t.ident: t.name for t in threading.enumerate()}
    out = []
    for ident, frame in sys._current_frames().items():
        name = names.get(ident, "")
        if name.startswith(("soak-command", "armctl")):
            out.append(f"thread {name}:\n" + "".join(traceback.format_stack(frame)[-10:]))
    return "".join(out).rstrip() or "(no command thread alive)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arm", default="so101", help="bundled config or path (default so101)")
    ap.add_argument("--minutes", type=float, default=None, help="wall-clock minutes to run")
    ap.add_argument("--commands", type=int, default=None, help="stop after this many commands")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--hang", type=float, default=60.0,
                    help="wall seconds after which a command counts as hung (default 60)")
    ap.add_argument("--trace", help="record every exchange on the wire to this JSONL file")
    ap.add_argument("--block-every", type=int, default=6,
                    help="every N commands a joint move with a joint blocked mid-move, the "
                         "joints in turn (0: none; default 6)")
    ap.add_argument("--quiet", action="store_true", help="print the summary only")
    args = ap.parse_args(argv)
    if args.minutes is None and args.commands is None:
        args.minutes = 1.0
    log = None if args.quiet else (lambda line: print(line, flush=True))
    report = run_soak(args.arm, args.seed, minutes=args.minutes, commands=args.commands,
                      hang_s=args.hang, trace=args.trace, log=log, block_every=args.block_every)
    print(report.text())
    return 0 if report.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
