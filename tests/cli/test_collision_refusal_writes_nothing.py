"""A command refused for a collision is refused before torque: the wire shows no write."""

from __future__ import annotations

import json

from armctl.cli.main import main

WRITES = {"03", "83"}  # WRITE and SYNC WRITE, the instructions that change a servo


def test_a_move_into_an_obstacle_is_refused_with_nothing_written(tmp_path, capsys):
    trace = tmp_path / "wire.jsonl"
    code = main(["move", "so101", "--joints", "0", "0.6", "-0.4", "0.9", "0", "--sim-speed",
                 "max", "--obstacle", "box", "block", "0.06", "0.1", "0.06", "0.35", "0", "0.03",
                 "--trace", str(trace)])
    assert code == 3
    assert "block box" in capsys.readouterr().err
    sent = [json.loads(line)["tx"].split()[4] for line in trace.read_text().splitlines()
            if '"tx"' in line]
    assert sent and not WRITES & set(sent), sorted(set(sent))
