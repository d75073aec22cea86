"""The example scripts run against the simulator (stepped clock here, real time by default)."""

from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np
import pytest

from armctl.clock import SimClock

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _main(name):
    return runpy.run_path(str(EXAMPLES / name))["main"]


def test_every_example_has_a_test():
    assert {p.name for p in EXAMPLES.glob("*.py")} == {
        "pick_and_place.py", "draw_square.py", "record_replay.py"}


def test_draw_square_stays_on_its_edges(capsys):
    worst = _main("draw_square.py")(clock=SimClock())
    assert worst < 0.002
    assert "square of 6 cm drawn" in capsys.readouterr().out


def test_pick_and_place_ends_home(capsys):
    _main("pick_and_place.py")(clock=SimClock())
    out = capsys.readouterr().out
    assert "done, tool back home" in out


def test_record_replay_reproduces_the_motion(capsys):
    err = _main("record_replay.py")(clock=SimClock())
    assert err < np.radians(1.0)
    assert "worst joint difference" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["pick_and_place.py", "draw_square.py", "record_replay.py"])
def test_examples_default_to_the_simulator(name):
    text = (EXAMPLES / name).read_text()
    assert 'def main(port: str = "sim"' in text and '__name__ == "__main__"' in text
