"""Numbers with units on the command line: one rule for every command.

* A bare number is SI: **metres** for lengths (and prismatic joints), **radians** for angles.
* Any value may carry its unit: ``200mm``, ``0.2m``, ``20cm``, ``90deg`` (or ``90°``),
  ``1.57rad``. A unit always wins over the defaults.
* Command-wide switches change the default of bare numbers for that one command: ``--mm``
  (lengths in millimetres) and ``--deg`` (angles in degrees).
* ``--json`` output is always SI; text output prints the unit next to every number.

Commands read their options as text (argparse ``type=token``) and convert them here once the
switches are known, so ``fk``, ``ik``, ``move``, ``jog``, ``workspace``, ``plot`` and ``run``
cannot disagree. Sequence files keep their own declared ``units``.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from armctl.errors import ArgumentError, ConfigError
from armctl.units import METRES, RADIANS, pick

if TYPE_CHECKING:  # pragma: no cover
    from armctl.kinematics.chain import Chain
    from armctl.teach_files import KeyframeSequence

LENGTH_UNITS: dict[str, float] = pick(METRES, ("m", "cm", "mm"))  # metres per unit
ANGLE_UNITS: dict[str, float] = pick(RADIANS, ("rad", "deg", "°"))

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_TOKEN = re.compile(rf"^\s*({_NUMBER})\s*(mm|cm|m|deg|rad|°)?\s*$")
# argparse takes "-50mm" for an option unless its negative-number pattern says otherwise
_NEGATIVE = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?:mm|cm|m|deg|rad|°)?$")

IMPLAUSIBLE_REACHES = 3.0  # this many reaches away, and it fits as mm: a unit slip
ABSURD_REACHES = 20.0  # this many reaches away: a typo, whatever the unit


@dataclass(frozen=True)
class Token:
    """One command-line number as typed: its value and the unit written after it (or None)."""

    number: float
    unit: str | None
    text: str

    def __str__(self) -> str:
        return self.text


Typed = Token | float | str  # one value as typed (a Token), or a number or text given in code


def token(text: str) -> Token:
    """argparse ``type=``: a number with an optional unit (checked, converted later)."""
    m = _TOKEN.match(text)
    if m is None:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number with an optional unit (m, cm, mm, rad, deg), "
            "e.g. 0.2, 200mm, 90deg")
    value = float(m.group(1))
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return Token(value, m.group(2), text)


def accept_negative_units(parser: argparse.ArgumentParser) -> None:
    """Let ``parser`` read ``-50mm`` / ``-90deg`` as values, as it reads ``-50``."""
    parser._negative_number_matcher = _NEGATIVE


def add_unit_switches(parser: argparse.ArgumentParser, *, mm: bool = True, deg: bool = True,
                      mm_help: str | None = None, deg_help: str | None = None) -> None:
    """Add ``--mm`` / ``--deg`` (bare lengths in mm / bare angles in degrees for this command)."""
    if mm:
        parser.add_argument("--mm", action="store_true",
                            help=mm_help or "bare lengths in millimetres (default metres; "
                            "a value may carry its unit: 200mm, 0.2m)")
    if deg:
        parser.add_argument("--deg", action="store_true",
                            help=deg_help or "bare angles in degrees (default radians; "
                            "a value may carry its unit: 90deg, 1.57rad)")
    accept_negative_units(parser)


@dataclass(frozen=True)
class Defaults:
    """The units of bare numbers for one command: from its ``--mm`` / ``--deg`` switches."""

    mm: bool = False
    deg: bool = False

    @classmethod
    def of(cls, args: argparse.Namespace) -> Defaults:
        return cls(bool(getattr(args, "mm", False)), bool(getattr(args, "deg", False)))

    @property
    def length_unit(self) -> str:
        return "mm" if self.mm else "m"

    @property
    def angle_unit(self) -> str:
        return "deg" if self.deg else "rad"

    def unit_of(self, kind: str) -> str:
        """Default unit of a ``"length"``/``"prismatic"`` or ``"angle"``/``"revolute"`` value."""
        return self.length_unit if kind in ("length", "prismatic") else self.angle_unit


def _value(tok: Token | float | str, kind: str, d: Defaults, what: str) -> tuple[float, str]:
    """(SI value, unit it was read in) of one token; ``kind`` "length" or "angle"."""
    if isinstance(tok, str):
        try:
            tok = token(tok)
        except argparse.ArgumentTypeError as exc:
            raise ArgumentError(f"{what}: {exc}") from None
    if not isinstance(tok, Token):
        tok = Token(float(tok), None, f"{float(tok):g}")
    table = LENGTH_UNITS if kind == "length" else ANGLE_UNITS
    unit = tok.unit or d.unit_of(kind)
    if unit not in table:
        want = "a length (m, cm, mm)" if kind == "length" else "an angle (rad, deg)"
        raise ArgumentError(f"{what}: {tok.text!r} has unit {unit!r}, but this value is {want}")
    return tok.number * table[unit], ("deg" if unit == "°" else unit)


def length(tok: Token | float | str, d: Defaults, what: str = "length") -> float:
    """A length in metres (bare: m, or mm with ``--mm``)."""
    return _value(tok, "length", d, what)[0]


def angle(tok: Token | float | str, d: Defaults, what: str = "angle") -> float:
    """An angle in radians (bare: rad, or degrees with ``--deg``)."""
    return _value(tok, "angle", d, what)[0]


def lengths(toks: Sequence[Typed], d: Defaults, what: str = "position") -> np.ndarray:
    """Several lengths in metres (e.g. x y z)."""
    return np.array([length(t, d, what) for t in toks], dtype=float)


def angles(toks: Sequence[Typed], d: Defaults, what: str = "angles") -> np.ndarray:
    """Several angles in radians (e.g. roll pitch yaw)."""
    return np.array([angle(t, d, what) for t in toks], dtype=float)


def joints(toks: Sequence[Typed], types: Sequence[str], d: Defaults, what: str = "--joints"
           ) -> tuple[np.ndarray, list[str]]:
    """Joint values in SI (rad, m for prismatic) and the unit each was typed in."""
    q, units = [], []
    for tok, jtype in zip(toks, types):
        v, unit = _value(tok, "length" if jtype == "prismatic" else "angle", d, what)
        q.append(v)
        units.append(unit)
    return np.array(q, dtype=float), units


# ---------------------------------------------------------------------------- printing
def in_unit(value: float, unit: str) -> float:
    """An SI ``value`` expressed in ``unit`` (m, cm, mm, rad, deg)."""
    table = LENGTH_UNITS if unit in LENGTH_UNITS else ANGLE_UNITS
    return value / table[unit]


def fmt(value: float, unit: str, digits: int | None = None) -> str:
    """``value`` (SI) written in ``unit`` with the unit after it: ``200 mm``, ``90 deg``."""
    v = in_unit(value, unit)
    text = f"{v:g}" if digits is None else f"{v:.{digits}f}"
    return f"{text} {unit}"


def fmt_joint(value: float, jtype: str, d: Defaults, digits: int | None = None) -> str:
    """A joint value (SI) in the command's unit for that joint type."""
    return fmt(value, d.unit_of(jtype), digits)


