"""Motion model and clocks: present follows goal under the profile, deterministically."""

from __future__ import annotations

import math
import time

import pytest

from armctl.sim import RealTimeClock, SimBus, SimClock

X_VEL_UNIT = 0.229 / 60 * 4096  # ticks/s per profile velocity unit


def _servo(protocol="dxl2", model="XL430-W250", **regs):
    bus = SimBus(protocol)
    s = bus.add_servo(1, model, **regs)
    return bus, s


def _run(bus, seconds, dt=0.01):
    samples = []
    for _ in range(round(seconds / dt)):
        bus.step(dt)
        s = bus.servo(1)
        samples.append((s.get("present_position"), s.get("moving")))
    return samples


def test_profile_velocity_limits_speed_and_reports_present_velocity():
    bus, s = _servo()
    s.set("torque_enable", 1)
    s.set("profile_velocity", 100)
    s.set("profile_acceleration", 50)
    s.set("goal_position", 3048)
    bus.step(0.3)
    assert s.get("present_velocity") == pytest.approx(100, abs=1)
    assert s.get("moving") == 1
    # 1000 ticks at ~1563 ticks/s with a short ramp: about 0.64 s plus the ramp time
    t_expected = 1000 / (100 * X_VEL_UNIT) + 100 * X_VEL_UNIT / (50 * 214.577 / 3600 * 4096)
    bus.step(t_expected - 0.3 - 0.05)
    assert s.get("present_position") < 3048
    bus.step(0.1)
    assert s.get("present_position") == 3048
    assert s.get("moving") == 0 and s.get("present_velocity") == 0


def test_acceleration_ramps_velocity():
    bus, s = _servo()
    s.set("torque_enable", 1)
    s.set("profile_acceleration", 5)  # 5 * 214.577 rev/min^2 = 0.298 rev/s^2
    s.set("goal_position", 4000)
    bus.step(0.5)
    accel_ticks = 5 * 214.577 / 3600 * 4096
    expected_v = accel_ticks * 0.5 / X_VEL_UNIT
    assert s.get("present_velocity") == pytest.approx(expected_v, rel=0.05)


def test_time_based_profile_arrives_on_time():
    bus, s = _servo()
    s.set("drive_mode", 4)
    s.set("torque_enable", 1)
    s.set("profile_velocity", 800)  # ms for the whole move
    s.set("profile_acceleration", 200)  # ms of acceleration
    s.set("goal_position", 2048 + 500)
    bus.step(0.7)
    assert s.get("present_position") < 2548
    bus.step(0.15)
    assert s.get("present_position") == 2548


def test_unlimited_profile_runs_at_the_models_no_load_speed():
    bus, s = _servo()
    s.set("torque_enable", 1)
    s.set("goal_position", 4000)
    bus.step(0.3)
    assert abs(s.get("present_velocity")) * 0.229 == pytest.approx(57, rel=0.03)


@pytest.mark.parametrize(("model", "rpm"), [("XL330-M288", 103), ("XL330-M077", 383)])
def test_the_xl330_gearings_turn_at_their_own_no_load_speed(model, rpm):
    bus, s = _servo(model=model, position=0)
    s.set("operating_mode", 4)  # extended position: room for ten turns
    s.set("torque_enable", 1)
    s.set("goal_position", 40960)
    bus.step(0.3)  # past the ramp (40 rev/s^2), not yet braking
    assert abs(s.get("present_velocity")) * 0.229 == pytest.approx(rpm, rel=0.03)
    assert s.get("velocity_limit") * 0.229 >= rpm * 0.96  # its e-manual default allows it


def test_goal_is_clamped_to_position_limits():
    bus, s = _servo()
    s.set("max_position_limit", 3000)
    s.set("torque_enable", 1)
    s.set("goal_position", 3500)  # backdoor: bypasses the data-limit check
    bus.step(5)
    assert s.get("present_position") == 3000


def test_feetech_goal_speed_and_acceleration():
    bus, s = _servo("sts", "STS3215")
    s.set("torque_enable", 1)
    s.set("goal_speed", 500)  # steps/s
    s.set("acceleration", 10)  # x100 steps/s^2
    s.set("goal_position", 3048)
    bus.step(1.0)
    assert s.get("present_speed") == 500
    assert s.get("moving") == 1
    bus.step(1.5)
    assert s.get("present_position") == 3048 and s.get("moving") == 0


def test_feetech_negative_speed_is_sign_magnitude():
    bus, s = _servo("sts", "STS3215")
    s.set("torque_enable", 1)
    s.set("goal_speed", 300)
    s.set("goal_position", 1000)
    bus.step(1.0)
    assert s.get("present_speed") == -300
    raw = int.from_bytes(s.read(58, 2)[1], "little")
    assert raw == 0x8000 | 300


