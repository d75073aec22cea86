"""Fault knobs, seen through the official SDKs: what a host meets on a bad bus."""

from __future__ import annotations

import dynamixel_sdk as dxl
import pytest
import scservo_sdk as scs

from armctl.errors import ArgumentError
from armctl.sim import SimBus, sdk_port_handler


@pytest.fixture
def x_bus(sim_url):
    bus = SimBus("dxl2")
    for i in (1, 2):
        bus.add_servo(i, "XL430-W250")
    port = sdk_port_handler(dxl, sim_url(bus))
    yield bus, port, dxl.PacketHandler(2.0)
    port.closePort()


def test_drop_executes_but_never_answers(x_bus):
    bus, port, ph = x_bus
    bus.servo(1).faults.drop("write", count=1)
    assert ph.write1ByteTxRx(port, 1, 65, 1)[0] == dxl.COMM_RX_TIMEOUT
    assert bus.servo(1).get("led") == 1  # the write happened; only the status was lost
    assert ph.write1ByteTxRx(port, 1, 65, 0) == (dxl.COMM_SUCCESS, 0)  # count used up


def test_drop_is_per_instruction(x_bus):
    bus, port, ph = x_bus
    bus.servo(1).faults.drop("read")
    assert ph.write1ByteTxRx(port, 1, 65, 1) == (dxl.COMM_SUCCESS, 0)
    assert ph.read1ByteTxRx(port, 1, 65)[1] == dxl.COMM_RX_TIMEOUT
    assert ph.read1ByteTxRx(port, 2, 65) == (0, dxl.COMM_SUCCESS, 0)  # per servo too


def test_corrupt_and_truncate_are_rx_corrupt(x_bus):
    bus, port, ph = x_bus
    bus.servo(1).faults.corrupt("read", count=1)
    assert ph.read4ByteTxRx(port, 1, 132)[1] == dxl.COMM_RX_CORRUPT
    bus.servo(1).faults.truncate(3, "read", count=1)
    assert ph.read4ByteTxRx(port, 1, 132)[1] == dxl.COMM_RX_CORRUPT
    assert ph.read4ByteTxRx(port, 1, 132) == (2048, dxl.COMM_SUCCESS, 0)


def test_wrong_id_reply_is_ignored_by_the_sdk(x_bus):
    bus, port, ph = x_bus
    bus.servo(1).faults.wrong_id(7, "read", count=1)
    assert ph.read4ByteTxRx(port, 1, 132)[1] == dxl.COMM_RX_TIMEOUT


def test_delay_past_the_timeout_leaves_a_stale_reply(x_bus):
    bus, port, ph = x_bus
    bus.servo(1).faults.delay(0.5, "read", count=1)
    assert ph.read4ByteTxRx(port, 1, 132)[1] == dxl.COMM_RX_TIMEOUT
    bus.step(1.0)  # the late reply lands in the input buffer now
    assert port.getBytesAvailable() == 15
    # dynamixel_sdk 4.x clears the input before transmitting, so the next read is right
    assert ph.read1ByteTxRx(port, 1, 65) == (0, dxl.COMM_SUCCESS, 0)


def test_scservo_flush_keeps_the_stale_reply(sim_url):
    """SDK quirk 9 reproduced: clearPort() only flushes output, stale input is parsed."""
    bus = SimBus("sts")
    s = bus.add_servo(1, "STS3215", position=1000)
    port = sdk_port_handler(scs, sim_url(bus))
    ph = scs.PacketHandler(0)
    s.faults.delay(0.5, "read", count=1)
    assert ph.read2ByteTxRx(port, 1, 56)[1] == scs.COMM_RX_TIMEOUT
    bus.step(1.0)
    s.move_by_hand(3000)
    value, result, _err = ph.read2ByteTxRx(port, 1, 56)
    assert (value, result) == (1000, scs.COMM_SUCCESS)  # the old reply, not 3000
    port.closePort()


