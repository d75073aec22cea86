"""Servo control tables as data: models, registers, sign encodings.

Loaded once from the package data file ``armctl/data/control_tables.json`` (the
project's ground-truth ``control_tables.json``, plus models added since; a test holds the
common part equal). A model that shares another's control table (XL330-M077 has the
XL330-M288's) names it with ``"control_table_of"`` instead of a copy. Pure facts, no I/O
beyond reading that file, no policy: both wire sides (host ``armctl.servos`` and
device ``armctl.sim``) use these tables.

Protocol names are the short ones used across armctl: ``"dxl1"`` (Dynamixel Protocol
1.0), ``"dxl2"`` (Dynamixel Protocol 2.0), ``"sts"`` (Feetech STS/SMS, little-endian
words) and ``"scs"`` (Feetech SCS, big-endian words); the facts of each protocol family
are in :mod:`armctl.protocol.families` (``ModelTable.family``).

Register *roles* name what a register is for where models call it differently, e.g.
``"profile_speed"`` is ``profile_velocity`` on the X series, ``moving_speed`` on
Protocol 1.0 and ``goal_speed`` on Feetech. ``ModelTable.register``/``has`` resolve them
(:data:`ROLES`), so no call site lists the spellings.

Raw register values are always unsigned integers as stored in the servo; ``decode_value``
turns them into signed numbers (two's complement for Dynamixel ``int16``/``int32``
registers, sign-magnitude with a named sign bit for Feetech STS), ``encode_value`` does
the reverse and checks the value fits.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from types import MappingProxyType
from typing import Literal, TypeVar

from armctl.errors import ArgumentError, RegisterError, UnknownModelError
from armctl.protocol.families import ProtocolFamily, family

# Register roles -> the register names that fill them, in the order tried (see above).
ROLES: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "profile_speed": ("profile_velocity", "goal_speed", "moving_speed"),
    "profile_accel": ("profile_acceleration", "acceleration", "goal_acceleration"),
    "supply_voltage": ("present_input_voltage", "present_voltage"),
    "error_status": ("hardware_error_status", "status"),
    "firmware": ("firmware_version", "firmware_major_version"),
    "load": ("present_load", "present_current"),  # what says how hard the servo works
})

# Protocol 2.0 status ERR field (kept under these names; the family record holds them)
DXL2_ALERT_BIT = family("dxl2").alert_bit
DXL2_ERROR_NAMES = family("dxl2").error_numbers

# Span assumed for a potentiometer model whose table gives no angle per tick (SCS0009):
# the usual 300 degrees of 10-bit potentiometer servos. Flagged by ModelTable.span_assumed.
_ASSUMED_POT_SPAN_DEG = 300.0

Signed = Literal["twos"] | tuple[Literal["sm"], int] | None  # ("sm", bit): sign bit


@dataclass(frozen=True)
class Register:
    """One control-table entry.

    ``addr`` byte address, ``size`` in bytes (1, 2 or 4), ``access`` "R" or "RW",
    ``signed`` None (unsigned), "twos" (two's complement) or ("sm", bit) (sign-magnitude,
    the sign in bit ``bit``), ``range`` (min, max) in decoded units or None, ``default``
    raw/decoded default or None, ``eeprom`` True when the address lies below the model's
    first RAM address.
    """

    name: str
    addr: int
    size: int
    access: str
    signed: Signed = None
    range: tuple[int, int] | None = None
    default: int | None = None
    eeprom: bool = False
    unit: str | None = None
    note: str | None = None

    @property
    def writable(self) -> bool:
        return "W" in self.access

    @property
    def end(self) -> int:
        """One past the last byte address of the register."""
        return self.addr + self.size


@dataclass(frozen=True)
class ModelTable:
    """Everything armctl knows about one servo model."""

    name: str
    model_number: int
    protocol: str
    resolution: int
    radians_per_tick: float
    centre: int
    byte_order: str
    registers: Mapping[str, Register]
    baud_rates: Mapping[int, int]
    error_bits: Mapping[int, str]
    eeprom_end: int
    hardware_error_bits: Mapping[int, str] = field(default_factory=dict)
    operating_modes: Mapping[int, str] = field(default_factory=dict)
    drive_mode_bits: Mapping[int, str] = field(default_factory=dict)  # bit -> description
    span_assumed: bool = False
    notes: tuple[str, ...] = ()

    def drive_mode_mask(self, meaning: str) -> int:
        """Mask of the Drive Mode bit whose description starts with ``meaning`` (``"reverse"``:
        bit 0 on the X series, ``"profile"``: bit 2); 0 when the model has no such bit."""
        return sum(1 << bit for bit, text in self.drive_mode_bits.items()
                   if text.lower().startswith(meaning.lower()))

    def register(self, name: str) -> Register:
        """The register called ``name`` (or filling the role ``name``, see :data:`ROLES`);
        RegisterError naming the model if unknown."""
        real = self.resolve(name)
        if real is None:
            raise RegisterError(
                f"{self.name} has no register {name!r} (known: {', '.join(sorted(self.registers))})"
            )
        return self.registers[real]

    def has(self, name: str) -> bool:
        """Whether the model has register (or role) ``name``."""
        return self.resolve(name) is not None

    def resolve(self, name: str) -> str | None:
        """The register name serving ``name``: itself, the model's register for a role,
        or None."""
        if name in self.registers:
            return name
        return next((n for n in ROLES.get(name, ()) if n in self.registers), None)

    @property
    def family(self) -> ProtocolFamily:
        """The facts of the model's protocol family."""
        return family(self.protocol)

    def at(self, addr: int) -> Register | None:
        """The register starting exactly at byte address ``addr`` (or None)."""
        return self._by_addr().get(addr)

    def covering(self, addr: int) -> Register | None:
        """The register whose bytes include ``addr`` (or None for an unmapped byte)."""
        for reg in self.registers.values():
            if reg.addr <= addr < reg.end:
                return reg
        return None

    @property
    def memory_size(self) -> int:
        """Bytes of register memory needed to hold every listed register."""
        return max(reg.end for reg in self.registers.values())

    def baud_code(self, baudrate: int) -> int:
        """Register code for ``baudrate`` bit/s (exact match); RegisterError otherwise."""
        for code, bps in self.baud_rates.items():
            if bps == baudrate:
                return code
        raise RegisterError(
            f"{self.name} has no baud code for {baudrate} bit/s "
            f"(supported: {sorted(set(self.baud_rates.values()))})"
        )

    def baudrate(self, code: int) -> int | None:
        """Bit/s for a baud register code, or None when the code is not valid."""
        return self.baud_rates.get(code)

    def _by_addr(self) -> dict[int, Register]:
        cache = self.__dict__.get("_addr_cache")
        if cache is None:
            cache = {reg.addr: reg for reg in self.registers.values()}
            object.__setattr__(self, "_addr_cache", cache)
        return cache


