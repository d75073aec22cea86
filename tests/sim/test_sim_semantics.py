"""Register semantics of the virtual servos, through the wire (no SDK)."""

from __future__ import annotations

import pytest
from sim_packets import read1, read2, status_v1, status_v2, u16, v1, v2, write1, write2

from armctl.sim import SimBus, wire


def _dxl2(model: str = "XL430-W250", ids=(1,)) -> SimBus:
    bus = SimBus("dxl2")
    for i in ids:
        bus.add_servo(i, model)
    return bus


def test_absent_id_and_corrupt_packets_get_silence():
    bus = _dxl2()
    assert bus.transact(read2(7, 132, 4)) is None
    good = bytearray(read2(1, 132, 4))
    good[-1] ^= 0x01  # bad CRC
    assert bus.transact(bytes(good)) is None
    assert bus.transact(read2(1, 132, 4)) is not None  # the receiver resynchronised


def test_packet_split_over_writes_is_reassembled():
    bus = _dxl2()
    pkt = read2(1, 132, 4)
    assert bus.transact(pkt[:5]) is None
    assert status_v2(bus.transact(pkt[5:]))[0] == 1


def test_eeprom_write_refused_while_torque_on_then_accepted():
    bus = _dxl2()
    bus.transact(write2(1, 64, b"\x01"))
    _sid, err, _ = status_v2(bus.transact(write2(1, 11, b"\x04")))  # operating mode
    assert err == 7  # access error
    assert bus.servo(1).get("operating_mode") == 3
    bus.transact(write2(1, 64, b"\x00"))
    assert status_v2(bus.transact(write2(1, 11, b"\x04")))[1] == 0
    assert bus.servo(1).get("operating_mode") == 4


def test_read_only_partial_and_out_of_range_writes():
    bus = _dxl2()
    assert status_v2(bus.transact(write2(1, 132, u16(5) * 2)))[1] == 7  # read-only
    assert status_v2(bus.transact(write2(1, 116, b"\x00\x04")))[1] == 5  # half a register
    assert status_v2(bus.transact(write2(1, 112, (40000).to_bytes(4, "little"))))[1] == 6
    assert bus.servo(1).get("profile_velocity") == 0


def test_id_change_takes_effect_after_its_status():
    bus = _dxl2()
    sid, err, _ = status_v2(bus.transact(write2(1, 7, b"\x05")))
    assert (sid, err) == (1, 0)  # the answer still comes from the old ID
    assert bus.transact(read2(1, 132, 4)) is None
    assert status_v2(bus.transact(read2(5, 132, 4)))[0] == 5
    bus.servo(5).reboot()
    assert bus.servos.keys() == {5}  # ID is EEPROM: survives a reboot


def test_baud_change_takes_effect_after_its_status():
    bus = _dxl2()
    assert status_v2(bus.transact(write2(1, 8, b"\x01")))[1] == 0  # code 1 = 57600
    assert bus.transact(read2(1, 132, 4)) is None  # still talking at 1 Mbps: silence
    assert bus.transact(read2(1, 132, 4), baudrate=57600) is not None


def test_protocol1_baud_tolerance_and_wrong_baud():
    bus = SimBus("dxl1")
    bus.add_servo(1, "MX-28", baudrate=1_000_000)
    bus.servo(1).set("baud_rate", 34)  # 2 Mbps / 35 = 57142 bps, 0.8 % from 57600
    assert bus.transact(read1(1, 36, 2), baudrate=57600) is not None
    assert bus.transact(read1(1, 36, 2), baudrate=115200) is None


def test_status_return_level():
    bus = _dxl2()
    assert bus.transact(write2(1, 68, b"\x01")) is None  # level 1: reads only
    assert bus.transact(write2(1, 65, b"\x01")) is None
    assert bus.servo(1).get("led") == 1  # executed all the same
    assert bus.transact(read2(1, 65, 1)) is not None
    bus.transact(write2(1, 68, b"\x00"))
    assert bus.transact(read2(1, 65, 1)) is None
    assert bus.transact(v2(1, wire.PING)) is not None  # PING is always answered


