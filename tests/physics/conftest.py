"""Physics tests need MuJoCo (the ``[physics]`` extra, Python >= 3.11): skipped without it.

Looked up, not imported: armctl imports MuJoCo itself (without an OpenGL backend, which is
what makes the import slow) when the first world is built."""

import importlib.util
import os
import sys

import pytest

if importlib.util.find_spec("mujoco") is None:
    # CI installs the test extra, which has MuJoCo on Python >= 3.11 (.ci/run): there a
    # missing MuJoCo is a failure, not a skip that would leave the physics untested; on 3.10
    # (no MuJoCo 4 wheel) and elsewhere the tests say what to install
    if os.environ.get("CI") and sys.version_info >= (3, 11):
        pytest.fail("CI must install the test extra's MuJoCo for the physics tests "
                    "(.ci/run: pip install -e '.[test]')", pytrace=False)
    pytest.skip("the [physics] extra (MuJoCo >= 4, Python >= 3.11) is not installed",
                allow_module_level=True)
