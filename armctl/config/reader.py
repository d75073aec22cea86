"""What every part of the config reader shares: the file's name for messages (each check
fails with a ConfigError naming the key), the file's units, and the small value rules."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from armctl import config_schema as S
from armctl.config_types import Units
from armctl.errors import ConfigError
from armctl.kinematics.spatial import make_pose

_T = TypeVar("_T")
# the frames every chain has: no joint takes their names, a side branch may hang from them
FRAMES = ("base", "flange", "tool")
# the moving joints of the serial path: (index in [[joints]], the row as written)
MovingRows = list[tuple[int, S.JointRaw]]


def fmt(value: float, unit: str) -> str:
    """A number and its unit, as messages print them (``"90 deg"``)."""
    return f"{value:g} {unit}".strip()


def given(value: _T | None, default: _T) -> _T:
    """A key's value, or when the file leaves it unset (None) the SI config's ``default``
    (a value that needs no unit conversion: s, Hz, °C, counts, fractions, names)."""
    return default if value is None else value


def given_si(value: float | None, scale: float, default: float) -> float:
    """A key's value in SI (``scale``: SI per file unit), or the SI ``default`` when unset."""
    return default if value is None else value * scale


def vec3(v: Sequence[float], scale: float | None = None) -> tuple[float, float, float]:
    """A 3-vector of the file (schema: exactly three numbers) as a tuple, times ``scale``
    (SI per file unit) when given; without it the numbers are kept as written."""
    if scale is None:
        return (v[0], v[1], v[2])
    return (v[0] * scale, v[1] * scale, v[2] * scale)


@dataclass(frozen=True)
class Keys:
    """The file being read, as messages name it (``where``): every check fails through
    :meth:`fail`, which names the key path."""

    where: str

    def fail(self, key: str, message: str) -> ConfigError:
        return ConfigError(message, path=self.where, key=key or None)

    def choice(self, key: str, value: str, allowed: Sequence[str], what: str) -> str:
        """``value`` when it is one of ``allowed``; else the failure listing them."""
        if value not in allowed:
            opts = ", ".join(f'"{a}"' for a in allowed)
            raise self.fail(key, f"unknown {what} {value!r} (use {opts})")
        return value

    def finite(self, key: str, values: Sequence[float]) -> None:
        """Every number of ``values`` finite: nan and inf are refused by name, before they
        reach a transform (where inf raises, and nan passes every comparison)."""
        if not all(math.isfinite(v) for v in values):
            raise self.fail(key, "must be a finite number" if len(values) == 1
                            else "must be finite numbers")

    def positive(self, key: str, value: float | None, unit: str, *, allow_zero: bool = False
                 ) -> None:
        """A finite ``value`` above 0 (or at 0 with ``allow_zero``); None is not given."""
        if value is None:
            return
        if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
            raise self.fail(key, f"must be {'>= 0' if allow_zero else '> 0'}, got "
                            f"{fmt(value, unit)}")


@dataclass(frozen=True)
class Reader(Keys):
    """A file whose ``[arm].units`` are known: its values convert to SI here."""

    units: Units

    @property
    def to_metres(self) -> float:
        """Metres per length unit of the file (``value * to_metres`` is SI)."""
        return self.units.length_scale

    @property
    def to_radians(self) -> float:
        """Radians per angle unit of the file (``value * to_radians`` is SI)."""
        return self.units.angle_scale

    def pose(self, key: str, p: S.PoseRaw | None) -> np.ndarray:
        """A fixed transform of the file (xyz, rpy) as a 4x4 (m); identity when not given."""
        if p is None:
            return np.eye(4)
        self.finite(f"{key}.xyz", p.xyz)
        self.finite(f"{key}.rpy", p.rpy)
        return make_pose(np.array(p.xyz) * self.to_metres, np.array(p.rpy) * self.to_radians)
