"""A servo's insides with physics: firmware position loop, DC motor, gear, winding heat.

One :class:`ServoDrive` per virtual servo of a physics arm. Once per firmware period
(``PLAN_STEPS`` physics steps, 10 ms: :meth:`ServoDrive.plan`) it hands MuJoCo the loop as a
linear law that MuJoCo's C code runs every 1 ms step, and afterwards (:meth:`ServoDrive.account`)
works out what the servo did. The loop:

1. moves the firmware's desired trajectory on (the servo's own profile generator,
   :meth:`armctl.sim.motion.MotionModel.profile_step`: profile / goal speed and acceleration
   as the registers say);
2. runs the family's position loop on the error between that trajectory and the horn, with
   the gains from the servo's own registers:

   * Dynamixel X (e-Manual, Position Control Mode): PWM = KPP e + KPI sum(e) + KPD de +
     KFF1 v + KFF2 a with KPP = P/128, KPI = I/65536, KPD = D/16, KFF = FF/4 (e in pulses,
     v, a per 1 ms period; 885 = full PWM), clamped by Goal PWM; in current-based position
     mode the output torque is also clamped by Goal Current, always by Current Limit.
   * Feetech STS/SCS: output = (P e + D de + I sum(e)) / 4096 of full torque (the scale is
     assumed: FEETECH do not publish it; P = 32 then gives full torque at 128 steps, 11 deg),
     clamped by Torque Limit.
   * Dynamixel AX/MX (Protocol 1.0): the compliance / P gain as a proportional loop, clamped
     by Torque Limit.

3. turns that duty into torque through a DC motor from the datasheet: stall torque and
   no-load speed at the nominal voltage, scaled by the supply voltage, the back-EMF slope in
   between; current in proportion to torque (stall current at stall torque);
4. heats the winding: dT/dt = (dT_stall (I/I_stall)^2 - (T - T_ambient)) / tau_thermal;
5. trips the protections the manuals describe: overload (the output held at its limit for
   ``STALL_OVERLOAD_S``; Feetech: above Overload Torque % for Protection Time x 10 ms),
   overheating (the temperature limit register) and input voltage (the voltage limits), each
   through the servo's own latch and shutdown / unloading mask.

The gear's friction (Coulomb, ``GEAR_FRICTION`` of stall torque) and the rotor's reflected
inertia (a mechanical time constant ``ROTOR_TAU_S``) are joint properties of the MJCF model;
the motor's back-EMF is the joint's damping while torque is on (outside the output clamp, as
in the motor). Within a period the desired position is a straight line, the integral term
and the protections advance once per period (what was assumed: docs/sim.md).
Units: ticks, ticks/s and the servo's registers inside; N m, rad, A, degC at the motor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from armctl.errors import ConfigError
from armctl.sim.register_units import register_unit

if TYPE_CHECKING:
    from armctl.sim.physics.models import ModelPhysics
    from armctl.sim.physics.world import PhysicsWorld
    from armctl.sim.servo import VirtualServo

GEAR_FRICTION = 0.03  # Coulomb friction at the horn, fraction of stall torque (assumed)
ROTOR_TAU_S = 0.01  # mechanical time constant of the motor at the horn (assumed)
HEAT_AT_STALL_C = 120.0  # winding temperature rise held at stall current (assumed)
THERMAL_TAU_S = 300.0  # winding -> ambient time constant (assumed)
_SATURATED = 0.98  # output at this fraction of its limit counts as "held at the limit"


@dataclass(frozen=True)
class Plan:
    """One servo's position loop over one firmware period, in its joint's units (N m or N,
    rad or m): force ``gain (q_des + slope t - q) - damping qdot + bias`` clamped to
    +-``limit``; ``emf`` the motor's back-EMF damping (N m s/rad) outside that clamp;
    ``per_duty`` the joint force of full duty."""

    gain: float
    damping: float
    bias: float
    q_des: float
    slope: float
    limit: float
    emf: float
    per_duty: float


@dataclass(frozen=True)
class Motor:
    """The DC motor and gear at the horn: stall torque ``stall_nm`` and current ``stall_a``
    and no-load speed ``no_load_rad_s`` at ``volts``."""

    stall_nm: float
    stall_a: float
    no_load_rad_s: float
    volts: float

    @classmethod
    def of(cls, facts: ModelPhysics, model: str) -> Motor:
        """From a model's datasheet facts (:class:`armctl.sim.physics.models.ModelPhysics`)."""
        if not facts.stall_torque_nm > 0 or not facts.stall_current_a > 0:
            raise ConfigError(f"servo model {model}: no stall torque / current in the "
                              "simulator's datasheet figures, so it has no physics")
        return cls(float(facts.stall_torque_nm), float(facts.stall_current_a),
                   facts.max_speed_rpm * 2 * math.pi / 60.0, float(facts.voltage_v))

    @property
    def rotor_inertia(self) -> float:
        """Reflected rotor inertia at the horn (kg m^2), from ``ROTOR_TAU_S``."""
        return ROTOR_TAU_S * self.stall_nm / self.no_load_rad_s

    def torque(self, duty: float, speed: float, supply_v: float) -> float:
        """Horn torque (N m) at ``duty`` (-1..1) turning at ``speed`` rad/s."""
        return self.stall_nm * (duty * supply_v / self.volts - speed / self.no_load_rad_s)


