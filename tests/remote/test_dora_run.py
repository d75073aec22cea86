"""The example dataflow (a leader and a follower armctl node) under `dora run --stop-after`.
Needs dora-rs and its CLI (the [dora] extra, Python >= 3.11); skipped with its reason otherwise."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("dora", reason="dora-rs is not installed (pip install 'armctl-servos[dora]')")
pytest.importorskip("pyarrow", reason="the dora node sends pyarrow arrays")

from tests.remote.conftest import env

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "dora"
DORA = shutil.which("dora") or str(Path(sys.executable).with_name("dora"))


@pytest.mark.slow
@pytest.mark.skipif(not Path(DORA).exists(), reason="the dora CLI (dora-rs-cli) is not installed")
def test_the_follower_comes_to_the_leader_under_dora_run(tmp_path) -> None:
    e = env()
    e["PATH"] = f"{Path(sys.executable).parent}:{e.get('PATH', '')}"  # this Python runs the nodes
    for name in ("dataflow.yml", "armctl_node.py"):  # dora writes its logs beside the dataflow
        shutil.copy(EXAMPLE / name, tmp_path / name)
    proc = subprocess.run([DORA, "run", str(tmp_path / "dataflow.yml"), "--stop-after", "10s"],
                          capture_output=True, text=True, env=e, cwd=tmp_path, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    final = {m.group(1): [float(x) for x in m.group(2).split(",")] for m in re.finditer(
        r"armctl dora (leader|follower): so101 final joints \[([^\]]+)\] deg", out)}
    assert set(final) == {"leader", "follower"}, out[-3000:]
    assert final["leader"] == pytest.approx([17.2, -45.8, 51.6, 51.6, 11.5], abs=0.3)
    assert final["follower"] == pytest.approx(final["leader"], abs=1.0)  # it came over