def test_broadcast_write_executes_silently_and_broadcast_ping_answers_in_id_order():
    bus = _dxl2(ids=(3, 1, 2))
    assert bus.transact(write2(0xFE, 65, b"\x01")) is None
    assert all(s.get("led") == 1 for s in bus.all_servos())
    reply = bus.transact(v2(0xFE, wire.PING))
    assert [p.id for p in wire.PacketReader(2).feed(reply)] == [1, 2, 3]


def test_reg_write_then_action():
    bus = _dxl2(ids=(1, 2))
    bus.transact(write2(0xFE, 64, b"\x01"))
    for i in (1, 2):
        assert bus.transact(v2(i, wire.REG_WRITE, u16(116) + (1000 + i).to_bytes(4, "little")))
    assert bus.servo(1).get("goal_position") == 2048
    assert bus.servo(1).get("registered_instruction") == 1
    assert bus.transact(v2(0xFE, wire.ACTION)) is None
    assert [bus.servo(i).get("goal_position") for i in (1, 2)] == [1001, 1002]
    # ACTION with nothing registered: instruction error
    assert status_v2(bus.transact(v2(1, wire.ACTION)))[1] == 2


def test_reboot_clears_ram_and_keeps_eeprom():
    bus = _dxl2()
    s = bus.servo(1)
    bus.transact(write2(1, 9, b"\x00"))  # return delay (EEPROM)
    bus.transact(write2(1, 64, b"\x01"))
    s.faults.hardware_error("overload")
    assert s.get("torque_enable") == 0 and s.get("hardware_error_status") == 0x20
    assert status_v2(bus.transact(v2(1, wire.REBOOT))) == (1, 0x80, b"")
    assert s.get("hardware_error_status") == 0 and s.get("return_delay_time") == 0
    assert status_v2(bus.transact(read2(1, 70, 1)))[1] == 0  # alert gone


def test_factory_reset_options():
    bus = _dxl2()
    s = bus.servo(1)
    bus.transact(write2(1, 7, b"\x09"))  # id 9
    bus.transact(write2(9, 9, b"\x00"))
    assert status_v2(bus.transact(v2(9, wire.FACTORY_RESET, b"\x02")))[0] == 9
    assert s.id == 9 and s.get("return_delay_time") == 250 and s.get("baud_rate") == 3
    bus.transact(v2(9, wire.FACTORY_RESET, b"\xff"))
    assert s.id == 1 and s.get("baud_rate") == 1  # everything back: ID 1 at 57600
    assert bus.transact(read2(1, 132, 4)) is None
    assert bus.transact(read2(1, 132, 4), baudrate=57600) is not None


def test_broadcast_factory_reset_all_is_ignored():
    bus = _dxl2()
    bus.transact(write2(1, 7, b"\x04"))
    assert bus.transact(v2(0xFE, wire.FACTORY_RESET, b"\xff")) is None
    assert bus.servo(4).id == 4


def test_clear_multi_turn_only_when_stopped():
    bus = _dxl2()
    s = bus.servo(1)
    s.set("operating_mode", 4)
    s.move_by_hand(4096 * 3 + 100)
    assert status_v2(bus.transact(v2(1, wire.CLEAR, bytes.fromhex("01 44 58 4C 22"))))[1] == 0
    assert s.get("present_position") == 100
    s.set("torque_enable", 1)
    s.set("goal_position", 3000)
    bus.step(0.05)
    assert status_v2(bus.transact(v2(1, wire.CLEAR, bytes.fromhex("01 44 58 4C 22"))))[1] == 1


def test_secondary_id_executes_without_answering():
    bus = _dxl2(ids=(1, 2))
    bus.servo(2).set("secondary_id", 1)
    assert status_v2(bus.transact(write2(1, 65, b"\x01")))[0] == 1  # one answer only
    assert bus.servo(2).get("led") == 1


def test_duplicate_ids_collide_on_the_line():
    bus = _dxl2(ids=(1, 1))
    bus.all_servos()[1].move_by_hand(100)
    reply = bus.transact(read2(1, 132, 4))
    assert reply is not None and not wire.PacketReader(2).feed(reply)  # garbled