# ---------------------------------------------------------------------------------------
# sign encodings


def _parse_signed(spec: object) -> Signed:
    if spec is None:
        return None
    text = str(spec).strip().lower()
    if text in ("int8", "int16", "int32", "twos", "twos-complement"):
        return "twos"
    match = re.match(r"sign-magnitude,?\s*bit\s*(\d+)", text)
    if match:
        return ("sm", int(match.group(1)))
    raise ValueError(f"unknown sign encoding {spec!r}")


def decode_value(reg: Register, raw: int) -> int:
    """Raw unsigned register contents -> signed number per the register's encoding."""
    raw = int(raw)
    if reg.signed is None:
        return raw
    if reg.signed == "twos":
        bits = 8 * reg.size
        return raw - (1 << bits) if raw & (1 << (bits - 1)) else raw
    bit = reg.signed[1]
    magnitude = raw & ((1 << bit) - 1)
    return -magnitude if raw & (1 << bit) else magnitude


def encode_value(reg: Register, value: int) -> int:
    """Signed (or unsigned) number -> raw unsigned contents; RegisterError if it cannot fit."""
    value = int(value)
    bits = 8 * reg.size
    if reg.signed is None:
        if not 0 <= value < (1 << bits):
            raise RegisterError(
                f"register {reg.name}: {value} does not fit {reg.size} unsigned byte(s)"
            )
        return value
    if reg.signed == "twos":
        lo, hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
        if not lo <= value <= hi:
            raise RegisterError(f"register {reg.name}: {value} outside [{lo}, {hi}]")
        return value & ((1 << bits) - 1)
    bit = reg.signed[1]
    limit = (1 << bit) - 1
    if abs(value) > limit:
        raise RegisterError(
            f"register {reg.name}: |{value}| exceeds {limit} (sign-magnitude, sign bit {bit})"
        )
    return (abs(value) | (1 << bit)) if value < 0 else value


def pack(raw: int, size: int, byte_order: str) -> bytes:
    """Raw unsigned value -> ``size`` bytes in the model's byte order ("little"/"big")."""
    return int(raw).to_bytes(size, "big" if byte_order == "big" else "little")


def unpack(data: bytes, byte_order: str) -> int:
    """Bytes of one register -> raw unsigned value."""
    return int.from_bytes(bytes(data), "big" if byte_order == "big" else "little")


def check_range(reg: Register, value: int) -> bool:
    """True when the decoded ``value`` lies inside the register's documented range."""
    if reg.range is None:
        return True
    lo, hi = reg.range
    return lo <= value <= hi


# ---------------------------------------------------------------------------------------
# loading


