"""Protocol families as data: one record per protocol, agreeing with the control tables,
and no code outside the protocol package branching on a protocol's name."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from armctl.errors import ConfigError
from armctl.protocol import tables
from armctl.protocol.families import FAMILIES, PROTOCOLS, SCAN_ORDER, family
from armctl.protocol.tables import RegisterError, baud_code, get_model

ROOT = Path(__file__).resolve().parents[2]


def test_every_model_belongs_to_a_family_that_agrees_with_its_table():
    for model in tables.iter_models():
        fam = model.family
        assert fam.name in PROTOCOLS
        assert model.byte_order == fam.byte_order, model.name
        assert model.eeprom_end == fam.eeprom_end
        assert model.register("torque_enable").addr == fam.eeprom_end  # RAM starts there
        assert model.register("model_number").addr == fam.model_number_addr
    assert sorted(SCAN_ORDER) == sorted(PROTOCOLS)


@pytest.mark.parametrize("spelling,name", [("dxl2", "dxl2"), ("Dynamixel2", "dxl2"),
                                           ("protocol1", "dxl1"), ("feetech_scs", "scs"),
                                           (" sts ", "sts")])
def test_aliases_resolve_in_the_record(spelling, name):
    assert family(spelling).name == name
    assert tables.normalise_protocol(spelling) == name


def test_unknown_protocol_names_the_known_ones():
    with pytest.raises(ConfigError, match="dxl1, dxl2, sts, scs"):
        family("can")


@pytest.mark.parametrize("role,model,register", [
    ("profile_speed", "XL430-W250", "profile_velocity"),
    ("profile_speed", "AX-12A", "moving_speed"),
    ("profile_speed", "STS3215", "goal_speed"),
    ("profile_accel", "MX-28", "goal_acceleration"),
    ("profile_accel", "STS3215", "acceleration"),
    ("supply_voltage", "XM430-W350", "present_input_voltage"),
    ("supply_voltage", "SCS0009", "present_voltage"),
    ("error_status", "XL330-M288", "hardware_error_status"),
    ("error_status", "STS3215", "status"),
    ("firmware", "SCS0009", "firmware_major_version"),
    ("firmware", "MX-28", "firmware_version"),
])
def test_register_roles_resolve_in_the_table(role, model, register):
    table = get_model(model)
    assert table.has(role) and table.register(role).name == register


def test_a_role_a_model_lacks_is_a_register_error():
    ax = get_model("AX-12A")
    assert not ax.has("error_status") and not ax.has("profile_accel")
    with pytest.raises(RegisterError, match="AX-12A has no register 'error_status'"):
        ax.register("error_status")


def test_baud_codes_per_family():
    assert baud_code(get_model("XL430-W250"), 57_600) == 1
    assert baud_code(get_model("STS3215"), 115_200) == 4
    ax = get_model("AX-12A")
    assert baud_code(ax, 57_600) == 34  # 57142 bit/s, within 3 %
    assert baud_code(ax, 3_000_000) == 252
    with pytest.raises(ConfigError, match="cannot run at 5000000"):
        baud_code(ax, 5_000_000)
    with pytest.raises(RegisterError):
        baud_code(get_model("STS3215"), 12_345)


def test_capabilities_by_family():
    assert FAMILIES["dxl1"].can_bulk_read(["MX-28", "MX-64"])
    assert not FAMILIES["dxl1"].can_bulk_read(["MX-28", "AX-12A"])
    assert FAMILIES["dxl2"].can_bulk_read(["XL430-W250"])
    assert not FAMILIES["sts"].can_bulk_read(["STS3215"])
    assert [f.name for f in FAMILIES.values() if f.sync_read] == ["dxl2", "sts"]
    assert {f.name: f.latch_clears_by for f in FAMILIES.values()} == {
        "dxl1": "power cycle", "dxl2": "reboot", "sts": "power cycle", "scs": "power cycle"}
    assert family("dxl2").ids == range(0, 253) and family("scs").ids == range(0, 254)


# Protocol names compared or listed in code: `protocol == "dxl2"`, `in ("sts", "scs")`...
_BRANCH = re.compile(r"""(==|!=|\bin)\s*[\(\[{]?\s*["'](dxl1|dxl2|sts|scs)["']""")
_LISTED = re.compile(r"""["'](dxl1|dxl2|sts|scs)["']\s*,\s*["'](dxl1|dxl2|sts|scs)["']""")


def test_no_code_branches_on_a_protocol_name():
    # The simulator (armctl/sim) is the device side and keeps its own per-family model.
    offenders = []
    for path in sorted((ROOT / "armctl").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel.startswith(("armctl/protocol/", "armctl/sim/")):
            continue
        for n, line in enumerate(path.read_text("utf-8").splitlines(), start=1):
            code = line.split("#", 1)[0]
            if '"""' in code or "``" in code:
                continue  # docstrings name the protocols for people
            if _BRANCH.search(code) or _LISTED.search(code):
                offenders.append(f"{rel}:{n}: {line.strip()}")
    assert not offenders, "ask armctl.protocol.families instead:\n" + "\n".join(offenders)
