"""Reading and writing the registers of one servo at a time.

:class:`ServoIO` does READ and WRITE of named registers (a mirrored shadow gets the write
too), the READ of several registers' span with the error flags beside the values, REG
WRITE and ACTION, and REBOOT. Reads and idempotent writes are retried by the bus's policy;
an id or baud change is tried once (:data:`NOT_IDEMPOTENT`).
"""

from __future__ import annotations

from collections.abc import Iterable

from armctl.errors import BusError
from armctl.protocol import instructions as inst
from armctl.servos._sdk import SdkFailure, Status
from armctl.servos.link import Link, sdk_packet
from armctl.servos.packets import Packets
from armctl.servos.roster import Roster

# Registers whose write changes how the servo is addressed: never retried blindly.
NOT_IDEMPOTENT = frozenset({"id", "baud_rate"})


class ServoIO:
    """Register reads and writes addressed to one servo."""

    def __init__(self, link: Link, packets: Packets, roster: Roster) -> None:
        self.link = link
        self.packets = packets
        self.roster = roster

    def _write_tries(self, name: str) -> int:
        return self.link.retry.attempts(idempotent=name not in NOT_IDEMPOTENT, read=False)

    # -- reads ---------------------------------------------------------------------------
    def read_bytes(self, servo_id: int, addr: int, size: int, register: str,
                   *, check: bool = True, attempts: int | None = None) -> Status:
        """READ ``size`` bytes at ``addr``: the status (its error byte raised unless not
        ``check``); a reply without an error must carry ``size`` bytes."""
        link = self.link
        tries = attempts or link.retry.attempts(idempotent=True, read=True)

        def once() -> Status:
            self.packets.send_read(servo_id, addr, size)
            status = link.rx([servo_id])[servo_id]
            if len(status.data) != size and not status.error:
                raise SdkFailure(f"status packet carries {len(status.data)} data byte(s), "
                                 f"expected {size}", kind="corrupt")
            return status

        status = link.attempt(once, servo_id=servo_id, register=register, what="read",
                              attempts=tries)
        if check:
            link.check(servo_id, status, register, tries, size)
        return status

    def read(self, servo_id: int, name: str) -> int:
        """Register ``name`` of ``servo_id``, sign-decoded (raw units)."""
        reg = self.roster.register(servo_id, name)
        status = self.read_bytes(servo_id, reg.addr, reg.size, name)
        return self.roster.decode(servo_id, reg, status.data)

    def read_with_status(self, servo_id: int, names: Iterable[str]
                         ) -> tuple[dict[str, int], list[str]]:
        """Several registers in one READ of their span, and the error flags of the reply.

        Unlike :meth:`read` a status error does not raise (a faulted servo still answers
        with valid data): the flags are returned beside the values.
        """
        roster = self.roster
        regs = [roster.register(servo_id, n) for n in names]
        start = min(r.addr for r in regs)
        size = max(r.end for r in regs) - start
        status = self.read_bytes(servo_id, start, size, ",".join(r.name for r in regs),
                                 check=False)
        flags = roster.error_flags(servo_id, status.error) if status.error else []
        if len(status.data) != size:
            raise self.link.fault(servo_id, regs[0].name, flags or ["no data"], 1)
        values = {r.name: roster.decode(servo_id, r, status.data[r.addr - start:r.end - start])
                  for r in regs}
        return values, flags

    def read_regs(self, servo_id: int, names: Iterable[str]) -> dict[str, int]:
        """Several registers of one servo in a single READ of their address span."""
        values, flags = self.read_with_status(servo_id, list(names))
        if flags:
            raise self.link.fault(servo_id, ",".join(values), flags, 1, value=values)
        return values

    # -- writes --------------------------------------------------------------------------
    def write(self, servo_id: int, name: str, value: int) -> None:
        """Write ``value`` (raw units, signed where the register is) and wait for the status.

        A "mirrored" shadow of ``servo_id`` gets the same write (mirrored where the register
        follows the joint direction) in its own packet.
        """
        roster = self.roster
        data = roster.encode(servo_id, name, value)
        shadow = roster.mirrored_shadow(servo_id)
        # both encoded before either is written: a value the shadow refuses moves neither
        mirrored = None if shadow is None else roster.encode(
            int(shadow.id), name, roster.mirror(servo_id, name, value))
        self.write_bytes(servo_id, name, data)
        if shadow is not None and mirrored is not None:
            self.write_bytes(int(shadow.id), name, mirrored)
        if name == "torque_enable":
            roster.torque[int(servo_id)] = bool(value)

    def write_bytes(self, servo_id: int, name: str, data: bytes, *,
                    attempts: int | None = None, accept_ids: Iterable[int] = ()) -> None:
        """WRITE ``data`` to register ``name`` and check the status (``accept_ids``: other
        ids whose answer counts, e.g. the new id of an id change)."""
        tries = attempts or self._write_tries(name)
        status = self.write_status(servo_id, name, data, tries, accept_ids)
        self.link.check(status.servo_id, status, name, tries, None)

    def write_status(self, servo_id: int, name: str, data: bytes, tries: int,
                     accept_ids: Iterable[int] = ()) -> Status:
        """WRITE and its status, error byte unchecked (the caller decides)."""
        link = self.link
        reg = self.roster.register(servo_id, name)

        def once() -> Status:
            self.packets.send_write(servo_id, reg.addr, data)
            return link.rx_one_of([servo_id, *accept_ids])

        return link.attempt(once, servo_id=servo_id, register=name, what="write",
                            attempts=tries)

    def write_with_status(self, servo_id: int, name: str, value: int) -> list[str]:
        """Write ``value`` and return the error flags of the reply instead of raising on
        them (a servo with a latched fault still takes writes, and says so)."""
        roster = self.roster
        status = self.write_status(servo_id, name, roster.encode(servo_id, name, value),
                                   self._write_tries(name))
        if name == "torque_enable":
            roster.torque[int(servo_id)] = bool(value)
        return roster.error_flags(servo_id, status.error) if status.error else []

    def reg_write(self, servo_id: int, name: str, value: int) -> None:
        """REG WRITE: the servo stores ``value`` and applies it at the next ACTION."""
        link = self.link
        reg = self.roster.register(servo_id, name)
        data = self.roster.encode(servo_id, name, value)

        def once() -> Status:
            link.tx(link.packet_handler.regWriteTxOnly, servo_id, reg.addr, len(data),
                    list(data))
            link.port_handler.setPacketTimeout(link.status_bytes(0))
            return link.rx([servo_id])[servo_id]

        tries = link.retry.attempts(idempotent=True, read=False)
        status = link.attempt(once, servo_id=servo_id, register=name, what="reg write",
                              attempts=tries)
        link.check(servo_id, status, name, tries, None)

    def action(self, servo_id: int = inst.BROADCAST_ID) -> None:
        """ACTION: apply the registered writes, all servos at once (broadcast, the default)
        or one. A single servo answers with a status, which is read here (SDK quirk 12:
        the 2.0 SDK leaves it in the input buffer)."""
        link = self.link
        packet = sdk_packet(link.family.framing, servo_id, inst.ACTION)

        def once() -> None:
            link.tx(link.packet_handler.txPacket, packet)
            if servo_id != inst.BROADCAST_ID:
                link.port_handler.setPacketTimeout(link.status_bytes(0))
                status = link.rx([servo_id])[servo_id]
                link.check(servo_id, status, None, 1, None)

        link.attempt(once, servo_id=None if servo_id == inst.BROADCAST_ID else servo_id,
                     register=None, what="action", attempts=1)

    def reboot(self, servo_id: int) -> None:
        """REBOOT ``servo_id`` (Protocol 2.0 only; clears a latched hardware error)."""
        link = self.link
        if not link.family.reboot:
            raise BusError(f"{self.roster.who(servo_id)}: {self.roster.protocol} has no reboot "
                           "instruction (power-cycle the servo)", servo_id=servo_id,
                           result="not available")
        link.attempt(lambda: self.packets.reboot_once(servo_id), servo_id=servo_id, register=None,
                     what="reboot", attempts=1)
        self.roster.torque[int(servo_id)] = False
