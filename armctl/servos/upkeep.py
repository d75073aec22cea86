"""Health and recovery of the servos on a bus.

:class:`Upkeep` reads each servo's error status, temperature, voltage, load and torque in
one READ (``health()``, a :class:`~armctl.servos.health.ServoHealth` each), one quantity of
many servos in SI units by SYNC READ (``read_si()``), and clears latched faults without a
jump (``recover()``).
"""

from __future__ import annotations

from collections.abc import Iterable

from armctl.errors import CommError, NotFoundError, ServoFaultError
from armctl.servos.group import GroupIO
from armctl.servos.health import HEALTH_REGISTERS, ServoHealth, to_si
from armctl.servos.presence import Presence
from armctl.servos.roster import Roster
from armctl.servos.servo_io import ServoIO


class Upkeep:
    """Health reports and fault recovery."""

    def __init__(self, roster: Roster, io: ServoIO, group: GroupIO, presence: Presence
                 ) -> None:
        self.roster = roster
        self.io = io
        self.group = group
        self.presence = presence

    def health(self, ids: Iterable[int] | None = None) -> dict[int, ServoHealth]:
        """Hardware error flags, temperature, voltage, load and torque of each servo
        (shadows of the given ids included). Never raises for a silent servo: its entry
        says ``reachable=False``."""
        wanted = [int(i) for i in (ids if ids is not None else self.roster.primary_ids())]
        for primary in list(wanted):
            if primary in self.roster.shadows:
                wanted.append(int(self.roster.shadows[primary].id))
        return {i: self._health_one(i) for i in wanted}

    def read_si(self, name: str, ids: Iterable[int]) -> dict[int, float]:
        """One health quantity of many servos in SI units, ``{id: value}``: temperature
        (``"present_temperature"``, degC), ``"supply_voltage"`` (V), ``"load"`` (fraction)
        or any register/role with a unit. One SYNC READ per register it resolves to;
        servos whose model lacks it are left out."""
        by_reg: dict[str, list[int]] = {}
        for i in ids:
            real = self.roster.model(int(i)).resolve(name)
            if real is not None:
                by_reg.setdefault(real, []).append(int(i))
        out: dict[int, float] = {}
        for real, group in by_reg.items():
            for sid, raw in self.group.sync_read(real, group).items():
                out[sid] = to_si(self.roster.model(sid), name, raw)
        return out

    def _health_one(self, servo_id: int) -> ServoHealth:
        model = self.roster.model(servo_id)
        # role -> the register serving it, for the roles this model has
        real = {n: r for n in HEALTH_REGISTERS if (r := model.resolve(n)) is not None}
        names = list(real.values())
        shadow_of = self.roster.shadow_of(servo_id)
        joint = self.roster.names.get(servo_id)
        try:
            values, flags = self.io.read_with_status(servo_id, names)
        except (CommError, ServoFaultError) as exc:
            return ServoHealth(servo_id, model.name, joint, (str(exc.result),),
                               shadow_of=shadow_of, reachable=False)
        errors = [f for f in flags if f != "hardware_alert"]
        values = {role: values[name] for role, name in real.items()}
        hw = values.get("error_status", 0)
        errors += self.roster.hardware_error_flags(servo_id, hw)
        if "hardware_alert" in flags and not hw:
            errors.append("hardware_alert")

        def si(name: str, source: str | None = None) -> float | None:
            source = source or name
            return to_si(model, name, values[source]) if source in values else None

        load_from = "present_load" if "present_load" in values else "present_current"
        return ServoHealth(servo_id, model.name, joint,
                           tuple(dict.fromkeys(errors)), temperature_c=si("present_temperature"),
                           voltage_v=si("supply_voltage"), load=si("load", load_from),
                           current_a=si("present_current"),
                           torque_enabled=bool(values["torque_enable"])
                           if "torque_enable" in values else None, shadow_of=shadow_of)

    def recover(self, ids: Iterable[int] | None = None, *, timeout: float = 1.0) -> dict[int, str]:
        """Clear latched faults: reboot (Protocol 2.0) or torque off/on (1.0, Feetech) each
        faulted servo, restore its operating mode, set goal = present so nothing jumps,
        and restore the torque state it had. Returns ``{id: what was done}``; raises
        ServoFaultError when a servo is still faulted afterwards (without a reboot
        instruction the message says that only a power cycle clears the latch).

        A faulted servo answers every packet with its error bits set: the torque cycle's
        writes and reads take those replies as answers (the cycle always completes)."""
        report: dict[int, str] = {}
        for sid, h in self.health(ids).items():
            if h.ok:
                continue
            if not h.reachable:
                raise NotFoundError(f"{self.roster.who(sid)} does not answer; cannot recover it",
                                    missing=[sid], servo_id=sid, joint=h.joint,
                                    result=h.errors[0] if h.errors else "no answer")
            torque_was = self.roster.torque.get(sid, bool(h.torque_enabled))
            model = self.roster.model(sid)
            # a faulted servo still answers, with the alert/error bits set: read leniently
            mode = self.io.read_with_status(sid, ["operating_mode"])[0]["operating_mode"] \
                if model.has("operating_mode") else None
            if self.roster.family.reboot:
                self.io.reboot(sid)
                self.presence.wait_alive(sid, timeout)
                action = "rebooted"
            else:
                self.io.write_with_status(sid, "torque_enable", 0)
                action = "torque cycled"
            if mode is not None and self._read_lenient(sid, "operating_mode") != mode:
                self.io.write_with_status(sid, "operating_mode", mode)
            if torque_was:
                self.io.write_with_status(sid, "goal_position",
                                          self._read_lenient(sid, "present_position"))
                self.io.write_with_status(sid, "torque_enable", 1)
            after = self._health_one(sid)
            if not after.ok:
                raise self._still_faulted(sid, after, action, torque_was)
            report[sid] = action + (", torque restored" if torque_was else "")
        return report

    def _read_lenient(self, servo_id: int, name: str) -> int:
        """A register of a servo that may carry a latched fault (flags ignored)."""
        return self.io.read_with_status(servo_id, [name])[0][name]

    def _still_faulted(self, servo_id: int, after: ServoHealth, action: str, torque_was: bool
                       ) -> ServoFaultError:
        errors = list(after.errors)
        done = action + (", torque restored" if torque_was else ", torque left off")
        if not after.reachable:
            why = "it stopped answering"
        elif self.roster.family.reboot:
            why = ("the reboot did not clear it: the cause is still there (load, heat, "
                   "supply), or only a power cycle clears it")
        else:
            why = (f"{self.roster.protocol} servos have no reboot instruction, so only a power "
                   "cycle clears this latch: remove the cause (load, heat, supply), switch the "
                   "servo power off and on, then recover again")
        return ServoFaultError(f"{self.roster.who(servo_id)}: still reports {', '.join(errors)} "
                               f"after the recovery ({done}): {why}", flags=errors,
                               joint=self.roster.names.get(servo_id), servo_id=servo_id,
                               result="still faulted: " + ", ".join(errors), tries=1)
