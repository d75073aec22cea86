"""Reading and writing many servos in one packet: SYNC WRITE, SYNC READ, BULK READ.

:class:`GroupIO` sends one packet for all ids (mirrored shadows ride along in a sync
write), falls back where the protocol lacks an instruction (a bulk read, else reads one by
one: the caller cannot tell), asks again only the ids whose reply was lost, within the
read retry budget, and checks the error byte of every reply.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

from armctl.protocol.tables import Register
from armctl.servos._sdk import SdkFailure, Status
from armctl.servos.link import Link
from armctl.servos.packets import Packets
from armctl.servos.roster import Roster
from armctl.servos.servo_io import ServoIO

# one exchange of a multi-servo read: the ids still silent -> the statuses that came
Exchange = Callable[[list[int]], Mapping[int, Status]]


class GroupIO:
    """One register of many servos per packet (or a register per id, bulk)."""

    def __init__(self, link: Link, packets: Packets, roster: Roster, io: ServoIO) -> None:
        self.link = link
        self.packets = packets
        self.roster = roster
        self.io = io

    def sync_write(self, name: str, values: Mapping[int, int]) -> None:
        """One SYNC WRITE of ``name`` to every id in ``values`` (no status packets).

        Mirrored shadows ride along in the same packet.
        """
        if not values:
            return
        roster, link = self.roster, self.link
        values = {int(k): int(v) for k, v in values.items()}
        for primary in list(values):
            shadow = roster.mirrored_shadow(primary)
            if shadow is not None and int(shadow.id) not in values:
                values[int(shadow.id)] = roster.mirror(primary, name, values[primary])
        reg = roster.common_register(name, values)
        param: list[int] = []
        for sid, value in values.items():
            param.append(sid)
            param.extend(roster.encode(sid, name, value))
        tries = link.retry.attempts(idempotent=True, read=False)
        link.attempt(lambda: self.packets.send_sync_write(reg.addr, reg.size, param), servo_id=None,
                     register=name, what="sync write", attempts=tries)
        if name == "torque_enable":
            roster.torque.update({sid: bool(v) for sid, v in values.items()})

    def torque(self, ids: Iterable[int], on: bool) -> None:
        """Torque on/off for all ``ids`` (and their shadows) in one SYNC WRITE packet."""
        self.sync_write("torque_enable", {int(i): int(bool(on)) for i in ids})

    def sync_read(self, name: str, ids: Iterable[int]) -> dict[int, int]:
        """``name`` of every id, as ``{id: value}``: one SYNC READ where the protocol has it,
        else a bulk read (Protocol 1.0 MX) or reads one by one -- the caller cannot tell.

        Ids whose reply is lost are read again (a sync read of just those), within the
        retry budget; error bytes inside the replies are checked for every id.
        """
        ids = [int(i) for i in ids]
        if not ids:
            return {}
        link = self.link
        reg = self.roster.common_register(name, ids)
        if not link.family.sync_read:
            if self.packets.can_bulk_read(ids):
                return self.bulk_read({i: name for i in ids})
            return {i: self.io.read(i, name) for i in ids}

        def exchange(missing: list[int]) -> dict[int, Status]:
            self.packets.send_sync_read(reg.addr, reg.size, missing)
            return link.rx(missing)

        return self.read_until_all({i: self.roster.register(i, name) for i in ids},
                                   "sync read", exchange)

    def bulk_read(self, requests: Mapping[int, str]) -> dict[int, int]:
        """A different register per id in one BULK READ (Protocol 2.0; MX on 1.0), else
        one read per id. ``{id: register name}`` -> ``{id: value}``."""
        link = self.link
        reqs = {int(k): v for k, v in requests.items()}
        if not self.packets.can_bulk_read(list(reqs)):
            return {i: self.io.read(i, n) for i, n in reqs.items()}
        regs = {i: self.roster.register(i, n) for i, n in reqs.items()}

        def exchange(missing: list[int]) -> dict[int, Status]:
            self.packets.send_bulk_read([(i, regs[i].addr, regs[i].size) for i in missing])
            return link.rx(missing)

        return self.read_until_all(regs, "bulk read", exchange)

    def read_until_all(self, regs: Mapping[int, Register], what: str,
                       exchange: Exchange) -> dict[int, int]:
        """Run a multi-servo read ``exchange(ids)`` until every id of ``regs`` (id ->
        register asked) has answered.

        Only the ids still silent are asked again, within the read retry budget; what a
        failed exchange did receive (``SdkFailure.partial``) is kept, unless its replies
        clashed (then nothing of it is). A reply without an error whose data is not the
        register's size counts as not received. Decodes the replies (error bytes checked
        per id) or raises CommError naming the missing ids -- IdClashError when replies
        clashed on the way.
        """
        link = self.link
        ids = list(regs)
        name = ",".join(dict.fromkeys(r.name for r in regs.values()))
        tries = link.retry.attempts(idempotent=True, read=True)
        got: dict[int, Status] = {}
        missing = ids
        last: SdkFailure | None = None
        clash: SdkFailure | None = None
        for attempt in range(1, tries + 1):
            with link.lock:
                link.begin(attempt, None, name, what)
                try:
                    fresh = dict(exchange(missing))
                except SdkFailure as failure:
                    # keep what arrived; only the silent ids are asked again
                    fresh = dict(failure.partial)
                    last = failure
                    if failure.kind == "clash":
                        link.stats.id_clashes += 1
                        clash = failure
            for i in [i for i, st in fresh.items() if not st.error
                      and len(st.data) != regs[i].size]:
                last = SdkFailure(f"status packet of id {i} carries {len(fresh.pop(i).data)} "
                                  f"data byte(s), expected {regs[i].size}", kind="corrupt")
            got.update(fresh)
            missing = [i for i in ids if i not in got]
            if not missing:
                return self._decode_many(regs, got, tries, what)
            if last is None:
                last = SdkFailure(f"no reply from id(s) {missing}", kind="timeout")
        link.stats.failures += 1
        if last is None:  # no try at all (a retry budget below one)
            last = SdkFailure(f"no reply from id(s) {missing}", kind="timeout")
        last.words = f"{last.words}; missing id(s) {missing}"
        raise link.comm_error(last, missing[0] if len(missing) == 1 else None, name, tries,
                              what, clash)

    def _decode_many(self, regs: Mapping[int, Register], got: Mapping[int, Status],
                     tries: int, what: str) -> dict[int, int]:
        roster = self.roster
        faults = {i: roster.error_flags(i, got[i].error) for i in regs if got[i].error}
        if faults:
            first = next(iter(faults))
            exc = self.link.fault(first, regs[first].name,
                                  sorted({f for fl in faults.values() for f in fl}), tries)
            exc.faults = faults
            raise exc
        out = {}
        for i, r in regs.items():
            if len(got[i].data) != r.size:  # a faulted reply is refused above; never here
                raise self.link.comm_error(SdkFailure(f"reply carries {len(got[i].data)} "
                                                      f"byte(s), expected {r.size}",
                                                      kind="corrupt"),
                                           i, r.name, tries, what)
            out[i] = roster.decode(i, r, got[i].data)
        return out
