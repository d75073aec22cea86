"""The compiled kernels (numba): loaded beside the work, never in its way.

Every compiled function of armctl (chain fk and Jacobian, the LM loop, the closed forms, the
collision distances under a bar) is loaded here, and no call ever waits for numba:

* Until the kernels are ready every call runs the numpy path (the same maths and the same
  choices). A one-shot command (``armctl fk``, ``ik``, ``move``) therefore never imports
  numba: it is exactly as fast with the ``[fast]`` extra as without.
* A process that keeps computing (the jog, a script solving many targets) starts the kernels
  by itself after :data:`WARMUP_CALLS` numpy kinematics calls: a child process compiles them
  into numba's on-disk cache (next to the package, or numba's user cache directory when that
  is read-only; the first time takes 10-40 s on a 2-core machine, on the other core), then a
  background thread of this process loads them from that cache (about a second) and the
  calls switch over.
* :func:`load` loads them now and waits (``progress`` gets one line per kernel): benchmarks
  and the kernel tests use it. ``python -m armctl.kinematics.kernels`` compiles ahead with a
  progress line per kernel (e.g. once after ``pip install 'armctl-servos[fast]'``).
* ``ARMCTL_IK_NUMBA=0`` switches the kernels off; ``ARMCTL_IK_NUMBA=manual`` loads them only
  through :func:`load` (the test suite runs so, for repeatable paths).

Each kernel is compiled for one argument signature (C-contiguous float64 arrays, bool joint
types): callers pass exactly those, and any other argument types raise TypeError instead of
starting a compile in the caller's thread (the caller then takes the numpy path).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import subprocess
import sys
import threading
from collections.abc import Callable
from typing import Any  # Any: numba's compiled kernels (numba has no types)

import numpy as np

__all__ = ["KERNELS", "MODE", "WARMUP_CALLS", "get", "load", "note_numpy_calls", "ready", "start",
           "state", "unload"]

WARMUP_CALLS = 20_000  # numpy kinematics calls (~0.1-0.2 s of work) before loading starts

_ENV = os.environ.get("ARMCTL_IK_NUMBA", "auto").strip().lower()
MODE = "off" if _ENV in ("0", "off", "false", "no") else ("manual" if _ENV == "manual" else "auto")
# numba compiles numpy.linalg calls against SciPy's BLAS bindings: both must be there
INSTALLED = (importlib.util.find_spec("numba") is not None
             and importlib.util.find_spec("scipy") is not None)


def _f(*shape: int) -> np.ndarray:
    return np.zeros(shape)


def _b(n: int) -> np.ndarray:
    return np.ones(n, dtype=np.bool_)


# name -> (module, function, example arguments: their types are the one signature compiled)
_SIGNATURES: dict[str, tuple[str, str, Callable[[], tuple]]] = {
    "chain_fk": ("armctl.kinematics._chain_kernel", "fk_into",
                 lambda: (_f(3, 4, 4), _f(1), _f(4, 4))),
    "chain_fk_jacobian": ("armctl.kinematics._chain_kernel", "fk_jacobian_into",
                          lambda: (_f(3, 4, 4), _f(1), _f(4, 4), _f(6, 1))),
    "chain_frames": ("armctl.kinematics._chain_kernel", "frames",
                     lambda: (_f(3, 4, 4), _f(1, 3, 3), _f(1))),
    "lm_multi": ("armctl.kinematics.ik._lm_kernel", "lm_multi",
                 lambda: (_f(48), _b(2), _f(2), _f(2), _f(2), 0, _f(3), _f(9), _f(3),
                          _f(3), _f(3), _f(3), 0.0, 0.0, 0.0, 0.0, 0, _f(1, 2), _f(2),
                          0.0)),
    "closed_form_yaw_planar": ("armctl.kinematics.ik._cf_kernel", "solve_packed",
                               lambda: (_f(55), _f(48), _b(2), _f(8), _f(16), 0)),
    "closed_form_spherical": ("armctl.kinematics.ik._cf_kernel", "solve_spherical_packed",
                              lambda: (_f(57), _f(48), _b(2), _f(8), _f(14))),
    "closed_form_ur": ("armctl.kinematics.ik._cf_kernel", "solve_ur_packed",
                       lambda: (_f(47), _f(48), _b(2), _f(8), _f(14))),
    "collision_below": ("armctl.kinematics._collision_kernel", "distances_below",
                        lambda: (_f(9), _f(1, 1, 4, 4), 0.0, _f(1, 1), _b(1).reshape(1, 1))),
    "collision_below_at": ("armctl.kinematics._collision_kernel", "distances_below_at",
                           lambda: (_f(9), _f(1, 1), 0.0, _f(1, 3, 4, 4), _f(1, 1),
                                    _b(1).reshape(1, 1))),
    "collision_clear_at": ("armctl.kinematics._collision_kernel", "clear_at",
                           lambda: (_f(9), _f(1), 0.0)),
}

_lock = threading.Lock()
_state = "off" if MODE == "off" or not INSTALLED else "idle"
KERNELS: dict[str, Any] = {}  # name -> loaded kernel (empty until ready)
_loaded: dict[str, Any] = {}  # every kernel compiled in this process (kept over unload())
_calls_left = WARMUP_CALLS
_error = ""


def state() -> str:
    """"off" (not installed or switched off), "idle", "loading", "ready" or "failed"."""
    return _state


def ready() -> bool:
    """True once every kernel is loaded: from then on the compiled path runs."""
    return _state == "ready"


def get(name: str) -> Any:
    """The loaded kernel ``name`` (see :data:`_SIGNATURES`), or None while not ready."""
    return KERNELS.get(name)


def note_numpy_calls(n: int = 1) -> None:
    """Count numpy kinematics calls; the :data:`WARMUP_CALLS`-th starts :func:`start`."""
    global _calls_left
    _calls_left -= n
    if _calls_left <= 0 and _state == "idle" and MODE == "auto":
        start()


def _compile_all(progress: Callable[[str], None] | None) -> dict[str, Any]:
    """Import every kernel and compile (or load from cache) its one signature."""
    import numba

    out = {}
    for k, (name, (module, func, example)) in enumerate(_SIGNATURES.items(), 1):
        if progress is not None:
            progress(f"armctl: compiled kernels {k}/{len(_SIGNATURES)}: {name}")
        disp = getattr(importlib.import_module(module), func)
        disp.compile(tuple(numba.typeof(a) for a in example()))
        disp.disable_compile()  # other argument types: TypeError, never a compile mid-call
        out[name] = disp
    return out


def load(progress: Callable[[str], None] | None = None) -> bool:
    """Load every kernel now (compiling what the on-disk cache lacks) and wait; True when the
    compiled path is on. ``progress`` is called with one line per kernel."""
    global _state, _error
    if _state == "off":
        return False
    with _lock:
        if _state == "ready":
            return True
        try:
            kernels = _loaded or _compile_all(progress)
        except Exception as exc:  # a broken numba install must not break kinematics
            _state, _error = "failed", f"{type(exc).__name__}: {exc}"
            return False
        _loaded.update(kernels)
        KERNELS.update(kernels)
        _state = "ready"
        return True


def unload() -> None:
    """Back to the numpy path (the compiled functions stay cached): for tests and benchmarks
    that compare the two."""
    global _state
    with _lock:
        KERNELS.clear()
        if _state == "ready":
            _state = "idle"


def start() -> None:
    """Start loading in the background (a no-op unless idle); calls go on on the numpy path."""
    global _state
    if _state != "idle" or not _lock.acquire(blocking=False):
        return  # never wait here: the caller is doing its work on the numpy path
    try:
        if _state != "idle":
            return
        _state = "loading"
    finally:
        _lock.release()
    threading.Thread(target=_background, name="armctl-kernels", daemon=True).start()


def _background() -> None:
    # the first compile runs in a child process (another core, no GIL shared with the work),
    # writing numba's on-disk cache; this process then only loads from that cache
    try:
        here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        path = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p)
        subprocess.run([sys.executable, "-m", "armctl.kinematics.kernels", "--quiet"],
                       stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, check=False, timeout=600,
                       env=dict(os.environ, PYTHONPATH=path))
    except (OSError, subprocess.SubprocessError):
        pass  # then the compile happens here, in this background thread
    load()


def _main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    quiet = "--quiet" in args
    if not INSTALLED:
        print("armctl: numba (and SciPy) not installed: nothing to compile "
              "(pip install 'armctl-servos[fast]')", file=sys.stderr)
        return 1
    try:
        _compile_all(None if quiet else lambda line: print(line, file=sys.stderr, flush=True))
    except Exception as exc:
        print(f"armctl: compiling the kernels failed: {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return 1
    if not quiet:
        print("armctl: compiled kernels ready (cached on disk)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(_main())
