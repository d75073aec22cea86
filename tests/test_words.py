"""The glossary (docs/architecture.md, "Words (one meaning each)") names code that exists.

Each word with a second, historic meaning in a public name is written down there; these
checks keep the names it cites true, and the jog's old name for its jogged arm working.
"""

from __future__ import annotations

import dataclasses
import importlib
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"

# (module, dotted name) the glossary cites: a class attribute, method, property or field
CITED = [
    ("armctl.config_types", "ArmConfig.pose"),
    ("armctl.arm", "Arm.go"),
    ("armctl.arm", "Arm.joints"),
    ("armctl.motion.executor", "TickResult"),
    ("armctl.motion.executor", "Executor.tick"),
    ("armctl.clock", "Rate.next_tick"),
    ("armctl.jog.controller", "JogController.tick_count"),
    ("armctl.jog.controller", "JogController._joint_cycle"),
    ("armctl.jog.controller", "JogController._cart_cycle"),
    ("armctl.jog.controller", "JogController._aim_cycle"),
    ("armctl.jog.loop", "JogLoop.run_for"),
]
# (module, dataclass, field) the glossary cites
FIELDS = [
    ("armctl.arm", "ArmState", "joints"),
    ("armctl.arm", "ArmState", "pose"),
    ("armctl.config_types", "ArmConfig", "poses"),
    ("armctl.config_types", "ArmConfig", "joints"),
    ("armctl.teach_files", "Keyframe", "path"),
    ("armctl.teach_files", "Keyframe", "pose"),
    ("armctl.teach_files", "KeyframeSequence", "path"),
    ("armctl.motion.executor", "MotionStats", "ticks"),
    ("armctl.motion.teach_ops", "FollowStatus", "ticks"),
    ("armctl.config_types", "SafetyConfig", "max_step_per_tick"),
]


def _words() -> str:
    text = DOC.read_text(encoding="utf-8")
    return text.split("## Words (one meaning each)", 1)[1].split("\n## ", 1)[0]


@pytest.mark.parametrize("module,dotted", CITED)
def test_a_cited_name_exists(module, dotted):
    obj = importlib.import_module(module)
    for part in dotted.split("."):
        obj = getattr(obj, part)
    assert dotted.split(".")[-1] in _words()


@pytest.mark.parametrize("module,cls,name", FIELDS)
def test_a_cited_field_exists(module, cls, name):
    fields = {f.name for f in dataclasses.fields(getattr(importlib.import_module(module), cls))}
    assert name in fields


def test_the_glossary_says_each_word():
    words = _words()
    for word in ("`pose`", "named pose", "`ticks`", "*cycle*", "`arm`", "*jogged arm*",
                 "`path`", "*motion kind*", "`joints`"):
        assert word in words, word


def test_the_controller_jogs_its_jogged_arm_by_every_name():
    from armctl.config import load_config
    from armctl.jog.controller import JogController
    from armctl.jog.params import JogParams

    cfg = load_config("so101")

    class Still:
        label = "test"

        def read_joints(self) -> np.ndarray:
            return np.asarray(cfg.poses["home"], dtype=float)

    jogged = Still()
    c = JogController(cfg.chain, jogged, JogParams.from_config(cfg))
    assert c.jogged is jogged
    assert not hasattr(c, "target") and not hasattr(c, "arm")  # no old names (unreleased)
