"""Physics tests need MuJoCo (the ``[physics]`` extra, Python >= 3.11): skipped without it."""

import pytest

pytest.importorskip("mujoco", reason="the [physics] extra (MuJoCo >= 4, Python >= 3.11) "
                    "is not installed")
