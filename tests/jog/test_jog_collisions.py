"""The jog keeps the arm out of itself and its scene: it stops before contact (the clearance is
kept), says which two shapes, and shows the nearest pair and its gap."""

from __future__ import annotations

import re

import numpy as np

from armctl.clock import SimClock
from armctl.config import load_config
from armctl.jog.controller import JogController
from armctl.jog.keymap import action_for
from armctl.jog.params import JogParams
from armctl.jog.view import pose_text
from armctl.motion.safety import Scene


class _Servos:  # reach every goal at once, and remember them
    label = "SIMULATED"

    def __init__(self, q):
        self.q = np.array(q, dtype=float)
        self.goals: list[np.ndarray] = []

    def read_joints(self):
        return self.q.copy()

    def send_goal(self, q):
        self.q = np.array(q, dtype=float)
        self.goals.append(self.q.copy())

    def idle(self):
        pass

    def read_health(self):
        return []


def test_the_jog_stops_before_an_obstacle_and_shows_the_nearest_pair():
    cfg = load_config("so101")
    scene = Scene(cfg)
    scene.add_box("block", size=(0.08, 0.12, 0.05), center=(0.23, 0.0, 0.025))
    params = JogParams.from_config(cfg, scene=scene)
    servos = _Servos(cfg.poses["home"])
    clock = SimClock()
    c = JogController(cfg.chain, servos, params, clock=clock)
    snap = c.tick()
    assert re.search(r"nearest \w+ \w+( \d+)? / \w+ \w+( \d+)? -?\d+\.\d mm", pose_text(snap))
    down = action_for("d")  # -Z, onto the block
    for _ in range(300):
        c.press(down, clock.now())
        clock.advance(params.period)
        snap = c.tick(clock.now())
    guard = scene.guard
    sent = np.array(servos.goals)
    assert len(sent) > 10  # it did move down
    assert guard.distances(sent).min() >= guard.clearance - 1e-9  # never into the clearance
    assert c.last_refusal is not None and c.last_refusal.code == "COLLISION"
    assert "block box" in c.last_refusal.message and "mm" in c.last_refusal.message
    assert "block box" in pose_text(snap)  # the nearest pair now is the gripper and the block
