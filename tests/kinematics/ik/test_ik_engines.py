"""The numeric IK answers the same with the compiled kernels as without them (issue 23, item
11): the LM loop is one source run by CPython or by numba (armctl/kinematics/_scalar.py), so
a long-running process never changes its answers when the kernels load. Before, the numpy
loop and the kernel rounded differently and parted on about 1 target in 200 (koch, wx250s,
omx, so101: up to 3.14 rad apart, both valid). The closed forms likewise (items 2 and 11):
their common path is one source too (armctl/kinematics/ik/_cf_core.py); before, numpy and
the kernel each wrote the formulas and were held together only to 1e-9."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from ik_helpers import SHIPPED, random_q, shipped, target_for

from armctl.kinematics import kernels
from armctl.kinematics.ik import IKTarget, fast, solve_ik
from armctl.kinematics.ik import solve as ik_solve

pytest.importorskip("numba")
pytest.importorskip("scipy")  # numba compiles numpy.linalg against SciPy's BLAS

pytestmark = [
    pytest.mark.fast_kernel,
    pytest.mark.skipif(os.environ.get("ARMCTL_IK_NUMBA") == "0",
                       reason="compiled IK kernels switched off by ARMCTL_IK_NUMBA=0"),
]

TASKS = ("position", "position+axis", "position+pitch", "pose")


@pytest.fixture(scope="module", autouse=True)
def _compiled(kernels_compiled_once):
    assert kernels.load()  # compiles, or loads from numba's on-disk cache
    yield
    kernels.unload()  # the rest of the suite runs the numpy path again


def _targets(name: str, count: int, seed: int):
    chain = shipped(name)
    rng = np.random.default_rng(seed)
    for i in range(count):
        task = TASKS[i % len(TASKS)]
        yield i, task, target_for(chain, random_q(chain, rng), task), random_q(chain, rng)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_lm_step_is_the_same_to_the_bit(name):
    """2,000 targets per arm, the four tasks in turn, each from a random start (limits block
    joints on the way) for two iterations: compiled and in CPython, the same joints, errors
    and iteration count to the last bit. Equal steps make equal runs of any length."""
    model = ik_solve.solver_for(shipped(name)).model
    apart = []
    for i, task, target, start in _targets(name, 2000, 2311):
        ctx = ik_solve._prepare(model, target, None, task, "lm", None, 1e-4, 1e-3, 2, 0, None,
                                0.2)
        starts = start[None, :]
        a = fast.lm_multi(model, ctx.task, starts, ctx.prm, compiled=True)
        b = fast.lm_multi(model, ctx.task, starts, ctx.prm, compiled=False)
        if not (np.array_equal(a[0], b[0]) and a[1:] == b[1:]):
            apart.append((i, task, float(np.abs(a[0] - b[0]).max())))
    assert not apart, f"{len(apart)} of 2000 LM runs parted: {apart[:5]}"


@pytest.mark.parametrize("name", SHIPPED)
def test_solve_ik_answers_the_same_with_and_without_the_kernels(name, monkeypatch):
    """Whole solves with the defaults (closed form where the arm has one, LM with its
    restarts otherwise; method lm for every task too): the same success, iterations,
    joints and errors to the last bit from a random seed (both the LM and the closed forms
    are one source each; the numpy family code a miss falls to is the same in either)."""
    assert fast.AVAILABLE
    chain = shipped(name)
    apart = []
    for i, task, target, seed in _targets(name, 16, 17):
        for method in ("auto", "lm"):
            kw = {"seed": seed, "method": method, "task": task, "explain": False}
            compiled = solve_ik(chain, target, **kw)
            monkeypatch.setattr(ik_solve, "USE_FAST", False)
            plain = solve_ik(chain, target, **kw)
            monkeypatch.setattr(ik_solve, "USE_FAST", True)
            gap = float(np.abs(compiled.q - plain.q).max())
            if not (np.array_equal(compiled.q, plain.q) and compiled.success == plain.success
                    and compiled.iterations == plain.iterations
                    and compiled.position_error == plain.position_error
                    and compiled.orientation_error == plain.orientation_error):
                apart.append((i, task, method, gap))
    assert not apart, f"{len(apart)} of 32 solves answered differently: {apart[:5]}"


# arm -> the tasks its closed-form core serves
CASES = {name: ("position", "position+pitch", "pose") for name in ("so101", "koch", "px100",
                                                                   "omx")}
CASES.update({name: ("pose",) for name in ("wx250s", "puma560", "ur5")})
COUNT = 2000


def _far(target, task: str):
    """The target moved 3 times as far from the origin: out of every arm's reach."""
    if task == "pose":
        T = target.copy()
        T[:3, 3] *= 3.0
        return T
    if task == "position":
        return 3.0 * target
    return IKTarget(3.0 * np.asarray(target.position), pitch=target.pitch)


