"""``[arm].units``: which units the file writes, and whether the arm's size agrees."""

from __future__ import annotations

from armctl import config_schema as S
from armctl.config.reader import Keys, Reader
from armctl.config_types import ANGLE_UNITS, LENGTH_UNITS, Units
from armctl.kinematics.chain import Chain

# An arm whose links add up to less / more than this (m) is written in the wrong length unit
MIN_ARM_SIZE = 0.01
MAX_ARM_SIZE = 10.0


def read_units(keys: Keys, u: S.UnitsRaw) -> Units:
    keys.choice("arm.units.length", u.length, tuple(LENGTH_UNITS), "unit")
    keys.choice("arm.units.angle", u.angle, tuple(ANGLE_UNITS), "unit")
    return Units(u.length, u.angle)


def check_size(rd: Reader, chain: Chain) -> None:
    """Refuse an arm whose size says its lengths are in the wrong unit: links adding up
    to less than MIN_ARM_SIZE or more than MAX_ARM_SIZE (m)."""
    size = chain.reach()  # the sum of the link lengths: cheap, and the reach's bound
    unit = rd.units.length
    if MIN_ARM_SIZE <= size <= MAX_ARM_SIZE:
        return
    if size < MIN_ARM_SIZE:
        guess = ("metres" if unit == "mm" else "millimetres"
                 if unit == "m" else "another unit")
        hint = (f"are the lengths written in {guess}? [arm].units says length = "
                f"\"{unit}\"")
        raise rd.fail("arm.units.length", f"the arm's links add up to {size * 1e3:.3g} mm, "
                      f"less than {MIN_ARM_SIZE * 1e2:g} cm: {hint}")
    hint = (f"are the lengths written in millimetres? [arm].units says length = "
            f"\"{unit}\"" if unit == "m" else "check the lengths and [arm].units")
    raise rd.fail("arm.units.length", f"the arm's links add up to {size:.4g} m, more than "
                  f"{MAX_ARM_SIZE:g} m: {hint}")