def test_sync_read_skips_absent_ids_and_keeps_order():
    bus = _dxl2(ids=(1, 3))
    reply = bus.transact(v2(0xFE, wire.SYNC_READ, u16(132) + u16(4) + bytes((3, 2, 1))))
    assert [p.id for p in wire.PacketReader(2).feed(reply)] == [3, 1]


def test_bulk_write_and_fast_bulk_read():
    bus = _dxl2(ids=(1, 2))
    params = bytes((1,)) + u16(65) + u16(1) + b"\x01" + bytes((2,)) + u16(31) + u16(1) + b"\x41"
    assert bus.transact(v2(0xFE, wire.BULK_WRITE, params)) is None
    assert bus.servo(1).get("led") == 1 and bus.servo(2).get("temperature_limit") == 0x41
    reply = bus.transact(v2(0xFE, wire.FAST_BULK_READ,
                            bytes((1,)) + u16(65) + u16(1) + bytes((2,)) + u16(31) + u16(1)))
    sid, _err, data = status_v2(reply)
    assert sid == 0xFE and data == bytes((1, 1)) + data[2:4] + bytes((0, 2, 0x41))


def test_unknown_instruction_is_an_instruction_error_on_dynamixel():
    bus = _dxl2()
    assert status_v2(bus.transact(v2(1, 0x42)))[1] == 2
    p1 = SimBus("dxl1")
    p1.add_servo(1, "AX-12A")
    assert status_v1(p1.transact(v1(1, 0x42)))[1] == 0x40
    sts = SimBus("sts")
    sts.add_servo(1, "STS3215")
    assert sts.transact(v1(1, 0x42)) is None


def test_protocol1_range_error_and_lock():
    bus = SimBus("dxl1")
    bus.add_servo(1, "AX-12A")
    assert status_v1(bus.transact(read1(1, 60, 4)))[1:] == (0x08, b"")  # past the table
    assert status_v1(bus.transact(write1(1, 47, b"\x01")))[1] == 0  # lock EEPROM
    assert status_v1(bus.transact(write1(1, 3, b"\x07")))[1] == 0x08
    assert bus.servo(1).id == 1
    bus.servo(1).power_cycle()
    assert status_v1(bus.transact(write1(1, 3, b"\x07")))[1] == 0
    assert bus.servo(7).id == 7


@pytest.mark.parametrize(("protocol", "model", "lock"), [("sts", "STS3215", 55),
                                                         ("scs", "SCS0009", 48)])
def test_feetech_lock_register_decides_persistence(protocol, model, lock):
    bus = SimBus(protocol)
    s = bus.add_servo(1, model)
    assert s.get("lock") == 1  # power-on: locked
    bus.transact(write1(1, 5, b"\x04"))  # ID 4: takes effect now...
    assert s.id == 4
    s.power_cycle()
    assert s.id == 1  # ...but was not persisted
    bus.transact(write1(1, lock, b"\x00"))
    bus.transact(write1(1, 5, b"\x04"))
    bus.transact(write1(4, lock, b"\x01"))
    s.power_cycle()
    assert s.id == 4


def test_feetech_goal_beyond_limits_is_clamped_by_the_motion():
    bus = SimBus("sts")
    s = bus.add_servo(1, "STS3215")
    bus.transact(write1(1, 11, u16(3000)))  # max position limit
    bus.transact(write1(1, 40, b"\x01"))
    assert status_v1(bus.transact(write1(1, 42, u16(4000))))[1] == 0
    bus.step(3.0)
    assert s.get("present_position") == 3000


def test_feetech_status_return_level_zero_answers_only_reads_and_ping():
    bus = SimBus("sts")
    bus.add_servo(1, "STS3215")
    assert bus.transact(write1(1, 8, b"\x00")) is None
    assert bus.transact(read1(1, 56, 2)) is not None
    assert bus.transact(v1(1, wire.PING)) is not None
    assert bus.transact(write1(1, 41, b"\x05")) is None


def test_scs_words_are_big_endian_in_memory():
    bus = SimBus("scs")
    s = bus.add_servo(1, "SCS0009", position=0x0123)
    _sid, _err, data = status_v1(bus.transact(read1(1, 56, 2)))
    assert data == b"\x01\x23"
    assert s.get("model_number") == 1284


