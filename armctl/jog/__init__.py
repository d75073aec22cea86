"""Keyboard jog for armctl: a pure controller, a fixed-rate loop thread and a Textual UI.

* :mod:`armctl.jog.controller` — key intents → limited joint goals (no UI, no thread); its
  parts :mod:`~armctl.jog.inbox`, :mod:`~armctl.jog.settings`, :mod:`~armctl.jog.latch`,
  :mod:`~armctl.jog.reads` and :mod:`~armctl.jog.status`;
* :mod:`armctl.jog.checks` — the limits every goal passes; :mod:`armctl.jog.state` — snapshots;
* :mod:`armctl.jog.loop` — the fixed-rate control thread and its timing statistics;
* :mod:`armctl.jog.jogged_arm` — the small interface the controller drives (:class:`JoggedArm`);
* :mod:`armctl.jog.live_arm` — that interface on an :class:`armctl.arm.Arm`;
* :mod:`armctl.jog.keyjog` — :class:`KeyJog`, the controller and loop without a screen, for
  programs of their own (``armctl.KeyJog``: the LeRobot keyboard teleoperator);
* :mod:`armctl.jog.app` / :mod:`armctl.jog.view` — the Textual screen (needs the ``[tui]`` extra).

Textual is imported only by ``app`` and ``view``, so the controller works without it.
"""

from armctl.jog.controller import JogController
from armctl.jog.jogged_arm import JoggedArm, JointHealth
from armctl.jog.keyjog import KeyJog
from armctl.jog.keymap import KEYMAP, KeyAction, action_for
from armctl.jog.loop import JogLoop, LoopStats
from armctl.jog.params import JogParams
from armctl.jog.state import JogSnapshot, Refusal

__all__ = [
    "KEYMAP",
    "JogController",
    "JogLoop",
    "JogParams",
    "JogSnapshot",
    "JoggedArm",
    "JointHealth",
    "KeyAction",
    "KeyJog",
    "LoopStats",
    "Refusal",
    "action_for",
]
