"""Health, recovery and the handshake helpers of a ServoBus (mixed into it).

``health()`` reads each servo's error status, temperature, voltage, load and torque in one
READ (a :class:`~armctl.servos.health.ServoHealth` each); ``read_si()`` reads one quantity
of many servos by SYNC READ; ``recover()`` clears latched faults without a jump;
``verify()`` pings every declared servo (shadows too) and checks its model;
``configure_shadows()`` sets up Dynamixel secondary-id shadows.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

from armctl.errors import CommError, ConfigError, NotFoundError, ServoFaultError
from armctl.servos.health import HEALTH_REGISTERS, ServoHealth, to_si

if TYPE_CHECKING:
    from armctl.servos.bus import ServoInfo

class UpkeepMixin:
    """Health and recovery for :class:`armctl.servos.bus.ServoBus`."""

    # provided by ServoBus
    shadows: dict[int, Any]
    names: dict[int, str]
    models: dict[int, Any]
    port_name: str
    baudrate: int
    protocol: str
    has_reboot: bool
    _torque: dict[int, bool]

    def health(self, ids: Iterable[int] | None = None) -> dict[int, ServoHealth]:
        """Hardware error flags, temperature, voltage, load and torque of each servo
        (shadows of the given ids included). Never raises for a silent servo: its entry
        says ``reachable=False``."""
        wanted = [int(i) for i in (ids if ids is not None else self.primary_ids())]
        for primary in list(wanted):
            if primary in self.shadows:
                wanted.append(int(self.shadows[primary].id))
        return {i: self._health_one(i) for i in wanted}

    def primary_ids(self) -> list[int]:
        shadow_ids = {int(s.id) for s in self.shadows.values()}
        return [i for i in self.models if i not in shadow_ids]

    def read_si(self, name: str, ids: Iterable[int]) -> dict[int, float]:
        """One health quantity of many servos in SI units, ``{id: value}``: temperature
        (``"present_temperature"``, degC), ``"supply_voltage"`` (V), ``"load"`` (fraction)
        or any register/role with a unit. One SYNC READ per register it resolves to;
        servos whose model lacks it are left out."""
        by_reg: dict[str, list[int]] = {}
        for i in ids:
            real = self.model(int(i)).resolve(name)
            if real is not None:
                by_reg.setdefault(real, []).append(int(i))
        out: dict[int, float] = {}
        for real, group in by_reg.items():
            for sid, raw in self.sync_read(real, group).items():
                out[sid] = to_si(self.model(sid), name, raw)
        return out

    def _health_one(self, servo_id: int) -> ServoHealth:
        model = self.model(servo_id)
        real = {n: model.resolve(n) for n in HEALTH_REGISTERS if model.has(n)}
        names = list(real.values())
        shadow_of = next((p for p, s in self.shadows.items() if int(s.id) == servo_id), None)
        try:
            values, flags = self.read_with_status(servo_id, names)
        except (CommError, ServoFaultError) as exc:
            return ServoHealth(servo_id, model.name, self.names.get(servo_id), (str(exc.result),),
                          shadow_of=shadow_of, reachable=False)
        errors = [f for f in flags if f != "hardware_alert"]
        values = {role: values[name] for role, name in real.items()}
        hw = values.get("error_status", 0)
        errors += self.hardware_error_flags(servo_id, hw)
        if "hardware_alert" in flags and not hw:
            errors.append("hardware_alert")

        def si(name: str, source: str | None = None) -> float | None:
            source = source or name
            return to_si(model, name, values[source]) if source in values else None

        load_from = "present_load" if "present_load" in values else "present_current"
        return ServoHealth(servo_id, model.name, self.names.get(servo_id),
                      tuple(dict.fromkeys(errors)), temperature_c=si("present_temperature"),
                      voltage_v=si("supply_voltage"), load=si("load", load_from),
                      current_a=si("present_current"),
                      torque_enabled=bool(values["torque_enable"]) if "torque_enable" in values
                      else None, shadow_of=shadow_of)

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
                raise NotFoundError(f"{self._who(sid)} does not answer; cannot recover it",
                                    missing=[sid], servo_id=sid, joint=h.joint,
                                    result=h.errors[0] if h.errors else "no answer")
            torque_was = self._torque.get(sid, bool(h.torque_enabled))
            model = self.model(sid)
            # a faulted servo still answers, with the alert/error bits set: read leniently
            mode = self.read_with_status(sid, ["operating_mode"])[0]["operating_mode"] \
                if model.has("operating_mode") else None
            if self.has_reboot:
                self.reboot(sid)
                self._wait_alive(sid, timeout)
                action = "rebooted"
            else:
                self.write_with_status(sid, "torque_enable", 0)
                action = "torque cycled"
            if mode is not None and self._read_lenient(sid, "operating_mode") != mode:
                self.write_with_status(sid, "operating_mode", mode)
            if torque_was:
                self.write_with_status(sid, "goal_position",
                                       self._read_lenient(sid, "present_position"))
                self.write_with_status(sid, "torque_enable", 1)
            after = self._health_one(sid)
            if not after.ok:
                raise self._still_faulted(sid, after, action, torque_was)
            report[sid] = action + (", torque restored" if torque_was else "")
        return report

    def _read_lenient(self, servo_id: int, name: str) -> int:
        """A register of a servo that may carry a latched fault (flags ignored)."""
        return self.read_with_status(servo_id, [name])[0][name]

    def _still_faulted(self, servo_id: int, after: ServoHealth, action: str, torque_was: bool
                       ) -> ServoFaultError:
        errors = list(after.errors)
        done = action + (", torque restored" if torque_was else ", torque left off")
        if not after.reachable:
            why = "it stopped answering"
        elif self.has_reboot:
            why = ("the reboot did not clear it: the cause is still there (load, heat, "
                   "supply), or only a power cycle clears it")
        else:
            why = (f"{self.protocol} servos have no reboot instruction, so only a power cycle "
                   "clears this latch: remove the cause (load, heat, supply), switch the "
                   "servo power off and on, then recover again")
        return ServoFaultError(f"{self._who(servo_id)}: still reports {', '.join(errors)} "
                               f"after the recovery ({done}): {why}", flags=errors,
                               joint=self.names.get(servo_id), servo_id=servo_id,
                               result="still faulted: " + ", ".join(errors), tries=1)

    def _wait_alive(self, servo_id: int, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while True:
            try:
                self.identify(servo_id, attempts=1)
                return
            except CommError:
                if time.monotonic() > deadline:
                    raise

    def verify(self, ids: Iterable[int] | None = None) -> dict[int, ServoInfo]:
        """Ping every declared servo (shadows too) and check its model number.

        NotFoundError lists the silent ids; ConfigError names a wrong model.
        """
        found: dict[int, ServoInfo] = {}
        missing: list[int] = []
        wanted = [int(i) for i in (ids if ids is not None else self.models)]
        for sid in wanted:
            try:
                found[sid] = self.identify(sid)
            except CommError:
                missing.append(sid)
        if missing:
            names = ", ".join(self._who(i) for i in missing)
            raise NotFoundError(f"no answer from {names} on {self.port_name} at {self.baudrate} "
                                f"bit/s; `armctl scan --port {self.port_name}` shows what is there",
                                missing=missing, servo_id=missing[0],
                                joint=self.names.get(missing[0]), result="no status packet")
        for sid, info in found.items():
            want = self.model(sid)
            if info.model_number != want.model_number:
                raise ConfigError(f"{self._who(sid)} is configured as {want.name} (model number "
                                  f"{want.model_number}) but answers model number "
                                  f"{info.model_number} ({info.model or 'unknown model'})")
        for primary, shadow in self.shadows.items():
            if shadow.mode == "secondary-id":
                sec = self.read(int(shadow.id), "secondary_id")
                if sec != primary:
                    raise ConfigError(f"shadow servo {shadow.id} of {primary} has secondary_id "
                                      f"{sec}, expected {primary}: run bus.configure_shadows()")
        return found

    def configure_shadows(self) -> None:
        """Write each secondary-id shadow's secondary_id (= primary id) and drive direction."""
        for primary, shadow in self.shadows.items():
            if shadow.mode != "secondary-id":
                continue
            sid = int(shadow.id)
            self.write_eeprom(sid, "secondary_id", primary, torque_off=True)
            drive = self.read(sid, "drive_mode")
            want = (drive | 1) if int(shadow.direction) == -1 else (drive & ~1)
            if want != drive:
                self.write_eeprom(sid, "drive_mode", want, torque_off=True)