def normalise_protocol(protocol: str) -> str:
    """Accept "dxl1"/"dxl2"/"sts"/"scs" (and the data file's long spellings)."""
    return family(protocol).name


def baud_code(model: ModelTable, baudrate: int) -> int:
    """Baud register code of ``baudrate`` bit/s for ``model``: a code of its table, or on a
    family with a baud formula (Protocol 1.0) the nearest code within its tolerance."""
    fam = model.family
    base = fam.baud_formula_base
    if base is None:
        return model.baud_code(baudrate)
    if baudrate in fam.special_baud_codes:
        return fam.special_baud_codes[baudrate]
    code = round(base / baudrate) - 1
    if not 0 <= code <= 249 or abs(base / (code + 1) - baudrate) / baudrate > fam.baud_tolerance:
        raise ArgumentError(f"{fam.title} servos cannot run at {baudrate} bit/s")
    return code


def _snake(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.strip().lower()).strip("_")


# The data file is package data, read as JSON objects: each value is checked to the type its
# field needs where it is read (a wrong one is a ValueError naming it: a bug in the file).
_T = TypeVar("_T")


def _table(value: object, what: str) -> Mapping[str, object]:
    """``value`` as a JSON object (``what``: whose, for the error)."""
    if not isinstance(value, dict):
        raise ValueError(f"control table data: {what} must be an object, got {value!r}")
    return value


def _get(spec: Mapping[str, object], key: str, kind: type[_T]) -> _T:
    """``spec[key]``, of type ``kind``."""
    value = spec[key]
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        words = {int: "whole number", str: "text", list: "list"}.get(kind, kind.__name__)
        raise ValueError(f"control table data: {key} must be a {words}, got {value!r}")
    return value


def _opt(spec: Mapping[str, object], key: str, kind: type[_T]) -> _T | None:
    """``spec[key]`` of type ``kind``, None when absent or null."""
    return None if spec.get(key) is None else _get(spec, key, kind)


def _number(spec: Mapping[str, object], key: str) -> float:
    value = spec[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"control table data: {key} must be a number, got {value!r}")
    return float(value)


def _texts(spec: Mapping[str, object]) -> dict[str, str]:
    """A JSON object of strings (key -> text)."""
    return {key: _get(spec, key, str) for key in spec}


def _notes(value: object) -> tuple[str, ...]:
    """A model's notes: a list of strings (a tuple once resolved)."""
    if not isinstance(value, (list, tuple)) or not all(isinstance(n, str) for n in value):
        raise ValueError(f"control table data: notes must be a list of texts, got {value!r}")
    return tuple(value)


def _bits(spec: Mapping[str, object] | None) -> dict[int, str]:
    out: dict[int, str] = {}
    for key, name in _texts(spec or {}).items():
        match = re.fullmatch(r"bit(\d+)", key)
        if match:
            out[int(match.group(1))] = _snake(name)
    return out


def _baud_rates(spec: Mapping[str, object], fam: ProtocolFamily) -> dict[int, int]:
    rates = {int(k): _get(spec, k, int) for k in spec if k.isdigit()}
    if fam.baud_formula_base is not None and "formula" in spec:
        # Protocol 1.0 baud register: bps = 2,000,000 / (value + 1) for every code 1..249
        # (the table lists the common ones; MX adds 250..252 as special high rates).
        for code in range(1, 250):
            rates.setdefault(code, round(fam.baud_formula_base / (code + 1)))
    return rates


def _sub_table(raw: Mapping[str, object], key: str) -> Mapping[str, object] | None:
    value = raw.get(key)
    return None if not value else _table(value, key)


def _register(name: str, r: Mapping[str, object], eeprom_end: int) -> Register:
    rng = _opt(r, "range", list)
    if rng and (len(rng) != 2 or not all(isinstance(v, int) for v in rng)):
        raise ValueError(f"control table data: register {name}'s range must be 2 whole "
                         f"numbers, got {rng!r}")
    addr = _get(r, "addr", int)
    return Register(
        name=name,
        addr=addr,
        size=_get(r, "size", int),
        access=_get(r, "access", str),
        signed=_parse_signed(r.get("signed")),
        range=(int(rng[0]), int(rng[1])) if rng else None,
        default=_opt(r, "default", int),
        eeprom=addr < eeprom_end,
        unit=_opt(r, "unit", str),
        note=_opt(r, "note", str),
    )


