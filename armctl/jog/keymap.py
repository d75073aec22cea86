"""Keys → jog actions: the key map as data, shared by the TUI, its help screen and the tests.

Key names are Textual's (``"q"``, ``"Q"`` for Shift+q, ``"shift+up"``, ``"pageup"``, ``"plus"``,
``"left_square_bracket"`` ...). Upper case letters and Shift+arrows mean *coarse*.

Cartesian axes are numbered 0..5 = X, Y, Z, roll, pitch, yaw. In joint mode the same six letter
pairs jog joints 1..6, the arrows jog the selected joint and ``1``..``9`` select one.
"""

from __future__ import annotations

from dataclasses import dataclass

AXIS_NAMES = ("X", "Y", "Z", "roll", "pitch", "yaw")

# letter pairs (+, -) per Cartesian axis (Pilz key_teleop layout: one keyboard column per axis)
_PAIRS = (("q", "a"), ("w", "s"), ("e", "d"), ("u", "j"), ("i", "k"), ("o", "l"))

# arrows / page keys → (axis, sign) in Cartesian mode (MoveIt keyboard demo style: up = +X,
# left = +Y, PgUp = +Z); in joint mode up/right = +, down/left = - on the selected joint.
_ARROWS = {"up": (0, +1), "down": (0, -1), "left": (1, +1), "right": (1, -1),
           "pageup": (2, +1), "pagedown": (2, -1)}
_ARROW_JOINT_SIGN = {"up": +1, "right": +1, "down": -1, "left": -1}


@dataclass(frozen=True)
class KeyAction:
    """One thing a key asks for.

    ``kind`` is one of: ``move`` (``axis`` 0..5, ``sign`` ±1: a Cartesian axis in Cartesian mode,
    joint ``axis`` in joint mode), ``arrow`` (``axis``/``sign`` as in Cartesian mode; in joint mode
    it jogs the selected joint with ``sign``), ``select`` (joint index ``axis``), ``mode``,
    ``frame``, ``stepmode``, ``speed`` (``sign``), ``stepsize`` (``sign``), ``gripper`` (``sign``:
    +1 open, -1 close), ``home``, ``park``, ``stop``, ``resume``, ``torque``, ``confirm``,
    ``help``, ``quit``. Front ends without keys (the browser panel) also send ``aim``
    (``value``: a base-frame TCP pose, 16 floats row by row, m: follow it while the aims keep
    coming), ``aim_end``, ``joints`` (``value``: a joint goal, rad / m), ``set_speed`` and
    ``set_gripper`` (``value``: one fraction 0..1) and ``halt`` (hold, not latched).
    """

    kind: str
    axis: int = -1
    sign: int = 0
    coarse: bool = False
    value: tuple[float, ...] | None = None

    @property
    def is_motion(self) -> bool:
        return self.kind in ("move", "arrow")


def _build() -> dict[str, KeyAction]:
    table: dict[str, KeyAction] = {}
    for axis, (plus, minus) in enumerate(_PAIRS):
        table[plus] = KeyAction("move", axis, +1)
        table[minus] = KeyAction("move", axis, -1)
        table[plus.upper()] = KeyAction("move", axis, +1, coarse=True)
        table[minus.upper()] = KeyAction("move", axis, -1, coarse=True)
    for key, (axis, sign) in _ARROWS.items():
        table[key] = KeyAction("arrow", axis, sign)
        table[f"shift+{key}"] = KeyAction("arrow", axis, sign, coarse=True)
    table["semicolon"] = KeyAction("arrow", 2, +1)  # MoveIt demo: ; and . are ±Z
    table["full_stop"] = KeyAction("arrow", 2, -1)
    for i in range(1, 10):
        table[str(i)] = KeyAction("select", i - 1)
    table.update({
        "tab": KeyAction("mode"),
        "t": KeyAction("frame"),
        "c": KeyAction("stepmode"),
        "plus": KeyAction("speed", sign=+1),
        "equals_sign": KeyAction("speed", sign=+1),  # + without Shift on most layouts
        "minus": KeyAction("speed", sign=-1),
        "left_square_bracket": KeyAction("stepsize", sign=-1),
        "right_square_bracket": KeyAction("stepsize", sign=+1),
        "z": KeyAction("gripper", sign=-1),
        "x": KeyAction("gripper", sign=+1),
        "Z": KeyAction("gripper", sign=-1, coarse=True),
        "X": KeyAction("gripper", sign=+1, coarse=True),
        "h": KeyAction("home"),
        "p": KeyAction("park"),
        "space": KeyAction("stop"),
        "r": KeyAction("resume"),
        "exclamation_mark": KeyAction("torque"),
        "y": KeyAction("confirm"),
        "question_mark": KeyAction("help"),
        "ctrl+c": KeyAction("quit"),
        "ctrl+q": KeyAction("quit"),
    })
    return table


KEYMAP: dict[str, KeyAction] = _build()


def action_for(key: str) -> KeyAction | None:
    """The action bound to Textual key name ``key``, or None for an unbound key."""
    return KEYMAP.get(key)


def arrow_joint_sign(action: KeyAction) -> int:
    """In joint mode an arrow jogs the selected joint: up/right = +1, down/left = -1."""
    for key, (axis, sign) in _ARROWS.items():
        if (axis, sign) == (action.axis, action.sign):
            return _ARROW_JOINT_SIGN.get(key, sign)
    return action.sign


HELP_LINE = ("q/a w/s e/d XYZ · u/j i/k o/l roll/pitch/yaw · Shift coarse · Tab joints · "
             "t frame · c step · ? help\n"
             "+/- speed · [ ] size · z/x grip · h/p home/park · Space STOP · r resume · ! torque · "
             "^Q quit")

HELP_TEXT = """\
Cartesian mode                          Joint mode (Tab)
  q / a   +X / -X  (arm frame: reach)     1..9       select joint
  w / s   +Y / -Y  (arm frame, <6 DOF:    arrows     jog the selected joint
                    swing the base)       q/a .. o/l jog joints 1..6
  e / d   +Z / -Z
  u / j   +roll / -roll                 Anywhere
  i / k   +pitch / -pitch                 Space  STOP (latched)   r  resume
  o / l   +yaw / -yaw (6-DOF arms)        h / p  home / park (confirm with y)
  arrows  ±X ±Y, PgUp/PgDn ±Z             !      torque off (confirm) / on
  Shift   coarse (big step, fast)         z / x  gripper close / open
                                          ?      this help
Tap = one step; hold = glide at the set speed (stops 150 ms after the last key repeat).
t cycles the frame base -> arm (yaw-aligned) -> tool; c toggles step / continuous;
+/- change speed (capped by the config's jog.speed_cap); [ ] change the step size.
Ctrl+C or Ctrl+Q quits safely: motion stops and the config's exit policy runs
(a second Ctrl+C while parking holds the arm where it is and quits).
"""
