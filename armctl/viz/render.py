"""Figures that work without a display, and the "file or window" decision.

Pictures are built on a bare :class:`matplotlib.figure.Figure` with an Agg canvas, so no
GUI toolkit is touched and nothing depends on the global pyplot state (safe in tests,
over SSH and in CI). Only when the user asked for a window *and* a display exists do we
hand the finished figure to pyplot.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from armctl.errors import ArgumentError, ArmctlError, ConfigError

DEFAULT_SIZE = (1200, 700)  # pixels
DEFAULT_DPI = 100
_FILE_BACKENDS = {"agg", "pdf", "svg", "ps", "cairo", "template"}  # no window possible


def require_matplotlib():
    """Import matplotlib or explain how to get it (pictures are the ``[plot]`` extra)."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - matplotlib is in the test extra
        raise ArmctlError(
            "pictures need matplotlib: pip install 'armctl-servos[plot]'"
        ) from exc
    return matplotlib


def parse_size(text: str) -> tuple[int, int]:
    """``"1200x700"`` → (1200, 700) pixels; a clear ArgumentError otherwise."""
    parts = text.lower().replace("×", "x").split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError:
        raise ArgumentError(f"--size: expected WIDTHxHEIGHT in pixels, got {text!r}") from None
    if not (100 <= w <= 8000 and 100 <= h <= 8000):
        raise ArgumentError(f"--size: {w}x{h} px is outside 100..8000 px per side")
    return w, h


def new_figure(size: tuple[int, int] = DEFAULT_SIZE, dpi: int = DEFAULT_DPI, *,
               window: bool = False):
    """A Figure of exactly ``size`` pixels (width, height) at ``dpi``.

    ``window=False`` (the default) gives a bare Agg figure that never touches a GUI.
    ``window=True`` asks pyplot for one it can show; callers should only ask when
    :func:`display_available` says so, and still get a working figure if the toolkit
    turns out to be missing (pyplot then falls back to Agg and :func:`output` writes a file).
    """
    require_matplotlib()
    figsize = (size[0] / dpi, size[1] / dpi)
    if window:
        import matplotlib.pyplot as plt

        return plt.figure(figsize=figsize, dpi=dpi)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def check_picture_path(path: str | Path) -> str:
    """The format of the picture file ``path`` (from its suffix, PNG by default); a
    ConfigError when its folder is missing or the format unknown. Commands call it before
    any work, so a mistyped ``-o`` is refused at once, not after the drawing."""
    require_matplotlib()
    from matplotlib.backend_bases import FigureCanvasBase

    path = Path(path)
    if path.parent and not path.parent.exists():
        raise ConfigError(f"cannot write {path}: folder {path.parent} does not exist")
    fmt = path.suffix.lstrip(".").lower() or "png"
    known = FigureCanvasBase.get_supported_filetypes()
    if fmt not in known:
        raise ConfigError(f"cannot write {path}: unknown picture format .{fmt} "
                          f"(use one of {', '.join('.' + k for k in sorted(known))})")
    return fmt


def save(fig, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix, PNG by default) at its own size."""
    fmt = check_picture_path(path)
    # No bbox_inches="tight": that would change the pixel size the user asked for.
    fig.savefig(path, format=fmt, dpi=fig.dpi)
    return Path(path)


def display_available() -> bool:
    """True when a window can be opened: not forced headless (MPLBACKEND=Agg, CI) and a
    display server is reachable (X11/Wayland on Linux; macOS and Windows always have one)."""
    backend = os.environ.get("MPLBACKEND", "").lower()
    if backend in _FILE_BACKENDS or os.environ.get("CI"):
        return False
    if sys.platform.startswith(("darwin", "win")):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _can_show(fig) -> bool:
    """True when ``fig`` is managed by pyplot with an interactive (GUI) backend."""
    import matplotlib

    manager = getattr(fig.canvas, "manager", None)
    backend = matplotlib.get_backend().lower()
    return manager is not None and backend not in _FILE_BACKENDS


def output(fig, out: str | Path | None, default_name: str, *, stream=None) -> Path | None:
    """Write to ``out`` when given; else show the window (a figure made with
    ``window=True`` where a GUI works); else write ``default_name`` in the current folder.
    Says where the file went on ``stream``; returns the path (None when shown)."""
    stream = stream or sys.stdout
    if out is None and _can_show(fig):
        import matplotlib.pyplot as plt

        plt.show()
        return None
    path = save(fig, out if out is not None else default_name)
    print(f"wrote {path} ({fig.bbox.width:.0f}x{fig.bbox.height:.0f} px)", file=stream)
    return path
