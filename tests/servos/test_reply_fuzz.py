"""Random corrupt replies: whatever comes back, only armctl errors escape (issue 16.3).

A port answers every instruction with random status packets -- well framed with a valid
checksum but the wrong id, error byte or data length, duplicated, truncated, bit-flipped,
garbage, or nothing -- and every multi-servo and single read, write and ping runs on it.
Any exception that is not an ArmctlError fails the test. The seed is fixed: a failure
reproduces.
"""

from __future__ import annotations

import os
import random

import pytest
from servo_helpers import ScriptedPort

from armctl.errors import ArmctlError
from armctl.protocol.framing import frame_v1, frame_v2
from armctl.servos import open_bus

IDS = [1, 2, 3]
FAMILIES = [("dxl2", "XL430-W250"), ("dxl1", "MX-28"), ("dxl1", "AX-12A"),
            ("sts", "STS3215"), ("scs", "SCS0009")]
# rounds of every call per family; ARMCTL_FUZZ_ROUNDS=1000 for a long run
ROUNDS = int(os.environ.get("ARMCTL_FUZZ_ROUNDS", "25"))


class FuzzPort(ScriptedPort):
    """A serial-like port whose every reply is random (mostly plausible) status bytes."""

    def __init__(self, version: int, rng: random.Random):
        super().__init__([])
        self.version, self.rng = version, rng
        self.replies = 0
        self.port = "fuzz://"

    def _status(self) -> bytes:
        r = self.rng
        sid = r.choice([*IDS, r.randrange(0, 256)]) if r.random() < 0.3 else r.choice(IDS)
        err = 0 if r.random() < 0.7 else r.randrange(0, 256)
        data = bytes(r.randrange(256) for _ in range(r.choice([0, 1, 2, 2, 4, 4, 5, 8])))
        if self.version == 2:
            return frame_v2(sid, 0x55, bytes((err,)) + data)
        return frame_v1(sid, err, data)

    def _reply(self) -> bytes:
        r = self.rng
        out = b"".join(self._status() for _ in range(r.choice([0, 1, 1, 2, 3, 3, 4])))
        mangle = r.random()
        if out and mangle < 0.15:  # flip one byte
            buf = bytearray(out)
            buf[r.randrange(len(buf))] ^= 1 << r.randrange(8)
            out = bytes(buf)
        elif out and mangle < 0.25:  # cut short
            out = out[:r.randrange(len(out))]
        elif mangle < 0.3:  # line noise
            out = bytes(r.randrange(256) for _ in range(r.randrange(1, 24))) + out
        return out

    def write(self, data) -> int:
        self.replies += 1
        self.input += self._reply()
        return len(bytes(data))


def _calls(bus, protocol: str):
    yield lambda: bus.sync_read("present_position", IDS)
    yield lambda: bus.read(1, "present_position")
    yield lambda: bus.read_with_status(2, ["present_position", "present_temperature"])
    yield lambda: bus.write(3, "goal_position", 512)
    yield lambda: bus.ping(2)
    yield lambda: bus.health([1])
    yield lambda: bus.recover([2], timeout=0.002)
    yield lambda: bus.verify()
    yield lambda: bus.anyone_there()
    yield lambda: bus.identify_unknown(7)
    if protocol == "dxl2" or bus.model(1).name == "MX-28":
        yield lambda: bus.bulk_read({1: "present_position", 2: "present_temperature",
                                     3: "torque_enable"})
    if protocol == "dxl2":
        yield lambda: bus.fast_sync_read("present_position", IDS)
        yield lambda: bus.broadcast_ping(wait_s=0.0005)
        yield lambda: bus.reboot(3)


@pytest.mark.parametrize("protocol,model", FAMILIES)
def test_only_armctl_errors_escape_random_replies(protocol, model):
    rng = random.Random(f"fuzz-{protocol}-{model}")
    port = FuzzPort(2 if protocol == "dxl2" else 1, rng)
    outcomes = {"ok": 0, "armctl error": 0}
    with open_bus(protocol, port, 1_000_000, dict.fromkeys(IDS, model), timeout=0.0002) as bus:
        calls = list(_calls(bus, protocol))
        for _ in range(ROUNDS):
            for call in calls:
                try:
                    call()
                    outcomes["ok"] += 1
                except ArmctlError:
                    outcomes["armctl error"] += 1
    print(f"\n{protocol} {model}: {port.replies} fuzzed replies, {outcomes['ok']} calls ok, "
          f"{outcomes['armctl error']} armctl errors, nothing else escaped")  # pytest -s
    # both outcomes happen: the fuzzing reaches the decoding, not only the timeouts
    assert outcomes["ok"] > 0 and outcomes["armctl error"] > 0