def _core(geo):
    if geo.family == "yaw_planar":
        return fast.closed_form_yaw_planar
    return fast.closed_form_ur if geo.family == "ur" else fast.closed_form_spherical


@pytest.mark.parametrize("name", list(CASES))
def test_every_closed_form_is_the_same_to_the_bit(name):
    """2,000 targets per arm, its tasks in turn (fk of random joints inside the limits; one
    in ten moved out of reach), each from a random seed: compiled and in CPython, the same
    found, joints and errors to the last bit."""
    chain = shipped(name)
    solver = ik_solve.solver_for(chain)
    model, geo = solver.model, solver.geometry
    core = _core(geo)
    tasks = CASES[name]
    rng = np.random.default_rng(2311)
    apart, found = [], 0
    for i in range(COUNT):
        task = tasks[i % len(tasks)]
        target = target_for(chain, random_q(chain, rng), task)
        if i % 10 == 9:
            target = _far(target, task)
        ctx = ik_solve._prepare(model, target, random_q(chain, rng), task, "auto", None, 1e-4,
                                1e-3, None, None, None, 0.2)
        a = core(model, geo, ctx.task, ctx.seed, ctx.prm, compiled=True)
        b = core(model, geo, ctx.task, ctx.seed, ctx.prm, compiled=False)
        found += bool(a[3])
        if not (np.array_equal(a[0], b[0]) and a[1:] == b[1:]):
            apart.append((i, task, float(np.abs(a[0] - b[0]).max())))
    assert not apart, f"{len(apart)} of {COUNT} closed forms parted: {apart[:5]}"
    assert found > COUNT // 2  # the core itself answers most reachable targets


@pytest.mark.parametrize("name", ["puma560", "wx250s"])
def test_a_straight_spherical_wrist_keeps_the_seeds_q4_in_both_engines(name):
    """q5 + δ = 0: the wrist's first and last axes line up and only q4 + q6 is fixed; the core
    keeps the seed's q4 (or q4 + π: both wrist branches are offered), and the two engines
    answer the same to the bit."""
    chain = shipped(name)
    solver = ik_solve.solver_for(chain)
    model, geo = solver.model, solver.geometry
    delta = geo.zyz[2]
    rng = np.random.default_rng(4)
    straight = 0
    for _ in range(40):
        q = random_q(chain, rng)
        q[4] = -delta
        seed = random_q(chain, rng)
        ctx = ik_solve._prepare(model, chain.fk(q), seed, "pose", "auto", None, 1e-4, 1e-3,
                                None, None, None, 0.2)
        a = fast.closed_form_spherical(model, geo, ctx.task, ctx.seed, ctx.prm, compiled=True)
        b = fast.closed_form_spherical(model, geo, ctx.task, ctx.seed, ctx.prm,
                                       compiled=False)
        assert np.array_equal(a[0], b[0]) and a[1:] == b[1:]
        assert solve_ik(chain, chain.fk(q), seed=seed).success
        if a[3] and abs(np.sin(a[0][4] + delta)) < 1e-9:  # this answer has the straight wrist
            straight += 1
            turn = abs(math.remainder(a[0][3] - ctx.seed[3], 2 * math.pi))
            assert min(turn, abs(turn - math.pi)) < 1e-9
    assert straight >= 5
