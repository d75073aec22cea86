"""``armctl check``: the nearest pairs of shapes at a joint vector (text and --json), exit 3 in
collision; ``--obstacle`` for check and the arm commands, refused before anything is written."""

from __future__ import annotations

import json

from armctl.cli.main import main

BLOCK = ["--obstacle", "box", "block", "0.1", "0.1", "0.1", "0.23", "0", "0.05"]


def test_check_prints_the_nearest_pairs_with_units(capsys):
    assert main(["check", "so101", "--pose", "home"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("so101: clear (clearance 1.0 mm), nearest pairs:")
    assert len([ln for ln in out.splitlines() if ln.rstrip().endswith(" mm")]) == 5


def test_check_json_says_not_clear_and_names_the_obstacle(capsys):
    assert main(["check", "so101", "--pose", "home", "--json", *BLOCK]) == 3
    doc = json.loads(capsys.readouterr().out)
    assert doc["clear"] is False and doc["clearance"] == 0.001
    assert doc["pairs"][0]["b"] == "block box" and doc["pairs"][0]["distance"] < 0


def test_an_obstacle_inside_the_base_is_refused_naming_the_rule(capsys):
    rc = main(["check", "so101", "--pose", "home", "--obstacle", "sphere", "s", "30mm", "0", "0",
               "0.03"])
    assert rc == 2
    assert "obstacle 's' is inside the base" in capsys.readouterr().err


def test_move_through_an_obstacle_is_refused_before_moving(capsys):
    rc = main(["move", "so101", "--joints", "0", "0.6", "-0.4", "0.9", "0", "--sim-speed", "max",
               "--obstacle", "box", "block", "0.06", "0.1", "0.06", "0.35", "0", "0.03"])
    assert rc == 3
    err = capsys.readouterr().err
    assert "planned motion refused: " in err and "block box at t = " in err
