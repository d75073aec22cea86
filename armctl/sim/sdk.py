"""Open the official SDKs' PortHandler on a ``sim://`` or ``replay://`` URL.

``PortHandler.openPort()`` in both ``dynamixel_sdk`` and ``scservo_sdk`` ends in
``serial.Serial(port=name, ...)``, which only opens device files, never URLs. Everything
else in the SDKs (PacketHandler, GroupSyncRead/Write, GroupBulkRead/Write) talks through
``port_handler.ser`` alone. So the honest, minimal way is a PortHandler subclass whose
only change is *how the serial object is created*: ``serial.serial_for_url`` instead of
``serial.Serial``, with exactly the settings the SDK itself uses (8N1, timeout 0). Every
byte still goes through the SDK's own code, unmodified.

For programs you cannot change (the SDKs' example scripts), use the pty bridge instead:
``armctl sim serve CONFIG`` prints a device path that plain ``serial.Serial`` opens.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any  # Any: the vendor SDKs' PortHandler and modules (untyped)

import serial

from armctl.errors import ArgumentError

_CLASS_CACHE: dict[int, type] = {}


def _url_port_handler_class(sdk_module: ModuleType) -> type:
    base = sdk_module.PortHandler
    cls = _CLASS_CACHE.get(id(base))
    if cls is not None:
        return cls

    def setupPort(self: Any, cflag_baud: int) -> bool:  # the SDK's method name, on its class
        if self.is_open:
            self.closePort()
        self.ser = serial.serial_for_url(self.port_name, baudrate=self.baudrate,
                                         bytesize=serial.EIGHTBITS, timeout=0)
        self.is_open = True
        self.ser.reset_input_buffer()
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0  # ms per byte, as the SDK
        return True

    cls = type(f"Url{base.__name__}", (base,), {
        "setupPort": setupPort,
        "__doc__": f"{base.__module__}.PortHandler that opens pyserial URLs (sim://, replay://).",
    })
    _CLASS_CACHE[id(base)] = cls
    return cls


def sdk_port_handler(sdk_module: ModuleType, url: str, baudrate: int = 1_000_000,
                     *, open_port: bool = True) -> Any:
    """A PortHandler of ``sdk_module`` (``dynamixel_sdk`` or ``scservo_sdk``) on ``url``.

    Opened at ``baudrate`` unless ``open_port`` is False. Raises ``serial.SerialException``
    when the URL cannot be opened, ArgumentError (a ValueError) when the SDK refuses the
    baud rate.
    """
    import armctl.sim  # noqa: F401  (registers the sim:// and replay:// URL handlers)

    handler = _url_port_handler_class(sdk_module)(url)
    if open_port:
        handler.baudrate = baudrate
        if not handler.openPort():
            raise ArgumentError(f"{sdk_module.__name__}.PortHandler refuses {baudrate} bit/s")
    return handler
