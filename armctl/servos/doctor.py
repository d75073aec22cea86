"""``armctl doctor``: check the things behind most "no status packet" threads, say the fix.

Each check yields :class:`Finding` s (``ok`` / ``warn`` / ``fail`` with the fix in words):
port permission and FTDI latency timer (Linux devices), every configured servo answering
with its configured model at the configured baud rate (else: where it does answer),
return delay time, supply voltage, temperature, latched hardware errors, replies that
carried another servo's id (an id clash), and the time of one sync read.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

from armctl.errors import BusError, IdClashError
from armctl.servos import make_bus
from armctl.servos.bus import ServoBus
from armctl.servos.ports import is_url, latency_fix, permission_fix, read_latency_timer
from armctl.servos.scan import baud_rates

if TYPE_CHECKING:  # servos sits below config: the type only, never the import
    from armctl.config_types import SafetyConfig


@dataclass(frozen=True)
class Finding:
    level: str  # "ok" | "warn" | "fail"
    message: str
    fix: str = ""


def check_port(port: str) -> Iterator[Finding]:
    """OS-level checks of a device path (nothing to check for a URL)."""
    if is_url(port):
        yield Finding("ok", f"{port} is a URL (simulator or trace): no OS checks apply")
        return
    if not os.path.exists(port):
        yield Finding("fail", f"{port} does not exist",
                      "plug the adapter in; `armctl ports` lists the serial ports")
        return
    if sys.platform.startswith("linux"):
        if os.access(port, os.R_OK | os.W_OK):
            yield Finding("ok", f"{port}: read/write permission")
        else:
            yield Finding("fail", f"{port}: no read/write permission", permission_fix(port))
        latency = read_latency_timer(port)
        if latency is None:
            yield Finding("ok", f"{port}: no FTDI latency timer (not an FTDI adapter)")
        elif latency > 1:
            yield Finding("warn", f"{port}: USB latency timer {latency} ms (each reply waits "
                          "for it)", latency_fix(port))
        else:
            yield Finding("ok", f"{port}: USB latency timer {latency} ms")


def check_servos(bus: ServoBus, expected: dict[int, str], safety: SafetyConfig | None = None
                 ) -> Iterator[Finding]:
    """Every configured servo: answers, model, return delay, voltage, temperature, errors."""
    answering = []
    for sid, model in expected.items():
        try:
            info = bus.identify(sid)
        except BusError:
            yield _find_elsewhere(bus, sid, model)
            continue
        want = bus.model(sid)
        if info.model_number != want.model_number:
            yield Finding("fail", f"servo {sid}: configured {model}, answers model number "
                          f"{info.model_number} ({info.model or 'unknown'})",
                          "fix the model in the config, or the servo's id")
            continue
        answering.append(sid)
        yield Finding("ok", f"servo {sid} ({bus.names.get(sid, model)}): {want.name} at "
                      f"{bus.baudrate} bit/s")
        try:
            yield from _check_registers(bus, sid)
        except BusError as exc:
            yield Finding("fail", f"servo {sid}: {exc}", "see the message")
    health = bus.health(answering) if answering else {}
    warn_t = getattr(safety, "warn_temperature_c", 55.0)
    max_t = getattr(safety, "max_temperature_c", 65.0)
    v_lo = getattr(safety, "min_voltage_v", None)
    v_hi = getattr(safety, "max_voltage_v", None)
    for sid, h in health.items():
        who = f"servo {sid}"
        if h.errors:
            yield Finding("fail", f"{who}: latched error(s) {', '.join(h.errors)}",
                          "find the cause (load, heat, supply), then reboot it "
                          "(Arm.recover() / bus.recover()) or power-cycle")
        if h.temperature_c is not None:
            level = "fail" if h.temperature_c >= max_t else "warn" if h.temperature_c >= warn_t \
                else "ok"
            yield Finding(level, f"{who}: {h.temperature_c:.0f} degC",
                          "" if level == "ok" else "let it cool down; reduce load or duty")
        if h.voltage_v is not None:
            bad = (v_lo is not None and h.voltage_v < v_lo) or (v_hi is not None
                                                                 and h.voltage_v > v_hi)
            yield Finding("fail" if bad else "ok", f"{who}: supply {h.voltage_v:.1f} V",
                          f"use a supply within {v_lo}..{v_hi} V" if bad else "")
    healthy = [sid for sid in answering if health[sid].ok]
    if len(healthy) > 1:
        yield _time_sync_read(bus, healthy)
    yield from _stray_replies(bus)


def _check_registers(bus: ServoBus, sid: int) -> Iterator[Finding]:
    model = bus.model(sid)
    if model.has("return_delay_time"):
        # leniently: a servo with a latched error still answers (its health says why)
        delay = bus.read_with_status(sid, ["return_delay_time"])[0]["return_delay_time"]
        if delay > 0:
            yield Finding("warn", f"servo {sid}: return delay {2 * delay} us before each reply",
                          f"`armctl servo write --port {bus.port_name} --protocol "
                          f"{bus.protocol} --id {sid} return_delay_time 0` (EEPROM)")


def _find_elsewhere(bus: ServoBus, sid: int, model: str) -> Finding:
    """A silent servo: try the protocol's other baud rates for this one id."""
    here = bus.baudrate
    try:
        for rate in baud_rates(bus.protocol):
            if rate == here:
                continue
            bus.set_baudrate(rate)
            try:
                info = bus.identify_unknown(sid)
            except BusError:
                continue
            return Finding("fail", f"servo {sid} ({model}) answers at {rate} bit/s, the config "
                           f"says {here}",
                           f"`armctl servo set-baud --port {bus.port_name} --protocol "
                           f"{bus.protocol} --baud {rate} --id {sid} {here}` (or fix the "
                           f"config); model number {info.model_number}")
    finally:
        bus.set_baudrate(here)
    return Finding("fail", f"servo {sid} ({model}) does not answer at any baud rate",
                   "check power and cable; `armctl scan` shows which ids answer")