def test_hardware_error_sets_alert_and_drops_torque(x_bus):
    bus, port, ph = x_bus
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (dxl.COMM_SUCCESS, 0)
    bus.servo(1).faults.hardware_error("overload")
    value, result, error = ph.read1ByteTxRx(port, 1, 70)
    assert (value, result, error) == (0x20, dxl.COMM_SUCCESS, 0x80)
    assert ph.read1ByteTxRx(port, 1, 64)[0] == 0  # torque dropped, as the real servo does
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (dxl.COMM_SUCCESS, 0x81)  # result fail
    assert ph.reboot(port, 1) == (dxl.COMM_SUCCESS, 0x80)
    assert ph.read1ByteTxRx(port, 1, 70) == (0, dxl.COMM_SUCCESS, 0)


def test_input_voltage_error_keeps_torque_by_default_shutdown_mask(x_bus):
    bus, port, ph = x_bus
    ph.write1ByteTxRx(port, 2, 64, 1)
    bus.servo(2).set_supply_voltage(16.0)  # above the 14.0 V limit
    assert ph.read1ByteTxRx(port, 2, 70) == (0x01, dxl.COMM_SUCCESS, 0x80)
    assert ph.read1ByteTxRx(port, 2, 64)[0] == 1  # shutdown (63) default has no voltage bit


def test_hardware_error_armed_for_an_instruction(x_bus):
    bus, port, ph = x_bus
    bus.servo(1).faults.hardware_error("overheating", "write")
    assert ph.read1ByteTxRx(port, 1, 70) == (0, dxl.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 65, 1)[1] == 0x80
    assert bus.servo(1).hardware_error == 0x04


@pytest.mark.parametrize(("protocol", "model", "bit"), [("dxl1", "AX-12A", 0x20),
                                                        ("sts", "STS3215", 0x20)])
def test_status_byte_families_report_overload_bit(protocol, model, bit, sim_url):
    bus = SimBus(protocol)
    s = bus.add_servo(1, model)
    s.set("torque_enable", 1)
    sdk = dxl if protocol == "dxl1" else scs
    port = sdk_port_handler(sdk, sim_url(bus))
    ph = dxl.PacketHandler(1.0) if protocol == "dxl1" else scs.PacketHandler(0)
    s.faults.hardware_error("overload")
    value, result, error = ph.read2ByteTxRx(port, 1, s.table.register("present_position").addr)
    assert (value, result, error) == (s.table.centre, 0, bit)
    assert s.get("torque_enable") == 0
    port.closePort()


def test_unplug_mid_run_and_plug_back(x_bus):
    bus, port, ph = x_bus
    assert ph.ping(port, 2)[1] == dxl.COMM_SUCCESS
    ph.write1ByteTxRx(port, 2, 65, 1)
    bus.servo(2).faults.unplug()
    assert ph.ping(port, 2)[1] == dxl.COMM_RX_TIMEOUT
    assert ph.ping(port, 1)[1] == dxl.COMM_SUCCESS
    bus.servo(2).faults.plug()
    bus.servo(2).power_cycle()
    assert ph.ping(port, 2)[1] == dxl.COMM_SUCCESS
    assert ph.read1ByteTxRx(port, 2, 65)[0] == 0  # RAM came back at power-on values


def test_wrong_baud_is_silent_until_the_host_matches(sim_url):
    bus = SimBus("dxl2")
    bus.add_servo(1, "XL430-W250", baudrate=57600)
    url = sim_url(bus)
    port = sdk_port_handler(dxl, url, 1_000_000)
    ph = dxl.PacketHandler(2.0)
    assert ph.ping(port, 1)[1] == dxl.COMM_RX_TIMEOUT
    assert port.setBaudRate(57600)
    assert ph.ping(port, 1) == (1060, dxl.COMM_SUCCESS, 0)
    port.closePort()


def test_fault_knob_validation():
    bus = SimBus("dxl2")
    faults = bus.add_servo(1, "XL430-W250").faults
    # bad arguments of a knob: ArgumentError (a ValueError)
    with pytest.raises(ArgumentError, match="unknown instruction"):
        faults.drop("jump")
    with pytest.raises(ArgumentError, match="unknown hardware error"):
        faults.hardware_error("gremlins")
    with pytest.raises(ArgumentError, match="angle_sensor"):
        faults.hardware_error("angle_sensor")  # an X-series servo has no such bit
    with pytest.raises(ArgumentError, match="count must be >= 1"):
        faults.drop(count=0)
    with pytest.raises(ValueError, match=r"xor must be 1\.\.255"):
        faults.corrupt(xor=0)
    faults.drop()
    faults.clear()
    assert faults.active == []
