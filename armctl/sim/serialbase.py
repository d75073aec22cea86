"""Common base of armctl's pyserial URL ports (sim://, replay://, record://).

None of them has modem lines or an output queue: writes go straight to their target. This
base answers the parts of pyserial's interface that a byte-stream-only port must still
provide (RTS/DTR/break setters, CTS/DSR/RI/CD, output buffer) so that any code written for
``serial.Serial`` works unchanged.
"""

from __future__ import annotations

from serial import SerialBase


class UrlSerialBase(SerialBase):
    """A pyserial port without modem lines or output buffering."""

    is_open: bool  # SerialBase's (pyserial ships no type hints)

    def _reconfigure_port(self) -> None:
        """Settings are read on every call; nothing to push anywhere."""

    def reset_output_buffer(self) -> None:
        """Output is never queued."""

    def flush(self) -> None:
        """Output is never queued; nothing to wait for."""

    @property
    def out_waiting(self) -> int:
        return 0

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return True

    def _update_rts_state(self) -> None:
        pass

    def _update_dtr_state(self) -> None:
        pass

    def _update_break_state(self) -> None:
        pass
