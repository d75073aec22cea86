"""Per-model simulation parameters the control tables do not carry.

No-load speed, nominal supply voltage, firmware version and power-on values of registers
whose table entry has no default. Speeds are the datasheet no-load speeds at the nominal
voltage (ROBOTIS e-manual model pages, FEETECH product pages); they cap how fast a
virtual servo can turn when its profile velocity / goal speed is 0 ("as fast as possible").
Stall torque and stall current at the same voltage (same pages) make the DC motor of the
physics world (``armctl.sim.physics.drive``); the kinematic simulator does not use them.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class ModelPhysics:
    """Simulation facts of one model.

    ``max_speed_rpm`` no-load speed at ``voltage_v``; ``max_accel_rev_s2`` the acceleration
    used when the profile says "unlimited"; ``power_on`` register values (decoded) that a
    fresh servo holds where the table gives no default; ``stall_torque_nm`` and
    ``stall_current_a`` at the horn and ``voltage_v`` (0: not known, no physics for it).
    """

    max_speed_rpm: float
    voltage_v: float
    firmware: int
    max_accel_rev_s2: float = 40.0
    ambient_c: float = 28.0
    power_on: dict[str, int] = field(default_factory=dict)
    stall_torque_nm: float = 0.0
    stall_current_a: float = 0.0


_X_COMMON = {"shutdown": 52, "temperature_limit": 80, "bus_watchdog": 0,
             "velocity_i_gain": 1600, "velocity_p_gain": 180, "position_p_gain": 800,
             "position_i_gain": 0, "position_d_gain": 0, "moving_threshold": 10,
             "registered_instruction": 0, "hardware_error_status": 0}

PHYSICS: dict[str, ModelPhysics] = {
    "XL330-M288": ModelPhysics(stall_torque_nm=0.52, stall_current_a=1.47,
        max_speed_rpm=103.0, voltage_v=5.0, firmware=46, power_on={
        **_X_COMMON, "temperature_limit": 70, "velocity_limit": 445, "goal_pwm": 885,
        "goal_current": 1750, "position_p_gain": 400}),
    # the M288's motor behind a 77.5:1 gear (not 288.4:1): 3.7x the speed, 0.41x the torque
    "XL330-M077": ModelPhysics(stall_torque_nm=0.215, stall_current_a=1.47,
        max_speed_rpm=383.0, voltage_v=5.0, firmware=46, power_on={
        **_X_COMMON, "temperature_limit": 70, "velocity_limit": 1620, "goal_pwm": 885,
        "goal_current": 1750, "position_p_gain": 400, "shutdown": 53}),
    "XC330-M288": ModelPhysics(stall_torque_nm=0.93, stall_current_a=1.8,
        max_speed_rpm=81.0, voltage_v=5.0, firmware=46, power_on={
        **_X_COMMON, "temperature_limit": 70, "velocity_limit": 445, "goal_pwm": 885,
        "goal_current": 2352, "position_p_gain": 400}),
    "XL430-W250": ModelPhysics(stall_torque_nm=1.4, stall_current_a=1.3,
        max_speed_rpm=57.0, voltage_v=11.1, firmware=45, power_on={
        **_X_COMMON, "temperature_limit": 72, "velocity_limit": 265, "goal_pwm": 885}),
    "XM430-W350": ModelPhysics(stall_torque_nm=4.1, stall_current_a=2.3,
        max_speed_rpm=46.0, voltage_v=12.0, firmware=45, power_on={
        **_X_COMMON, "velocity_limit": 200, "goal_pwm": 885, "goal_current": 1193,
        "current_limit": 1193, "max_voltage_limit": 160, "min_voltage_limit": 95}),
    "AX-12A": ModelPhysics(stall_torque_nm=1.5, stall_current_a=1.5,
        max_speed_rpm=59.0, voltage_v=11.1, firmware=24, max_accel_rev_s2=30.0, power_on={
        "torque_limit": 1023, "moving_speed": 0, "registered": 0, "lock": 0, "punch": 32}),
    "MX-28": ModelPhysics(stall_torque_nm=2.5, stall_current_a=1.4,
        max_speed_rpm=55.0, voltage_v=12.0, firmware=30, power_on={
        "torque_limit": 1023, "moving_speed": 0, "registered": 0, "lock": 0, "punch": 0}),
    "STS3215": ModelPhysics(stall_torque_nm=1.91, stall_current_a=2.7,
        max_speed_rpm=45.0, voltage_v=7.4, firmware=3, max_accel_rev_s2=30.0, power_on={
        "return_delay_time": 0, "status_return_level": 1, "max_temperature_limit": 70,
        "max_voltage_limit": 140, "min_voltage_limit": 40, "max_torque_limit": 1000,
        "torque_limit": 1000, "unloading_condition": 44, "led_alarm_condition": 47,
        "p_coefficient": 32, "d_coefficient": 32, "i_coefficient": 0,
        "protection_current": 500, "angular_resolution": 1, "protective_torque": 20,
        "protection_time": 200, "overload_torque": 80, "lock": 1, "firmware_minor_version": 9,
        "firmware_major_version": 3}),
    "SCS0009": ModelPhysics(stall_torque_nm=0.23, stall_current_a=1.0,
        max_speed_rpm=100.0, voltage_v=6.0, firmware=5, max_accel_rev_s2=40.0, power_on={
        "baud_rate": 0, "return_delay_time": 0, "status_return_level": 1,
        "min_position_limit": 0, "max_position_limit": 1023, "max_temperature_limit": 70,
        "max_voltage_limit": 80, "min_voltage_limit": 40, "max_torque_limit": 1000,
        "unloading_condition": 37, "led_alarm_condition": 37, "p_coefficient": 15,
        "d_coefficient": 0, "i_coefficient": 0, "protective_torque": 20,
        "protection_time": 200, "torque_enable": 0, "lock": 1,
        "firmware_major_version": 5, "firmware_minor_version": 4}),
}


def physics(model_name: str) -> ModelPhysics:
    """Simulation facts for a canonical model name (generic values for unknown ones)."""
    return PHYSICS.get(model_name, ModelPhysics(50.0, 12.0, 1))
