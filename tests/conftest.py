"""Suite-wide settings.

The compiled kernels load only when a test asks for them (``kernels.load()``, the
``fast_kernel`` tests): every other test runs the numpy path, the same in every run, and no
test waits for numba or starts a background compile (child processes inherit this too).
"""

import os

os.environ.setdefault("ARMCTL_IK_NUMBA", "manual")