# ---------------------------------------------------------------------------- plausibility
def check_plausible_position(p: np.ndarray, toks: Sequence[Typed], chain: Chain, d: Defaults,
                             name: str, what: str = "--xyz") -> None:
    """Refuse a target whose numbers look like the wrong unit for the arm ``chain``.

    Size is judged by the sum of the arm's link lengths (``chain.reach()``, cheap; the reach is
    never above it). Farther than IMPLAUSIBLE_REACHES of it from the base while the same bare
    numbers read as millimetres fit the arm (a tenth of it up to 1.5 times it): "did you mean
    millimetres?". The other way round, bare numbers with ``--mm`` closer than 2 mm that fit as
    metres: "did you mean metres?". Anything farther than ABSURD_REACHES is refused too. A
    target merely out of reach is left to the reach checks. The refusal names the arm's reach
    (:func:`armctl.kinematics.reach.arm_reach`, computed only then).
    """
    size = float(chain.reach())
    bare = [t for t in toks if not (isinstance(t, Token) and t.unit is not None)]
    dist = float(np.linalg.norm(p))
    text = " ".join(str(t) for t in toks)
    why = hint = None
    if bare and not d.mm and dist > IMPLAUSIBLE_REACHES * size and (
            0.1 * size <= dist * 1e-3 <= 1.5 * size):
        mm = " ".join(f"{t}mm" if t in bare else str(t) for t in toks)
        why = f"is {dist:g} m from the base"
        hint = f"did you mean millimetres? write {mm} or add --mm"
    elif dist > ABSURD_REACHES * size:
        why, hint = f"is {dist:g} m from the base", "check the numbers and their units"
    elif (bare and d.mm and len(bare) == len(toks) and dist < 2e-3
            and 0.1 * size <= dist * 1e3 <= 1.5 * size):
        m = " ".join(f"{t}m" for t in toks)
        why = f"--mm is {dist * 1e3:g} mm from the base"
        hint = f"did you mean metres? write {m} or drop --mm"
    if why is not None:
        from armctl.kinematics.reach import arm_reach

        raise ArgumentError(f"{what} {text} {why}, implausible for {name} (reach "
                            f"{arm_reach(chain):.3f} m): {hint}")


def check_plausible_joints(q: np.ndarray, toks: Sequence[Typed], types: Sequence[str],
                           names: Sequence[str], limits: np.ndarray, d: Defaults,
                           what: str = "--joints") -> None:
    """Refuse bare radians that are out of their limits but would fit as degrees, with a hint
    ("did you mean degrees? write 45deg or add --deg")."""
    if d.deg:
        return
    for i, (tok, jtype) in enumerate(zip(toks, types)):
        if jtype != "revolute" or (isinstance(tok, Token) and tok.unit is not None):
            continue
        lo, hi = float(limits[i][0]), float(limits[i][1])
        if lo - 1e-9 <= q[i] <= hi + 1e-9:
            continue
        as_deg = math.radians(q[i])
        if lo - 1e-9 <= as_deg <= hi + 1e-9:
            fixed = " ".join(f"{t}deg" if types[k] == "revolute" and not (
                isinstance(t, Token) and t.unit is not None) else str(t)
                for k, t in enumerate(toks))
            raise ArgumentError(f"{what}: {names[i]} = {tok} rad is outside its limits "
                                f"[{lo:.4g}, {hi:.4g}] rad: did you mean degrees? write "
                                f"{fixed} (a unit on each value) or add --deg")


