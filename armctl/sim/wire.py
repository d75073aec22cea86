"""Device-side wire codecs: find instruction packets in a byte stream, build status packets.

Written from the protocol descriptions (ROBOTIS e-manual Protocol 1.0 / 2.0, FEETECH
FT-SCS), not from the SDKs. A receiver on a real bus sees a stream of bytes, not packets:
``PacketReader.feed`` takes whatever bytes arrived and returns the complete, valid
instruction packets found so far. Anything that fails its checksum / CRC, has an
impossible length or ID, is skipped, exactly as a servo ignores a corrupt packet (it never
answers it). Bytes of an incomplete packet are kept for the next ``feed``, unless a later
complete valid packet shows that the line moved on (a real servo's inter-byte timeout).
"""

from __future__ import annotations

from dataclasses import dataclass

from armctl.errors import ArgumentError
from armctl.protocol.families import family
from armctl.protocol.framing import (
    V1_HEADER,
    V2_HEADER,
    checksum,
    crc16,
    frame_v1,
    frame_v2,
    stuff,
    unstuff,
)

# the instruction codes this side reads: protocol/'s facts, read here as wire.PING, ...
from armctl.protocol.instructions import (  # noqa: F401
    ACTION,
    BROADCAST_ID,
    BULK_READ,
    BULK_WRITE,
    CLEAR,
    FACTORY_RESET,
    FAST_BULK_READ,
    FAST_SYNC_READ,
    INSTRUCTION_NAMES,
    PING,
    READ,
    REBOOT,
    REG_WRITE,
    STATUS_INSTRUCTION,
    SYNC_READ,
    SYNC_WRITE,
    WRITE,
)

# A receiver's buffer is small on real servos; more than this without a valid packet is noise.
_MAX_BUFFER = 4096
# Largest Protocol 2.0 LEN accepted (X-series receive buffers are well below this).
_MAX_V2_LEN = 1024


@dataclass(frozen=True)
class Packet:
    """One instruction (or status) packet: ``code`` is INST (or ERR for a 1.0 status)."""

    version: int
    id: int
    code: int
    params: bytes
    raw: bytes
    valid: bool = True  # False: a well-framed packet whose checksum / CRC is wrong

    @property
    def name(self) -> str:
        return INSTRUCTION_NAMES.get(self.code, f"0x{self.code:02X}")


def protocol_version(protocol: str) -> int:
    """Framing version of an armctl protocol name (its family's ``framing``: 2 for
    "dxl2", 1 for the others)."""
    return family(protocol).framing


def _try_v1(buf: bytes | bytearray, i: int) -> tuple[str, int, Packet | None]:
    """Look for a 1.0 frame at ``i``: ("ok", end, pkt) | ("short", 0, None) | ("bad", 0, None)."""
    n = len(buf)
    if n - i < 4:
        return "short", 0, None
    sid, length = buf[i + 2], buf[i + 3]
    if sid == 0xFF or length < 2:
        return "bad", 0, None
    end = i + 4 + length
    if end > n:
        return "short", 0, None
    body = bytes(buf[i + 2:end - 1])
    if checksum(body) != buf[end - 1]:
        return "corrupt", end, Packet(1, sid, body[2], body[3:], bytes(buf[i:end]), False)
    return "ok", end, Packet(1, sid, body[2], body[3:], bytes(buf[i:end]))


def _try_v2(buf: bytes | bytearray, i: int) -> tuple[str, int, Packet | None]:
    n = len(buf)
    if n - i < 7:
        return "short", 0, None
    if buf[i + 3] != 0x00:
        return "bad", 0, None
    sid = buf[i + 4]
    length = buf[i + 5] | (buf[i + 6] << 8)
    if sid in (0xFD, 0xFF) or length < 3 or length > _MAX_V2_LEN:
        return "bad", 0, None
    end = i + 7 + length
    if end > n:
        return "short", 0, None
    frame = bytes(buf[i:end])
    if crc16(frame[:-2]) != frame[-2] | (frame[-1] << 8):
        payload = unstuff(frame[7:-2])
        return "corrupt", end, Packet(2, sid, payload[0], payload[1:], frame, False)
    payload = unstuff(frame[7:-2])
    return "ok", end, Packet(2, sid, payload[0], payload[1:], frame)


