"""The simulated bus: virtual servos that speak the real bytes.

Device side of the wire. Knows packets and control tables (``armctl.protocol``), never
the host-side bus classes (``armctl.servos``) nor configs (``armctl.config``).

    from armctl.sim import SimBus, register_bus
    bus = SimBus("dxl2")                      # stepped SimClock by default
    bus.add_servo(1, "XL430-W250")
    register_bus("arm", bus)                  # serial.serial_for_url("sim://arm")

Importing this package adds ``"armctl.sim"`` to ``serial.protocol_handler_packages``, so
``sim://`` (``protocol_sim.py``), ``replay://`` (``protocol_replay.py``) and
``record://`` (``protocol_record.py``) URLs open.
"""

import serial

from armctl.clock import RealTimeClock, SimClock
from armctl.sim.bus import Reply, SimBus
from armctl.sim.faults import Faults
from armctl.sim.port import SimSerial, get_bus, register_bus, unregister_bus
from armctl.sim.sdk import sdk_port_handler
from armctl.sim.servo import VirtualServo
from armctl.sim.trace import TraceRecorder, load_exchanges

if "armctl.sim" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("armctl.sim")

__all__ = [
    "Faults",
    "RealTimeClock",
    "Reply",
    "SimBus",
    "SimClock",
    "SimSerial",
    "TraceRecorder",
    "VirtualServo",
    "get_bus",
    "load_exchanges",
    "register_bus",
    "sdk_port_handler",
    "unregister_bus",
]
