"""Suite-wide settings.

The compiled kernels load only when a test asks for them (``kernels.load()``, the
``fast_kernel`` tests): every other test runs the numpy path, the same in every run, and no
test waits for numba or starts a background compile (child processes inherit this too).

Bytecode: where writing it is turned off (``PYTHONDONTWRITEBYTECODE``), every test process
and every ``armctl`` subprocess would compile armctl and pytest would rewrite every test module
again (about 1.5 s of CPU per Python start, 15 s per collection). The suite keeps it instead in
a cache of its own outside the source tree (``PYTHONPYCACHEPREFIX``), so the tree stays as
clean as the setting asks and what is run is the same code.

Hang-ups: a suite started under ``nohup`` inherits SIGHUP ignored, and armctl rightly keeps
an ignored SIGHUP ignored, so every test of how a closed terminal ends a command would see a
terminal that never hangs up. The suite puts SIGHUP back to its default (in each process,
and so in each process it starts), as a terminal session has it.
"""

import hashlib
import itertools
import os
import signal
import sys
import tempfile
from pathlib import Path

import pytest

try:
    import fcntl
except ImportError:  # Windows: the workers may compile side by side
    fcntl = None

os.environ.setdefault("ARMCTL_IK_NUMBA", "manual")

if hasattr(signal, "SIGHUP") and signal.getsignal(signal.SIGHUP) == signal.SIG_IGN:
    signal.signal(signal.SIGHUP, signal.SIG_DFL)

if sys.dont_write_bytecode and not sys.pycache_prefix:
    sys.pycache_prefix = str(Path(tempfile.gettempdir()) / "armctl-test-pycache")
    sys.dont_write_bytecode = False
    os.environ["PYTHONPYCACHEPREFIX"] = sys.pycache_prefix  # xdist workers and subprocesses
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)


@pytest.fixture(scope="session")
def kernels_compiled_once() -> bool:
    """The compiled kernels loaded, one xdist worker at a time: the first compiles them into
    numba's on-disk cache, the others then load them from it (on a cold cache every worker
    compiled them all at once: minutes of CPU each). True when the compiled path is on."""
    from armctl.kinematics import kernels

    key = hashlib.sha1(str(Path(kernels.__file__).resolve()).encode()).hexdigest()[:12]
    with open(Path(tempfile.gettempdir()) / f"armctl-kernels-{key}.lock", "w") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        return kernels.load()


_sim_names = itertools.count()


@pytest.fixture
def sim():
    """``sim(protocol, {id: model}, **kw) -> (SimBus, url)``: a simulated bus registered under
    a fresh name (its ``sim://`` URL), unregistered afterwards."""
    from armctl.sim import SimBus, register_bus, unregister_bus

    made = []

    def make(protocol, servos, **kw):
        sb = SimBus(protocol, **kw)
        for sid, model in servos.items():
            sb.add_servo(sid, model)
        name = f"test-bus-{next(_sim_names)}"
        made.append(name)
        return sb, register_bus(name, sb)

    yield make
    for name in made:
        unregister_bus(name)
