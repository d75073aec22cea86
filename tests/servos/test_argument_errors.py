"""The servo layer: a bad argument of a call is an ArgumentError (issue 23, item 6), refused
before a packet; a bad calibration file stays a ConfigError (it is a file, not a call)."""

from __future__ import annotations

import pytest

from armctl.errors import ArgumentError, ArmctlError, ConfigError
from armctl.protocol import tables
from armctl.servos import open_bus
from armctl.servos.calibration import Calibration, JointCalibration, JointEntry
from armctl.servos.calibration_file import load_calibration
from armctl.servos.dynamixel import DynamixelBus
from armctl.servos.feetech import FeetechBus


def _is_argument_error(exc: BaseException) -> None:
    assert isinstance(exc, ArgumentError) and isinstance(exc, ValueError)
    assert isinstance(exc, ArmctlError) and exc.exit_code == 2


@pytest.mark.parametrize("call, match", [
    (lambda bus: bus.read(9, "present_position"), "servo id 9 is not declared"),
    (lambda bus: bus.add_servo(300, "XL430-W250"), "out of range"),
    (lambda bus: bus.add_servo(5, "STS3215"), "speaks sts"),
    (lambda bus: bus.set_operating_mode([1], "turbo"), "no operating mode 'turbo'"),
    (lambda bus: bus.change_id(1, 2), "id 2 is already declared"),
], ids=["undeclared-id", "id-range", "model-protocol", "mode-name", "id-taken"])
def test_a_bad_argument_of_a_bus_call_is_refused_before_a_packet(sim, call, match):
    sb, url = sim("dxl2", {1: "XL430-W250", 2: "XL430-W250"})
    with open_bus("dxl2", url, servos={1: "XL430-W250", 2: "XL430-W250"}) as bus:
        bus.torque([1], True)
        before = sb.exchanges
        with pytest.raises(ArgumentError, match=match) as err:
            call(bus)
        _is_argument_error(err.value)
        assert sb.exchanges == before  # nothing was sent: torque stays as it was
        assert sb.servo(1).torque


def test_a_baud_rate_no_protocol_1_servo_runs_at_is_refused_before_a_packet(sim):
    sb, url = sim("dxl1", {1: "AX-12A"})
    with open_bus("dxl1", url, servos={1: "AX-12A"}) as bus:
        before = sb.exchanges
        with pytest.raises(ArgumentError, match="cannot run at 5000000 bit/s"):
            bus.change_baudrate(1, 5_000_000)
        assert sb.exchanges == before
    with pytest.raises(ArgumentError):
        tables.baud_code(tables.get_model("AX-12A"), 5_000_000)


@pytest.mark.parametrize("make", [
    lambda: DynamixelBus("sim://unused", protocol=3),
    lambda: FeetechBus("sim://unused", series="xyz"),
], ids=["dxl-protocol", "feetech-series"])
def test_a_backend_of_no_known_protocol_is_an_argument_error(make):
    with pytest.raises(ArgumentError) as err:
        make()
    _is_argument_error(err.value)


def test_joint_values_of_the_wrong_count_or_not_finite_are_argument_errors():
    jc = JointCalibration("XL430-W250", name="elbow")
    cal = Calibration([JointEntry("elbow", 1, "XL430-W250", jc)])
    with pytest.raises(ArgumentError, match="expected 1 joint values, got 2"):
        cal.to_ticks([0.0, 0.0])
    with pytest.raises(ArgumentError, match="not a finite number"):
        jc.to_ticks(float("nan"))


def test_a_calibration_file_that_is_wrong_stays_a_config_error(tmp_path):
    bad = tmp_path / "arm.toml"
    bad.write_text("schema_version = [\n", encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        load_calibration(bad)
    assert not isinstance(err.value, ArgumentError)
    with pytest.raises(ConfigError) as err:
        load_calibration(tmp_path / "missing.toml")
    assert not isinstance(err.value, ArgumentError)


@pytest.mark.parametrize("protocol, model, call", [
    ("dxl2", "XL430-W250", lambda bus: bus.set_operating_mode([1], 99)),
    ("dxl2", "XL430-W250",
     lambda bus: bus.write_eeprom(1, "max_position_limit", 99_999, torque_off=True)),
    ("dxl2", "XL430-W250", lambda bus: bus.change_id(1, 300)),
    ("sts", "STS3215",
     lambda bus: bus.write_eeprom(1, "max_position_limit", 99_999, torque_off=True)),
], ids=["mode-code", "eeprom-value", "id-value", "feetech-eeprom-value"])
def test_a_value_a_servo_cannot_hold_is_refused_before_torque_or_a_lock_changes(
        sim, protocol, model, call):
    """Torque off and Feetech's EEPROM lock come before an EEPROM write: a value out of the
    register's range (or a mode the model does not have) is refused before either."""
    sb, url = sim(protocol, {1: model})
    with open_bus(protocol, url, servos={1: model}) as bus:
        bus.torque([1], True)
        before = sb.exchanges
        with pytest.raises(ArmctlError):
            call(bus)
        assert sb.exchanges == before  # nothing sent: torque on, the lock (if any) closed
        assert sb.servo(1).torque
        if protocol == "sts":
            assert bus.read(1, "lock") == 1