def check_plausible_sequence(seq: KeyframeSequence, chain: Chain, name: str) -> None:
    """Refuse a sequence whose tool positions are implausibly far for the arm (a file written
    in millimetres that declares metres), naming the keyframe."""
    size = float(chain.reach())  # the sum of the link lengths, as check_plausible_position
    for kf in seq.keyframes:
        if kf.xyz is None:
            continue
        dist = float(np.linalg.norm(kf.xyz))
        if dist > IMPLAUSIBLE_REACHES * size:
            from armctl.kinematics.reach import arm_reach

            hint = (": the file's numbers look like millimetres: declare "
                    "units = { length = \"mm\" } (the default) or write metres"
                    if dist * 1e-3 <= 1.5 * size else "")
            raise ConfigError(f"keyframe[{kf.index}]: xyz is {dist:g} m from the base, "
                              f"implausible for {name} (reach {arm_reach(chain):.3f} m){hint}",
                              path=str(seq.path) if seq.path else None)


# ---------------------------------------------------------------------------- times
LONG_S = 3600.0  # s: a move, recording or session longer than this needs --long
ABSURD_S = 7 * 86400.0  # s: longer than a week is a typo, whatever --long says
MAX_WATCHDOG_S = 10.0  # s: a silent client must stop the arm within seconds, not minutes
WATCHDOG_PERIODS = 2  # a watchdog shorter than this many control periods trips between ticks


def span(seconds: float) -> str:
    """A long time in words: ``2.5 h``, ``3.2 days``, ``31.7 years`` (short ones in s)."""
    for unit, size in (("years", 365.25 * 86400.0), ("days", 86400.0), ("h", 3600.0),
                       ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:g} s"


def check_duration(value: float | None, what: str, *, long: bool = False,
                   of: str = "a move") -> None:
    """Refuse a time in seconds that no arm means: not finite, negative, longer than a week,
    or longer than LONG_S without ``--long`` (the message says how to ask for it, and what
    the number was if it was typed in milliseconds). ``of`` names what lasts that long."""
    if value is None:
        return
    if not math.isfinite(value) or value < 0:
        raise ArgumentError(f"{what} must be a number of seconds >= 0, got {value:g}: write the "
                            "time in seconds, e.g. 2.5")
    if value > ABSURD_S:
        raise ArgumentError(f"{what} {value:g} s is {span(value)}, implausible for {of} (at most "
                            f"{span(ABSURD_S)}): check the number; it is in seconds")
    if value > LONG_S and not long:
        ms = f" (if it was milliseconds: {value / 1000:g} s)" if value / 1000 <= LONG_S else ""
        raise ArgumentError(f"{what} {value:g} s is {span(value)}, longer than {span(LONG_S)} "
                            f"for {of}: add --long if you mean it{ms}")


def check_sequence_times(seq: KeyframeSequence, *, long: bool = False) -> None:
    """Every keyframe's ``time`` (a move's duration or a wait's pause) by :func:`check_duration`,
    and the whole run (all repeats) too, naming the keyframe."""
    total = 0.0
    for kf in seq.keyframes:
        if kf.time is None:
            continue
        what = f"keyframe[{kf.index}]: {'wait' if kf.kind == 'wait' else 'time'}"
        try:
            check_duration(kf.time, what, long=long, of="one keyframe")
        except ConfigError as exc:
            raise ConfigError(str(exc), path=str(seq.path) if seq.path else None) from None
        total += float(kf.time)
    repeats = int(getattr(seq, "repeat", 1) or 1)
    check_duration(total * repeats, f"the sequence's timed keyframes ({repeats} x {total:g} s)",
                   long=long, of="one run")


def check_watchdog(value: float | None, rate_hz: float) -> None:
    """A watchdog (s) that can work at the control rate ``rate_hz``: at least
    WATCHDOG_PERIODS periods (else it trips between two ticks), at most MAX_WATCHDOG_S."""
    if value is None:
        return
    shortest = WATCHDOG_PERIODS / float(rate_hz)
    if not math.isfinite(value) or value < shortest:
        raise ArgumentError(f"--watchdog {value:g} s is shorter than {WATCHDOG_PERIODS} control "
                            f"periods at {rate_hz:g} Hz ({shortest:g} s): it would hold the arm "
                            f"between two ticks; use at least {shortest:g} s (or a higher --rate)")
    if value > MAX_WATCHDOG_S:
        raise ArgumentError(f"--watchdog {value:g} s would let an arm whose client went silent "
                            f"move on for {span(value)}; use at most {MAX_WATCHDOG_S:g} s (a "
                            "silent link must stop motion)")
