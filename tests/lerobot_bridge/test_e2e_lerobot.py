"""End to end with LeRobot's own commands on the simulator (when LeRobot is installed).

`lerobot-teleoperate` and `lerobot-record` run as a user would type them, with the armctl
plugins on two simulated SO-101s served on pseudo-terminals (tools/lerobot_e2e.py does the
work and prints the numbers: run it by hand to see them). HF_HOME, HF_LEROBOT_HOME and
HF_LEROBOT_CALIBRATION point into the test's temporary folder, so nothing is written to the
user's home. Timing numbers are printed, never asserted (the machine's speed is not a test).
"""

from __future__ import annotations

import importlib.metadata
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("lerobot", reason="LeRobot is not installed in this Python (it needs "
                    "Python >= 3.12 and torch; see integrations/lerobot/README.md)")


def _installed(dist: str) -> bool:
    try:
        importlib.metadata.distribution(dist)
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not (_installed("lerobot_robot_armctl")
                            and _installed("lerobot_teleoperator_armctl")),
                       reason="the armctl LeRobot plugins are not installed next to LeRobot "
                       "(pip install -e integrations/lerobot/lerobot_robot_armctl "
                       "-e integrations/lerobot/lerobot_teleoperator_armctl)"),
    pytest.mark.skipif(sys.platform == "win32", reason="the simulator's ptys need POSIX"),
]

TOOL = Path(__file__).resolve().parents[2] / "tools" / "lerobot_e2e.py"


def _has_cli(mode: str) -> bool:
    """Whether LeRobot's ``lerobot-<mode>`` command is there (beside this Python or on PATH)."""
    exe = Path(sys.executable).with_name(f"lerobot-{mode}")
    return exe.exists() or shutil.which(f"lerobot-{mode}") is not None


def _needs_cli(mode: str):
    return pytest.mark.skipif(not _has_cli(mode), reason=f"lerobot-{mode} is not on PATH")


def _run(mode: str, folder: Path) -> dict:
    proc = subprocess.run([sys.executable, str(TOOL), mode, "--seconds", "10", "--keep",
                           str(folder)], capture_output=True, text=True, timeout=600)
    print(proc.stdout)
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["exit_code"] == 0, (folder / f"{mode}.log").read_text()[-3000:]
    return summary


@_needs_cli("teleoperate")
def test_lerobot_teleoperate_drives_the_follower_to_the_leader(tmp_path):
    s = _run("teleoperate", tmp_path)
    assert s["leader_moved_deg"] > 5.0  # the hand really moved the leader
    assert s["max_follower_error_deg"] < 1.0
    assert s["armctl_cycles"] > 0


@_needs_cli("record")
def test_lerobot_record_writes_a_local_dataset(tmp_path):
    s = _run("record", tmp_path)
    assert s["dataset_episodes"] == 1 and s["dataset_frames"] > 0
    assert {"action", "observation.state"} <= set(s["dataset_features"])
    info = json.loads((tmp_path / "dataset" / "meta" / "info.json").read_text())
    names = info["features"]["action"]["names"]
    assert names[:2] == ["shoulder_pan.pos", "shoulder_lift.pos"] and "gripper.pos" in names
    assert s["max_follower_error_deg"] < 1.0
