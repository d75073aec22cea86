"""Physics tests need MuJoCo (the ``[physics]`` extra, Python >= 3.11): skipped without it.

Looked up, not imported: armctl imports MuJoCo itself (without an OpenGL backend, which is
what makes the import slow) when the first world is built."""

import importlib.util

import pytest

if importlib.util.find_spec("mujoco") is None:
    pytest.skip("the [physics] extra (MuJoCo >= 4, Python >= 3.11) is not installed",
                allow_module_level=True)
