"""The motion model of a virtual servo (a mixin of ``VirtualServo``).

With torque on, present position follows goal position under the model's profile:

* Dynamixel X: Profile Velocity (0.229 rev/min) and Profile Acceleration (214.577 rev/min^2),
  or, with Drive Mode bit 2, a time-based profile (both in ms); 0 = as fast as the model goes.
* Dynamixel AX/MX: Moving Speed (0.111 / 0.114 rev/min), MX Goal Acceleration (8.583 deg/s^2).
* Feetech: Goal Speed (steps/s) and Acceleration (100 steps/s^2).

The profile is trapezoidal: accelerate at the limit, cruise, brake so as to stop on the goal
(v <= sqrt(2 a d)); integrated in fixed sub-steps of at most 2 ms, so results barely depend on
how a test steps time. Goals are clamped to the position limits. Velocity / wheel modes turn at
the goal velocity. Load rises with acceleration and speed (plus a small holding load),
temperature follows load with a 10-minute time constant, voltage sags slightly under load.
Present-value registers are rewritten lazily, only when the state changed.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import TYPE_CHECKING

from armctl.protocol.families import ProtocolFamily
from armctl.protocol.tables import ModelTable, Register
from armctl.sim.register_units import from_ticks, to_ticks

if TYPE_CHECKING:
    from armctl.sim.physics.drive import ServoDrive
    from armctl.sim.physics.models import ModelPhysics

_HOLD_LOAD_PCT = 2.0
_THERMAL_TAU_S = 600.0
_HEAT_AT_FULL_LOAD_C = 45.0
_MAX_SUBSTEPS = 4000
_SUBSTEP_S = 0.002


class MotionModel(ABC):
    """Motion state (``position`` ticks, ``velocity`` ticks/s, ``temperature`` degC) and its
    integration; uses the register helpers of ``VirtualServo``."""

    STALL_OVERLOAD_S = 1.0  # s at full load against an obstacle before an overload error
    obstacle: tuple[float | None, float | None] | None = None
    # with physics: the ServoDrive that moves this servo (armctl.sim.physics.drive)
    drive: ServoDrive | None = None
    # the servo's model and state (set by VirtualServo)
    table: ModelTable
    fam: ProtocolFamily
    physics: ModelPhysics
    _regs: Mapping[str, Register]
    _ticks_per_rev: float
    position: float  # ticks, as Present Position reads
    velocity: float  # ticks/s
    temperature: float  # degC
    supply_voltage: float  # V
    _accel: float  # ticks/s^2 used in the last step
    _t: float  # s, the time the state is at
    _target: float  # ticks, the clamped goal
    _profile: tuple[float, float] | None  # time-based profile (ticks/s, ticks/s^2)
    _dirty: bool  # present-value registers not yet rewritten
    _hw_bits: int  # latched hardware error bits
    generation = 0  # bumped by every change of the registers the motion reads
    _stall = 0.0  # -1 / +1 while pushing against an obstacle
    _stall_s = 0.0

    # ---- the register memory (VirtualServo) -----------------------------------------------
    @abstractmethod
    def _val(self, name: str, default: int = 0) -> int:
        """Decoded value of register ``name`` (``default`` where the model has none)."""

    @abstractmethod
    def _store(self, name: str, value: float) -> None:
        """Write a decoded value, clamped into the register (skipped where it has none)."""

    @abstractmethod
    def _put(self, reg: Register, raw: int) -> None:
        """Write a raw register value."""

    @abstractmethod
    def _latch_hardware_error(self, kind: str) -> None:
        """Latch hardware error ``kind`` (armctl.sim.faults.HARDWARE_ERRORS)."""

    @property
    @abstractmethod
    def torque(self) -> bool:
        """Torque Enable is on."""

    @property
    @abstractmethod
    def hardware_error(self) -> int:
        """Latched hardware error bits."""

    def _torque_off(self) -> None:
        self.generation += 1
        self._store("torque_enable", 0)
        self.velocity = 0.0
        self._accel = 0.0
        self._target = self.position

    def _mode(self) -> int:
        """Operating Mode (its factory value where the table has none)."""
        return self._val("operating_mode", self.fam.default_operating_mode)

    def _is_wheel(self) -> bool:
        """The horn turns instead of holding a goal position."""
        if self.fam.angle_limits:  # both angle limits 0: wheel mode
            return self._val("cw_angle_limit") == 0 and self._val("ccw_angle_limit") == 0
        return self._mode() in self.fam.turning_modes

    def _limits(self) -> tuple[float, float] | None:
        """The goal's (low, high) ticks, or None without limits."""
        fam = self.fam
        if fam.angle_limits:
            return float(self._val("cw_angle_limit")), float(self._val("ccw_angle_limit"))
        if self._mode() in fam.multi_turn_modes:
            return None
        lo, hi = self._val("min_position_limit"), self._val("max_position_limit")
        if fam.position_limits_optional and not hi > lo:
            return None
        return float(lo), float(hi)

    def _max_speed(self) -> float:
        return self.physics.max_speed_rpm / 60.0 * self._ticks_per_rev

    def _max_accel(self) -> float:
        return self.physics.max_accel_rev_s2 * self._ticks_per_rev

    def _time_based(self) -> bool:
        return bool(self._val("drive_mode") & self.table.drive_mode_mask("profile"))

    def _retarget(self) -> None:
        """A new goal: clamp it, and size a time-based profile if the drive mode says so."""
        if not self.torque or self._is_wheel():
            return
        goal = float(self._val("goal_position"))
        limits = self._limits()
        if limits is not None:
            goal = min(max(goal, limits[0]), limits[1])
        self._target = goal
        self._profile = None
        if self._time_based():
            t_total = self._val("profile_velocity") / 1000.0
            t_acc = self._val("profile_acceleration") / 1000.0
            dist = abs(goal - self.position)
            if t_total > 0 and dist > 0:
                t_acc = min(t_acc, t_total / 2)
                vmax = dist / (t_total - t_acc)
                amax = vmax / t_acc if t_acc > 0 else self._max_accel()
                self._profile = (min(vmax, self._max_speed()), amax)

    def _speed_accel(self) -> tuple[float, float]:
        """Profile (max speed ticks/s, max acceleration ticks/s^2) from the registers."""
        vcap, acap = self._max_speed(), self._max_accel()
        if self._profile is not None:
            return self._profile
        tpr = self._ticks_per_rev
        speed_reg, accel_reg = self._reg("profile_speed"), self._reg("profile_accel")
        speed = self._val(speed_reg.name) if speed_reg is not None else 0
        bit = self.fam.speed_load_sign_bit  # the speed below the direction bit (1.0)
        speed = speed & ((1 << bit) - 1) if bit is not None else abs(speed)
        accel = self._val(accel_reg.name) if accel_reg is not None else 0
        v = to_ticks(speed, speed_reg, tpr) if speed else vcap
        a = to_ticks(accel, accel_reg, tpr) if accel else acap
        return min(v, vcap), min(a, acap) if a > 0 else acap

    def _reg(self, role: str) -> Register | None:
        """The model's register for ``role`` (see armctl.protocol.tables.ROLES), or None."""
        name = self.table.resolve(role)
        return self._regs[name] if name is not None else None

    def _wheel_velocity(self) -> float:
        """The turning modes' goal velocity, ticks/s."""
        fam = self.fam
        if fam.velocity_mode is not None and self._mode() != fam.velocity_mode:
            return 0.0
        reg = self._regs.get(fam.wheel_speed_register)
        raw = self._val(fam.wheel_speed_register)
        bit = fam.speed_load_sign_bit  # sign-magnitude where the table names no sign (1.0)
        if bit is None:
            return to_ticks(raw, reg, self._ticks_per_rev)
        mag = to_ticks(raw & ((1 << bit) - 1), reg, self._ticks_per_rev)
        return -mag if raw & (1 << bit) else mag

    def update_to(self, now: float) -> None:
        """Integrate the motion model up to time ``now`` (seconds)."""
        if self.drive is not None:  # physics: the world moves every servo on it at once
            self.drive.world.advance_to(now)
            return
        dt = now - self._t
        if dt <= 0:
            return
        self._t = now
        self._dirty = True
        self._thermal(dt)
        if not self.torque:
            self.velocity = 0.0
            self._accel = 0.0
            self._stall = 0.0
            return
        self._integrate(dt)
        if self.obstacle is not None:
            self._hit_obstacle(dt, *self.obstacle)

    # ---- an obstacle in the way: the joint stalls ---------------------------------------
    def block(self, lo: float | None = None, hi: float | None = None) -> None:
        """Put something in the way: the horn cannot go below ``lo`` / above ``hi`` ticks.

        Pushing against it stalls the servo at full load; after ``STALL_OVERLOAD_S`` of
        that it latches an overload error (and drops torque, by the default shutdown mask).
        """
        self.obstacle = (lo, hi)
        self._dirty = True

    def unblock(self) -> None:
        """Take the obstacle away."""
        self.obstacle = None
        self._stall = 0.0
        self._stall_s = 0.0
        self._dirty = True

    def _hit_obstacle(self, dt: float, lo: float | None, hi: float | None) -> None:
        pushing = 0.0
        if lo is not None and self.position < lo:
            self.position, pushing = float(lo), -1.0
        elif hi is not None and self.position > hi:
            self.position, pushing = float(hi), 1.0
        elif self._stall and abs(self._target - self.position) > 0.5 and \
                (self._target - self.position) * self._stall > 0:
            pushing = self._stall  # still pressing against it (at rest on the bound)
        if not pushing:
            self._stall, self._stall_s = 0.0, 0.0
            return
        self.velocity, self._accel, self._stall = 0.0, 0.0, pushing
        self._stall_s += dt
        if self._stall_s >= self.STALL_OVERLOAD_S and not self.hardware_error & (1 << 5):
            self._latch_hardware_error("overload")

    def _integrate(self, dt: float) -> None:
        self.position, self.velocity, self._accel = self.profile_step(
            self.position, self.velocity, dt, *self._speed_accel())

    def profile_step(self, pos: float, vel: float, dt: float, vmax: float, amax: float,
                     wheel: bool | None = None) -> tuple[float, float, float]:
        """The profile moved on by ``dt`` s from (``pos`` ticks, ``vel`` ticks/s) toward the
        goal (or the wheel velocity) under ``vmax``/``amax``: (pos, vel, acceleration used).

        The kinematic simulator moves the horn along it; with physics it is the firmware's
        desired trajectory that the position loop follows.
        """
        if wheel is None:
            wheel = self._is_wheel()
        if not wheel and vel == 0.0 and pos == self._target:
            return pos, vel, 0.0
        steps = min(_MAX_SUBSTEPS, max(1, math.ceil(dt / _SUBSTEP_S)))
        h = dt / steps
        a_used = 0.0
        if wheel:
            v_goal = max(-vmax, min(vmax, self._wheel_velocity()))
            for k in range(steps):
                if vel == v_goal:
                    pos += vel * (dt - k * h)  # cruising: the rest in one go
                    a_used = 0.0
                    break
                dv = max(-amax * h, min(amax * h, v_goal - vel))
                pos += (vel + 0.5 * dv) * h
                vel += dv
                a_used = dv / h
            return pos, vel, a_used
        target = self._target
        for _ in range(steps):
            err = target - pos
            if err == 0.0 and vel == 0.0:
                break
            v_des = math.copysign(min(vmax, math.sqrt(2.0 * amax * abs(err))), err)
            dv = max(-amax * h, min(amax * h, v_des - vel))
            vel += dv
            a_used = dv / h
            new = pos + vel * h
            if (target - new) * err <= 0.0:  # reached or crossed the goal
                pos, vel = target, 0.0
                break
            pos = new
        return pos, vel, a_used

    def _thermal(self, dt: float) -> None:
        load = self._load_pct() / 100.0
        heat = _HEAT_AT_FULL_LOAD_C * abs(load)
        k = min(1.0, dt / _THERMAL_TAU_S)
        self.temperature += k * (self.physics.ambient_c + heat - self.temperature)
        self._check_temperature()

    def _check_temperature(self) -> None:
        """Above the temperature limit: latch the overheating error (once)."""
        limit_name = "temperature_limit" if "temperature_limit" in self._regs \
            else "max_temperature_limit"
        limit = self._val(limit_name, 0)
        if limit and self.temperature > limit and not self._hw_bits & (1 << 2):
            self._latch_hardware_error("overheating")

    def _check_voltage(self) -> None:
        lo, hi = self._val("min_voltage_limit"), self._val("max_voltage_limit")
        tenths = self.supply_voltage * 10.0
        if (lo and tenths < lo) or (hi and tenths > hi):
            self._latch_hardware_error("input_voltage")

    def _load_pct(self) -> float:
        """Signed load in percent of stall torque: holding + acceleration + friction
        (with physics: the motor's torque)."""
        if not self.torque:
            return 0.0
        if self.drive is not None:
            return max(-100.0, min(100.0, self.drive.load_pct))
        if self._stall:
            return 100.0 * self._stall
        vmax, amax = self._max_speed(), self._max_accel()
        accel = 30.0 * self._accel / amax if amax else 0.0
        friction = 8.0 * self.velocity / vmax if vmax else 0.0
        total = accel + friction
        if abs(total) < _HOLD_LOAD_PCT:
            total = math.copysign(_HOLD_LOAD_PCT, total if total else 1.0)
        return max(-100.0, min(100.0, total))

    def _current_units(self, load: float) -> float:
        """Present Current in register units: the motor's current with physics, else the
        load's share of the current limit (a kinematic stand-in)."""
        if self.drive is not None:
            return self.drive.current_a * 1000.0 / self.drive.current_unit_ma
        full = self.fam.full_load_current
        cap = self._val("current_limit", full) or full
        return load / 100.0 * cap

    # ---- present-value registers -----------------------------------------------------------
    @property
    def moving(self) -> bool:
        if not self.torque:
            return False
        return abs(self.velocity) > 1e-6 or abs(self._target - self.position) > 0.5

    def _refresh(self) -> None:
        """Write the motion state into the present-value registers (lazily); a register the
        model lacks is skipped."""
        if not self._dirty:
            return
        self._dirty = False
        fam = self.fam
        pos, vel, load = self.position, self.velocity, self._load_pct()
        volts = self.supply_voltage - 0.003 * abs(load)
        res = self.table.resolution
        if fam.angle_limits:  # one turn: 0..resolution-1
            present = min(max(pos, 0), res - 1)
        elif fam.present_wraps_in_mode is not None and \
                self._val("operating_mode") == fam.present_wraps_in_mode:
            present = pos % res
        else:
            present = pos
        self._store("present_position", present)
        self._store("position_trajectory", self._target if self.torque else pos)
        speed = from_ticks(vel, self._reg("profile_speed"), self._ticks_per_rev)
        self._store("present_velocity", speed)
        self._store("velocity_trajectory", speed)
        if fam.present_speed_whole:
            speed = round(speed)
        self._store_present("present_speed", speed, fam.present_speed_sign_bit, None)
        self._store_present("present_load", load * (fam.present_load_full_scale / 100.0),
                            fam.present_load_sign_bit, fam.present_load_full_scale)
        self._store("present_current", self._current_units(load))
        self._store("present_pwm", load / 100.0 * fam.loop_full_output)
        self._store("present_input_voltage", volts * 10.0)
        self._store("present_voltage", volts * 10.0)
        self._store("realtime_tick", int(self._t * 1000) % 32768)
        moving = self.moving
        self._store("moving", int(moving))
        in_pos = abs(self._target - pos) <= 0.5
        self._store("moving_status", (1 if in_pos else 0) | (2 if moving else 0))
        self._store("present_temperature", self.temperature)

    def _store_present(self, name: str, value: float, sign_bit: int | None,
                       cap: int | None) -> None:
        """A present value the firmware writes sign-magnitude with ``sign_bit`` (the
        direction of ``value`` even where its magnitude rounds to 0; at most ``cap``, else
        all bits below the sign), or as the table encodes it when ``sign_bit`` is None."""
        reg = self._regs.get(name)
        if reg is None:
            return
        if sign_bit is None:
            self._store(name, value)
            return
        top = (1 << sign_bit) - 1 if cap is None else cap
        self._put(reg, min(top, round(abs(value))) | ((1 << sign_bit) if value < 0 else 0))