def _build_model(name: str, raw: Mapping[str, object]) -> ModelTable:
    fam = family(_get(raw, "protocol", str))
    protocol = fam.name
    eeprom_end = fam.eeprom_end
    registers = {reg_name: _register(reg_name, _table(r, f"{name}'s {reg_name}"), eeprom_end)
                 for reg_name, r in _table(raw["registers"], f"{name}'s registers").items()}
    resolution = _get(raw, "resolution_ticks", int)
    span_assumed = False
    if raw.get("span_degrees"):
        rad_per_tick = math.radians(_number(raw, "span_degrees")) / resolution
    elif raw.get("degrees_per_tick") and resolution >= 4096:
        # magnetic encoders: a full turn over the resolution (0.088 deg is 360/4096 rounded)
        rad_per_tick = 2 * math.pi / resolution
    elif raw.get("degrees_per_tick"):
        rad_per_tick = math.radians(_number(raw, "degrees_per_tick"))
    else:
        rad_per_tick = math.radians(_ASSUMED_POT_SPAN_DEG) / resolution
        span_assumed = True
    error_bits = _bits(_sub_table(raw, "error_bits") or _sub_table(raw, "status_error_bits")
                       or _sub_table(raw, "hardware_error_bits"))
    modes = _texts(_sub_table(raw, "operating_modes") or {})
    drive = _texts(_sub_table(raw, "drive_mode_bits") or {})
    return ModelTable(
        name=name,
        model_number=_get(raw, "model_number", int),
        protocol=protocol,
        resolution=resolution,
        radians_per_tick=rad_per_tick,
        centre=resolution // 2,
        byte_order=_opt(raw, "byte_order", str) or "little",
        registers=MappingProxyType(registers),
        baud_rates=MappingProxyType(_baud_rates(_sub_table(raw, "baud_rates") or {}, fam)),
        error_bits=MappingProxyType(error_bits),
        eeprom_end=eeprom_end,
        hardware_error_bits=MappingProxyType(_bits(_sub_table(raw, "hardware_error_bits"))),
        operating_modes=MappingProxyType({int(k): v for k, v in modes.items()}),
        drive_mode_bits=MappingProxyType(
            {int(k[3:]): v for k, v in drive.items() if re.fullmatch(r"bit\d+", k)}
        ),
        span_assumed=span_assumed,
        notes=_notes(raw.get("notes", ())),
    )


def load_raw() -> dict[str, object]:
    """The package data file, parsed (for the agreement test and tools): one JSON object,
    its values checked where a model's table is built."""
    text = resources.files("armctl").joinpath("data/control_tables.json").read_text("utf-8")
    return dict(_table(json.loads(text), "the control table file"))


# A model entry may name another model whose control table it shares ("control_table_of"):
# it then lists only what differs (model number, source, notes), so the table is written once.
SHARED_TABLE_KEY = "control_table_of"


def resolve_entry(raw: Mapping[str, object], name: str) -> dict[str, object]:
    """Model ``name``'s entry of the data file with a shared control table filled in: the
    named model's entry, overlaid by this one's keys; the Model Number register's default
    is this model's number."""
    spec = dict(_table(raw[name], name))
    base_name = spec.pop(SHARED_TABLE_KEY, None)
    if base_name is None:
        return spec
    base = raw.get(base_name) if isinstance(base_name, str) else None
    if not isinstance(base, dict) or SHARED_TABLE_KEY in base:
        raise ValueError(f"control table of {name}: {base_name!r} is not a model with its "
                         f"own control table")
    merged: dict[str, object] = {**base, "notes": (), **spec}
    registers = dict(_table(merged["registers"], f"{name}'s registers"))
    if "model_number" in registers:
        registers["model_number"] = {**_table(registers["model_number"], "model_number"),
                                     "default": _get(merged, "model_number", int)}
    merged["registers"] = registers
    return merged


@lru_cache(maxsize=1)
def _models() -> dict[str, ModelTable]:
    raw = load_raw()
    return {name: _build_model(name, resolve_entry(raw, name)) for name in raw
            if not name.startswith("_")}


def model_names() -> list[str]:
    """Canonical model names, in the data file's order."""
    return list(_models())


def iter_models() -> Iterator[ModelTable]:
    return iter(_models().values())


def get_model(name: str) -> ModelTable:
    """The table of a model by canonical name (case-insensitive; "xl430w250" also works)."""
    models = _models()
    if name in models:
        return models[name]
    wanted = re.sub(r"[^a-z0-9]", "", str(name).lower())
    for canonical, table in models.items():
        if re.sub(r"[^a-z0-9]", "", canonical.lower()) == wanted:
            return table
    raise UnknownModelError(
        f"unknown servo model {name!r} (known: {', '.join(models)})"
    )


def model_by_number(protocol: str, number: int) -> ModelTable:
    """The model of ``protocol`` whose model number is ``number`` (what a ping returns)."""
    proto = normalise_protocol(protocol)
    for table in _models().values():
        if table.protocol == proto and table.model_number == int(number):
            return table
    raise UnknownModelError(f"no {proto} servo model with model number {number}")


def models_for(protocol: str) -> list[ModelTable]:
    """All models that speak ``protocol``."""
    proto = normalise_protocol(protocol)
    return [t for t in _models().values() if t.protocol == proto]
