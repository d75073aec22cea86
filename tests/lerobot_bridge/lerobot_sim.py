"""Test helper: calibrate a simulated arm the way LeRobot does, through the wire.

LeRobot's procedure for an SO-101 / Koch (its ``calibrate()``): torque off; homing offset 0 and
the position limits opened to 0..4095; the arm held in the middle of its range, where a
homing offset is written so the servo then reports half a turn (Feetech: present = actual -
offset, offset = present - 2047; Dynamixel: present = actual + offset, offset = 2047 -
present); every joint swept by hand while the present positions are read, the full-turn
joints given 0..4095; then homing offset and range written to each servo's registers. This
helper does those register writes over a real bus on the simulated servos, moving the virtual
horns "by hand" (in actual, un-offset ticks) where the user would.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

from armctl.servos import open_bus

HALF_TURN = 2047  # LeRobot: int((resolution - 1) / 2) on a 4096-step servo


def hand_to(sim_bus, servo_id: int, actual: float) -> None:
    """Turn a horn by hand to ``actual`` ticks (before the homing offset)."""
    servo = sim_bus.servo(servo_id)
    offset = servo.get("homing_offset") if servo.table.has("homing_offset") else 0
    if servo.table.protocol in ("sts", "scs"):
        servo.move_by_hand((actual - offset) % servo.table.resolution)
    else:
        servo.move_by_hand(actual + offset)


def lerobot_calibrate(sim_arm, cfg, middle: dict[int, int], sweeps: dict[int, tuple[int, int]],
                      full_turn: tuple[int, ...]) -> dict[str, dict[str, int]]:
    """Run LeRobot's calibration on ``sim_arm`` (ids -> actual ticks); returns its JSON dict,
    keyed by the config's joint names (LeRobot's names for so101 / koch)."""
    names = {sid: name for name, sid in sim_arm.ids.items()}
    ids = sorted(middle)
    feetech = cfg.bus.protocol in ("sts", "scs")
    bus = open_bus(cfg.bus.protocol, sim_arm.url, cfg.bus.baudrate,
                   {sid: sim_arm.bus.servo(sid).table.name for sid in ids})
    try:
        bus.torque(ids, False)
        for sid in ids:
            bus.write_eeprom(sid, "homing_offset", 0, torque_off=True)
            bus.write_eeprom(sid, "min_position_limit", 0, torque_off=True)
            bus.write_eeprom(sid, "max_position_limit", 4095, torque_off=True)
            hand_to(sim_arm.bus, sid, middle[sid])
        present = bus.sync_read("present_position", ids)
        offsets = {sid: (present[sid] - HALF_TURN) if feetech else (HALF_TURN - present[sid])
                   for sid in ids}
        for sid in ids:
            bus.write_eeprom(sid, "homing_offset", offsets[sid], torque_off=True)
        lo = {sid: HALF_TURN for sid in ids}
        hi = dict(lo)
        for sid in ids:  # one joint after the other, as the user sweeps them
            if sid in full_turn:
                continue
            for actual in (*sweeps[sid], middle[sid]):
                hand_to(sim_arm.bus, sid, actual)
                now = bus.sync_read("present_position", ids)
                lo = {i: min(lo[i], now[i]) for i in ids}
                hi = {i: max(hi[i], now[i]) for i in ids}
        for sid in full_turn:
            lo[sid], hi[sid] = 0, 4095
        for sid in ids:
            bus.write_eeprom(sid, "homing_offset", offsets[sid], torque_off=True)
            bus.write_eeprom(sid, "min_position_limit", lo[sid], torque_off=True)
            bus.write_eeprom(sid, "max_position_limit", hi[sid], torque_off=True)
    finally:
        bus.close()
    return {names[sid]: {"id": sid, "drive_mode": 0, "homing_offset": offsets[sid],
                         "range_min": lo[sid], "range_max": hi[sid]} for sid in ids}


# the SO-101 as a user might hold it (actual ticks): the middle pose, then each joint's sweep
SO101_MIDDLE = {1: 3000, 2: 1500, 3: 2600, 4: 900, 5: 2048, 6: 3800}
SO101_SWEEPS = {1: (1900, 4200), 2: (700, 2700), 3: (1500, 3500), 4: (100, 1800),
                6: (3700, 4900)}


@contextlib.contextmanager
def lerobot_calibrated_so101(folder):
    """A simulated SO-101 calibrated by LeRobot's procedure, and its LeRobot JSON in
    ``folder``: yields (cfg, clock, sim_arm, path, data)."""
    from armctl.config import load_config
    from armctl.motion.sim_factory import build_sim_arm
    from armctl.servos.calibration import Calibration
    from armctl.sim import SimClock

    cfg = load_config("so101")
    clock = SimClock()
    sim = build_sim_arm(cfg, Calibration.from_config(cfg), clock)
    try:
        data = lerobot_calibrate(sim, cfg, SO101_MIDDLE, SO101_SWEEPS, full_turn=(5,))
        path = Path(folder) / "follower.json"
        path.write_text(json.dumps(data, indent=4))
        yield cfg, clock, sim, path, data
    finally:
        sim.close()
