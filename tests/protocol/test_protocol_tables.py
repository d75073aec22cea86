"""Control tables: loading, lookups, sign encodings, agreement with the ground truth."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from armctl.errors import ArmctlError, ConfigError
from armctl.protocol import tables
from armctl.protocol.tables import (
    RegisterError,
    UnknownModelError,
    decode_value,
    encode_value,
    get_model,
    model_by_number,
)

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "protocol" / "control_tables.json"

MODELS = ["XL330-M288", "XL330-M077", "XC330-M288", "XL430-W250", "XM430-W350", "AX-12A", "MX-28",
          "STS3215", "SCS0009"]


@pytest.mark.skipif(not SHARED.exists(), reason="ground-truth ../shared/protocol not present")
def test_package_data_agrees_with_shared_ground_truth():
    shared = json.loads(SHARED.read_text("utf-8"))
    raw = tables.load_raw()
    assert {name: raw[name] for name in shared} == shared
    # models added since share a ground-truth control table instead of copying it
    for name in set(raw) - set(shared):
        assert raw[name][tables.SHARED_TABLE_KEY] in shared, name


def test_a_model_sharing_a_control_table_has_it_all_with_its_own_number():
    m077, m288 = get_model("XL330-M077"), get_model("XL330-M288")
    assert (m077.protocol, m077.model_number) == ("dxl2", 1190)
    assert model_by_number("dxl2", 1190) is m077
    assert m077.register("model_number").default == 1190
    assert m288.register("model_number").default == 1200  # the shared table is untouched
    same = {n: r for n, r in m077.registers.items() if n != "model_number"}
    assert same == {n: r for n, r in m288.registers.items() if n != "model_number"}
    assert (m077.resolution, m077.baud_rates, m077.eeprom_end) == \
        (m288.resolution, m288.baud_rates, m288.eeprom_end)
    assert "77.5:1" in m077.notes[0]


def test_drive_mode_bits_come_from_the_tables():
    for name in ("XL330-M288", "XL330-M077", "XL430-W250", "XM430-W350"):
        t = get_model(name)
        assert (t.drive_mode_mask("reverse"), t.drive_mode_mask("profile")) == (0x01, 0x04)
    for name in ("AX-12A", "MX-28", "STS3215", "SCS0009"):  # no Drive Mode register
        assert get_model(name).drive_mode_mask("reverse") == 0


def test_a_shared_control_table_must_be_a_model_with_its_own():
    raw = {"A": {"control_table_of": "B"}, "B": {"control_table_of": "C"}}
    with pytest.raises(ValueError, match="'B' is not a model with its own control table"):
        tables.resolve_entry(raw, "A")
    with pytest.raises(ValueError, match="'Z' is not"):
        tables.resolve_entry({"A": {"control_table_of": "Z"}}, "A")


@pytest.mark.parametrize("edit, words", [
    (lambda e: e["registers"]["goal_position"].update(addr="116"), "addr must be a whole number"),
    (lambda e: e.update(resolution_ticks=True), "resolution_ticks must be a whole number"),
    (lambda e: e["registers"]["goal_position"].update(range=[0, "4095"]), "range must be 2"),
    (lambda e: e.update(notes="one"), "notes must be a list of texts"),
])
def test_a_wrong_value_in_the_table_data_is_named(edit, words):
    """The bundled tables are JSON read value by value: a value of the wrong type (which
    int() or tuple() took before) is a ValueError naming its key."""
    raw = tables.load_raw()
    entry = json.loads(json.dumps(tables.resolve_entry(raw, "XL430-W250")))
    assert tables._build_model("XL430-W250", entry) == get_model("XL430-W250")
    edit(entry)
    with pytest.raises(ValueError, match=words):
        tables._build_model("XL430-W250", entry)


def test_every_model_loads_with_its_protocol_and_number():
    expected = {"XL330-M288": ("dxl2", 1200), "XL330-M077": ("dxl2", 1190),
                "XC330-M288": ("dxl2", 1240),
                "XL430-W250": ("dxl2", 1060), "XM430-W350": ("dxl2", 1020),
                "AX-12A": ("dxl1", 12), "MX-28": ("dxl1", 29),
                "STS3215": ("sts", 777), "SCS0009": ("scs", 1284)}
    assert tables.model_names() == MODELS
    for name, (proto, number) in expected.items():
        t = get_model(name)
        assert (t.protocol, t.model_number) == (proto, number)
        assert model_by_number(proto, number) is t


def test_lookup_is_case_and_punctuation_insensitive():
    assert get_model("xl430-w250").name == "XL430-W250"
    assert get_model("sts3215").name == "STS3215"
    assert get_model("ax12a").name == "AX-12A"
    assert get_model("xl330-m077").name == "XL330-M077"  # LeRobot's spelling of the model


def test_unknown_model_is_a_config_error_naming_it():
    with pytest.raises(UnknownModelError, match="XL999") as info:
        get_model("XL999")
    assert isinstance(info.value, ConfigError)
    with pytest.raises(UnknownModelError, match="1234"):
        model_by_number("dxl2", 1234)
    with pytest.raises(ConfigError, match="protocol"):
        tables.normalise_protocol("can")


def test_unknown_register_names_model_and_register():
    with pytest.raises(RegisterError, match=r"AX-12A has no register 'profile_velocity'"):
        get_model("AX-12A").register("profile_velocity")


@pytest.mark.parametrize(("name", "eeprom_end", "torque_addr"), [
    ("XL330-M288", 64, 64), ("XM430-W350", 64, 64), ("AX-12A", 24, 24), ("MX-28", 24, 24),
    ("STS3215", 40, 40), ("SCS0009", 40, 40)])
def test_eeprom_ends_where_torque_enable_begins(name, eeprom_end, torque_addr):
    t = get_model(name)
    assert t.eeprom_end == eeprom_end
    assert t.register("torque_enable").addr == torque_addr
    assert not t.register("torque_enable").eeprom
    assert t.register("id").eeprom and t.register("baud_rate").eeprom
    assert not t.register("goal_position").eeprom


def test_key_addresses_match_the_reference_table():
    # a few rows of the README's key-register table, per family
    assert get_model("XL430-W250").register("goal_position").addr == 116
    assert get_model("XL430-W250").register("present_position").size == 4
    assert get_model("AX-12A").register("present_position").addr == 36
    assert get_model("STS3215").register("lock").addr == 55
    assert get_model("SCS0009").register("lock").addr == 48
    assert get_model("STS3215").register("homing_offset").signed == ("sm", 11)
    assert get_model("XM430-W350").register("present_velocity").signed == "twos"
    assert get_model("STS3215").byte_order == "little"
    assert get_model("SCS0009").byte_order == "big"


def test_resolution_and_angle_per_tick():
    assert get_model("XL330-M288").radians_per_tick == pytest.approx(2 * math.pi / 4096)
    assert get_model("XL330-M288").centre == 2048
    ax = get_model("AX-12A")
    assert ax.radians_per_tick == pytest.approx(math.radians(300) / 1024)
    assert ax.centre == 512
    assert get_model("SCS0009").span_assumed  # no angle per tick in the sources


def test_twos_complement_round_trip_and_fixture_values():
    reg = get_model("XL430-W250").register("present_velocity")
    assert decode_value(reg, 4294967271) == -25  # bulk_read fixture, ID 2
    assert encode_value(reg, -25) == 4294967271
    pos = get_model("XL430-W250").register("goal_position")
    assert encode_value(pos, -131073) == 0xFFFDFFFF  # the byte-stuffing fixture
    assert decode_value(pos, 0xFFFDFFFF) == -131073
    cur = get_model("XM430-W350").register("present_current")
    assert decode_value(cur, 0xFFFF) == -1
    with pytest.raises(RegisterError, match="goal_current"):
        encode_value(get_model("XM430-W350").register("goal_current"), 40000)


def test_sign_magnitude_round_trip_and_fixture_values():
    speed = get_model("STS3215").register("present_speed")
    assert decode_value(speed, 0x8064) == -100  # read_present_speed_id1_negative fixture
    assert encode_value(speed, -100) == 0x8064
    assert encode_value(speed, 100) == 100
    offset = get_model("STS3215").register("homing_offset")
    assert encode_value(offset, -5) == (1 << 11) | 5
    assert decode_value(offset, (1 << 11) | 5) == -5
    load = get_model("STS3215").register("present_load")
    assert decode_value(load, (1 << 10) | 300) == -300
    with pytest.raises(RegisterError, match="sign bit 11"):
        encode_value(offset, 3000)


def test_unsigned_values_must_fit():
    reg = get_model("AX-12A").register("goal_position")
    assert encode_value(reg, 1023) == 1023
    with pytest.raises(RegisterError):
        encode_value(reg, -1)
    with pytest.raises(RegisterError):
        encode_value(reg, 70000)


def test_baud_codes():
    x = get_model("XL430-W250")
    assert x.baudrate(3) == 1_000_000 and x.baud_code(57600) == 1
    assert x.baudrate(7) == 4_500_000
    assert get_model("XL330-M288").baudrate(7) is None
    ax = get_model("AX-12A")
    assert ax.baudrate(1) == 1_000_000 and ax.baudrate(3) == 500_000
    assert get_model("MX-28").baudrate(252) == 3_000_000
    sts = get_model("STS3215")
    assert sts.baudrate(0) == 1_000_000 and sts.baudrate(7) == 38400
    with pytest.raises(RegisterError, match="12345"):
        sts.baud_code(12345)


def test_errors_are_armctl_errors():
    assert issubclass(RegisterError, ArmctlError)
    assert issubclass(UnknownModelError, ArmctlError)


def test_register_at_and_covering():
    t = get_model("XL430-W250")
    assert t.at(132).name == "present_position"
    assert t.covering(134).name == "present_position"
    assert t.at(133) is None
    assert t.memory_size >= 147


FIXTURE_MODELS = {"dynamixel2.json": "XM430-W350", "dynamixel1.json": "MX-28",
                  "feetech_sts.json": "STS3215", "feetech_scs.json": "SCS0009"}


@pytest.mark.parametrize(("fname", "model"), sorted(FIXTURE_MODELS.items()))
def test_every_fixture_address_is_a_register_of_the_model(fname, model):
    fixtures = Path(__file__).resolve().parents[1] / "fixtures" / "protocol"
    table = get_model(model)
    cases = json.loads((fixtures / fname).read_text("utf-8"))["cases"]
    seen = 0
    for case in cases:
        exp = case.get("expect", {})
        addrs = [exp["address"]] if "address" in exp else []
        addrs += [r["address"] for r in exp.get("requests", [])]
        for addr in addrs:
            assert table.at(addr) is not None, (case["name"], addr)
            seen += 1
    assert seen >= 5
