"""ServoBus against the simulated bus (real SDKs, real bytes): every model, faults, shadows."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from armctl.errors import BusError, CommError, ConfigError, NotFoundError, ServoFaultError
from armctl.protocol.tables import RegisterError, get_model
from armctl.servos import open_bus

MODELS = ["XL330-M288", "XL330-M077", "XC330-M288", "XL430-W250", "XM430-W350", "AX-12A", "MX-28",
          "STS3215", "SCS0009"]


@pytest.mark.parametrize("model", MODELS)
def test_full_round_trip_every_model(sim, model):
    table = get_model(model)
    ids = {1: model, 2: model, 3: model}
    sb, url = sim(table.protocol, ids)
    with open_bus(table.protocol, url, 1_000_000, ids) as bus:
        assert bus.ping(2) == table.model_number
        start = bus.sync_read("present_position", ids)
        assert start == {i: table.centre for i in ids}
        bus.torque(ids, True)
        goals = {1: table.centre - 100, 2: table.centre + 50, 3: table.centre + 200}
        bus.sync_write("goal_position", goals)
        sb.step(3.0)
        assert bus.sync_read("present_position", ids) == goals
        assert bus.bulk_read({1: "present_position", 2: "torque_enable"}) == \
            {1: goals[1], 2: 1}
        bus.write(3, "goal_position", table.centre)
        sb.step(3.0)
        assert bus.read(3, "present_position") == table.centre
        health = bus.health([1])[1]
        assert health.ok and health.torque_enabled and 0 < health.temperature_c < 60
        assert health.voltage_v > 4.0


def test_signed_registers_round_trip(sim):
    sb, url = sim("dxl2", {1: "XL430-W250"})
    with open_bus("dxl2", url, servos={1: "XL430-W250"}) as bus:
        bus.write(1, "goal_velocity", -123)
        assert bus.read(1, "goal_velocity") == -123
    sb, url = sim("sts", {1: "STS3215"})
    with open_bus("sts", url, servos={1: "STS3215"}) as bus:
        bus.write(1, "goal_speed", -400)
        assert bus.read(1, "goal_speed") == -400
        assert bytes(sb.servo(1).mem[46:48]) == (0x8000 | 400).to_bytes(2, "little")


def test_koch_mixed_models_share_a_sync_read_but_not_differing_addresses(sim):
    koch = {1: "XL430-W250", 2: "XL430-W250", 3: "XL330-M288", 4: "XL330-M288"}
    _sb, url = sim("dxl2", koch)
    with open_bus("dxl2", url, servos=koch) as bus:
        assert bus.sync_read("present_position", koch) == {i: 2048 for i in koch}
        with pytest.raises(RegisterError, match=r"indirect_data_1.*224.*208"):
            bus.sync_read("indirect_data_1", koch)


@pytest.mark.parametrize("protocol,model", [("dxl2", "XL430-W250"), ("sts", "STS3215"),
                                            ("dxl1", "AX-12A")])
@pytest.mark.parametrize("fault", ["drop", "corrupt", "truncate", "noise"])
def test_one_bad_reply_is_retried(sim, protocol, model, fault):
    sb, url = sim(protocol, {1: model})
    knob = getattr(sb.servo(1).faults, fault)
    knob(instruction="read", count=1) if fault != "noise" else knob(b"\x00\xff\x13", "read", 1)
    with open_bus(protocol, url, servos={1: model}) as bus:
        assert bus.read(1, "present_position") == get_model(model).centre
        assert bus.stats.retries == (0 if fault == "noise" else 1)


def test_lasting_silence_is_a_comm_error_naming_joint_and_tries(sim):
    sb, url = sim("dxl2", {1: "XL430-W250", 2: "XL430-W250"})
    sb.servo(2).faults.drop("sync_read")
    with open_bus("dxl2", url, servos={1: "XL430-W250", 2: "XL430-W250"},
                  joints={2: "elbow"}) as bus, pytest.raises(CommError) as err:
        bus.sync_read("present_position", [1, 2])
    e = err.value
    assert (e.joint, e.servo_id, e.register, e.tries) == ("elbow", 2, "present_position", 3)
    assert "COMM_RX_TIMEOUT" in e.result and "elbow" in str(e)


def test_reply_delayed_past_the_timeout_then_retried(sim):
    sb, url = sim("sts", {1: "STS3215"})
    sb.servo(1).faults.delay(0.05, "read", count=1)
    with open_bus("sts", url, servos={1: "STS3215"}) as bus:
        assert bus.read(1, "present_position") == 2048


def test_wrong_id_is_named(sim):
    sb, url = sim("dxl2", {1: "XL430-W250"})
    sb.servo(1).faults.wrong_id(9, "read")
    with open_bus("dxl2", url, servos={1: "XL430-W250"}) as bus, \
            pytest.raises(CommError, match=r"from id\(s\) \[9\]"):
        bus.read(1, "present_position")


def test_unplugged_servo_is_not_found(sim):
    ids = {1: "STS3215", 2: "STS3215"}
    sb, url = sim("sts", ids)
    sb.servo(2).faults.unplug()
    with open_bus("sts", url, servos=ids) as bus, pytest.raises(NotFoundError) as err:
        bus.verify()
    assert err.value.missing == [2]


def test_hardware_error_health_and_recover_dxl2(sim):
    ids = {1: "XM430-W350", 2: "XM430-W350"}
    sb, url = sim("dxl2", ids)
    with open_bus("dxl2", url, servos=ids) as bus:
        bus.set_operating_mode([1], "extended_position")
        bus.torque(ids, True)
        sb.servo(1).faults.hardware_error("overload")
        with pytest.raises(ServoFaultError) as err:
            bus.sync_read("present_position", ids)
        assert err.value.servo_id == 1 and "hardware_alert" in err.value.flags
        health = bus.health()
        assert health[1].errors == ("overload",) and not health[1].ok and health[2].ok
        report = bus.recover()
        assert report == {1: "rebooted, torque restored"}
        assert bus.health()[1].ok
        assert bus.read(1, "operating_mode") == 4 and bus.read(1, "torque_enable") == 1


def test_feetech_latched_error_cannot_be_cleared_without_power(sim):
    sb, url = sim("sts", {1: "STS3215"})
    with open_bus("sts", url, servos={1: "STS3215"}) as bus:
        sb.servo(1).faults.hardware_error("overheating")
        assert bus.health()[1].errors == ("overheat",)
        with pytest.raises(ServoFaultError, match="overheat"):
            bus.recover()


def test_reboot_missing_on_feetech_is_a_clear_error(sim):
    _sb, url = sim("sts", {1: "STS3215"})
    with open_bus("sts", url, servos={1: "STS3215"}) as bus, pytest.raises(BusError,
                                                                          match="no reboot"):
        bus.reboot(1)


def test_dxl1_sync_read_falls_back_transparently(sim):
    for model in ("AX-12A", "MX-28"):
        ids = {1: model, 2: model}
        _sb, url = sim("dxl1", ids)
        with open_bus("dxl1", url, servos=ids) as bus:
            assert bus.sync_read("present_position", ids) == {1: get_model(model).centre,
                                                              2: get_model(model).centre}


def test_mirrored_shadow_gets_mirrored_writes(sim):
    ids = {2: "STS3215", 12: "STS3215"}
    sb, url = sim("sts", ids)
    shadow = SimpleNamespace(id=12, model="STS3215", direction=-1, mode="mirrored")
    with open_bus("sts", url, servos={2: "STS3215"}, shadows={2: shadow}) as bus:
        bus.torque([2], True)  # one packet, shadow included
        assert sb.servo(12).torque
        bus.sync_write("goal_position", {2: 2148})
        bus.write(2, "goal_speed", 300)
        sb.step(2.0)
        assert bus.read(2, "present_position") == 2148
        assert bus.read(12, "present_position") == 1948
        assert bus.read(12, "goal_speed") == -300
        assert set(bus.health([2])) == {2, 12}


def test_secondary_id_shadow_follows_the_primary(sim):
    ids = {2: "XM430-W350", 12: "XM430-W350"}
    sb, url = sim("dxl2", ids)
    shadow = SimpleNamespace(id=12, model="XM430-W350", direction=-1, mode="secondary-id")
    with open_bus("dxl2", url, servos={2: "XM430-W350"}, shadows={2: shadow}) as bus:
        bus.configure_shadows()
        assert bus.verify()[12].model == "XM430-W350"
        bus.torque([2], True)
        bus.sync_write("goal_position", {2: 2248})
        sb.step(2.0)
        assert bus.read(12, "present_position") == 2248  # drive mode reverse is on the servo
        assert bus.read(12, "drive_mode") & 1
        # the same count, the mirrored horn: 200 ticks CCW of centre on 2, CW on 12
        assert (sb.servo(2).horn_position, sb.servo(12).horn_position) == (2248, 1848)


def test_eeprom_write_needs_torque_off_and_uses_the_feetech_lock(sim):
    sb, url = sim("sts", {1: "STS3215"})
    with open_bus("sts", url, servos={1: "STS3215"}) as bus:
        bus.torque([1], True)
        with pytest.raises(BusError, match="torque is on"):
            bus.write_eeprom(1, "max_position_limit", 3000)
        bus.write_eeprom(1, "max_position_limit", 3000, torque_off=True)
        assert bus.read(1, "lock") == 1
    sb.servo(1).power_cycle()
    assert sb.servo(1).get("max_position_limit") == 3000  # it persisted


@pytest.mark.parametrize("protocol,model", [("dxl2", "XL330-M288"), ("sts", "STS3215")])
def test_change_id_and_baud(sim, protocol, model):
    sb, url = sim(protocol, {1: model})
    with open_bus(protocol, url, servos={1: model}) as bus:
        bus.change_id(1, 7)
        assert bus.ping(7) == get_model(model).model_number
        rate = 57_600 if protocol == "dxl2" else 115_200
        bus.change_baudrate(7, rate)
        assert bus.baudrate == rate and bus.ping(7) == get_model(model).model_number
    assert sb.servo(7).baudrate == rate
    sb.servo(7).power_cycle()  # both changes were written to EEPROM, not just to RAM
    assert (sb.servo(7).id, sb.servo(7).baudrate) == (7, rate)


def test_servos_layer_never_imports_the_simulator():
    import subprocess
    import sys

    code = (
        "import sys, armctl.servos, armctl.servos.bus, armctl.servos.dynamixel, "
        "armctl.servos.feetech, armctl.servos.scan, armctl.servos.doctor, "
        "armctl.servos.calibrate, armctl.servos.calibration, armctl.servos.ports\n"
        "assert 'armctl.sim' not in sys.modules, 'servos imported the sim'\n"
        "from armctl.servos import open_bus\n"
        "url = 'sim://by-url?protocol=dxl2&model=XL430-W250&ids=1'\n"
        "with open_bus('dxl2', url, servos={1: 'XL430-W250'}) as bus:\n"
        "    assert bus.ping(1) == 1060\n"
        "assert 'armctl.sim' in sys.modules  # reached through pyserial's URL registry\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_open_bus_sends_nothing(sim):
    sb, url = sim("dxl2", {1: "XL430-W250"})
    before = sb.exchanges
    with open_bus("dxl2", url, servos={1: "XL430-W250"}):
        pass
    assert sb.exchanges == before


def test_closed_bus_is_a_clear_error(sim):
    _sb, url = sim("dxl2", {1: "XL430-W250"})
    bus = open_bus("dxl2", url, servos={1: "XL430-W250"})
    bus.close()
    with pytest.raises(CommError, match="not open"):
        bus.read(1, "present_position")


@pytest.mark.parametrize("protocol,model,vel_reg,acc_reg", [
    ("dxl2", "XL430-W250", "profile_velocity", "profile_acceleration"),
    ("sts", "STS3215", "goal_speed", "acceleration"),
    ("dxl1", "MX-28", "moving_speed", "goal_acceleration"),
    ("dxl1", "AX-12A", "moving_speed", None),
])
def test_profile_lands_in_the_family_registers(sim, protocol, model, vel_reg, acc_reg):
    ids = {1: model, 2: model}
    _sb, url = sim(protocol, ids)
    with open_bus(protocol, url, servos=ids) as bus:
        bus.set_profile(ids, velocity=200, acceleration=20)
        assert bus.sync_read(vel_reg, ids) == {1: 200, 2: 200}
        if acc_reg:
            assert bus.read(2, acc_reg) == 20


def test_operating_mode_by_name_turns_torque_off_first(sim):
    _sb, url = sim("sts", {1: "STS3215"})
    with open_bus("sts", url, servos={1: "STS3215"}) as bus:
        bus.torque([1], True)
        bus.set_operating_mode([1], "velocity")
        assert bus.read(1, "operating_mode") == 1 and bus.read(1, "torque_enable") == 0
        with pytest.raises(ConfigError, match="no operating mode 'turbo'"):
            bus.set_operating_mode([1], "turbo")
    # Dynamixel mode names come from its control table
    _sb, url = sim("dxl2", {2: "XL430-W250"})
    with open_bus("dxl2", url, servos={2: "XL430-W250"}) as bus:
        bus.set_operating_mode([2], "extended_position")
        assert bus.read(2, "operating_mode") == 4


@pytest.mark.parametrize("protocol,model", [("dxl2", "XL430-W250"), ("sts", "STS3215")])
def test_reg_write_moves_only_at_action(sim, protocol, model):
    ids = {1: model, 2: model}
    sb, url = sim(protocol, ids)
    with open_bus(protocol, url, servos=ids) as bus:
        bus.torque(ids, True)
        bus.reg_write(1, "goal_position", 1500)
        bus.reg_write(2, "goal_position", 2500)
        sb.step(2.0)
        assert bus.sync_read("present_position", ids) == {1: 2048, 2: 2048}
        bus.action()
        sb.step(2.0)
        assert bus.sync_read("present_position", ids) == {1: 1500, 2: 2500}


def test_fast_sync_read_on_the_sim_with_a_lost_block(sim):
    ids = {1: "XL430-W250", 2: "XL430-W250", 3: "XL330-M288"}
    sb, url = sim("dxl2", ids)
    sb.servo(2).faults.drop("fast_sync_read", count=1)
    with open_bus("dxl2", url, servos=ids) as bus:
        assert bus.fast_sync_read("present_position", list(ids)) == {1: 2048, 2: 2048, 3: 2048}
        assert bus.stats.retries == 1
        sb.servo(3).faults.hardware_error("overload")
        with pytest.raises(ServoFaultError) as err:
            bus.fast_sync_read("present_position", list(ids))
        assert err.value.servo_id == 3


def test_stuffed_values_survive_every_read_path(sim):
    # -131073 is FF FF FD FF on the wire: stuffed in replies (and in writes of it)
    ids = {1: "XL430-W250", 2: "XL430-W250"}
    sb, url = sim("dxl2", ids)
    for i in ids:
        sb.move_by_hand(i, -131073)
    with open_bus("dxl2", url, servos=ids) as bus:
        want = {1: -131073, 2: -131073}
        assert bus.read(1, "present_position") == -131073
        assert bus.sync_read("present_position", ids) == want
        assert bus.fast_sync_read("present_position", list(ids)) == want
        assert bus.bulk_read({1: "present_position", 2: "present_position"}) == want
        bus.write(2, "homing_offset", -131073)  # a stuffed WRITE the sim must unstuff
        assert bus.read(2, "homing_offset") == -131073


@pytest.mark.parametrize("protocol,model", [("sts", "STS3215"), ("scs", "SCS0009"),
                                            ("dxl1", "AX-12A")])
def test_recover_without_reboot_finishes_the_torque_cycle_and_names_the_power_cycle(
        sim, protocol, model):
    # Issue 16.3: the torque-off write of a latched servo is answered with its error bits;
    # recover() used to raise there, leaving the cycle half done.
    ids = {1: model, 2: model}
    sb, url = sim(protocol, ids)
    with open_bus(protocol, url, servos=ids) as bus:
        bus.torque(ids, True)
        sb.servo(1).faults.hardware_error("overheating")
        sent = []
        original = sb.exchange
        sb.exchange = lambda data, **kw: (sent.append(bytes(data)), original(data, **kw))[1]
        with pytest.raises(ServoFaultError, match="overheat") as err:
            bus.recover()
        assert "only a power cycle clears this latch" in str(err.value)
        assert err.value.servo_id == 1
        torque = get_model(model).register("torque_enable").addr
        writes = [p[5:-1] for p in sent if p[2] == 1 and p[4] == 0x03]  # WRITE to servo 1
        assert writes[0] == bytes((torque, 0))  # torque off ...
        assert writes[-1] == bytes((torque, 1))  # ... and on again: the cycle completed
        assert bus.torque_state()[1] is True
        sb.servo(1).power_cycle()  # what the message asks for
        assert bus.health()[1].ok and bus.recover() == {}


@pytest.mark.parametrize("model", MODELS)
def test_one_health_record_and_one_conversion_for_every_model(sim, model):
    from armctl.servos import ServoHealth

    table = get_model(model)
    ids = {1: model, 2: model}
    _sb, url = sim(table.protocol, ids)
    with open_bus(table.protocol, url, servos=ids) as bus:
        bus.torque(ids, True)
        health = bus.health()
        assert all(isinstance(h, ServoHealth) and h.ok and h.problem is None
                   for h in health.values())
        # the control loop's cheap reads give what health gives, through the same formula
        for name, field in (("present_temperature", "temperature_c"),
                            ("supply_voltage", "voltage_v"), ("load", "load")):
            polled = bus.read_si(name, ids)
            assert polled == {i: getattr(health[i], field) for i in ids}
        assert health[1].load is not None and abs(health[1].load) <= 1.0
        assert (health[1].current_a is not None) == table.has("present_current")


def test_health_of_a_silent_servo_says_no_answer(sim):
    ids = {1: "XL330-M288", 2: "XL330-M288"}
    sb, url = sim("dxl2", ids)
    sb.servo(2).faults.unplug()
    with open_bus("dxl2", url, servos=ids) as bus:
        h = bus.health()[2]
        assert not h.reachable and not h.ok and "COMM_RX_TIMEOUT" in h.problem
        assert bus.read_si("present_temperature", [1]) == {1: bus.health([1])[1].temperature_c}
