"""The servo layer (host side): buses over the vendor SDKs, calibration, ports.

    from armctl.servos import open_bus
    with open_bus("dxl2", "sim://koch", servos={1: "XL430-W250", 2: "XL330-M288"}) as bus:
        bus.sync_read("present_position", [1, 2])

``open_bus`` opens the port and sends nothing: every packet belongs to a call that asks.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any  # a port: a device path/URL or an open pyserial object (untyped)

from armctl.protocol.families import family
from armctl.servos.bus import BusStats, RetryPolicy, ServoBus, ServoInfo
from armctl.servos.health import ServoHealth
from armctl.servos.roster import ShadowSpec

__all__ = ["BusStats", "RetryPolicy", "ServoBus", "ServoHealth", "ServoInfo",
           "make_bus", "open_bus"]


def make_bus(protocol: str, port: Any, baudrate: int = 1_000_000,
             servos: Mapping[int, str] | None = None, **kw: Any) -> ServoBus:
    """The bus object for ``protocol`` ("dxl1" | "dxl2" | "sts" | "scs"), port not yet open."""
    fam = family(protocol)  # ConfigError naming the known protocols
    if fam.vendor == "dynamixel":
        from armctl.servos.dynamixel import DynamixelBus

        return DynamixelBus(port, baudrate, servos, protocol=int(fam.sdk_protocol), **kw)
    from armctl.servos.feetech import FeetechBus

    return FeetechBus(port, baudrate, servos, series=fam.name, **kw)


def open_bus(protocol: str, port: Any, baudrate: int = 1_000_000,
             servos: Mapping[int, str] | None = None, *, retries: int | RetryPolicy | None = None,
             timeout: float | None = None, joints: Mapping[int, str] | None = None,
             shadows: Mapping[int, ShadowSpec] | None = None, latency_ms: float | None = None
             ) -> ServoBus:
    """Open a servo bus on ``port`` (device path, ``sim://NAME``, ``replay://PATH``, or an
    open pyserial-like object). Nothing is sent on the wire.

    ``servos`` maps id -> model name (control-table spelling, case-insensitive);
    ``retries`` is the number of retries for reads and idempotent writes (default 2) or a
    RetryPolicy; ``timeout`` (s) is the wait for a reply beyond its wire time (default:
    twice the adapter latency timer + 2 ms for devices, 3 ms for URLs); ``joints`` maps id
    -> joint name for error messages; ``shadows`` maps a primary id -> a shadow spec
    (``.id``, ``.model``, ``.direction``, ``.mode`` "mirrored" | "secondary-id").
    The bus is a context manager; ``close()`` closes the port.
    """
    bus = make_bus(protocol, port, baudrate, servos, retries=retries, timeout=timeout,
                   joints=joints, shadows=shadows, latency_ms=latency_ms)
    return bus.open()