def test_protocol1_moving_speed_and_direction_bit():
    bus, s = _servo("dxl1", "AX-12A")
    s.set("torque_enable", 1)
    s.set("moving_speed", 200)  # 0.111 rpm units
    s.set("goal_position", 100)
    bus.step(0.5)
    raw = s.get("present_speed")
    assert raw & 0x400  # CW (decreasing position)
    assert raw & 0x3FF == pytest.approx(200, abs=2)


def test_velocity_mode_turns_continuously():
    bus, s = _servo()
    s.set("operating_mode", 1)
    s.set("torque_enable", 1)
    s.set("goal_velocity", -50)
    bus.step(2.0)
    assert s.get("present_velocity") == -50
    assert s.get("present_position") < 2048 - 1000


def test_torque_off_allows_moving_by_hand_only():
    bus, s = _servo()
    bus.move_by_hand(1, 1234)
    assert s.get("present_position") == 1234
    s.set("torque_enable", 1)
    assert s.get("goal_position") == 1234  # torque on holds where it is, no lurch
    with pytest.raises(RuntimeError, match="torque is on"):
        bus.move_by_hand(1, 2000)
    bus.step(1.0)
    assert s.get("present_position") == 1234


def test_plausible_load_voltage_temperature():
    bus, s = _servo("dxl2", "XM430-W350")
    assert 115 <= s.get("present_input_voltage") <= 121
    assert 20 <= s.get("present_temperature") <= 35
    s.set("torque_enable", 1)
    s.set("profile_acceleration", 20)
    s.set("goal_position", 4000)
    bus.step(0.2)
    assert s.get("present_current") > 0  # accelerating towards higher ticks
    bus.step(5)
    assert 0 < abs(s.get("present_current")) < 100  # holding


def test_simulation_is_deterministic():
    def run():
        bus, s = _servo()
        s.set("torque_enable", 1)
        s.set("profile_velocity", 70)
        s.set("goal_position", 3500)
        return _run(bus, 1.0, 0.013)

    assert run() == run()


def test_step_size_does_not_change_the_result():
    def final(dt):
        bus, s = _servo()
        s.set("torque_enable", 1)
        s.set("profile_velocity", 70)
        s.set("profile_acceleration", 30)
        s.set("goal_position", 3500)
        _run(bus, 0.5, dt)
        return s.position

    assert final(0.001) == pytest.approx(final(0.05), abs=3)


def test_sim_clock_is_stepped_only():
    clock = SimClock()
    assert clock.now() == 0.0
    clock.advance(0.25)
    assert clock.now() == 0.25
    with pytest.raises(ValueError):
        clock.advance(-1)


def test_realtime_clock_speed_factor():
    clock = RealTimeClock(speed=20.0)
    outer0 = time.monotonic()
    t0 = clock.now()
    inner0 = time.monotonic()
    time.sleep(0.02)
    inner1 = time.monotonic()
    t1 = clock.now()
    outer1 = time.monotonic()
    # 20 x the real time that passed, however long the machine took to get round to it
    assert 20.0 * (inner1 - inner0) - 1e-6 <= t1 - t0 <= 20.0 * (outer1 - outer0) + 1e-6
    assert t1 - t0 >= 20.0 * 0.02 - 1e-6
    bus = SimBus("dxl2", clock=clock)
    s = bus.add_servo(1, "XL430-W250")
    s.set("torque_enable", 1)
    s.set("goal_position", 2148)
    time.sleep(0.03)
    bus.step(0)  # real-time clocks move on their own; step(0) just brings servos up to date
    assert s.get("present_position") == 2148
    assert not math.isnan(s.position)


def test_an_obstacle_stalls_the_joint_then_overloads_it():
    bus, s = _servo()
    s.block(hi=2300)
    s.set("torque_enable", 1)
    s.set("goal_position", 3000)
    bus.step(0.5)
    assert s.get("present_position") == 2300  # stuck on the obstacle
    assert s.get("present_load") == 1000  # full load (0.1 % units)
    assert s.get("hardware_error_status") == 0
    bus.step(0.6)
    assert s.get("hardware_error_status") == 0x20  # overload after a second of stalling
    assert s.get("torque_enable") == 0
    s.unblock()
    s.reboot()
    s.set("torque_enable", 1)
    s.set("goal_position", 2200)
    bus.step(1.0)
    assert s.get("present_position") == 2200 and s.get("hardware_error_status") == 0
