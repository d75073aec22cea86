"""The jog's status line says why the IK refused a step (the IK's diagnosis), and a key held
against a boundary does not pay for the diagnosis on every tick."""

from __future__ import annotations

import math

import numpy as np

from armctl.config import load_config
from armctl.jog.solver import JogRef, JogSolver
from armctl.kinematics import ik


def test_a_refused_jog_step_says_why_once_per_target(monkeypatch):
    chain = load_config("so101").chain
    solver = JogSolver(chain)
    seed = chain.mid()
    T = chain.fk(seed)
    T[:3, 3] = [0.2, 0.0, 0.1]
    ref = JogRef(np.linalg.solve(chain.base, T), pitch=-math.pi / 2, roll=0.0)  # from below
    calls = []
    real = ik.diagnose
    monkeypatch.setattr(ik, "diagnose", lambda *a, **k: calls.append(1) or real(*a, **k))
    first = solver.solve(ref, seed)
    assert not first.ok and "not at approach pitch -90°" in first.message
    assert "the approach pitch can be" in first.message
    again = solver.solve(ref, seed)
    assert again.message == first.message and len(calls) == 1  # remembered, not recomputed
