"""The optional numba LM kernel gives the same kind of answers as the numpy path."""

from __future__ import annotations

import os

import numpy as np
import pytest
from ik_helpers import check_errors, random_q, shipped, target_for

from armctl.kinematics import kernels
from armctl.kinematics.ik import fast, solve_ik

pytest.importorskip("numba")
pytest.importorskip("scipy")  # numba compiles numpy.linalg against SciPy's BLAS

pytestmark = [
    pytest.mark.slow,
    pytest.mark.fast_kernel,
    pytest.mark.skipif(os.environ.get("ARMCTL_IK_NUMBA") == "0",
                       reason="compiled IK kernels switched off by ARMCTL_IK_NUMBA=0"),
]


@pytest.fixture(scope="module", autouse=True)
def _compiled(kernels_compiled_once):
    assert kernels.load()  # compiles, or loads from numba's on-disk cache
    yield
    kernels.unload()  # the rest of the suite runs the numpy path again


@pytest.mark.parametrize("task", ["pose", "position", "position+axis", "position+pitch"])
def test_kernel_solves_what_the_numpy_path_solves(task):
    assert fast.AVAILABLE
    chain = shipped("panda")
    rng = np.random.default_rng(21)
    for _ in range(8):
        target = target_for(chain, random_q(chain, rng), task)
        res = solve_ik(chain, target, method="lm", task=task)  # kernel (numba installed)
        assert chain.within_limits(res.q)
        assert res.success, res.message
        pe, oe = check_errors(chain, target, task, res.q)
        assert pe <= 1e-4 and oe <= 1e-3
        assert abs(pe - res.position_error) < 1e-9


def test_kernel_never_calls_an_unreachable_pose_a_success():
    chain = shipped("ur5")
    T = chain.fk(chain.mid())
    T[:3, 3] = [2.0, 0.0, 0.3]  # out of reach: the reach test answers before any iteration
    assert not solve_ik(chain, T, method="lm").success
    # inside the reach sphere but with the limits squeezed: LM must stall, not pretend
    from armctl.kinematics.chain import Chain

    tight = Chain.from_dh([(0.3, 0.0, 0.0, 0.0), (0.2, 0.0, 0.0, 0.0)], limits=[(0, 0.5), (0, 0.5)])
    res = solve_ik(tight, tight.fk([-0.4, 0.3])[:3, 3], method="lm", restarts=5)
    assert not res.success and tight.within_limits(res.q)


@pytest.mark.parametrize("name", ["so101", "koch", "px100", "omx"])
@pytest.mark.parametrize("task", ["pose", "position+pitch", "position"])
def test_compiled_closed_form_matches_the_numpy_closed_form(name, task, monkeypatch):
    from armctl.kinematics.ik import solve as ik_solve

    chain = shipped(name)
    rng = np.random.default_rng(5)
    for _ in range(15):
        target = target_for(chain, random_q(chain, rng), task)
        seed = random_q(chain, rng)
        fast_res = solve_ik(chain, target, seed=seed)
        monkeypatch.setattr(ik_solve, "USE_FAST", False)
        ref = solve_ik(chain, target, seed=seed)
        monkeypatch.setattr(ik_solve, "USE_FAST", True)
        assert fast_res.success and ref.success
        assert chain.within_limits(fast_res.q)
        pe, oe = check_errors(chain, target, task, fast_res.q)
        assert pe <= 1e-4 and oe <= 1e-3
        if task != "position":  # exact tasks: the very same nearest branch
            assert np.allclose(fast_res.q, ref.q, atol=1e-6)


@pytest.mark.parametrize("name", ["puma560", "ur5", "wx250s"])
def test_compiled_six_dof_closed_forms_match_the_numpy_ones(name, monkeypatch):
    from armctl.kinematics.ik import solve as ik_solve

    chain = shipped(name)
    rng = np.random.default_rng(8)
    for _ in range(25):
        T = chain.fk(random_q(chain, rng))
        seed = random_q(chain, rng)
        fast_res = solve_ik(chain, T, seed=seed)
        monkeypatch.setattr(ik_solve, "USE_FAST", False)
        ref = solve_ik(chain, T, seed=seed)
        monkeypatch.setattr(ik_solve, "USE_FAST", True)
        assert fast_res.success and fast_res.method.startswith("analytic")
        assert np.allclose(fast_res.q, ref.q, atol=1e-6)  # the same nearest branch
        pe, oe = check_errors(chain, T, "pose", fast_res.q)
        assert pe <= 1e-4 and oe <= 1e-3



# (arm, task, targets): every closed-form path the kernels cover; the position task of the
# yaw-planar arms (a free tool angle searched for least motion) gets the most targets
CLOSED_FORM_CASES = ([(name, "position", 1000) for name in ("so101", "koch", "px100", "omx")]
                     + [(name, task, 250) for name in ("so101", "koch", "px100", "omx")
                        for task in ("position+pitch", "pose")]
                     + [(name, "pose", 250) for name in ("puma560", "ur5", "wx250s")])


@pytest.mark.parametrize(("name", "task", "count"), CLOSED_FORM_CASES)
def test_compiled_closed_forms_return_the_numpy_answer(name, task, count, monkeypatch):
    """A long-running process must not change its answers when the kernels load: the same
    branch, to 1e-9, from the default seed, on every target, compiled and in CPython (see
    test_ik_engines.py for the same to the bit; the least-motion tool angle of
    a position task was once chosen per yaw branch by the kernel and over all branches by
    numpy: koch answered 0.15 rad apart)."""
    from armctl.kinematics.ik import solve as ik_solve

    chain = shipped(name)
    rng = np.random.default_rng(23)
    apart = []
    for i in range(count):
        target = target_for(chain, random_q(chain, rng), task)
        fast_res = solve_ik(chain, target)
        monkeypatch.setattr(ik_solve, "USE_FAST", False)
        ref = solve_ik(chain, target)
        monkeypatch.setattr(ik_solve, "USE_FAST", True)
        if fast_res.success != ref.success or np.abs(fast_res.q - ref.q).max() > 1e-9:
            apart.append((i, float(np.abs(fast_res.q - ref.q).max())))
    assert not apart, f"{len(apart)} of {count} targets answered differently: {apart[:5]}"
