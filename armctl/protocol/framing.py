"""Checksums, CRC-16, byte stuffing and frame assembly: what both wire sides compute.

Pure functions on bytes. Written from the protocol descriptions:

* Dynamixel Protocol 1.0 and Feetech (STS/SCS): ``FF FF ID LEN INST/ERR P.. CHK`` with
  ``CHK = ~(ID + LEN + INST + sum(P)) & 0xFF`` and ``LEN = len(P) + 2``.
* Dynamixel Protocol 2.0: ``FF FF FD 00 ID LEN_L LEN_H INST P.. CRC_L CRC_H``. CRC-16 with
  polynomial 0x8005, initial value 0, no reflection, no final XOR (CRC-16/BUYPASS; check
  value 0xFEE8 for ``b"123456789"``), over every byte from the first FF to the last
  parameter of the *stuffed* packet. Byte stuffing inserts an extra FD after every
  ``FF FF FD`` in the INST+parameter region; LEN counts the stuffed bytes plus the CRC.
"""

from __future__ import annotations

V1_HEADER = b"\xff\xff"
V2_HEADER = b"\xff\xff\xfd\x00"

_PATTERN = b"\xff\xff\xfd"


def checksum(data: bytes) -> int:
    """Protocol 1.0 / Feetech checksum over ID..last parameter (header excluded)."""
    return ~sum(data) & 0xFF


def _crc_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data: bytes, crc: int = 0) -> int:
    """CRC-16/BUYPASS (poly 0x8005, init 0, MSB first, no final XOR) of ``data``.

    ``crc`` continues a running value, so a CRC can be computed over pieces.
    """
    table = _CRC_TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[((crc >> 8) ^ byte) & 0xFF]
    return crc


def stuff(data: bytes) -> bytes:
    """Insert FD after every ``FF FF FD`` (Protocol 2.0 byte stuffing)."""
    if _PATTERN not in data:
        return bytes(data)
    return bytes(data).replace(_PATTERN, _PATTERN + b"\xfd")


def unstuff(data: bytes) -> bytes:
    """Remove the FD that stuffing put after every ``FF FF FD`` (inverse of :func:`stuff`)."""
    data = bytes(data)
    if _PATTERN + b"\xfd" not in data:
        return data
    # Non-overlapping left-to-right replacement is the exact inverse: FF FF FD cannot
    # overlap itself (FD is not FF), and an inserted FD can never begin a new pattern.
    return data.replace(_PATTERN + b"\xfd", _PATTERN)


def frame_v1(servo_id: int, code: int, params: bytes = b"") -> bytes:
    """A Protocol 1.0 / Feetech packet: ``code`` is INST (instruction) or ERR (status)."""
    body = bytes((servo_id & 0xFF, len(params) + 2, code & 0xFF)) + bytes(params)
    return V1_HEADER + body + bytes((checksum(body),))


def frame_v2(servo_id: int, code: int, params: bytes = b"") -> bytes:
    """A Protocol 2.0 packet with stuffing, LEN and CRC.

    For an instruction ``code`` is INST and ``params`` the parameters; for a status packet
    pass ``code=instructions.STATUS_INSTRUCTION`` and ``params = bytes([err]) + data``.
    """
    payload = stuff(bytes((code & 0xFF,)) + bytes(params))
    length = len(payload) + 2
    head = V2_HEADER + bytes((servo_id & 0xFF, length & 0xFF, length >> 8))
    packet = head + payload
    crc = crc16(packet)
    return packet + bytes((crc & 0xFF, crc >> 8))


def v1_valid(packet: bytes) -> bool:
    """True when ``packet`` is exactly one well-formed Protocol 1.0 / Feetech frame."""
    if len(packet) < 6 or packet[:2] != V1_HEADER or packet[3] != len(packet) - 4:
        return False
    return checksum(packet[2:-1]) == packet[-1]


def v2_valid(packet: bytes) -> bool:
    """True when ``packet`` is exactly one well-formed Protocol 2.0 frame (CRC checked)."""
    if len(packet) < 10 or packet[:4] != V2_HEADER:
        return False
    if packet[5] | (packet[6] << 8) != len(packet) - 7:
        return False
    return crc16(packet[:-2]) == packet[-2] | (packet[-1] << 8)


def to_hex(data: bytes | None) -> str | None:
    """Bytes -> "FF FF FD ..." (the fixtures' hex format); None stays None."""
    if data is None:
        return None
    return " ".join(f"{b:02X}" for b in bytes(data))


def from_hex(text: str | None) -> bytes | None:
    """"FF FF FD ..." -> bytes; None stays None; "" is b""."""
    if text is None:
        return None
    return bytes.fromhex(text)


def split_frames(data: bytes, version: int) -> list[bytes]:
    """Split concatenated frames by their LEN fields (``version`` 1 or 2).

    No checksum validation; raises ValueError when the bytes do not start with a header
    or end in the middle of a frame. Meant for fixtures and traces, not for noisy lines.
    """
    data = bytes(data)
    frames: list[bytes] = []
    i = 0
    while i < len(data):
        if version == 2:
            if data[i:i + 4] != V2_HEADER or i + 7 > len(data):
                raise ValueError(f"no Protocol 2.0 header at byte {i}")
            end = i + 7 + (data[i + 5] | (data[i + 6] << 8))
        else:
            if data[i:i + 2] != V1_HEADER or i + 4 > len(data):
                raise ValueError(f"no Protocol 1.0 header at byte {i}")
            end = i + 4 + data[i + 3]
        if end > len(data):
            raise ValueError(f"frame at byte {i} is truncated")
        frames.append(data[i:end])
        i = end
    return frames
