"""The Arm's view of the servo bus: joint vectors in SI in, packets out.

:class:`ServoDriver` wraps a :class:`armctl.servos.ServoBus` and the arm's
:class:`armctl.servos.calibration.Calibration`. It knows which servo drives which joint
(shadows and the gripper included), turns joint vectors into one sync write of goal
ticks and one sync read of present ticks, and does the handshake - with no write at
all - before anything moves.

Everything is SI at this door: rad (m for prismatic joints), degC, V, fraction of load.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from armctl.errors import BusError, ConfigError, NotFoundError, UnknownModelError
from armctl.servos.health import ServoHealth

if TYPE_CHECKING:  # pragma: no cover
    from armctl.config_types import ArmConfig, ShadowConfig
    from armctl.protocol.tables import ModelTable
    from armctl.servos.bus import ServoBus
    from armctl.servos.calibration import Calibration, JointEntry
    from armctl.servos.calibration import Clamp as TickClamp  # the servo layer's clamp


@dataclass(frozen=True)
class ServoRef:
    """One servo on the bus and what it drives."""

    id: int
    model: str
    joint: str  # joint name, "<joint> (shadow)" or the gripper's name
    role: str  # "joint" | "shadow" | "gripper"
    index: int  # joint index for joint/shadow, -1 for the gripper


def _model_table(name: str) -> ModelTable:
    from armctl.protocol.tables import get_model

    return get_model(name)


class ServoDriver:
    """Joint-level I/O over a ServoBus (see module doc).

    ``bus`` is an open ServoBus; ``cfg`` the ArmConfig; ``calibration`` the arm's
    Calibration (joints and, if any, the gripper as its last entry).
    """

    def __init__(self, bus: ServoBus, cfg: ArmConfig, calibration: Calibration) -> None:
        self.bus = bus
        self.cfg = cfg
        self.cal = calibration
        self.joint_names = tuple(j.name for j in cfg.joints)
        self._joint_entries = [calibration[name] for name in self.joint_names]
        self.joint_ids = tuple(e.servo_id for e in self._joint_entries)
        g = cfg.gripper
        has_servo = g is not None and g.servo is not None
        self.gripper_entry = calibration[g.name] if g is not None and has_servo else None
        # (closed, open) SI: the gripper's opening 0 and 1 (the calibrated range, if any)
        self.gripper_span: tuple[float, float] | None = (
            calibration.gripper_span(g) if g is not None and has_servo else None)
        self.servos: list[ServoRef] = []
        for i, (name, e) in enumerate(zip(self.joint_names, self._joint_entries)):
            self.servos.append(ServoRef(e.servo_id, e.model, name, "joint", i))
            if e.shadow is not None:
                self.servos.append(ServoRef(int(e.shadow.id), str(e.shadow.model),
                                            f"{name} (shadow)", "shadow", i))
        if self.gripper_entry is not None:
            self.servos.append(ServoRef(self.gripper_entry.servo_id, self.gripper_entry.model,
                                        self.gripper_entry.name, "gripper", -1))
        self.all_ids = tuple(s.id for s in self.servos)
        # Mirrored shadows get their own goal write; secondary-id shadows follow the primary
        # on the servo itself (Dynamixel Secondary ID), so they are only pinged and read.
        self._mirrored = [(s, self._joint_entries[s.index]) for s in self.servos
                          if s.role == "shadow"
                          and getattr(self._joint_entries[s.index].shadow, "mode",
                                      "mirrored") == "mirrored"]

    # -- names ------------------------------------------------------------------------
    def name_of(self, servo_id: int | None) -> str:
        for s in self.servos:
            if s.id == servo_id:
                return s.joint
        return f"servo {servo_id}"

    # -- handshake (no writes) ------------------------------------------------------------
    def handshake(self) -> np.ndarray:
        """Ping every servo, check models, read present joints. Writes nothing.

        Raises NotFoundError naming every silent servo, or ConfigError naming every
        servo that answers with another model than the config says.
        """
        missing: list[ServoRef] = []
        wrong: list[str] = []
        for s in self.servos:
            try:
                number = int(self.bus.ping(s.id))
            except BusError:
                missing.append(s)
                continue
            expected = _model_table(s.model)
            if number != int(expected.model_number):
                found = _found_model_name(self.cfg, number)
                wrong.append(f"servo {s.id} ({s.joint}) answers as {found} (model number "
                             f"{number}), the config says {expected.name} "
                             f"({expected.model_number})")
        if missing:
            names = ", ".join(f"{s.id} ({s.joint})" for s in missing)
            raise NotFoundError(
                f"{len(missing)} configured servo(s) did not answer a ping: {names}. Check "
                "power, cabling, ids and baud rate (`armctl scan --port ...`). Nothing was "
                "written to the bus.", missing=[s.id for s in missing],
                servo_id=missing[0].id, joint=missing[0].joint, register="ping")
        if wrong:
            raise ConfigError("wrong servo model(s): " + "; ".join(wrong)
                              + ". Nothing was written to the bus.")
        return self.read_q()

    # -- joint vectors ----------------------------------------------------------------
    def read_ticks(self) -> dict[int, int]:
        return self.bus.sync_read("present_position", list(self.joint_ids))

    def read_q(self) -> np.ndarray:
        """Present joint values (chain order, SI)."""
        ticks = self.read_ticks()
        return np.array([e.calibration.to_q(ticks[e.servo_id]) for e in self._joint_entries])

    def read_q_lenient(self) -> tuple[np.ndarray, dict[int, list[str]]]:
        """Present joints even when a servo reports a fault: ``(q, {id: error flags})``.

        One sync read normally; if it fails, one READ per servo that tolerates error
        flags (a faulted servo still answers with valid data). A servo that does not
        answer at all keeps NaN and the flag "no answer".
        """
        try:
            return self.read_q(), {}
        except BusError:
            pass
        q = np.full(len(self._joint_entries), np.nan)
        flags: dict[int, list[str]] = {}
        for i, e in enumerate(self._joint_entries):
            try:
                values, f = self.bus.read_with_status(e.servo_id, ["present_position"])
            except BusError:
                flags[e.servo_id] = ["no answer"]
                continue
            q[i] = e.calibration.to_q(values["present_position"])
            if f:
                flags[e.servo_id] = list(f)
        return q, flags

    def goal_ticks(self, q: Sequence[float] | np.ndarray
                   ) -> tuple[dict[int, int], list[TickClamp]]:
        """Ticks for joint goals (clamped to the calibrated limits, clamps returned)."""
        clamps: list[TickClamp] = []
        out: dict[int, int] = {}
        for e, v in zip(self._joint_entries, q):
            out[e.servo_id] = e.calibration.to_ticks(float(v), on_clamp=clamps.append)
        for s, e in self._mirrored:
            out[s.id] = _shadow_ticks(e, float(np.clip(q[s.index], *e.calibration.limits)))
        return out, clamps

    def write_q(self, q: Sequence[float] | np.ndarray) -> list[TickClamp]:
        """One sync write of goal positions for every joint (and mirrored shadow)."""
        ticks, clamps = self.goal_ticks(q)
        self.bus.sync_write("goal_position", ticks)
        return clamps

    def hold(self) -> np.ndarray:
        """Goal = present for every joint, now (a category-2 stop). Returns present q."""
        ticks = self.read_ticks()
        goals = {e.servo_id: int(ticks[e.servo_id]) for e in self._joint_entries}
        q = np.array([e.calibration.to_q(ticks[e.servo_id]) for e in self._joint_entries])
        for s, e in self._mirrored:
            goals[s.id] = _shadow_ticks(e, float(q[s.index]))
        self.bus.sync_write("goal_position", goals)
        return q

    def torque(self, on: bool) -> None:
        """Torque on or off for every servo (joints, shadows, gripper) in one packet; before
        torque on, the gripper's output is capped at ``gripper.max_effort`` (its grip)."""
        if on:
            self.limit_gripper_effort()
        self.bus.torque(list(self.all_ids), on)

    def limit_gripper_effort(self) -> None:
        """Cap the gripper servo's output at ``max_effort`` of its full torque, in the
        register its firmware limits the output by: Goal PWM (Dynamixel X, of PWM Limit),
        Torque Limit (Protocol 1.0 of 1023, Feetech of 1000)."""
        e, g = self.gripper_entry, self.cfg.gripper
        if e is None or g is None:  # (an entry is made only for a configured gripper)
            return
        table = _model_table(str(e.model))
        effort = float(g.max_effort)
        # the full output is the top of the limit register's range (885, 1000 or 1023)
        for goal, full in (("goal_pwm", "pwm_limit"), ("torque_limit", "torque_limit")):
            reg = table.registers.get(full)
            if goal in table.registers and reg is not None and reg.range is not None:
                self.bus.write(e.servo_id, goal, round(effort * reg.range[1]))
                return

    def read_torque(self) -> dict[int, bool]:
        """Torque on/off as the servos report it now (a read; ``bus.torque_state()`` is
        what was last commanded)."""
        raw = self.bus.sync_read("torque_enable", list(self.all_ids))
        return {i: bool(v) for i, v in raw.items()}


    # -- gripper ----------------------------------------------------------------------
    def read_gripper(self) -> float | None:
        e = self.gripper_entry
        if e is None:
            return None
        return float(e.calibration.to_q(self.bus.read(e.servo_id, "present_position")))

    def write_gripper(self, q: float) -> list[TickClamp]:
        e = self.gripper_entry
        if e is None:
            raise ConfigError("this arm has no gripper in its config", key="gripper")
        clamps: list[TickClamp] = []
        ticks = e.calibration.to_ticks(q, on_clamp=clamps.append)
        self.bus.write(e.servo_id, "goal_position", ticks)
        return clamps

    def hold_gripper(self) -> None:
        e = self.gripper_entry
        if e is not None:
            self.bus.write(e.servo_id, "goal_position", int(self.bus.read(e.servo_id,
                                                                          "present_position")))

    # -- health -------------------------------------------------------------------------
    def read_si(self, name: str, ids: Sequence[int]) -> dict[int, float]:
        """One health quantity of ``ids`` in SI: ``"present_temperature"`` (degC),
        ``"supply_voltage"`` (V), ``"load"`` (fraction); one sync read per register
        (the bus's one conversion, :func:`armctl.servos.health.to_si`)."""
        return self.bus.read_si(name, list(ids))

    def health(self, ids: Sequence[int] | None = None) -> dict[int, ServoHealth]:
        """The bus's one health record (:class:`~armctl.servos.health.ServoHealth`) of
        each servo (default: every servo of the arm)."""
        return self.bus.health(list(self.all_ids if ids is None else ids))


def _shadow_ticks(entry: JointEntry, q: float) -> int:
    """Goal ticks of a mirrored shadow servo for joint value ``q``."""
    sh = cast("ShadowConfig", entry.shadow)  # called for a joint with a shadow only
    mirrored = entry.calibration.mirrored(_model_table(str(sh.model)), sh.direction)
    return mirrored.ticks_unclamped(q)


def _found_model_name(cfg: ArmConfig, number: int) -> str:
    from armctl.protocol.tables import model_by_number

    try:
        return model_by_number(cfg.bus.protocol, number).name
    except UnknownModelError:  # a number no table knows: the message says so
        return "an unknown model"