def _time_sync_read(bus: ServoBus, ids: list[int], n: int = 20) -> Finding:
    start = time.perf_counter()
    try:
        for _ in range(n):
            bus.sync_read("present_position", ids)
    except IdClashError as exc:
        return Finding("fail", f"id clash: {exc}", _CLASH_FIX)
    except BusError as exc:
        return Finding("fail", f"sync read of {len(ids)} positions: {exc}", "see the message")
    per = (time.perf_counter() - start) / n * 1000.0
    level = "warn" if per > 10.0 else "ok"
    return Finding(level, f"sync read of {len(ids)} positions: {per:.2f} ms",
                   "lower the USB latency timer and return delay times" if level == "warn"
                   else "")


_CLASH_FIX = ("two servos answer as one id, or one answers with another's: connect them one "
              "at a time, `armctl scan` each, and give every servo its own id "
              "(`armctl servo set-id`)")


def _stray_replies(bus: ServoBus) -> Iterator[Finding]:
    """Status packets of this session that were never taken as data, by the id they carried."""
    stats = bus.stats
    if not stats.stray_replies:
        yield Finding("ok", "every reply carried the id of the servo asked")
        return
    ids = ", ".join(f"id {i} ({n}x)" for i, n in sorted(stats.stray_ids.items()))
    clashes = f"; {stats.id_clashes} exchange(s) had two replies for one id" \
        if stats.id_clashes else ""
    yield Finding("fail", f"{stats.stray_replies} reply(ies) carried an id other than the servo "
                  f"asked: {ids}{clashes} (never used as data)", _CLASH_FIX)


def run_doctor(port: str, protocol: str, baudrate: int, expected: dict[int, str],
               names: dict[int, str] | None = None,
               safety: SafetyConfig | None = None) -> list[Finding]:
    """All checks for ``port``; never raises for a bus problem (it becomes a finding)."""
    findings = list(check_port(port))
    if any(f.level == "fail" for f in findings):
        return findings
    try:
        with make_bus(protocol, port, baudrate, expected, joints=names) as bus:
            for finding in check_servos(bus, expected, safety):
                findings.append(finding)
    except BusError as exc:
        findings.append(Finding("fail", f"bus: {exc}", "see the message"))
    return findings
