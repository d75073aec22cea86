"""Text of the jog screen, from a :class:`~armctl.jog.controller.JogSnapshot`: pure functions.

The pose line is a small contract (scripts and tests parse it)::

    POSE base  X 212.4 Y 0.0 Z 148.9 mm  roll 0.0 pitch -12.5 yaw 17.0 deg

i.e. ``X <mm> Y <mm> Z <mm>`` (one decimal, single spaces) of the TCP in the base frame, then
roll / pitch / yaw in degrees (R = Rz(yaw) Ry(pitch) Rx(roll)).
"""

from __future__ import annotations

import math
import re

import numpy as np
from rich.text import Text

from armctl.jog.jogged_arm import REMOTE_LABEL, SIMULATED_LABEL
from armctl.jog.keymap import AXIS_NAMES, HELP_LINE
from armctl.jog.state import JogSnapshot
from armctl.kinematics.spatial import matrix_to_rpy

POSE_RE = re.compile(r"X (-?\d+\.\d) Y (-?\d+\.\d) Z (-?\d+\.\d) mm +roll (-?\d+\.\d) "
                     r"pitch (-?\d+\.\d) yaw (-?\d+\.\d)")
BAR_WIDTH = 21
TABLE_NEAR_MM = 1.0  # the TCP this close to the table plane shows AT TABLE
NEAR_FRACTION = 0.1  # a joint within this fraction of its range from a soft limit shows yellow


def pose_line(T: np.ndarray) -> str:
    """The one-line TCP pose: ``X <mm> Y <mm> Z <mm> mm  roll <deg> pitch <deg> yaw <deg> deg``
    (a contract for scripts: roll-pitch-yaw about the fixed axes; the approach pitch is shown
    apart, labelled "approach pitch")."""
    x, y, z = (_r1(v * 1000.0) for v in T[:3, 3])
    r, p, w = (_r1(_wrap_deg(math.degrees(v))) for v in matrix_to_rpy(T[:3, :3]))
    return f"X {x} Y {y} Z {z} mm  roll {r} pitch {p} yaw {w} deg"


def parse_pose_line(text: str) -> tuple[float, ...] | None:
    """(x, y, z mm, roll, pitch, yaw deg) from the first pose line found in ``text``, or None."""
    m = POSE_RE.search(text)
    return tuple(float(g) for g in m.groups()) if m else None


def _wrap_deg(a: float) -> float:
    """Angle in (-180, 180] after rounding to 0.1°, so ±180 does not flicker in sign."""
    a = round(a, 1)
    return 180.0 if a <= -180.0 else a


def _r1(v: float) -> str:
    s = f"{v:.1f}"
    return "0.0" if s == "-0.0" else s


def joint_value(v: float, jtype: str) -> str:
    """A joint value for the table: degrees, or mm for a prismatic joint."""
    return f"{v * 1000:7.1f}mm" if jtype == "prismatic" else f"{math.degrees(v):7.1f}°"


def limit_level(v: float, lo: float, hi: float) -> str:
    """"ok", "near" (within 10 % of the range of a soft limit) or "at" (on / past it)."""
    span = hi - lo
    room = min(v - lo, hi - v)
    if room <= 1e-3 * span:
        return "at"
    if room <= NEAR_FRACTION * span:
        return "near"
    return "ok"


def limit_bar(v: float, lo: float, hi: float, width: int = BAR_WIDTH) -> str:
    """``[····█·····]``: where ``v`` sits between the soft limits ``lo`` and ``hi``."""
    f = 0.0 if hi <= lo else (v - lo) / (hi - lo)
    i = min(max(round(f * (width - 1)), 0), width - 1)
    return "[" + "·" * i + "█" + "·" * (width - 1 - i) + "]"


_LEVEL_STYLE = {"ok": "green", "near": "yellow", "at": "bold red"}
# the header's arm label by its first word: the simulator here, an arm served elsewhere
_LABEL_STYLES = {SIMULATED_LABEL: "bold black on yellow", REMOTE_LABEL: "bold black on cyan"}


def header(s: JogSnapshot, name: str, rate_hz: float, p99_ms: float, nominal_hz: float) -> Text:
    t = Text()
    t.append(f" armctl jog · {name} · ")
    t.append(s.label, style=_LABEL_STYLES.get(s.label.split(" ", 1)[0], "bold"))
    rate = "--" if rate_hz != rate_hz else f"{rate_hz:.0f}"
    p99 = "--" if p99_ms != p99_ms else f"{p99_ms:.1f}"
    t.append(f" · loop {rate} Hz of {nominal_hz:.0f} (p99 {p99} ms) · ")
    t.append("TORQUE ON" if s.torque_on else "TORQUE OFF",
             style="bold green" if s.torque_on else "bold red")
    if s.stopped:
        t.append(" · ")
        t.append(" STOPPED ", style="bold white on red")
    return t


