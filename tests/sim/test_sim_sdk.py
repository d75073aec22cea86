"""The official SDKs, unmodified, drive the simulated bus through sim:// for every model."""

from __future__ import annotations

import dynamixel_sdk as dxl
import pytest
import scservo_sdk as scs

from armctl.protocol.tables import get_model
from armctl.sim import SimBus, sdk_port_handler

DXL2 = ["XL330-M288", "XL330-M077", "XC330-M288", "XL430-W250", "XM430-W350"]
DXL1 = ["AX-12A", "MX-28"]
FEETECH = [("STS3215", "sts", 0), ("SCS0009", "scs", 1)]
IDS = (1, 2, 3)


def _bus(protocol: str, model: str) -> SimBus:
    bus = SimBus(protocol)
    centre = get_model(model).centre
    for i in IDS:
        bus.add_servo(i, model, position=centre + 10 * i)
    return bus


@pytest.mark.parametrize("model", DXL2)
def test_dynamixel_protocol2_sdk_round_trip(model, sim_url):
    bus = _bus("dxl2", model)
    t = get_model(model)
    port = sdk_port_handler(dxl, sim_url(bus))
    ph = dxl.PacketHandler(2.0)
    assert ph.ping(port, 1) == (t.model_number, dxl.COMM_SUCCESS, 0)
    assert ph.ping(port, 9)[1] == dxl.COMM_RX_TIMEOUT  # nobody there: silence
    pos = t.register("present_position").addr
    assert ph.read4ByteTxRx(port, 2, pos) == (t.centre + 20, dxl.COMM_SUCCESS, 0)
    torque, goal = t.register("torque_enable").addr, t.register("goal_position").addr
    assert ph.write1ByteTxRx(port, 1, torque, 1) == (dxl.COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 1, goal, 1000) == (dxl.COMM_SUCCESS, 0)
    assert bus.servo(1).get("goal_position") == 1000

    sw = dxl.GroupSyncWrite(port, ph, goal, 4)
    for i in IDS:
        assert sw.addParam(i, list((1500 + i).to_bytes(4, "little")))
    assert sw.txPacket() == dxl.COMM_SUCCESS
    assert [bus.servo(i).get("goal_position") for i in IDS] == [1501, 1502, 1503]

    # REG WRITE + ACTION (broadcast): nothing moves until the action arrives
    for i in IDS:
        assert ph.regWriteTxRx(port, i, goal, 4, list((1600 + i).to_bytes(4, "little")))[0] == 0
    assert [bus.servo(i).get("goal_position") for i in IDS] == [1501, 1502, 1503]
    assert ph.action(port, dxl.BROADCAST_ID) == dxl.COMM_SUCCESS
    assert [bus.servo(i).get("goal_position") for i in IDS] == [1601, 1602, 1603]
    sw.changeParam(1, list((1501).to_bytes(4, "little")))
    sw.txPacket()

    bus.servo(2).set("torque_enable", 1)
    bus.servo(2).set("goal_position", 3000)
    bus.step(5.0)  # long enough for any profile to finish
    sr = dxl.GroupSyncRead(port, ph, pos, 4)
    for i in IDS:
        sr.addParam(i)
    assert sr.txRxPacket() == dxl.COMM_SUCCESS
    got = {i: sr.getData(i, pos, 4) for i in IDS}
    assert got == {1: 1501, 2: 3000, 3: t.centre + 30}  # 3 had torque off: it stayed

    assert sr.fastSyncRead() == dxl.COMM_SUCCESS  # FAST SYNC READ (0x8A), one combined reply
    assert {i: sr.getData(i, pos, 4) for i in IDS} == got

    br = dxl.GroupBulkRead(port, ph)
    temp = t.register("present_temperature").addr
    assert br.addParam(1, pos, 4) and br.addParam(3, temp, 1)
    assert br.txRxPacket() == dxl.COMM_SUCCESS
    assert br.getData(1, pos, 4) == 1501
    assert 20 <= br.getData(3, temp, 1) <= 40
    assert br.fastBulkRead() == dxl.COMM_SUCCESS
    assert br.getData(1, pos, 4) == 1501
    port.closePort()


@pytest.mark.parametrize("model", DXL1)
def test_dynamixel_protocol1_sdk_round_trip(model, sim_url):
    bus = _bus("dxl1", model)
    t = get_model(model)
    port = sdk_port_handler(dxl, sim_url(bus))
    ph = dxl.PacketHandler(1.0)
    assert ph.ping(port, 3) == (t.model_number, dxl.COMM_SUCCESS, 0)
    pos = t.register("present_position").addr
    assert ph.read2ByteTxRx(port, 1, pos) == (t.centre + 10, dxl.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, t.register("torque_enable").addr, 1) == (0, 0)
    goal = t.register("goal_position").addr
    sw = dxl.GroupSyncWrite(port, ph, goal, 2)
    for i in IDS:
        sw.addParam(i, list((300 + i).to_bytes(2, "little")))
    assert sw.txPacket() == dxl.COMM_SUCCESS
    assert [bus.servo(i).get("goal_position") for i in IDS] == [301, 302, 303]
    bus.step(5.0)
    assert ph.read2ByteTxRx(port, 1, pos) == (301, dxl.COMM_SUCCESS, 0)
    # out of the CW/CCW angle limits: angle limit error bit, goal unchanged
    ph.write2ByteTxRx(port, 1, t.register("ccw_angle_limit").addr, 400)
    assert ph.write2ByteTxRx(port, 1, goal, 500) == (dxl.COMM_SUCCESS, 0x02)
    assert bus.servo(1).get("goal_position") == 301
    port.closePort()


@pytest.mark.parametrize(("model", "protocol", "end"), FEETECH)
def test_feetech_sdk_round_trip(model, protocol, end, sim_url):
    bus = _bus(protocol, model)
    t = get_model(model)
    port = sdk_port_handler(scs, sim_url(bus))
    ph = scs.PacketHandler(end)  # sets scservo's module-global byte order (quirk 8)
    assert ph.ping(port, 2) == (t.model_number, scs.COMM_SUCCESS, 0)
    pos, goal = t.register("present_position").addr, t.register("goal_position").addr
    assert ph.read2ByteTxRx(port, 3, pos) == (t.centre + 30, scs.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, t.register("torque_enable").addr, 1) == (0, 0)
    sw = scs.GroupSyncWrite(port, ph, goal, 2)
    for i in IDS:
        v = 400 + i
        sw.addParam(i, [scs.SCS_LOBYTE(v), scs.SCS_HIBYTE(v)])
    assert sw.txPacket() == scs.COMM_SUCCESS
    assert [bus.servo(i).get("goal_position") for i in IDS] == [401, 402, 403]
    bus.step(5.0)
    assert ph.read2ByteTxRx(port, 1, pos) == (401, scs.COMM_SUCCESS, 0)
    sr = scs.GroupSyncRead(port, ph, pos, 2)
    for i in IDS:
        sr.addParam(i)
    if protocol == "sts":
        assert sr.txRxPacket() == scs.COMM_SUCCESS
        assert [sr.getData(i, pos, 2) for i in IDS] == [401, t.centre + 20, t.centre + 30]
    else:  # SCS: no SYNC READ (treated as unsupported), the SDK times out
        assert sr.txRxPacket() == scs.COMM_RX_TIMEOUT
    port.closePort()
