"""Serial ports: open one by URL or device path, and find the adapters a user has plugged in.

``open_port("sim://arm")`` and ``open_port("replay://trace.jsonl")`` reach armctl's simulator
through pyserial's URL-handler registry (``serial.protocol_handler_packages``): this module
only appends the package *name* "armctl.sim" to that list and never imports the simulator, so
the host side cannot tell a simulated bus from a serial device.

Nothing here guesses a real device: every command needs an explicit ``--port``.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any  # Any: pyserial's Serial and ListPortInfo (untyped)

import serial

from armctl.errors import CommError, PortBusyError

SIM_HANDLER_PACKAGE = "armctl.sim"

# VID:PID -> what it usually is on a servo bus (a guess, shown as such).
ADAPTERS: dict[tuple[int, int], str] = {
    (0x0403, 0x6014): "FTDI FT232H (ROBOTIS U2D2)",
    (0x0403, 0x6001): "FTDI FT232R (USB2Dynamixel and similar)",
    (0x0403, 0x6010): "FTDI FT2232",
    (0x0403, 0x6011): "FTDI FT4232",
    (0x0403, 0x6015): "FTDI FT-X series",
    (0x1A86, 0x7523): "CH340 (Feetech FE-URT and many servo driver boards)",
    (0x1A86, 0x55D3): "CH343 (Waveshare/Feetech bus servo adapter, SO-ARM boards)",
    (0x1A86, 0x55D4): "CH9102 (bus servo driver boards)",
    (0x10C4, 0xEA60): "Silicon Labs CP210x",
    (0x0483, 0x5740): "STM32 virtual COM port (ROBOTIS OpenCR / OpenRB)",
}

FTDI_VID = 0x0403


def _ensure_sim_handlers() -> None:
    """Let pyserial find ``sim://`` and ``replay://`` in armctl.sim, by name only."""
    if SIM_HANDLER_PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(SIM_HANDLER_PACKAGE)


def is_url(port: str) -> bool:
    return "://" in port


def physical_device(port: str) -> str | None:
    """The serial device behind ``port``: itself for a path, the inner port of a
    ``record://TRACE?port=...`` URL, None for a simulator or trace (no adapter latency)."""
    if not is_url(port):
        return port
    from urllib.parse import parse_qs, urlsplit

    parts = urlsplit(port)
    if parts.scheme.lower() == "record":
        inner = parse_qs(parts.query).get("port", [None])[-1]
        return physical_device(inner) if inner else None
    return None


def open_port(url: str, baudrate: int = 1_000_000) -> Any:
    """Open ``url`` (device path or pyserial URL) as a non-blocking 8N1 port.

    Raises PortBusyError when another process holds the device and CommError for any other
    failure, naming the port and the fix.
    """
    _ensure_sim_handlers()
    # exclusive: a second program on the same device fails at once instead of
    # interleaving its packets with ours (POSIX lock; URLs handle this themselves)
    extra = {} if is_url(url) else {"exclusive": True}
    try:
        port = serial.serial_for_url(url, baudrate=baudrate, timeout=0, **extra)
    except ValueError as exc:  # unknown URL scheme, bad baud rate
        raise CommError(f"cannot open port {url!r}: {exc}", result="port open failed") from None
    except serial.SerialException as exc:
        text = str(exc)
        if "lock" in text.lower() or "busy" in text.lower():
            raise PortBusyError(f"port {url} is in use by another program (close it first): {text}",
                                result="port busy") from None
        hint = ""
        if "Permission denied" in text or "Errno 13" in text:
            hint = " -- " + permission_fix(url)
        elif "No such file" in text or "Errno 2" in text:
            hint = " -- is the adapter plugged in? `armctl ports` lists what is there"
        raise CommError(f"cannot open port {url}: {text}{hint}",
                        result="port open failed") from None
    return port


@dataclass
class PortInfo:
    """One serial port as seen by ``armctl ports``."""

    device: str
    description: str = ""
    vid: int | None = None
    pid: int | None = None
    serial_number: str | None = None
    manufacturer: str | None = None
    adapter: str | None = None
    latency_timer_ms: int | None = None
    readable_writable: bool | None = None
    problems: list[str] = field(default_factory=list)

    @property
    def vid_pid(self) -> str:
        if self.vid is None or self.pid is None:
            return "-"
        return f"{self.vid:04X}:{self.pid:04X}"


def guess_adapter(vid: int | None, pid: int | None, description: str = "") -> str | None:
    if vid is not None and pid is not None and (vid, pid) in ADAPTERS:
        return ADAPTERS[(vid, pid)]
    if vid == FTDI_VID:
        return "FTDI (unknown model)"
    if "u2d2" in description.lower():
        return ADAPTERS[(0x0403, 0x6014)]
    return None


SYSFS_USB_SERIAL = Path("/sys/bus/usb-serial/devices")


def latency_timer_path(device: str, root: Path = SYSFS_USB_SERIAL) -> Path:
    """sysfs file of the FTDI latency timer of ``/dev/ttyUSBn`` (Linux)."""
    return root / Path(os.path.realpath(device)).name / "latency_timer"


def read_latency_timer(device: str, root: Path = SYSFS_USB_SERIAL) -> int | None:
    """The FTDI latency timer in ms, or None when the OS does not expose one."""
    path = latency_timer_path(device, root)
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


def latency_fix(device: str) -> str:
    name = Path(os.path.realpath(device)).name
    return (f"the USB latency timer of {device} is high, so every reply waits for it: set it "
            f"to 1 ms with `echo 1 | sudo tee /sys/bus/usb-serial/devices/{name}/latency_timer`, "
            "or for good "
            "with a udev rule: ACTION==\"add\", SUBSYSTEM==\"usb-serial\", DRIVER==\"ftdi_sio\", "
            "ATTR{latency_timer}=\"1\" (in /etc/udev/rules.d/99-armctl.rules)")


def permission_fix(device: str) -> str:
    if sys.platform.startswith("linux"):
        return (f"no read/write permission on {device}: add yourself to its group with "
                "`sudo usermod -aG dialout $USER` (the group may be `uucp` on Arch), then log out "
                "and back in")
    return f"no read/write permission on {device}: check the driver and the device's permissions"


def inspect_port(info: Any, *, sysfs_root: Path = SYSFS_USB_SERIAL) -> PortInfo:
    """Turn a pyserial ListPortInfo into a PortInfo with the checks ``ports``/``doctor`` show."""
    p = PortInfo(device=info.device, description=info.description or "", vid=info.vid,
                 pid=info.pid, serial_number=info.serial_number, manufacturer=info.manufacturer)
    p.adapter = guess_adapter(p.vid, p.pid, p.description)
    if sys.platform.startswith("linux"):
        p.readable_writable = os.access(p.device, os.R_OK | os.W_OK)
        if not p.readable_writable:
            p.problems.append(permission_fix(p.device))
        if p.vid == FTDI_VID:
            p.latency_timer_ms = read_latency_timer(p.device, sysfs_root)
            if p.latency_timer_ms is not None and p.latency_timer_ms > 1:
                p.problems.append(latency_fix(p.device))
    return p


def list_ports() -> list[PortInfo]:
    """Every serial port the OS reports, sorted by device name."""
    from serial.tools import list_ports as lp

    return sorted((inspect_port(i) for i in lp.comports()), key=lambda p: p.device)
