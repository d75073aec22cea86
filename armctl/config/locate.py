"""Where a config file is: a path, or the name of a config shipped with armctl."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from armctl.errors import ConfigError

# The bundled configs live in configs/ at the repository root; armctl/data/configs is a
# symlink to it, so they are package data in a wheel and found in an editable checkout.
_PACKAGE_CONFIGS = ("data", "configs")
_REPO_CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def _bundled_dirs() -> list[Path]:
    dirs: list[Path] = []
    try:
        pkg = resources.files("armctl")
        for part in _PACKAGE_CONFIGS:  # one part at a time: Traversable.joinpath takes one
            pkg = pkg.joinpath(part)
        if pkg.is_dir():
            dirs.append(Path(str(pkg)))
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError):  # pragma: no cover
        pass
    if _REPO_CONFIGS.is_dir():  # a checkout where the symlink is missing (e.g. Windows)
        dirs.append(_REPO_CONFIGS)
    return dirs


def bundled_config_names() -> list[str]:
    """Names of the configs shipped with armctl (``so101``, ``ur5``, ...), sorted."""
    names = {p.stem for d in _bundled_dirs() for p in d.glob("*.toml")}
    return sorted(names)


def resolve_config_path(name_or_path: str | os.PathLike[str]) -> Path:
    """The config file for a path or a bundled name.

    An existing file wins; otherwise a bare name (no directory, optional ``.toml``) is looked
    up among the bundled configs. ConfigError (exit 2) lists the bundled names when nothing fits.
    """
    text = os.fspath(name_or_path)
    path = Path(text).expanduser()
    if path.is_file():
        return path
    if path.is_dir():
        raise ConfigError("is a directory, expected an arm config (.toml) file", path=text)
    bare = path.name == text or (len(path.parts) == 1)
    if bare:
        stem = path.name[:-5] if path.name.endswith(".toml") else path.name
        for d in _bundled_dirs():
            candidate = d / f"{stem}.toml"
            if candidate.is_file():
                return candidate.resolve()  # through the symlink: configs/<name>.toml
    known = ", ".join(bundled_config_names()) or "none"
    raise ConfigError(f"no such config file or bundled config (bundled: {known})", path=text)


def display_path(path: Path) -> str:
    """The path as a user would write it: relative to the working directory when inside it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)