class ServoDrive:
    """The physics of one servo on one joint of the world.

    ``dof`` the joint's index in MuJoCo's velocity vector; the servo counts
    ``ticks = tick0 + k q`` for joint value q (rad or m), so the horn turns ``g = k rad/tick``
    rad per joint unit.
    """

    def __init__(self, servo: VirtualServo, joint: str, dof: int, qpos_adr: int, tick0: float,
                 k: float, world: PhysicsWorld) -> None:
        self.servo = servo
        self.joint = joint
        self.dof = dof
        self.qpos_adr = qpos_adr
        self.tick0 = float(tick0)
        self.k = float(k)
        self.motor = Motor.of(servo.physics, servo.model)
        self.rad_per_tick = float(servo.table.radians_per_tick)
        self.traj = (float(servo.position), 0.0)  # desired (ticks, ticks/s)
        self.integral = 0.0
        self.last_error = 0.0
        self.torque_nm = 0.0  # at the horn, toward increasing ticks
        self.current_a = 0.0
        self.saturated_s = 0.0
        self._written = float(servo.position)
        self._reversed = bool(servo.reversed)
        self._generation = -1  # the servo's register generation last read
        self._plan: Plan | None = None
        self._stale = True  # the plan must be made again (registers, a hand, a recount)
        self.resting = False  # the last plan holds still on the goal (no trajectory)
        self._torque_on = False
        self._full_duty, self._amp_full = 1.0, math.inf
        self.world = world
        reg = servo._regs.get("present_current")
        self.current_unit_ma = register_unit(reg) if reg is not None else 1.0
        servo.drive = self

    @property
    def gear(self) -> float:
        """Horn radians per joint unit (signed: ticks grow with q when positive)."""
        return self.k * self.rad_per_tick

    # ---- the servo's counting changed under us (homing offset, reverse bit, one turn) -----
    def recount(self, q: float) -> None:
        """The servo re-counted its horn (register semantics): keep the horn, change the map."""
        s = self.servo
        if bool(s.reversed) != self._reversed:
            self._reversed = bool(s.reversed)
            self.k = -self.k
        self.tick0 = s.position - self.k * q
        self._written = s.position
        self.traj = (s.position, 0.0)
        self._stale = True

    def hand_to(self, ticks: float) -> None:
        """A hand turns the horn to ``ticks``: the joint goes there, at rest."""
        self._written = float(ticks)
        self.traj = (float(ticks), 0.0)
        self._stale = True
        self.world.set_q(self.joint, self.q_of(ticks))  # and the loop plans from there

    def ticks(self, q: float) -> float:
        return self.tick0 + self.k * q

    def q_of(self, ticks: float) -> float:
        return (ticks - self.tick0) / self.k

    # ---- the registers as they are now (read again only after they changed) --------------
    def read_registers(self) -> bool:
        """Snapshot the gains and limits the loop uses (registers cannot change while the
        world steps: the bus is locked); True when they changed since the last read."""
        s = self.servo
        if s.generation == self._generation:
            return False
        self._generation = s.generation
        v = s._val
        fam = s.fam
        full = fam.loop_full_output
        scale = 1.0 / full
        gains = {term: v(reg) / divisor for term, (reg, divisor) in fam.position_loop.items()}
        kp = gains["p"] if gains else 4.0 * full / s.table.resolution  # 1/4 turn: full output
        ki, kd = gains.get("i", 0.0), gains.get("d", 0.0)
        ff1, ff2 = gains.get("ff1", 0.0), gains.get("ff2", 0.0)
        amp_cap = amp_full = math.inf
        limit = fam.torque_limit_full
        if limit is None:  # PWM Limit / Goal PWM, Current Limit / Goal Current
            pwm_full = round(full)  # the factory PWM Limit: full output
            pwm_cap = v("pwm_limit", pwm_full) or pwm_full
            duty_cap = min(abs(v("goal_pwm", pwm_full)), pwm_cap) / full
            full_duty = pwm_cap / full
            unit = register_unit(s._regs.get("current_limit")) / 1000.0  # A per unit
            amp_full = v("current_limit") * unit if "current_limit" in s._regs else math.inf
            amp_cap = amp_full
            if s._mode() == fam.current_based_mode and "goal_current" in s._regs:
                amp_cap = min(amp_cap, abs(v("goal_current")) * unit)
        else:  # Torque Limit (and Max Torque, 1.0) of full torque
            duty_cap = min(v("torque_limit", limit), limit) / float(limit)
            full_duty = min(v("max_torque", limit) or limit, limit) / float(limit)
        self._gains = (kp * scale, ki * scale, kd * scale, ff1 * scale, ff2 * scale)
        # overload is the output held at the servo's own maximum (PWM Limit, Current Limit),
        # not at a lower goal the host set (a gripper's effort cap)
        self._duty_cap, self._amp_cap = duty_cap, amp_cap
        self._full_duty, self._amp_full = full_duty, amp_full
        if fam.overload_registers:  # above Overload Torque % for Protection Time x 10 ms
            self._over_nm = v("overload_torque", 80) / 100.0 * self.motor.stall_nm
            self._over_s = v("protection_time", 200) * 0.01
        else:  # the output held at its limit
            self._over_nm = math.inf
            self._over_s = s.STALL_OVERLOAD_S
        self._vmax, self._amax = s._speed_accel()
        self._wheel = s._is_wheel()
        self._torque_on = s.torque
        self._stale = True
        return True

    # ---- once per firmware period: the loop as MuJoCo's actuator, then what it did ------
    def plan(self, q: float, period: float) -> Plan | None:
        """The position loop for the next ``period`` s as a linear law MuJoCo's C code runs
        every step (None: torque off, the servo pushes nothing).

        The firmware's trajectory moves on by ``period`` (the servo's own profile
        generator); within the period the desired position is the straight line between
        its ends (the actuator's activation integrates the slope). The loop is linear in
        the error and its rate, so its output is exactly ``G (q_des - q) - D qdot + C``
        in joint units, clamped by the output limit (PWM / Torque Limit, Current Limit).
        """
        s = self.servo
        if s.position != self._written:
            self.recount(q)
        if not self._torque_on or s.unplugged:
            self.traj = (self.ticks(q), 0.0)
            self.integral = 0.0
            self._plan = None
            self.resting = True  # limp: nothing to plan
            return None
        tpos, tvel = self.traj
        resting = tvel == 0.0 and tpos == s._target and not self._wheel
        self.resting = resting and self._gains[1] == 0.0  # the law stays as it is
        if self.resting and not self._stale and self._plan is not None:
            return self._plan  # holding still, nothing changed: the same law as before
        if not resting:
            end, tvel, tacc = s.profile_step(tpos, tvel, period, self._vmax, self._amax,
                                             self._wheel)
        else:
            end, tacc = tpos, 0.0  # resting on the goal
        self.traj = (end, tvel)
        slope = (end - tpos) / period  # ticks/s along the period
        self._stale = slope != 0.0  # a plan that moves is never the one to hold still with
        kp, ki, kd, ff1, ff2 = self._gains
        full = self.motor.stall_nm * s.supply_voltage / self.motor.volts  # N m at duty 1
        g = self.gear
        # per 1 ms loop period: differences are rates x 1e-3 s, accelerations x 1e-6 s^2
        drive = full * g  # joint force per unit of duty
        plan = Plan(gain=drive * kp * self.k, damping=drive * kd * 1e-3 * self.k,
                    bias=drive * ((kd + ff1) * 1e-3 * slope + ff2 * 1e-6 * tacc
                                  + ki * self.integral),
                    q_des=self.q_of(tpos), slope=slope / self.k,
                    limit=abs(g) * min(self._duty_cap * full,
                                       self._amp_cap / self.motor.stall_a * self.motor.stall_nm),
                    emf=self.motor.stall_nm / self.motor.no_load_rad_s * g * g,
                    per_duty=drive)
        self._plan = plan
        return plan

    def account(self, q: float, qdot: float, dt: float, since: float) -> None:
        """What the servo did over the last ``dt`` s, ``since`` s into its plan: the loop's
        output now, its torque and current through the motor curve, the winding's heat, the
        integral term and the overload timer."""
        s = self.servo
        plan = self._plan
        if plan is None or not self._torque_on or s.unplugged:
            self.torque_nm = self.current_a = 0.0
            self.saturated_s = 0.0
            self._heat(dt)
            return
        q_des = plan.q_des + plan.slope * since
        self.integral += self.k * (q_des - q) * dt / 1e-3  # the firmware sums e every 1 ms
        out = (plan.gain * (q_des - q) - plan.damping * qdot + plan.bias) / plan.per_duty
        cap = self._duty_cap
        duty = cap if out > cap else -cap if out < -cap else out
        motor = self.motor
        tau = motor.torque(duty, self.gear * qdot, s.supply_voltage)
        amps = abs(tau) / motor.stall_nm * motor.stall_a
        if amps > self._amp_cap:
            tau *= self._amp_cap / amps
            amps = self._amp_cap
        self.torque_nm = tau
        self.current_a = amps if tau >= 0 else -amps
        self._heat(dt)
        held = (abs(tau) >= self._over_nm or abs(duty) >= _SATURATED * self._full_duty
                or amps >= _SATURATED * self._amp_full)
        self.saturated_s = self.saturated_s + dt if held else 0.0
        if self.saturated_s >= self._over_s and not s.hardware_error & (1 << 5):
            s._latch_hardware_error("overload")

    def _heat(self, h: float) -> None:
        s = self.servo
        rise = HEAT_AT_STALL_C * (self.current_a / self.motor.stall_a) ** 2
        s.temperature += h / THERMAL_TAU_S * (s.physics.ambient_c + rise - s.temperature)

    def sense(self, q: float, qdot: float) -> None:
        """Write the joint's new state into the servo (its present values follow lazily)."""
        s = self.servo
        s.position = self.ticks(q)
        s.velocity = self.k * qdot
        self._written = s.position
        s._dirty = True

    @property
    def load_pct(self) -> float:
        """Signed load, percent of stall torque (toward increasing ticks positive)."""
        return 100.0 * self.torque_nm / self.motor.stall_nm
