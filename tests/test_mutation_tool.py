"""tools/mutation.py reads mutmut's verdicts right: the score it prints and the survivors it
sends back for a second run."""

from __future__ import annotations

import importlib.util
from pathlib import Path

TOOL = Path(__file__).resolve().parents[1] / "tools" / "mutation.py"
spec = importlib.util.spec_from_file_location("armctl_mutation_tool", TOOL)
tool = importlib.util.module_from_spec(spec)
spec.loader.exec_module(tool)

LINES = """
    armctl.kinematics.ik.numeric.x_attempt_ccd__mutmut_1: killed
    armctl.kinematics.ik.numeric.x_attempt_ccd__mutmut_2: survived
    armctl.kinematics.ik.numeric.xǁAttemptǁok__mutmut_3: timeout
    armctl.kinematics.trajectory.x_line_poses__mutmut_7: survived
    armctl.kinematics.trajectory.x_line_poses__mutmut_8: no tests
    armctl.kinematics.trajectory.x_line_poses__mutmut_9: not checked
""".splitlines()


def test_scores_count_timeouts_as_killed_and_leave_unrun_mutants_out():
    per = tool.score(LINES)
    assert set(per) == {"armctl.kinematics.ik.numeric", "armctl.kinematics.trajectory"}
    row = tool._row("numeric", per["armctl.kinematics.ik.numeric"]).split()
    # tested, killed (timeouts included), timeouts, survived, no tests, score %
    assert row[1:] == ["3", "2", "1", "1", "0", "66.7"]
    row = tool._row("trajectory", per["armctl.kinematics.trajectory"]).split()
    assert row[1:] == ["2", "0", "0", "1", "1", "0.0"]


def test_survivors_to_rerun_are_the_survived_ones_matching_a_glob():
    both = ["armctl.kinematics.ik.numeric.x_attempt_ccd__mutmut_2",
            "armctl.kinematics.trajectory.x_line_poses__mutmut_7"]
    assert tool.survivors_to_rerun(LINES, []) == both
    assert tool.survivors_to_rerun(LINES, ["*trajectory*"]) == both[1:]
    assert tool.survivors_to_rerun(LINES, ["*solve*"]) == []
