"""Drive Mode's reverse bit (Dynamixel X, bit 0), driven through the official dynamixel_sdk.

A servo in reverse mode counts and turns the other way round: a goal of N ticks ends at the
mirrored horn angle and Present Position reads N back. Drive Mode is EEPROM: a write with
torque on is refused with an access error and changes nothing.
"""

from __future__ import annotations

import dynamixel_sdk as dxl
import pytest

from armctl.protocol.tables import get_model
from armctl.sim import SimBus, sdk_port_handler

T = get_model("XL330-M288")
DRIVE, MODE, OFFSET = (T.register(n).addr for n in ("drive_mode", "operating_mode",
                                                     "homing_offset"))
TORQUE, GOAL = T.register("torque_enable").addr, T.register("goal_position").addr
PRESENT, VELOCITY = T.register("present_position").addr, T.register("present_velocity").addr
ACCESS_ERROR = 7  # Protocol 2.0 status error number


def _signed(value: int) -> int:
    return value - (1 << 32) if value & (1 << 31) else value


@pytest.fixture
def link(sim_url):
    """``(bus, port, packet handler)``: two XL330-M288 horns at 1000 ticks, id 1 and 2."""
    bus = SimBus("dxl2")
    for sid in (1, 2):
        bus.add_servo(sid, "XL330-M288", position=1000)
    port = sdk_port_handler(dxl, sim_url(bus))
    yield bus, port, dxl.PacketHandler(2.0)
    port.closePort()


def _present(port, ph, sid: int) -> int:
    value, comm, err = ph.read4ByteTxRx(port, sid, PRESENT)
    assert (comm, err) == (dxl.COMM_SUCCESS, 0)
    return _signed(value)


def _move(bus, port, ph, sid: int, goal: int) -> None:
    assert ph.write1ByteTxRx(port, sid, TORQUE, 1) == (dxl.COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, sid, GOAL, goal) == (dxl.COMM_SUCCESS, 0)
    bus.step(3.0)


def test_setting_the_bit_recounts_the_horn_where_it_is(link):
    bus, port, ph = link
    assert ph.write1ByteTxRx(port, 1, DRIVE, 1) == (dxl.COMM_SUCCESS, 0)
    assert bus.servo(1).horn_position == 1000  # nothing moved
    assert _present(port, ph, 1) == 4096 - 1000  # counted the other way round, one turn
    assert ph.write1ByteTxRx(port, 1, DRIVE, 0) == (dxl.COMM_SUCCESS, 0)
    assert _present(port, ph, 1) == 1000


def test_a_goal_ends_at_the_mirrored_angle_and_reads_back(link):
    bus, port, ph = link
    assert ph.write1ByteTxRx(port, 2, DRIVE, 1) == (dxl.COMM_SUCCESS, 0)
    for sid in (1, 2):
        _move(bus, port, ph, sid, 1500)
        assert _present(port, ph, sid) == 1500
    assert bus.servo(1).horn_position == 1500
    assert bus.servo(2).horn_position == 4096 - 1500  # the mirror image of servo 1
    # on the way up the count rises, as in normal mode: the horn itself turns CW
    for sid in (1, 2):
        assert ph.write4ByteTxRx(port, sid, GOAL, 2500) == (dxl.COMM_SUCCESS, 0)
    bus.step(0.05)  # under way (1000 ticks take ~0.2 s at 103 rev/min)
    horn = [bus.servo(sid).horn_position for sid in (1, 2)]
    assert _signed(ph.read4ByteTxRx(port, 2, VELOCITY)[0]) > 0
    assert horn[0] > 1500 and horn[1] < 4096 - 1500
    bus.step(3.0)
    assert [_present(port, ph, sid) for sid in (1, 2)] == [2500, 2500]
    assert bus.servo(2).horn_position == 4096 - 2500


def test_the_bit_only_changes_with_torque_off(link):
    bus, port, ph = link
    _move(bus, port, ph, 1, 1200)
    assert ph.write1ByteTxRx(port, 1, DRIVE, 1) == (dxl.COMM_SUCCESS, ACCESS_ERROR)
    assert ph.read1ByteTxRx(port, 1, DRIVE) == (0, dxl.COMM_SUCCESS, 0)
    _move(bus, port, ph, 1, 1300)  # still counts the normal way
    assert (_present(port, ph, 1), bus.servo(1).horn_position) == (1300, 1300)
    assert ph.write1ByteTxRx(port, 1, TORQUE, 0) == (dxl.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, DRIVE, 1) == (dxl.COMM_SUCCESS, 0)
    assert _present(port, ph, 1) == 4096 - 1300
    _move(bus, port, ph, 1, 1300)
    assert (_present(port, ph, 1), bus.servo(1).horn_position) == (1300, 4096 - 1300)


def test_the_homing_offset_keeps_its_sign_in_reverse_mode(link):
    bus, port, ph = link
    assert ph.write1ByteTxRx(port, 1, DRIVE, 1) == (dxl.COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 1, OFFSET, 100) == (dxl.COMM_SUCCESS, 0)
    # Present Position = actual position (reversed) + Homing Offset
    assert _present(port, ph, 1) == 4096 - 1000 + 100
    assert bus.servo(1).horn_position == 1000
    _move(bus, port, ph, 1, 2000)
    assert bus.servo(1).horn_position == -(2000 - 100) % 4096


def test_in_extended_position_mode_the_count_goes_negative(link):
    bus, port, ph = link
    assert ph.write1ByteTxRx(port, 1, MODE, 4) == (dxl.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, DRIVE, 1) == (dxl.COMM_SUCCESS, 0)
    assert _present(port, ph, 1) == -1000  # a multi-turn count, not folded into one turn
    _move(bus, port, ph, 1, -2024)
    assert _present(port, ph, 1) == -2024
    assert bus.servo(1).horn_position == 2024


def test_models_without_the_bit_ignore_it():
    bus = SimBus("dxl2")
    s = bus.add_servo(1, "XL430-W250", position=1000)
    s.set("drive_mode", 4)  # time-based profile only
    assert (s.reversed, s.horn_position) == (False, 1000)
    ax = SimBus("dxl1").add_servo(1, "AX-12A", position=300)
    assert (ax.reversed, ax.horn_position) == (False, 300)  # AX has no Drive Mode


def test_position_mode_counts_within_one_turn_from_torque_on(link):
    bus, port, ph = link
    assert ph.write1ByteTxRx(port, 1, MODE, 4) == (dxl.COMM_SUCCESS, 0)
    _move(bus, port, ph, 1, 5000)  # extended position: past one turn
    assert ph.write1ByteTxRx(port, 1, TORQUE, 0) == (dxl.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, MODE, 3) == (dxl.COMM_SUCCESS, 0)
    assert _present(port, ph, 1) == 5000 - 4096  # reset into one turn
    # torque off, the count runs on while a hand turns it; torque on folds it again,
    # the homing offset added on top
    assert ph.write4ByteTxRx(port, 1, OFFSET, 50) == (dxl.COMM_SUCCESS, 0)
    bus.servo(1).move_by_hand(4096 + 200 + 50)
    assert _present(port, ph, 1) == 4346
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (dxl.COMM_SUCCESS, 0)
    assert _present(port, ph, 1) == 200 + 50
    assert bus.servo(1).horn_position == 200
