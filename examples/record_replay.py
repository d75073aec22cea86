"""Teach by hand, then replay: record a motion with torque off and play it back.

On a real arm you move the arm yourself while it records. On the simulator (the default:
``python examples/record_replay.py``) nobody can, so this script plays the hand: it turns
the simulated servos itself while recording, exactly as a hand would.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

from armctl import Arm


def hand_motion(t: float) -> np.ndarray:
    """Joint offsets (rad) from home that the 'hand' makes over 3 s: a smooth wave that swings
    the arm aside and lifts it with the wrist tilted up (curling the wrist down as well would
    fold the gripper back into the shoulder, which the collision guard rightly refuses)."""
    s = min(t / 3.0, 1.0)
    w = 0.5 - 0.5 * math.cos(2 * math.pi * s)  # starts and ends at rest, like a hand
    return np.array([0.5 * w, -0.2 * w, 0.3 * w, -0.3 * math.sin(math.pi * s) ** 2, 0.0])


def record_and_replay(arm: Arm, path: Path, seconds: float = 3.0) -> float:
    """Record ``seconds`` s, replay at normal speed; returns the worst joint error (rad)."""
    home = np.asarray(arm.cfg.poses["home"], dtype=float)
    joints = [arm.driver.cal[name] for name in arm.names]

    def simulated_hand(k: int, t: float, q: np.ndarray) -> None:
        if arm.simulated:  # a real arm is moved by your hand instead
            for j, v in zip(joints, home + hand_motion(t)):
                arm.sim.bus.move_by_hand(j.servo_id, j.calibration.ticks_unclamped(float(v)))

    print(f"recording {seconds:.0f} s to {path} (torque off: move the arm by hand)")
    # force: your hand (here the simulated one) holds the raised arm as torque goes off
    rec = arm.record(path, rate_hz=50, duration=seconds, on_sample=simulated_hand, force=True)
    print(f"recorded {len(rec)} samples; replaying")
    arm.torque(True)                       # goal = present first: nothing jumps
    arm.home()                             # start elsewhere: play approaches slowly
    seen = []
    arm.on_tick = lambda res: seen.append(res.present)
    arm.play(rec, speed=1.0)
    arm.on_tick = None
    played = np.array(seen[-len(rec):])
    return float(np.max(np.abs(played - rec.q[-len(played):])))


def main(port: str = "sim", **open_kwargs) -> float:
    with tempfile.TemporaryDirectory() as tmp, Arm.open("so101", port=port,
                                                       **open_kwargs) as arm:
        err = record_and_replay(arm, Path(tmp) / "demo.jsonl")
        print(f"replayed; worst joint difference from the recording: {math.degrees(err):.2f} deg")
    return err


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--port", default="sim", help="'sim' (default) or a serial device")
    main(ap.parse_args().port)