class PacketReader:
    """Incremental receiver for one framing version (1 or 2).

    With ``keep_corrupt`` a complete, well-framed packet whose checksum / CRC is wrong is
    returned too (``valid=False``) and skipped as a whole, for a servo that answers those
    with a checksum / CRC error status; by default such bytes are skipped one at a time.
    """

    def __init__(self, version: int, *, keep_corrupt: bool = False) -> None:
        if version not in (1, 2):
            raise ArgumentError(f"framing version must be 1 or 2, got {version}")
        self.version = version
        self.keep_corrupt = keep_corrupt
        self._header = V2_HEADER[:3] if version == 2 else V1_HEADER
        self._try = _try_v2 if version == 2 else _try_v1
        self._buf = bytearray()

    @property
    def pending(self) -> int:
        """Bytes held back as the start of a packet not yet complete."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget a partial packet (what an inter-byte timeout does on a servo)."""
        self._buf.clear()

    def feed(self, data: bytes) -> list[Packet]:
        """Add received bytes; return every complete valid packet, in order."""
        buf = self._buf
        buf += data
        out: list[Packet] = []
        i = 0
        header = self._header
        while True:
            i = buf.find(header, i)
            if i < 0:
                # keep a trailing FF that may begin the next header
                keep = 1 if buf[-1:] == b"\xff" else 0
                del buf[:len(buf) - keep]
                break
            status, end, pkt = self._try(buf, i)
            if pkt is not None and (status == "ok" or (status == "corrupt" and self.keep_corrupt)):
                out.append(pkt)
                i = end
                continue
            if status in ("bad", "corrupt"):
                i += 1
                continue
            # incomplete: wait for more bytes, unless a later valid packet is already complete
            later = self._later_complete(i + 1)
            if later is None:
                del buf[:i]
                break
            i = later
        if len(buf) > _MAX_BUFFER:
            del buf[:len(buf) - _MAX_BUFFER]
        return out

    def _later_complete(self, start: int) -> int | None:
        buf = self._buf
        j = buf.find(self._header, start)
        while j >= 0:
            if self._try(buf, j)[0] == "ok":
                return j
            j = buf.find(self._header, j + 1)
        return None


# ---------------------------------------------------------------------------------------
# status packets


def status_v1(servo_id: int, error: int, data: bytes = b"") -> bytes:
    """Protocol 1.0 / Feetech status: ``FF FF ID LEN ERR data CHK``."""
    return frame_v1(servo_id, error, data)


def status_v2(servo_id: int, error: int, data: bytes = b"") -> bytes:
    """Protocol 2.0 status: INST 0x55, ERR, data; stuffed, with CRC."""
    return frame_v2(servo_id, STATUS_INSTRUCTION, bytes((error & 0xFF,)) + bytes(data))


def status(version: int, servo_id: int, error: int, data: bytes = b"") -> bytes:
    return status_v2(servo_id, error, data) if version == 2 else status_v1(servo_id, error, data)


def fast_status_v2(blocks: list[tuple[int, int, bytes]]) -> bytes:
    """The single combined status of FAST SYNC/BULK READ (Protocol 2.0, ID 0xFE).

    ``blocks`` = [(error, id, data)]. Layout after INST 0x55: per device ``ERR ID DATA
    CRC_L CRC_H``, where every block's CRC is the running CRC-16 of the packet up to that
    point; the last block's CRC is the packet CRC. The layout follows the SDK's parser
    (the e-manual copy available to us has no section on it): see the fixture notes.
    """
    length = 1 + sum(4 + len(data) for _e, _i, data in blocks)
    packet = bytearray(V2_HEADER + bytes((BROADCAST_ID, length & 0xFF, length >> 8)))
    packet.append(STATUS_INSTRUCTION)
    for k, (error, sid, data) in enumerate(blocks):
        packet += bytes((error & 0xFF, sid & 0xFF)) + bytes(data)
        if k < len(blocks) - 1:
            crc = crc16(bytes(packet))
            packet += bytes((crc & 0xFF, crc >> 8))
    region = bytes(packet[7:])
    if b"\xff\xff\xfd" in region:
        # rare: stuff the region and fix LEN (intermediate CRCs stay over unstuffed bytes)
        region = stuff(region)
        length = len(region) + 2
        packet = bytearray(V2_HEADER + bytes((BROADCAST_ID, length & 0xFF, length >> 8))) + region
    crc = crc16(bytes(packet))
    return bytes(packet) + bytes((crc & 0xFF, crc >> 8))
