"""Find servos on a port: every protocol and baud rate asked for, every id.

Protocol 2.0 uses one broadcast PING per baud rate (every servo answers in turn);
Protocol 1.0 and Feetech ping id by id (their answers to a broadcast would collide).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any  # Any: a port, a device path or an open pyserial object (untyped)

from armctl.errors import BusError
from armctl.protocol import tables
from armctl.protocol.families import SCAN_ORDER, family
from armctl.protocol.instructions import BROADCAST_ID
from armctl.servos import make_bus
from armctl.servos.bus import ServoBus, ServoInfo

Progress = Callable[[str, int, int | None, int], None]  # protocol, baud, id (None = done), found


def baud_rates(protocol: str) -> list[int]:
    """Every baud rate the protocol's models support, fastest first (the family's own list
    where every code would be too many: Protocol 1.0)."""
    if family(protocol).scan_baud_rates:
        return list(family(protocol).scan_baud_rates)
    rates: set[int] = set()
    for model in tables.models_for(protocol):
        rates.update(model.baud_rates.values())
    return sorted(rates, reverse=True)


def default_ids(protocol: str) -> list[int]:
    return list(family(protocol).ids)


def _firmware(bus: ServoBus, info: ServoInfo) -> ServoInfo:
    """Fill in the firmware from its register when the ping did not carry it."""
    if info.firmware is not None or info.model is None:
        return info
    try:
        bus.add_servo(info.servo_id, info.model)
        fw = bus.read(info.servo_id, "firmware")  # the register role, per model
    except BusError:
        return info
    return ServoInfo(info.servo_id, info.model_number, info.model, fw, info.baudrate,
                     info.protocol)


def scan_bus(bus: ServoBus, ids: Iterable[int] | None, progress: Progress | None = None,
             found_so_far: int = 0) -> list[ServoInfo]:
    """Every servo answering ``bus`` at its current baud rate."""
    ids = default_ids(bus.protocol) if ids is None else list(ids)
    found: list[ServoInfo] = []
    if bus.family.broadcast_ping:
        if progress:
            progress(bus.protocol, bus.baudrate, BROADCAST_ID, found_so_far)
        answers = bus.broadcast_ping(wait_s=None if bus.port_handler.latency_ms == 0
                                     else _broadcast_wait(bus))
        found = [ServoInfo(i, n, _name(bus.protocol, n), fw, bus.baudrate, bus.protocol)
                 for i, (n, fw) in sorted(answers.items()) if i in ids]
    elif bus.anyone_there():  # one broadcast PING first: most baud rates are silent
        for sid in ids:
            if progress:
                progress(bus.protocol, bus.baudrate, sid, found_so_far + len(found))
            try:
                found.append(_firmware(bus, bus.identify_unknown(sid)))
            except BusError:
                continue
    return found


def _broadcast_wait(bus: ServoBus) -> float:
    """Seconds to listen after a broadcast PING: 253 answers' wire time + latency + margin."""
    ph = bus.port_handler
    return (ph.wire_ms(14 * 253) + 3.0 * 253 * (ph.latency_ms > 0) + 2 * ph.latency_ms
            + ph.margin_ms) / 1000.0


def _name(protocol: str, number: int) -> str | None:
    try:
        return tables.model_by_number(protocol, number).name
    except tables.UnknownModelError:
        return None


def scan_port(port: Any, protocols: Iterable[str] = SCAN_ORDER,
              bauds: Iterable[int] | None = None, ids: Iterable[int] | None = None,
              progress: Progress | None = None, timeout: float | None = None
              ) -> list[ServoInfo]:
    """Sweep ``protocols`` x baud rates (``bauds`` or every rate the protocol knows).

    Returns every servo found, in sweep order. Opens and closes the port per protocol.
    """
    found: list[ServoInfo] = []
    id_list = None if ids is None else list(ids)
    for protocol in protocols:
        rates = list(bauds) if bauds is not None else baud_rates(protocol)
        bus = make_bus(protocol, port, rates[0], {}, retries=0, timeout=timeout)
        with bus:
            for rate in rates:
                bus.set_baudrate(rate)
                found += scan_bus(bus, id_list, progress, len(found))
        if progress:
            progress(protocol, rates[-1], None, len(found))
    return _drop_doubles(found)


def _drop_doubles(found: list[ServoInfo]) -> list[ServoInfo]:
    """Drop an unknown-model answer when the same id at ~the same baud rate was identified
    under another protocol with the same framing: Dynamixel 1.0 and Feetech share theirs,
    so a servo of one family answers the other's PING, reading some other bytes as its
    "model number"."""
    known = [f for f in found if f.model is not None]

    def same_wire(a: ServoInfo, b: ServoInfo) -> bool:
        return a.protocol != b.protocol and family(a.protocol).framing == \
            family(b.protocol).framing

    def double(f: ServoInfo) -> bool:
        return f.model is None and any(
            k.servo_id == f.servo_id and same_wire(k, f)
            and abs(k.baudrate - f.baudrate) <= 0.03 * k.baudrate for k in known)

    return [f for f in found if not double(f)]
