"""Arm config files: TOML → validated, frozen, SI config objects.

    cfg = load_config("so101")            # a bundled name, or a path to a .toml file
    cfg.chain.fk(cfg.poses["home"])      # 4x4 world ← TCP, metres

Pipeline: read TOML (``tomllib``; ``tomli`` on Python 3.10) → check the shape with the
pydantic schema in :mod:`armctl.config_schema` (unknown keys and wrong types refused) →
check the rules that need context (units, convention, limits, servo models and ids, poses)
→ convert every length and angle once from the file's ``[arm].units`` to SI → build the
:class:`~armctl.kinematics.chain.Chain` and the frozen objects of :mod:`armctl.config_types`.

Every failure is one :class:`armctl.errors.ConfigError` whose text names the file, the key
path and the rule broken, e.g. ``configs/so101.toml: joints[2].limits: min (100 deg) must
be below max (90 deg)``. See docs/config.md for the format.

The package, one job per module: :mod:`~armctl.config.locate` (a name or path → the file),
:mod:`~armctl.config.validate` (schema version and shape, in config-file words),
:mod:`~armctl.config.build` (the order of the steps), and one module per part of the file:
``file_units``, ``joints``, ``limits``, ``servos``, ``gripper``, ``safety``, ``poses``,
``jog``, ``lerobot``, ``shapes``, ``collision``; :mod:`~armctl.config.reader` holds what they
share (the file's name and units, the failure that names a key).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from armctl.config.build import build_config
from armctl.config.locate import bundled_config_names, display_path, resolve_config_path
from armctl.config_types import ArmConfig
from armctl.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = [
    "ArmConfig",
    "bundled_config_names",
    "load_config",
    "parse_config",
    "resolve_config_path",
]


def load_config(name_or_path: str | os.PathLike[str]) -> ArmConfig:
    """Load, validate and convert an arm config (a path or a bundled name) → :class:`ArmConfig`."""
    path = resolve_config_path(name_or_path)
    shown = display_path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read: {exc}", path=shown) from None
    return parse_config(text, path=path, shown=shown)


def parse_config(text: str, *, path: str | os.PathLike[str] = "<string>",
                 shown: str | None = None) -> ArmConfig:
    """Validate and convert config TOML ``text`` (``path`` is used in messages and ``cfg.path``)."""
    where = shown if shown is not None else os.fspath(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", path=where) from None
    return build_config(data, Path(os.fspath(path)), where)
