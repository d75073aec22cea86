"""ServoBus: one interface to a chain of serial bus servos, over the vendor SDKs.

Registers are addressed by *name* (the snake_case names of the control tables); values are
raw register units, sign-decoded where the register is signed. SI units live one layer up
(:mod:`armctl.servos.calibration`).

Policy owned by the bus, not by call sites:

* retries: reads and idempotent writes are retried (``RetryPolicy``, default 2 retries);
  an id or baud change, a reboot and anything else with a side effect is tried once;
* every transmit starts from an input buffer emptied of stale bytes;
* every failure is a :class:`~armctl.errors.BusError` subclass naming joint, servo id,
  register, the SDK result in words and the number of tries;
* every status packet's error byte is checked, in sync and bulk reads too.

:class:`ServoBus` is a facade over parts with one job each, which it builds and wires:

* :mod:`.roster` -- the declared servos, names, shadows, register encodings (no I/O);
* :mod:`.link` -- the port, the retry loop, the SDK calls, failures in words;
* :mod:`.packets` -- the instruction packets of the protocol, as its SDK sends them;
* :mod:`.servo_io` -- reads and writes of one servo (REG WRITE, ACTION, REBOOT too);
* :mod:`.group` -- sync write, sync read and bulk read of many servos;
* :mod:`.presence` -- pings, scans, the broadcast pings, the model check;
* :mod:`.settings` -- EEPROM settings, id and baud changes, modes, profiles;
* :mod:`.upkeep` -- health and fault recovery.

Backends (:mod:`.dynamixel`, :mod:`.feetech`) only say which link (the SDK's classes),
which packets (what the protocol frames its own way) and which settings part to use.
``open_bus`` itself sends nothing: every packet belongs to a call.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any, ClassVar  # Any: pyserial's port and the SDK's PortHandler (untyped)

from armctl.protocol import instructions as inst
from armctl.protocol import tables
from armctl.protocol.families import ProtocolFamily, family
from armctl.protocol.tables import Register
from armctl.servos.group import GroupIO
from armctl.servos.health import ServoHealth
from armctl.servos.link import BusStats, Link, RetryPolicy, sdk_packet
from armctl.servos.packets import Packets
from armctl.servos.presence import Presence, ServoInfo
from armctl.servos.roster import DIRECTIONAL, SIGNED_DIRECTIONAL, Roster, ShadowSpec
from armctl.servos.servo_io import NOT_IDEMPOTENT, ServoIO
from armctl.servos.settings import Settings
from armctl.servos.upkeep import Upkeep

__all__ = ["DIRECTIONAL", "NOT_IDEMPOTENT", "SIGNED_DIRECTIONAL", "BusStats", "RetryPolicy",
           "ServoBus", "ServoInfo", "sdk_packet"]


def _retry_policy(retries: int | RetryPolicy | None) -> RetryPolicy:
    if isinstance(retries, RetryPolicy):
        return retries
    if retries is None:
        return RetryPolicy()
    return RetryPolicy(int(retries), int(retries))


class ServoBus:
    """Base class of the SDK-backed buses. Use :func:`armctl.servos.open_bus`."""

    protocol: str = ""  # set by the backend before ServoBus.__init__; the rest follows
    link_class: ClassVar[type[Link]] = Link
    packets_class: ClassVar[type[Packets]] = Packets
    settings_class: ClassVar[type[Settings]] = Settings

    def __init__(self, port: Any, baudrate: int = 1_000_000,
                 servos: Mapping[int, str] | None = None, *,
                 retries: int | RetryPolicy | None = None, timeout: float | None = None,
                 joints: Mapping[int, str] | None = None,
                 shadows: Mapping[int, ShadowSpec] | None = None,
                 latency_ms: float | None = None):
        roster = Roster(self.protocol, family(self.protocol), joints)
        for sid, model in (servos or {}).items():
            roster.add_servo(sid, model)
        for primary, shadow in (shadows or {}).items():
            roster.add_shadow(primary, shadow)
        link = self.link_class(roster, port, baudrate, _retry_policy(retries),
                               margin_ms=None if timeout is None else timeout * 1000.0,
                               latency_ms=latency_ms)
        packets = self.packets_class(link, roster)
        io = ServoIO(link, packets, roster)
        group = GroupIO(link, packets, roster, io)
        presence = Presence(link, packets, roster, io)
        self._roster, self._link, self._io, self._group = roster, link, io, group
        self._presence = presence
        self._settings = self.settings_class(link, roster, io, group, presence)
        self._upkeep = Upkeep(roster, io, group, presence)

    # -- what the bus is -------------------------------------------------------------------
    @property
    def family(self) -> ProtocolFamily:
        """The protocol family's facts (which instructions exist, framing, ids)."""
        return self._roster.family

    @property
    def baudrate(self) -> int:
        """The host side's baud rate (bit/s)."""
        return self._link.baudrate

    @property
    def port_name(self) -> str:
        return self._link.port_name

    @property
    def port_handler(self) -> Any:
        """The SDK's PortHandler (armctl's subclass of it) the bus talks through."""
        return self._link.port_handler

    @property
    def stats(self) -> BusStats:
        return self._link.stats

    @property
    def retry(self) -> RetryPolicy:
        return self._link.retry

    @retry.setter
    def retry(self, policy: RetryPolicy) -> None:
        self._link.retry = policy

    @property
    def models(self) -> dict[int, tables.ModelTable]:
        """The declared servos' control tables by id."""
        return self._roster.models

    @property
    def names(self) -> dict[int, str]:
        """Joint names by servo id (for messages)."""
        return self._roster.names

    @property
    def shadows(self) -> dict[int, ShadowSpec]:
        """Shadow servos by their primary's id."""
        return self._roster.shadows

    # -- servo list and registers (roster) --------------------------------------------------
    def add_servo(self, servo_id: int, model: str | tables.ModelTable) -> None:
        """Declare servo ``servo_id`` as ``model`` (a name as in the control tables)."""
        self._roster.add_servo(servo_id, model)

    def add_shadow(self, primary: int, shadow: ShadowSpec) -> None:
        """Make ``shadow`` (``.id``, ``.model``, ``.direction``, ``.mode``) follow ``primary``."""
        self._roster.add_shadow(primary, shadow)

    def model(self, servo_id: int) -> tables.ModelTable:
        return self._roster.model(servo_id)

    def register(self, servo_id: int, name: str) -> Register:
        """The named register of ``servo_id``'s model (with Protocol 1.0 sign fixes)."""
        return self._roster.register(servo_id, name)

    def common_register(self, name: str, ids: Iterable[int]) -> Register:
        """The register ``name`` shared by all ``ids``; RegisterError if addresses differ."""
        return self._roster.common_register(name, ids)

    def encode(self, servo_id: int, name: str, value: int) -> bytes:
        """Bytes of ``value`` for register ``name`` of ``servo_id`` (checked to fit)."""
        return self._roster.encode(servo_id, name, value)

    def mirror(self, primary: int, name: str, value: int) -> int:
        """The value a mirrored shadow of ``primary`` gets for a write of ``value``."""
        return self._roster.mirror(primary, name, value)

    def error_flags(self, servo_id: int, error: int) -> list[str]:
        """Names of what a status packet's error byte says."""
        return self._roster.error_flags(servo_id, error)

    def hardware_error_flags(self, servo_id: int, value: int) -> list[str]:
        """Names of the bits set in a hardware error status (Dynamixel 70, Feetech 65)."""
        return self._roster.hardware_error_flags(servo_id, value)

    def primary_ids(self) -> list[int]:
        """The declared ids that are not a shadow of another."""
        return self._roster.primary_ids()

    def torque_state(self) -> dict[int, bool]:
        """Torque state as last commanded through this bus."""
        return dict(self._roster.torque)

    # -- port (link) ----------------------------------------------------------------------
    def open(self) -> ServoBus:
        """Open the port (no packet is sent). Called by ``open_bus``."""
        self._link.open()
        return self

    def close(self) -> None:
        """Close the port (torque is left as it is: the Arm decides the safe state)."""
        self._link.close()

    def __enter__(self) -> ServoBus:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def set_baudrate(self, baudrate: int) -> None:
        """Change the host side's baud rate (servos are not told)."""
        self._link.set_baudrate(baudrate)

    def status_bytes(self, data_len: int) -> int:
        """Bytes of a status packet carrying ``data_len`` data bytes."""
        return self._link.status_bytes(data_len)

    # -- one servo (servo_io) ---------------------------------------------------------------
    def read(self, servo_id: int, name: str) -> int:
        """Register ``name`` of ``servo_id``, sign-decoded (raw units)."""
        return self._io.read(servo_id, name)

    def read_with_status(self, servo_id: int, names: Iterable[str]
                         ) -> tuple[dict[str, int], list[str]]:
        """Several registers in one READ of their span, and the error flags of the reply
        (a status error does not raise: a faulted servo still answers with valid data)."""
        return self._io.read_with_status(servo_id, names)

    def read_regs(self, servo_id: int, names: Iterable[str]) -> dict[str, int]:
        """Several registers of one servo in a single READ of their address span."""
        return self._io.read_regs(servo_id, names)

    def write(self, servo_id: int, name: str, value: int) -> None:
        """Write ``value`` (raw units, signed where the register is) and wait for the status;
        a "mirrored" shadow gets the same write (mirrored where it follows the joint)."""
        self._io.write(servo_id, name, value)

    def write_with_status(self, servo_id: int, name: str, value: int) -> list[str]:
        """Write ``value`` and return the error flags of the reply instead of raising."""
        return self._io.write_with_status(servo_id, name, value)

    def reg_write(self, servo_id: int, name: str, value: int) -> None:
        """REG WRITE: the servo stores ``value`` and applies it at the next ACTION."""
        self._io.reg_write(servo_id, name, value)

    def action(self, servo_id: int = inst.BROADCAST_ID) -> None:
        """ACTION: apply the registered writes, all servos (broadcast, the default) or one."""
        self._io.action(servo_id)

    def reboot(self, servo_id: int) -> None:
        """REBOOT ``servo_id`` (Protocol 2.0 only; clears a latched hardware error)."""
        self._io.reboot(servo_id)

    # -- many servos (group) ----------------------------------------------------------------
    def sync_write(self, name: str, values: Mapping[int, int]) -> None:
        """One SYNC WRITE of ``name`` to every id in ``values`` (no status packets);
        mirrored shadows ride along in the same packet."""
        self._group.sync_write(name, values)

    def sync_read(self, name: str, ids: Iterable[int]) -> dict[int, int]:
        """``name`` of every id, as ``{id: value}`` (one SYNC READ where the protocol has
        it, else a bulk read or reads one by one); lost replies are asked again."""
        return self._group.sync_read(name, ids)

    def bulk_read(self, requests: Mapping[int, str]) -> dict[int, int]:
        """A different register per id in one BULK READ where there is one, else one read
        per id. ``{id: register name}`` -> ``{id: value}``."""
        return self._group.bulk_read(requests)

    def torque(self, ids: Iterable[int], on: bool) -> None:
        """Torque on/off for all ``ids`` (and their shadows) in one SYNC WRITE packet."""
        self._group.torque(ids, on)

    # -- who is there (presence) ------------------------------------------------------------
    def ping(self, servo_id: int) -> int:
        """Model number of ``servo_id`` (CommError if it does not answer)."""
        return self._presence.identify(servo_id).model_number

    def identify(self, servo_id: int, *, attempts: int | None = None) -> ServoInfo:
        """Ping ``servo_id``: model number, model name, firmware (where the ping gives it)."""
        return self._presence.identify(servo_id, attempts=attempts)

    def identify_unknown(self, servo_id: int) -> ServoInfo:
        """Ping an id whose model is not declared (one try; used by scans)."""
        return self._presence.identify_unknown(servo_id)

    def scan(self, ids: Iterable[int] | None = None,
             progress: Callable[[int], None] | None = None) -> list[ServoInfo]:
        """Every servo answering at the current baud rate (every id by default)."""
        return self._presence.scan(ids, progress)

    def anyone_there(self) -> bool:
        """Broadcast PING (Protocol 1.0 framing): did any byte at all come back?"""
        return self._presence.anyone_there()

    def broadcast_ping(self, wait_s: float | None = None) -> dict[int, tuple[int, int]]:
        """Protocol 2.0 broadcast PING: ``{id: (model number, firmware)}`` of every answer
        (NotImplementedError on a protocol without it)."""
        return self._presence.broadcast_ping(wait_s)

    def verify(self, ids: Iterable[int] | None = None) -> dict[int, ServoInfo]:
        """Ping every declared servo (shadows too) and check its model number.

        NotFoundError lists the silent ids; ConfigError names a wrong model.
        """
        return self._presence.verify(ids)

    # -- settings -------------------------------------------------------------------------
    def set_operating_mode(self, ids: Iterable[int], mode: str | int) -> None:
        """Write the operating mode (EEPROM): torque is switched off first and left off."""
        self._settings.set_operating_mode(ids, mode)

    def set_profile(self, ids: Iterable[int], velocity: int | None = None,
                    acceleration: int | None = None) -> None:
        """Servo-side motion profile in raw units, one SYNC WRITE per register."""
        self._settings.set_profile(ids, velocity, acceleration)

    def write_eeprom(self, servo_id: int, name: str, value: int, *,
                     torque_off: bool = False) -> None:
        """Write an EEPROM register so it persists: torque must be off (or ``torque_off``
        switches it off), Feetech's lock register is opened and closed around the write."""
        self._settings.write_eeprom(servo_id, name, value, torque_off=torque_off)

    def change_id(self, old: int, new: int) -> None:
        """Give servo ``old`` the id ``new`` (EEPROM, torque off first), then check it."""
        self._settings.change_id(old, new)

    def change_baudrate(self, servo_id: int, baudrate: int) -> None:
        """Set the servo's baud rate (EEPROM), switch the host to it and check the servo."""
        self._settings.change_baudrate(servo_id, baudrate)

    def configure_shadows(self) -> None:
        """Write each secondary-id shadow's secondary_id (= primary id) and drive direction."""
        self._settings.configure_shadows()

    # -- health and recovery (upkeep) --------------------------------------------------------
    def health(self, ids: Iterable[int] | None = None) -> dict[int, ServoHealth]:
        """Hardware error flags, temperature, voltage, load and torque of each servo
        (shadows of the given ids included); a silent servo says ``reachable=False``."""
        return self._upkeep.health(ids)

    def read_si(self, name: str, ids: Iterable[int]) -> dict[int, float]:
        """One health quantity of many servos in SI units, ``{id: value}`` (degC, V, a load
        fraction...): one SYNC READ per register it resolves to."""
        return self._upkeep.read_si(name, ids)

    def recover(self, ids: Iterable[int] | None = None, *, timeout: float = 1.0) -> dict[int, str]:
        """Clear latched faults without a jump (reboot, or torque off/on where there is no
        reboot); ``{id: what was done}``. ``timeout`` (s): the wait for a rebooted servo."""
        return self._upkeep.recover(ids, timeout=timeout)