def test_group_instructions_a_family_does_not_have_are_ignored():
    p1 = SimBus("dxl1")
    p1.add_servo(1, "MX-28")
    assert p1.transact(v1(0xFE, wire.SYNC_READ, bytes((36, 2, 1)))) is None  # no 1.0 sync read
    sts = SimBus("sts")
    sts.add_servo(1, "STS3215")
    bulk = bytes((1,)) + u16(56) + u16(2)
    assert sts.transact(v1(0xFE, wire.BULK_READ, bytes((0, 2, 1, 56)))) is None
    assert sts.transact(v1(0xFE, wire.BULK_WRITE, bulk + b"\x00\x00")) is None
    assert status_v1(sts.transact(v1(0xFE, wire.SYNC_READ, bytes((56, 2, 1)))))[0] == 1


def test_backdoor_reads_are_safe_while_a_loop_exchanges():
    import threading

    bus = _dxl2(ids=(1, 2))
    bus.transact(write2(0xFE, 64, b"\x01"))
    errors: list[BaseException] = []
    stop = threading.Event()

    def watch():
        try:
            while not stop.is_set():
                assert 0 <= bus.servo(1).get("present_position") < 4096
        except BaseException as exc:  # surfaced below
            errors.append(exc)

    t = threading.Thread(target=watch)
    t.start()
    for k in range(300):
        bus.transact(write2(1, 116, (1000 + k).to_bytes(4, "little")))
        bus.step(0.001)
    stop.set()
    t.join()
    assert errors == []


def test_feetech_ignores_impossible_id_and_baud_values():
    bus = SimBus("sts")
    s = bus.add_servo(1, "STS3215")
    assert status_v1(bus.transact(write1(1, 5, b"\xfe")))[1] == 0  # ID 254 = broadcast
    assert s.id == 1
    bus.transact(write1(1, 6, b"\x09"))  # no baud code 9
    assert s.get("baud_rate") == 0


def test_corrupt_packets_can_be_answered_with_a_checksum_error_when_asked():
    bus = SimBus("dxl2", answer_corrupt=True)
    bus.add_servo(1, "XL430-W250")
    bad = bytearray(write2(1, 65, b"\x01"))
    bad[-2] ^= 0x10
    assert status_v2(bus.transact(bytes(bad))) == (1, 3, b"")  # error 3: CRC error
    assert bus.servo(1).get("led") == 0  # not executed
    p1 = SimBus("dxl1", answer_corrupt=True)
    p1.add_servo(1, "AX-12A")
    bad = bytearray(write1(1, 25, b"\x01"))
    bad[-1] ^= 0x01
    assert status_v1(p1.transact(bytes(bad)))[1] == 0x10  # checksum error bit
    assert p1.transact(read1(1, 36, 2)) is not None


def test_building_a_bus_wrongly_is_a_config_error():
    from armctl.errors import ArgumentError, ConfigError
    from armctl.protocol.tables import RegisterError

    bus = SimBus("dxl2")
    # a bad argument of add_servo (an ArgumentError is a ConfigError and a ValueError)
    with pytest.raises(ArgumentError, match="STS3215 speaks sts"):
        bus.add_servo(1, "STS3215")
    with pytest.raises(ArgumentError, match=r"outside 0\.\.252"):
        bus.add_servo(253, "XL430-W250")
    with pytest.raises(ConfigError, match="unknown servo model"):
        bus.add_servo(1, "XL999")
    with pytest.raises(RegisterError, match="no baud code for 12345"):
        bus.add_servo(1, "XL430-W250", baudrate=12345)
    with pytest.raises(ConfigError, match="protocol"):
        SimBus("canbus")


def test_a_protocol1_read_too_long_for_one_status_packet():
    """LEN is one byte on Protocol 1.0 / Feetech: at most 253 data bytes fit a status."""
    sts = SimBus("sts")
    sts.add_servo(1, "STS3215")
    assert sts.transact(read1(1, 0, 254)) is None  # Feetech: silence
    assert len(status_v1(sts.transact(read1(1, 0, 200)))[2]) == 200
    mx = SimBus("dxl1")
    mx.add_servo(1, "MX-28")
    _sid, error, data = status_v1(mx.transact(read1(1, 0, 254)))
    assert error & 0x08 and data == b""  # range error, no data
