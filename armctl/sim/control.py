"""A hand on the simulated arm: text commands that act on a running SimBus as a person would.

``armctl sim serve --control PATH`` (a unix socket) or ``--control -`` (stdin) accepts one
command per line and answers one line: ``ok: ...`` or ``error: ...``. The same commands in
Python: ``SimControl(bus, joints).execute("hand elbow_flex 30deg")``.

A servo is named by its joint (``elbow_flex``, ``gripper``) or by its ID (``3``). A position
is a number in the joint's SI unit (rad; m for a prismatic joint) or carries its unit:
``30deg``, ``0.5rad``, ``12mm``, ``0.01m``, ``2048ticks`` (raw encoder ticks).

=================================  ======================================================
``hand JOINT POS``                 turn the joint by hand to POS (torque must be off)
``push JOINT POS``                 torque off: as ``hand``; torque on: hold the horn at POS
                                   against the servo (it stalls at full load and latches an
                                   overload after 1 s, as on hardware)
``release JOINT``                  take the hand (or an obstacle) away
``block JOINT LO HI``              an obstacle: the horn cannot pass below LO / above HI
                                   (``-`` for no bound)
``unplug JOINT`` / ``plug JOINT``  take the servo off the bus / plug it back (a power
                                   cycle: torque off, RAM at power-on values)
``power-cycle JOINT``              switch the servo's power off and on
``voltage JOINT VOLTS``            supply voltage (outside the limits: input voltage error)
``fault JOINT KIND [ARG] [on=INSTR,...] [count=N]``
                                   a fault knob: drop, corrupt, truncate N, delay SECONDS,
                                   wrong_id ID, error BYTE, noise HEX, hardware_error NAME
``clear JOINT`` / ``clear all``    remove the knobs (and obstacles, hands) of one / every servo
``status [JOINT]``                 one JSON object: position, torque, load, faults per servo
``force LINK FX FY FZ SECONDS``    physics: push the link LINK moves with a force (N, world
                                   axes, at its centre of mass) for SECONDS
``place NAME SX SY SZ KG X Y Z [YAW]``
                                   physics: a box of SX x SY x SZ m and KG kg, centred at
                                   X Y Z m (base frame), turned YAW rad about z
``remove NAME``                    physics: take box NAME away
``payload KG``                     physics: a point mass at the tool (0: none)
``help``                           this list
=================================  ======================================================
"""

from __future__ import annotations

import json
import math
import re
import shlex
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from armctl.errors import ControlError
from armctl.sim.faults import HARDWARE_ERRORS, FaultRule
from armctl.units import METRES, RADIANS, pick

if TYPE_CHECKING:
    from armctl.sim.bus import SimBus
    from armctl.sim.physics.world import PhysicsWorld
    from armctl.sim.servo import VirtualServo

_UNIT = re.compile(r"^([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-z]*)$")
_ANGLE = {"": 1.0, **pick(RADIANS, ("rad", "deg"))}  # a bare number is SI
_LENGTH = {"": 1.0, **pick(METRES, ("m", "mm"))}
_KNOBS = ("drop", "corrupt", "truncate", "delay", "wrong_id", "error", "noise", "hardware_error")


class JointTicks(Protocol):
    """What the hand needs of a joint calibration (armctl.servos.calibration's
    JointCalibration): joint value (rad or m) <-> present ticks."""

    def ticks_unclamped(self, q: float) -> int: ...

    def to_q(self, ticks: float) -> float: ...


@dataclass(frozen=True)
class ControlJoint:
    """A servo the hand can name: its joint name, ID and (optional) joint calibration.

    ``calibration`` (a :class:`armctl.servos.calibration.JointCalibration`) turns SI
    positions into ticks; without it only ``...ticks`` positions are accepted.
    """

    name: str
    servo_id: int
    calibration: JointTicks | None = None
    prismatic: bool = False


