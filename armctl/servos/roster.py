"""The servos a bus knows, and how their register values become bytes (no I/O here).

A :class:`Roster` holds what the host was told or has commanded: id -> model table, joint
names (for messages), shadow servos, the torque state as last commanded. It resolves a
register *name* to its address and encoding (with the family's sign fixes), packs and
unpacks values in the model's byte order, mirrors a value for a mirrored shadow, and puts
a status packet's error byte into words. Every other part of a bus asks it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace
from typing import Protocol

from armctl.errors import ArgumentError
from armctl.protocol import tables
from armctl.protocol.families import ProtocolFamily
from armctl.protocol.tables import Register, RegisterError

# Registers that follow the joint's direction (mirrored for a "mirrored" shadow servo).
DIRECTIONAL = frozenset({"goal_position"})
SIGNED_DIRECTIONAL = frozenset({"goal_velocity", "goal_speed", "goal_current", "goal_pwm"})

# Registers whose direction bit the family may name (ProtocolFamily.speed_load_sign_bit).
_SPEED_LOAD = frozenset({"present_speed", "present_load"})


class ShadowSpec(Protocol):
    """A second servo on one joint (``armctl.config_types.ShadowConfig`` is one): its
    ``id``, ``model``, ``direction`` (+1 or -1 against the primary) and ``mode``
    ("mirrored": the host writes both; "secondary-id": the servo follows the primary)."""

    @property
    def id(self) -> int: ...
    @property
    def model(self) -> str: ...
    @property
    def direction(self) -> int: ...
    @property
    def mode(self) -> str: ...


class Roster:
    """Declared servos, their names and shadows, and their registers' encodings."""

    def __init__(self, protocol: str, fam: ProtocolFamily,
                 joints: Mapping[int, str] | None = None) -> None:
        self.protocol = protocol
        self.family = fam
        self.models: dict[int, tables.ModelTable] = {}
        self.names: dict[int, str] = dict(joints or {})
        self.shadows: dict[int, ShadowSpec] = {}
        self.torque: dict[int, bool] = {}  # as last commanded through the bus

    # -- who is on the bus -------------------------------------------------------------
    def add_servo(self, servo_id: int, model: str | tables.ModelTable) -> None:
        """Declare servo ``servo_id`` as ``model`` (a name as in the control tables)."""
        table = model if isinstance(model, tables.ModelTable) else tables.get_model(str(model))
        if table.protocol != self.protocol:
            raise ArgumentError(f"servo {servo_id}: model {table.name} speaks {table.protocol}, "
                                f"this bus is {self.protocol}")
        if int(servo_id) not in self.family.ids:
            raise ArgumentError(f"servo id {servo_id} out of range for {self.protocol}")
        self.models[int(servo_id)] = table

    def add_shadow(self, primary: int, shadow: ShadowSpec) -> None:
        """Make ``shadow`` (``.id``, ``.model``, ``.direction``, ``.mode``) follow ``primary``."""
        mode = getattr(shadow, "mode", "mirrored")
        if mode not in ("mirrored", "secondary-id"):
            raise ArgumentError(f"shadow of servo {primary}: mode {mode!r} is not "
                                "'mirrored' or 'secondary-id'")
        if mode == "secondary-id" and not self.family.secondary_id:
            raise ArgumentError(f"shadow of servo {primary}: the secondary-id mechanism exists "
                                "only on Dynamixel Protocol 2.0; use mode = 'mirrored'")
        self.add_servo(int(shadow.id), shadow.model)
        self.shadows[int(primary)] = shadow
        self.names.setdefault(int(shadow.id), f"{self.names.get(int(primary), primary)} (shadow)")

    def primary_ids(self) -> list[int]:
        """The declared ids that are not a shadow of another."""
        shadow_ids = {int(s.id) for s in self.shadows.values()}
        return [i for i in self.models if i not in shadow_ids]

    def shadow_of(self, servo_id: int) -> int | None:
        """The primary id ``servo_id`` is a shadow of, None for a primary."""
        return next((p for p, s in self.shadows.items() if int(s.id) == servo_id), None)

    def mirrored_shadow(self, primary: int) -> ShadowSpec | None:
        """The shadow the host writes along with ``primary`` (mode "mirrored"), if any."""
        shadow = self.shadows.get(int(primary))
        return shadow if shadow is not None and shadow.mode == "mirrored" else None

    def who(self, servo_id: int | None) -> str:
        """``servo 3 (elbow)`` for messages; ``bus`` for no servo in particular."""
        if servo_id is None:
            return "bus"
        name = self.names.get(servo_id)
        return f"servo {servo_id}" + (f" ({name})" if name else "")

    # -- registers ---------------------------------------------------------------------
    def model(self, servo_id: int) -> tables.ModelTable:
        """The control table of a declared servo (ArgumentError for an undeclared id)."""
        try:
            return self.models[int(servo_id)]
        except KeyError:
            raise ArgumentError(f"servo id {servo_id} is not declared on this bus (declared: "
                                f"{sorted(self.models)}); pass it in servos={{id: model}}"
                                ) from None

    def register(self, servo_id: int, name: str) -> Register:
        """The named register of ``servo_id``'s model (with Protocol 1.0 sign fixes)."""
        model = self.model(servo_id)
        try:
            reg = model.register(name)
        except RegisterError as exc:
            raise RegisterError(f"servo {servo_id} ({model.name}): {exc}") from None
        bit = self.family.speed_load_sign_bit
        if bit is not None and reg.name in _SPEED_LOAD and reg.signed is None:
            reg = replace(reg, signed=("sm", bit))
        return reg

    def common_register(self, name: str, ids: Iterable[int]) -> Register:
        """The register ``name`` shared by all ``ids``; RegisterError if addresses differ."""
        ids = list(ids)
        regs = {i: self.register(i, name) for i in ids}
        places = {(r.addr, r.size) for r in regs.values()}
        if len(places) > 1:
            detail = ", ".join(f"id {i} ({self.models[i].name}) at {r.addr}/{r.size} B"
                               for i, r in regs.items())
            raise RegisterError(f"one sync operation cannot span register {name!r} at different "
                                f"addresses or sizes: {detail}; split it by model")
        return regs[ids[0]]

    def encode(self, servo_id: int, name: str, value: int) -> bytes:
        """Bytes of ``value`` for register ``name`` of ``servo_id`` (checked to fit)."""
        reg = self.register(servo_id, name)
        if not reg.writable:
            raise RegisterError(f"{self.who(servo_id)}: register {name} is read-only")
        try:
            raw = tables.encode_value(reg, int(value))
        except RegisterError as exc:
            raise RegisterError(f"{self.who(servo_id)}: {exc}") from None
        if reg.range is not None and not tables.check_range(reg, int(value)):
            raise RegisterError(f"{self.who(servo_id)}: {name} = {value} is outside the "
                                f"documented range {reg.range[0]}..{reg.range[1]}")
        return tables.pack(raw, reg.size, self.model(servo_id).byte_order)

    def decode(self, servo_id: int, reg: Register, data: bytes) -> int:
        """Register bytes of ``servo_id`` -> its value (sign-decoded, raw units)."""
        return tables.decode_value(reg, tables.unpack(data, self.model(servo_id).byte_order))

    def mirror(self, primary: int, name: str, value: int) -> int:
        """The value a mirrored shadow of ``primary`` gets for a write of ``value``."""
        shadow = self.shadows[int(primary)]
        if int(shadow.direction) == 1:
            return int(value)
        if name in DIRECTIONAL:
            return 2 * self.model(int(shadow.id)).centre - int(value)
        if name in SIGNED_DIRECTIONAL:
            return -int(value)
        return int(value)

    # -- what a status says ------------------------------------------------------------
    def error_flags(self, servo_id: int, error: int) -> list[str]:
        """Names of what a status packet's error byte says: one flag per bit, or (2.0) the
        Alert flag ("hardware_alert") and the error number's name."""
        alert = self.family.alert_bit
        if alert is None:
            names = self.model(servo_id).error_bits
            return [names.get(b, f"bit{b}") for b in range(8) if error & (1 << b)]
        flags = ["hardware_alert"] if error & alert else []
        number = error & ~alert & 0xFF
        if number:
            flags.append(self.family.error_numbers.get(number, f"error_number_{number}"))
        return flags

    def hardware_error_flags(self, servo_id: int, value: int) -> list[str]:
        """Names of the bits set in a hardware error status (Dynamixel 70, Feetech 65)."""
        model = self.model(servo_id)
        bits = model.hardware_error_bits or model.error_bits
        return [bits.get(b, f"bit{b}") for b in range(8) if int(value) & (1 << b)]