def settings_line(s: JogSnapshot) -> str:
    mode = "Cartesian" if s.mode == "cartesian" else f"Joint ({s.joint_names[s.selected_joint]})"
    how = "continuous" if s.continuous else "step"
    step = f"{s.linear_step * 1000:g} mm / {math.degrees(s.angular_step):g}°"
    off = [AXIS_NAMES[i] for i, ok in enumerate(s.served) if not ok]
    free = f"  ({'/'.join(off)} disabled)" if off and s.mode == "cartesian" else ""
    return f" MODE {mode}   FRAME {s.frame}   SPEED {s.speed:.0%}   STEP {step} {how}{free}"


def pose_text(s: JogSnapshot) -> str:
    """The pose line (roll pitch yaw are the rpy angles), the approach pitch on arms jogged by
    it, the floor: the TCP's height above the table plane (``AT TABLE`` on it), and the closest
    pair of collision shapes with its gap."""
    line = f" POSE base  {pose_line(s.pose)}"
    if s.approach_pitch is not None:  # what i/k change on a 4/5-DOF arm
        line += f"   approach pitch {_r1(math.degrees(s.approach_pitch))}°"
    if s.table_clearance is not None:
        mm = s.table_clearance * 1000.0
        line += "   AT TABLE" if mm < TABLE_NEAR_MM else f"   table {_r1(mm)} mm below"
    if s.nearest is not None:
        a, b, d = s.nearest
        line += f"   nearest {a} / {b} {_r1(d * 1000.0)} mm"
    return line


def joint_table(s: JogSnapshot, joint_types: tuple[str, ...]) -> Text:
    t = Text()
    w = max(len(n) for n in s.joint_names)
    t.append(f"   {'joint':<{w}}  {'value':>8}  {'soft limits':^{BAR_WIDTH + 16}}  "
             f"{'°C':>4}  {'load':>5}  error\n", style="dim")
    for i, name in enumerate(s.joint_names):
        lo, hi = (float(v) for v in s.soft_limits[i])
        v = float(s.q[i])
        level = limit_level(v, lo, hi)
        sel = "▶ " if s.mode == "joint" and i == s.selected_joint else "  "
        h = s.health[i] if i < len(s.health) else None
        hot = h is not None and h.temperature_c is not None and \
            h.temperature_c >= s.warn_temperature_c
        temp = "  --" if h is None or h.temperature_c is None else f"{h.temperature_c:4.0f}"
        load = "   --" if h is None or h.load is None else f"{h.load * 100:4.0f}%"
        err = "–" if h is None or not h.error else h.error
        t.append(f" {sel}{name:<{w}}  {joint_value(v, joint_types[i])}  ")
        t.append(f"{_lim(lo, joint_types[i]):>7} ")
        t.append(limit_bar(v, lo, hi), style=_LEVEL_STYLE[level])
        t.append(f" {_lim(hi, joint_types[i]):<7}  ")
        t.append(temp, style="bold red" if hot else "")
        t.append(f"  {load}  ")
        t.append(f"{err}\n", style="bold red" if h is not None and h.error else "")
    if s.gripper is not None:
        t.append(f"   {'gripper':<{w}}  {s.gripper * 100:6.0f} % open  (z close / x open)\n")
    return t


def _lim(v: float, jtype: str) -> str:
    return f"{v * 1000:.0f}mm" if jtype == "prismatic" else f"{math.degrees(v):.0f}°"


def status_text(s: JogSnapshot) -> Text:
    t = Text(" STATUS ")
    code = s.status
    style = "bold green" if code == "OK" else ("bold yellow" if code in (
        "CONFIRM", "DECEL_APPROACHING_SINGULARITY", "STEP_CLAMPED") else "bold red")
    if s.exiting:
        code, style = "EXITING", "bold yellow"
    t.append(code, style=style)
    msg = s.exit_message if s.exiting and s.exit_message else s.status_message
    if s.busy and not msg:
        msg = s.busy
    if msg:
        t.append(f" {msg}")
    if s.last_refusal is not None:
        t.append("   last: ", style="dim")
        t.append(f"{s.last_refusal.code} ({s.last_refusal.message})", style="dim")
    return t


def help_line() -> str:
    return "\n".join(" " + line for line in HELP_LINE.splitlines())
