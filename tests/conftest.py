"""Suite-wide settings.

The compiled kernels load only when a test asks for them (``kernels.load()``, the
``fast_kernel`` tests): every other test runs the numpy path, the same in every run, and no
test waits for numba or starts a background compile (child processes inherit this too).

Bytecode: where writing it is turned off (``PYTHONDONTWRITEBYTECODE``), every test process
and every ``armctl`` subprocess would compile armctl and pytest would rewrite every test module
again (about 1.5 s of CPU per Python start, 15 s per collection). The suite keeps it instead in
a cache of its own outside the source tree (``PYTHONPYCACHEPREFIX``), so the tree stays as
clean as the setting asks and what is run is the same code.
"""

import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("ARMCTL_IK_NUMBA", "manual")

if sys.dont_write_bytecode and not sys.pycache_prefix:
    sys.pycache_prefix = str(Path(tempfile.gettempdir()) / "armctl-test-pycache")
    sys.dont_write_bytecode = False
    os.environ["PYTHONPYCACHEPREFIX"] = sys.pycache_prefix  # xdist workers and subprocesses
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
