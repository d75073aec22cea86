"""A reply is only ever its own servo's: misaddressed replies and id clashes on every
protocol, with the simulator's fault knobs and a tap on the instructions sent."""

from __future__ import annotations

import itertools

import pytest

from armctl.errors import BusError, CommError, IdClashError, ServoFaultError
from armctl.protocol.tables import get_model
from armctl.servos import open_bus
from armctl.sim import SimBus, register_bus, unregister_bus, wire

_names = itertools.count()

# (protocol, model, the instruction a multi-servo read goes out as)
FAMILIES = [("dxl2", "XL430-W250", "sync_read"), ("sts", "STS3215", "sync_read"),
            ("dxl1", "MX-28", "bulk_read"), ("dxl1", "AX-12A", "read"),
            ("scs", "SCS0009", "read")]
IDS = (1, 2, 3)


class Tapped:
    """A SimBus with three servos at distinct positions; every instruction is recorded."""

    def __init__(self, protocol: str, model: str):
        self.sb = SimBus(protocol)
        centre = get_model(model).centre
        self.truth = {i: centre + 100 * i for i in IDS}
        for i in IDS:
            self.sb.add_servo(i, model, position=self.truth[i])
        self.name = f"reply-match-{next(_names)}"
        self.url = register_bus(self.name, self.sb)
        self.sent: list[wire.Packet] = []
        reader = wire.PacketReader(self.sb.version)
        original = self.sb.exchange

        def tapped(data, **kw):
            self.sent.extend(reader.feed(bytes(data)))
            return original(data, **kw)

        self.sb.exchange = tapped

    def reads(self) -> list[wire.Packet]:
        return [p for p in self.sent if p.name in ("read", "sync_read", "bulk_read",
                                                   "fast_sync_read")]


@pytest.fixture
def tapped():
    made = []

    def make(protocol, model):
        t = Tapped(protocol, model)
        made.append(t)
        return t

    yield make
    for t in made:
        unregister_bus(t.name)


def _open(t: Tapped, protocol: str, model: str, **kw):
    return open_bus(protocol, t.url, 1_000_000, dict.fromkeys(IDS, model), **kw)


@pytest.mark.parametrize("protocol,model,inst", FAMILIES)
def test_a_misaddressed_reply_is_never_another_servos_data(tapped, protocol, model, inst):
    # Servo 1 answers once as servo 2: servo 2's position must never be servo 1's.
    t = tapped(protocol, model)
    t.sb.servo(1).faults.wrong_id(2, inst, count=1)
    with _open(t, protocol, model) as bus:
        assert bus.sync_read("present_position", IDS) == t.truth
        assert bus.stats.stray_replies >= 1 and bus.stats.stray_ids.get(2, 0) >= 1


@pytest.mark.parametrize("protocol,model,inst", FAMILIES)
def test_a_lasting_misaddressed_reply_is_an_error_never_data(tapped, protocol, model, inst):
    t = tapped(protocol, model)
    t.sb.servo(1).faults.wrong_id(2, inst)
    with _open(t, protocol, model) as bus, pytest.raises(BusError) as err:
        bus.sync_read("present_position", IDS)
    if inst == "read":  # one servo per packet: the stranger is named, nothing is data
        assert isinstance(err.value, CommError)
        assert "answers came from id(s) [2]" in str(err.value)
    else:  # two statuses claimed id 2 in one exchange: an id clash, a fault
        assert isinstance(err.value, IdClashError) and err.value.ids == [2]
        assert "two servos may share id 2" in str(err.value)


@pytest.mark.parametrize("protocol,model,inst", [f for f in FAMILIES if f[2] != "read"])
def test_an_id_clash_is_a_fault_after_the_retries(tapped, protocol, model, inst):
    t = tapped(protocol, model)
    t.sb.servo(3).faults.wrong_id(1, inst)  # servo 3 claims to be servo 1
    with _open(t, protocol, model) as bus:
        with pytest.raises(IdClashError) as err:
            bus.sync_read("present_position", IDS)
        assert isinstance(err.value, ServoFaultError)  # a fault: the executor stops on it
        assert err.value.ids == [1] and err.value.flags == ["id_clash"]
        assert bus.stats.id_clashes == 3  # every try clashed (default: 2 retries)
        # every try asked every servo again: nothing of a clashed exchange was kept
        asked = [sorted(_ids_of(p, t.sb.version)) for p in t.reads()]
        assert asked == [list(IDS)] * 3


@pytest.mark.parametrize("protocol,model,inst", [f for f in FAMILIES if f[2] != "read"])
def test_a_clash_once_is_retried_for_every_id(tapped, protocol, model, inst):
    t = tapped(protocol, model)
    t.sb.servo(2).faults.wrong_id(3, inst, count=1)
    with _open(t, protocol, model) as bus:
        assert bus.sync_read("present_position", IDS) == t.truth
        assert bus.stats.id_clashes == 1 and bus.stats.retries == 1
    assert [sorted(_ids_of(p, t.sb.version)) for p in t.reads()] == [list(IDS)] * 2


@pytest.mark.parametrize("protocol,model,inst", [f for f in FAMILIES if f[2] != "read"])
def test_misaddressed_reply_in_a_silent_servos_place_is_not_kept(tapped, protocol, model,
                                                                  inst):
    # Servo 1 answers as 3, and servo 3's own answer is lost: the one "3" that arrives
    # came out of turn (before 2) while 1 is missing, so nothing of that exchange is kept.
    t = tapped(protocol, model)
    t.sb.servo(1).faults.wrong_id(3, inst, count=1)
    t.sb.servo(3).faults.drop(inst, count=1)
    with _open(t, protocol, model) as bus:
        assert bus.sync_read("present_position", IDS) == t.truth


@pytest.mark.parametrize("protocol,model", [("dxl2", "XL430-W250"), ("dxl1", "MX-28")])
def test_bulk_read_matches_replies_strictly(tapped, protocol, model):
    t = tapped(protocol, model)
    t.sb.servo(1).faults.wrong_id(2, "bulk_read")
    with _open(t, protocol, model) as bus:
        with pytest.raises(IdClashError):
            bus.bulk_read({1: "present_position", 2: "present_temperature"})
        t.sb.servo(1).faults.clear()
        got = bus.bulk_read({1: "present_position", 2: "present_temperature"})
        assert got[1] == t.truth[1]


def test_fast_sync_read_blocks_are_matched_too(tapped):
    t = tapped("dxl2", "XL430-W250")
    t.sb.servo(2).faults.drop("fast_sync_read", count=1)
    with _open(t, "dxl2", "XL430-W250") as bus:
        assert bus.fast_sync_read("present_position", list(IDS)) == t.truth
    assert [sorted(_ids_of(p, 2)) for p in t.reads()] == [[1, 2, 3], [2]]


def _ids_of(pkt: wire.Packet, version: int) -> list[int]:
    """The servo ids one read instruction asks."""
    p = pkt.params
    if pkt.name == "read":
        return [pkt.id]
    if pkt.name in ("sync_read", "fast_sync_read"):
        return list(p[4:] if version == 2 else p[2:])
    if version == 2:
        return [p[i] for i in range(0, len(p), 5)]
    return [p[i + 1] for i in range(1, len(p), 3)]