class SimControl:
    """Parses and runs hand commands on ``bus`` (see module doc). Thread-safe."""

    def __init__(self, bus: SimBus, joints: Iterable[ControlJoint] = ()) -> None:
        self.bus = bus
        self.joints = list(joints)
        self._by_name = {j.name: j for j in self.joints}
        self._by_id = {j.servo_id: j for j in self.joints}

    # ---- entry point ----------------------------------------------------------------
    def execute(self, line: str) -> str:
        """Run one command line; returns ``ok: ...`` or ``error: ...`` (never raises)."""
        try:
            words = shlex.split(line, comments=True)
        except ValueError as exc:
            return f"error: {exc}"
        if not words:
            return "ok: (nothing to do)"
        verb, args = words[0].lower(), words[1:]
        handler = getattr(self, "_do_" + verb.replace("-", "_"), None)
        if handler is None:
            return f"error: unknown command {verb!r} (try: help)"
        try:
            with self.bus.lock:
                return "ok: " + handler(args)
        except ControlError as exc:
            return f"error: {exc}"
        except (RuntimeError, ValueError, KeyError) as exc:  # the simulator refused it
            return f"error: {exc.args[0] if exc.args else exc}"

    # ---- naming ---------------------------------------------------------------------
    def _servo(self, ref: str) -> tuple[VirtualServo, ControlJoint | None]:
        joint = self._by_name.get(ref)
        if joint is None and ref.isdigit():
            joint = self._by_id.get(int(ref))
            sid = int(ref)
        elif joint is None:
            names = ", ".join(j.name for j in self.joints) or "none"
            raise ControlError(f"no joint {ref!r} (joints: {names}; or give a servo ID)")
        else:
            sid = joint.servo_id
        try:
            return self.bus.servo(sid), joint
        except KeyError:
            raise ControlError(f"no servo with ID {sid} on this bus") from None

    def _ticks(self, text: str, joint: ControlJoint | None) -> float:
        m = _UNIT.match(text.strip().lower())
        if not m:
            raise ControlError(f"{text!r} is not a position (e.g. 0.5, 30deg, 12mm, 2048ticks)")
        value, unit = float(m.group(1)), m.group(2)
        if unit in ("tick", "ticks"):
            return value
        if joint is None or joint.calibration is None:
            raise ControlError(f"servo has no joint calibration here: give ticks ({text}ticks)")
        units = _LENGTH if joint.prismatic else _ANGLE
        if unit not in units:
            raise ControlError(f"{text!r}: {joint.name} takes {' or '.join(u for u in units if u)}"
                               " (or ticks)")
        return float(joint.calibration.ticks_unclamped(value * units[unit]))

    def _describe(self, ticks: float, joint: ControlJoint | None) -> str:
        if joint is None or joint.calibration is None:
            return f"{ticks:.0f} ticks"
        q = joint.calibration.to_q(ticks)
        shown = f"{q * 1000:.1f} mm" if joint.prismatic else f"{math.degrees(q):.1f} deg"
        return f"{shown} ({ticks:.0f} ticks)"

    @staticmethod
    def _need(args: list[str], n: int, usage: str) -> None:
        if len(args) != n:
            raise ControlError(f"usage: {usage}")

    # ---- commands ---------------------------------------------------------------------
    def _do_help(self, args: list[str]) -> str:
        return ("hand J POS | push J POS | release J | block J LO HI | unplug J | plug J | "
                "power-cycle J | voltage J VOLTS | fault J KIND [ARG] [on=INSTR,..] [count=N] "
                "| clear J|all | status [J] | force LINK FX FY FZ S | place NAME SX SY SZ KG X "
                "Y Z [YAW] | remove NAME | payload KG   (J: joint name or servo ID; POS: SI or "
                "with a unit: 30deg, 12mm, 2048ticks; the last four need --physics)")

    def _do_hand(self, args: list[str]) -> str:
        self._need(args, 2, "hand JOINT POS")
        servo, joint = self._servo(args[0])
        if servo.torque:
            raise ControlError(f"{args[0]}: torque is on, a hand cannot turn it (turn torque "
                               "off, or `push` against it)")
        ticks = self._ticks(args[1], joint)
        self.bus.move_by_hand(servo.id, ticks)
        return f"{args[0]} turned by hand to {self._describe(ticks, joint)}"

    def _do_push(self, args: list[str]) -> str:
        self._need(args, 2, "push JOINT POS")
        servo, joint = self._servo(args[0])
        ticks = self._ticks(args[1], joint)
        if not servo.torque:
            self.bus.move_by_hand(servo.id, ticks)
            return f"{args[0]} (torque off) pushed to {self._describe(ticks, joint)}"
        self.bus.step(0.0)  # bring the motion state up to now
        if ticks >= servo.position:
            servo.block(lo=ticks)
        else:
            servo.block(hi=ticks)
        return (f"{args[0]} held at {self._describe(ticks, joint)} against the servo "
                "(release to let go)")

    def _do_release(self, args: list[str]) -> str:
        self._need(args, 1, "release JOINT")
        servo, _joint = self._servo(args[0])
        servo.unblock()
        return f"{args[0]} released"

    def _do_block(self, args: list[str]) -> str:
        self._need(args, 3, "block JOINT LO|- HI|-")
        servo, joint = self._servo(args[0])
        lo = None if args[1] == "-" else self._ticks(args[1], joint)
        hi = None if args[2] == "-" else self._ticks(args[2], joint)
        if lo is None and hi is None:
            raise ControlError("block: give LO, HI or both (- for no bound)")
        servo.block(lo, hi)
        span = " .. ".join("-" if t is None else self._describe(t, joint) for t in (lo, hi))
        return f"{args[0]} blocked outside {span}"

    def _do_unplug(self, args: list[str]) -> str:
        self._need(args, 1, "unplug JOINT")
        servo, _joint = self._servo(args[0])
        servo.faults.unplug()
        return f"{args[0]} (servo {servo.id}) unplugged: silent on the bus"

    def _do_plug(self, args: list[str]) -> str:
        self._need(args, 1, "plug JOINT")
        servo, _joint = self._servo(args[0])
        servo.faults.plug()
        servo.power_cycle()
        return f"{args[0]} (servo {servo.id}) plugged back in: powered up, torque off"

    def _do_power_cycle(self, args: list[str]) -> str:
        self._need(args, 1, "power-cycle JOINT")
        servo, _joint = self._servo(args[0])
        servo.power_cycle()
        return f"{args[0]} (servo {servo.id}) power-cycled: torque off, latched errors cleared"

    def _do_voltage(self, args: list[str]) -> str:
        self._need(args, 2, "voltage JOINT VOLTS")
        servo, _joint = self._servo(args[0])
        volts = _number(args[1].lower().removesuffix("v"), "VOLTS")
        servo.set_supply_voltage(volts)
        return f"{args[0]} supply at {volts:.2f} V"

    def _do_fault(self, args: list[str]) -> str:
        if len(args) < 2:
            raise ControlError(f"usage: fault JOINT KIND [ARG] [on=INSTR,...] [count=N] "
                               f"(KIND: {', '.join(_KNOBS)})")
        servo, _joint = self._servo(args[0])
        kind, rest = args[1].lower(), args[2:]
        if kind == "clear":
            return self._do_clear(args[:1])
        if kind not in _KNOBS:
            raise ControlError(f"unknown fault {kind!r} (known: {', '.join(_KNOBS)})")
        options = {k: v for k, _, v in (w.partition("=") for w in rest if "=" in w)}
        plain = [w for w in rest if "=" not in w]
        unknown = set(options) - {"on", "count"}
        if unknown:
            raise ControlError(f"fault: unknown option(s) {', '.join(sorted(unknown))} "
                               "(options: on=INSTR,... count=N)")
        on = options["on"].split(",") if "on" in options else None
        count = int(_number(options["count"], "count")) if "count" in options else None
        f = servo.faults
        arg = plain[0] if plain else None
        if kind == "drop":
            f.drop(on, count)
        elif kind == "corrupt":
            f.corrupt(on, count)
        elif kind == "truncate":
            f.truncate(int(_number(arg or "2", "N")), on, count)
        elif kind == "delay":
            f.delay(_number((arg or "0.1").removesuffix("s"), "SECONDS"), on, count)
        elif kind == "wrong_id":
            f.wrong_id(int(_number(_required(arg, "wrong_id ID"), "ID")), on, count)
        elif kind == "error":
            f.error(int(_required(arg, "error BYTE"), 0), on, count)
        elif kind == "noise":
            f.noise(bytes.fromhex(_required(arg, "noise HEX")), on, count)
        else:
            name = _required(arg, f"hardware_error NAME ({', '.join(HARDWARE_ERRORS)})")
            f.hardware_error(name, on)
        where = f" on {','.join(on)}" if on else ""
        times = f" for {count} repl{'y' if count == 1 else 'ies'}" if count else ""
        return f"{args[0]} (servo {servo.id}): {kind}{' ' + arg if arg else ''}{where}{times}"

    def _do_clear(self, args: list[str]) -> str:
        self._need(args, 1, "clear JOINT|all")
        servos = self.bus.all_servos() if args[0] == "all" else [self._servo(args[0])[0]]
        for s in servos:
            s.faults.clear()
            s.unblock()
        return f"knobs cleared on {'every servo' if args[0] == 'all' else args[0]} " \
            "(latched hardware errors stay until reboot or power cycle)"

    def _do_status(self, args: list[str]) -> str:
        if len(args) > 1:
            raise ControlError("usage: status [JOINT]")
        self.bus.step(0.0)  # bring the motion state up to now
        servos = [self._servo(args[0])] if args else [
            (s, self._by_id.get(s.id)) for s in self.bus.all_servos()]
        out: dict[str, object] = {}
        for s, joint in servos:
            entry: dict[str, object] = {
                "id": s.id, "model": s.model, "ticks": round(s.position, 1),
                "torque": s.torque, "unplugged": s.unplugged,
                "hardware_error": s.hardware_error,
                "faults": [_rule_text(r) for r in s.faults.active]}
            if joint is not None and joint.calibration is not None:
                q = joint.calibration.to_q(s.position)
                if joint.prismatic:
                    entry["position_m"] = round(q, 6)
                else:
                    entry["position_rad"] = round(q, 6)
                    entry["position_deg"] = round(math.degrees(q), 3)
            if s.obstacle is not None:
                entry["obstacle_ticks"] = list(s.obstacle)
            out[joint.name if joint is not None else str(s.id)] = entry
        return json.dumps(out)


    # ---- the physics world (armctl sim serve --physics) ----------------------------------
    def _world(self, verb: str) -> PhysicsWorld:
        world = self.bus.world
        if world is None:
            raise ControlError(f"{verb}: the simulator has no physics (serve with --physics)")
        return world

    def _do_force(self, args: list[str]) -> str:
        self._need(args, 5, "force LINK FX FY FZ SECONDS")
        world = self._world("force")
        f = [_number(a, "force") for a in args[1:4]]
        seconds = _number(args[4], "force SECONDS")
        world.push(args[0], f, seconds)
        return f"{args[0]} pushed with ({f[0]:g}, {f[1]:g}, {f[2]:g}) N for {seconds:g} s"

    def _do_place(self, args: list[str]) -> str:
        from armctl.sim.physics.mjcf import BoxObject

        if len(args) not in (8, 9):
            raise ControlError("usage: place NAME SX SY SZ KG X Y Z [YAW]")
        world = self._world("place")
        n = [_number(a, "place") for a in args[1:]]
        box = BoxObject((n[0], n[1], n[2]), n[3], (n[4], n[5], n[6]), n[7] if len(n) > 7 else 0.0)
        world.place(args[0], box)
        return (f"box {args[0]} ({n[0]:g} x {n[1]:g} x {n[2]:g} m, {n[3]:g} kg) at "
                f"({n[4]:g}, {n[5]:g}, {n[6]:g}) m")

    def _do_remove(self, args: list[str]) -> str:
        self._need(args, 1, "remove NAME")
        self._world("remove").remove(args[0])
        return f"box {args[0]} removed"

    def _do_payload(self, args: list[str]) -> str:
        self._need(args, 1, "payload KG")
        kg = _number(args[0], "payload")
        self._world("payload").set_payload(kg)
        return f"payload {kg:g} kg at the tool"


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ControlError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ControlError(f"{what}: must be finite, got {text}")
    return value


def _required(arg: str | None, usage: str) -> str:
    if arg is None:
        raise ControlError(f"usage: fault JOINT {usage}")
    return arg


def _rule_text(rule: FaultRule) -> str:
    on = "" if rule.instructions is None else " on " + ",".join(sorted(rule.instructions))
    left = "" if rule.remaining is None else f" x{rule.remaining}"
    return f"{rule.kind}{on}{left}"
