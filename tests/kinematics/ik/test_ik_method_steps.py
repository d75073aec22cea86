"""One iteration of each numeric IK method is the step docs/ik.md describes.

Each expected step is rebuilt here from the chain's own fk and Jacobian (numpy's pinv / lstsq
and a one-dimensional search for CCD), not from the solver's code, so a change to a method's
step (a dropped weight, a wrong sign, a lost limit rule) changes the answer and fails a test.
The cases are small and fast: they run first in the mutation run (tools/mutation.py).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from ik_helpers import shipped, two_link

from armctl.kinematics.chain import Chain, DHRow
from armctl.kinematics.ik import IKTarget, solve_ik

TOL = 1e-9


def _one(chain, target, seed, method, **kw):
    """q after one iteration of ``method`` from ``seed`` (no restarts, no diagnosis)."""
    kw.setdefault("max_iterations", 1)
    return solve_ik(chain, target, seed=seed, method=method, restarts=0, explain=False, **kw)


def _log3(R: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of a rotation matrix, away from π (enough for small test steps)."""
    c = max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))
    th = math.acos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    return v if th < 1e-9 else v * (th / math.sin(th))


def _residual(chain: Chain, q, target, scale: float):
    """Error (target minus current; orientation rows times ``scale`` m/rad) and its Jacobian."""
    T, J = chain.fk(q), chain.jacobian(q)
    if np.shape(target) == (4, 4):
        e = np.concatenate([target[:3, 3] - T[:3, 3],
                            scale * _log3(target[:3, :3] @ T[:3, :3].T)])
        return e, np.vstack([J[:3], scale * J[3:]])
    return np.asarray(target, float) - T[:3, 3], J[:3]


def _error(chain: Chain, q, target) -> float:
    T = chain.fk(q)
    p = target[:3, 3] if np.shape(target) == (4, 4) else np.asarray(target, float)
    return float(np.linalg.norm(T[:3, 3] - p))


def _near_case(name="so101", dq=0.05):
    chain = shipped(name)
    seed = chain.mid() + 0.1
    return chain, seed, chain.fk(seed + dq)[:3, 3]


# --- pseudo-inverse -------------------------------------------------------------------------

@pytest.mark.parametrize(("w", "col"), [
    (None, None), ([1, 4, 1, 9, 1], None), (None, [1, 1, 3, 1, 1]),
    ([2, 1, 1, 1, 5], [1, 2, 1, 1, 1])])
def test_pinv_step_is_the_weighted_scaled_minimum_norm_step(w, col):
    # Δq = S (J S)⁺ e with S = diag(col / √w): the least-squares step that moves heavy joints
    # least and lets large-scale joints take more
    chain, seed, p = _near_case()
    s = np.ones(chain.dof) if col is None else np.asarray(col, float)
    if w is not None:
        s = s / np.sqrt(np.asarray(w, float))
    e, J = _residual(chain, seed, p, 0.2)
    want = seed + s * (np.linalg.pinv(J * s) @ e)
    got = _one(chain, p, seed, "pinv", weights=w, column_scale=col).q
    assert np.allclose(got, want, atol=TOL, rtol=0), got - want


def _far_so101():
    chain = shipped("so101")
    seed = chain.mid()
    return chain, seed, chain.fk(seed + np.array([0.9, -0.7, 0.8, 0.6, 0.0]))[:3, 3]


def test_pinv_caps_a_long_step_at_half_a_radian_and_halves_it_until_the_error_drops():
    chain, seed, p = _far_so101()
    e, J = _residual(chain, seed, p, 0.2)
    full = np.linalg.pinv(J) @ e
    assert np.abs(full).max() > 0.5  # the case needs the cap
    step = full * (0.5 / np.abs(full).max())
    e0 = _error(chain, seed, p)
    for _ in range(7):  # the documented rule, rebuilt: halve until the error drops
        if _error(chain, chain.clip(seed + step), p) < e0:
            break
        step = step * 0.5
    got = _one(chain, p, seed, "pinv").q
    assert np.allclose(got, chain.clip(seed + step), atol=TOL, rtol=0)
    assert _error(chain, got, p) < e0


def test_pinv_halves_when_the_capped_step_overshoots():
    # a far target from a folded arm: the first (capped) Gauss–Newton step makes things worse,
    # so the line search must shorten it: the step taken is a half (or less) of the capped step
    chain = shipped("so101")
    seed = np.array([-1.6, 1.3, 1.5, -0.8, 0.0])
    p = chain.fk([-0.1, -1.1, 1.6, 1.3, 2.6])[:3, 3]
    e, J = _residual(chain, seed, p, 0.2)
    full = np.linalg.pinv(J) @ e
    capped = full * min(1.0, 0.5 / np.abs(full).max())
    e0 = _error(chain, seed, p)
    assert _error(chain, chain.clip(seed + capped), p) >= e0  # the case needs the halving
    got = _one(chain, p, seed, "pinv").q
    k = np.abs(got - seed).max() / np.abs(capped).max()
    assert k <= 0.5 + 1e-12 and math.log2(k) == pytest.approx(round(math.log2(k)), abs=1e-9)
    assert np.allclose(got, chain.clip(seed + k * capped), atol=TOL, rtol=0)
    assert _error(chain, got, p) < e0


def _at_limit(side: int = 1):
    """so101 with wrist_flex on its upper (side 1) or lower (side 0) limit and a target that
    asks it to go further out."""
    chain = shipped("so101")
    j = 3
    seed = chain.mid()
    seed[j] = chain.limits[j, side]
    ask = seed.copy()
    ask[j] += 0.15 if side else -0.15
    ask[1] += 0.05
    return chain, seed, chain.fk(ask)[:3, 3], j


@pytest.mark.parametrize("side", [0, 1])
def test_pinv_freezes_a_joint_on_its_limit_and_solves_for_the_others(side):
    chain, seed, p, j = _at_limit(side)
    e, J = _residual(chain, seed, p, 0.2)
    out = (np.linalg.pinv(J) @ e)[j]
    assert out > 0 if side else out < 0  # the free step would push it out
    free = np.arange(chain.dof) != j
    want = seed.copy()
    want[free] += np.linalg.pinv(J[:, free]) @ e
    got = _one(chain, p, seed, "pinv").q
    assert got[j] == chain.limits[j, side]
    assert np.allclose(got, want, atol=TOL, rtol=0)


def test_a_fixed_step_size_takes_beta_times_the_step_even_when_the_error_rises():
    chain = shipped("so101")
    seed = np.array([-1.6, 1.3, 1.5, -0.8, 0.0])  # the overshooting case above
    p = chain.fk([-0.1, -1.1, 1.6, 1.3, 2.6])[:3, 3]
    e, J = _residual(chain, seed, p, 0.2)
    step = 0.9 * (np.linalg.pinv(J) @ e)
    step *= min(1.0, 0.5 / np.abs(step).max())
    got = _one(chain, p, seed, "pinv", step_size=0.9).q
    assert np.allclose(got, chain.clip(seed + step), atol=TOL, rtol=0)
    assert _error(chain, got, p) > _error(chain, seed, p)  # no line search: as documented


@pytest.mark.parametrize("method", ["pinv", "jt", "lm"])
@pytest.mark.parametrize("step_size", [0.5, "adaptive"])
def test_every_jacobian_method_solves_a_pose_with_or_without_a_fixed_step(method, step_size):
    # the orientation rows (scaled by orientation_scale) are part of every method's step
    chain = shipped("ur5")
    seed = chain.mid() + 0.2
    T = chain.fk(seed + np.array([0.05, -0.04, 0.06, 0.05, -0.05, 0.04]))
    res = solve_ik(chain, T, seed=seed, method=method, restarts=0, step_size=step_size,
                   max_iterations=3000, explain=False)
    assert res.success, res.message
    got = chain.fk(res.q)
    assert np.linalg.norm(got[:3, 3] - T[:3, 3]) <= 1e-4
    assert np.linalg.norm(_log3(T[:3, :3] @ got[:3, :3].T)) <= 1e-3


def test_pinv_pose_step_weighs_orientation_by_the_orientation_scale():
    chain = shipped("ur5")
    seed = chain.mid() + 0.2
    T = chain.fk(seed + np.array([0.02, -0.03, 0.02, 0.04, -0.03, 0.05]))
    for scale in (0.2, 0.7):
        e, J = _residual(chain, seed, T, scale)
        want = seed + np.linalg.pinv(J) @ e
        got = _one(chain, T, seed, "pinv", orientation_scale=scale).q
        assert np.allclose(got, want, atol=1e-8, rtol=0), scale


# --- Jacobian transpose ---------------------------------------------------------------------

def _jt_step(J, e, winv, beta=1.0):
    """Δq = β·α·g, g = W⁻¹S²Jᵀe, α = eᵀ(Jg) / |Jg|² (the error-optimal length along g)."""
    g = winv * (J.T @ e)
    Jg = J @ g
    return beta * float(e @ Jg) / float(Jg @ Jg) * g


@pytest.mark.parametrize(("w", "col", "beta"), [
    (None, None, "adaptive"), ([1, 4, 1, 9, 1], None, 0.5), (None, [1, 1, 3, 1, 1], "adaptive")])
def test_jt_step_is_the_weighted_gradient_at_its_optimal_length(w, col, beta):
    chain, seed, p = _near_case()
    winv = np.ones(chain.dof) if w is None else 1.0 / np.asarray(w, float)
    if col is not None:
        winv = winv * np.asarray(col, float) ** 2
    e, J = _residual(chain, seed, p, 0.2)
    want = seed + _jt_step(J, e, winv, 1.0 if beta == "adaptive" else beta)
    got = _one(chain, p, seed, "jt", weights=w, column_scale=col, step_size=beta).q
    assert np.allclose(got, want, atol=TOL, rtol=0)


def test_jt_pose_step_includes_the_scaled_orientation_rows():
    chain = shipped("ur5")
    seed = chain.mid() + 0.2
    T = chain.fk(seed + np.array([0.02, -0.03, 0.02, 0.04, -0.03, 0.05]))
    e, J = _residual(chain, seed, T, 0.5)
    want = seed + _jt_step(J, e, np.ones(6))
    got = _one(chain, T, seed, "jt", orientation_scale=0.5).q
    assert np.allclose(got, want, atol=1e-8, rtol=0)


@pytest.mark.parametrize("side", [0, 1])
def test_jt_freezes_a_joint_on_its_limit(side):
    chain, seed, p, j = _at_limit(side)
    e, J = _residual(chain, seed, p, 0.2)
    out = (J.T @ e)[j]
    assert out > 0 if side else out < 0  # the gradient points out of the limit
    J = J.copy()
    J[:, j] = 0.0  # the frozen joint leaves the step (and its length)
    want = seed + _jt_step(J, e, np.ones(chain.dof))
    got = _one(chain, p, seed, "jt").q
    assert got[j] == chain.limits[j, side]
    assert np.allclose(got, want, atol=TOL, rtol=0)


@pytest.mark.parametrize("method", ["lm", "pinv", "jt", "ccd"])
def test_an_attempt_takes_exactly_the_iterations_it_is_given(method):
    chain, seed, p = _far_so101()
    for k in (1, 3):
        res = _one(chain, p, seed, method, max_iterations=k, step_size=0.05
                   if method != "ccd" else "adaptive", max_joint_step=0.01 if method == "ccd"
                   else None)
        assert not res.success and res.iterations == k


@pytest.mark.parametrize("method", ["lm", "pinv", "jt", "ccd"])
def test_a_pose_met_in_position_but_not_in_orientation_is_not_a_success(method):
    # the SO-101's tool heading follows its base yaw: a pose turned 0.5 rad about the vertical
    # can be met in position (orientation weighs almost nothing here) but never in orientation
    chain = shipped("so101")
    q = chain.mid() + 0.2
    T = chain.fk(q)
    c, s_ = math.cos(0.5), math.sin(0.5)
    T[:3, :3] = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ T[:3, :3]
    res = solve_ik(chain, T, seed=q, method=method, task="pose", restarts=1,
                   orientation_scale=1e-4, max_iterations=300, explain=False)
    assert not res.success
    assert res.orientation_error > 0.1


# --- Levenberg–Marquardt --------------------------------------------------------------------

def test_lm_lowers_the_error_at_every_iteration_until_it_converges():
    chain, seed, p = _far_so101()
    errs = [_error(chain, _one(chain, p, seed, "lm", max_iterations=k).q, p) for k in range(8)]
    assert all(b < a or a < 1e-4 for a, b in itertools.pairwise(errs)), errs
    assert errs[-1] < 1e-4


@pytest.mark.parametrize("side", [0, 1])
@pytest.mark.parametrize("col", [None, [1.0, 1.0, 2.0, 1.0, 1.0]])
def test_lm_freezes_a_joint_on_its_limit_and_still_gains(side, col):
    chain, seed, p, j = _at_limit(side)
    got = _one(chain, p, seed, "lm", column_scale=col).q
    assert got[j] == chain.limits[j, side]
    assert np.abs(np.delete(got - seed, j)).max() > 1e-3  # the others took the step
    assert _error(chain, got, p) < 0.5 * _error(chain, seed, p)


def test_lm_first_step_is_nearly_gauss_newton_near_the_target():
    # tiny damping at the start: on a near target the first LM step is the weighted
    # least-squares step, within the damping's effect
    chain, seed, p = _near_case(dq=0.01)
    w = np.array([1.0, 4.0, 1.0, 9.0, 1.0])
    e, J = _residual(chain, seed, p, 0.2)
    s = 1.0 / np.sqrt(w)
    gn = s * (np.linalg.pinv(J * s) @ e)
    got = _one(chain, p, seed, "lm", weights=w).q - seed
    assert np.linalg.norm(got - gn) < 0.02 * np.linalg.norm(gn)


# --- CCD ------------------------------------------------------------------------------------

def _objective(chain: Chain, q, target, scale: float) -> float:
    """What CCD minimises joint by joint: squared position error plus scale² times the
    squared differences of the constrained tool axes."""
    T = chain.fk(q)
    if isinstance(target, IKTarget):
        a = T[:3, 2] - np.asarray(target.axis) / np.linalg.norm(target.axis)
        return float(np.sum((T[:3, 3] - target.position) ** 2) + scale ** 2 * (a @ a))
    if np.shape(target) == (4, 4):
        return float(np.sum((T[:3, 3] - target[:3, 3]) ** 2)
                     + scale ** 2 * np.sum((T[:3, :3] - target[:3, :3]) ** 2))
    return float(np.sum((T[:3, 3] - np.asarray(target)) ** 2))


def _best_value(f, lo: float, hi: float) -> float:
    """argmin of f on [lo, hi] by a fine grid, then golden-section search in the best cell."""
    xs = np.linspace(lo, hi, 2001)
    k = int(np.argmin([f(x) for x in xs]))
    a, b = xs[max(k - 1, 0)], xs[min(k + 1, len(xs) - 1)]
    g = (math.sqrt(5) - 1) / 2
    for _ in range(80):
        c, d = b - g * (b - a), a + g * (b - a)
        if f(c) < f(d):
            b = d
        else:
            a = c
    x = (a + b) / 2
    return min((x, lo, hi), key=f)


def _best_near(f, lo: float, hi: float, now: float) -> float:
    """The best value on [lo, hi]; of equal ones (a turn of 2π apart) the one nearest ``now``;
    ``now`` itself when the joint does not change f at all."""
    if np.ptp([f(x) for x in np.linspace(lo, hi, 64)]) < 1e-14:
        return now
    best = _best_value(f, lo, hi)
    same = [best + k * 2 * math.pi for k in (-1, 0, 1)
            if lo <= best + k * 2 * math.pi <= hi]
    return min(same, key=lambda x: abs(x - now))


def _ccd_sweep(chain: Chain, q0, target, scale=0.2, w=None, cap=math.inf) -> np.ndarray:
    """One CCD sweep rebuilt by search: joint by joint, last to first, each joint moves
    min(w)/w_i of the way to its best value inside its limits (at most ``cap``); a partial
    move that would raise the objective is not taken."""
    q = np.array(q0, float)
    w = np.ones(chain.dof) if w is None else np.asarray(w, float)
    for i in range(chain.dof - 1, -1, -1):
        def f(x, i=i):
            qq = q.copy()
            qq[i] = x
            return _objective(chain, qq, target, scale)
        best = _best_near(f, *chain.limits[i], q[i])
        t = float(np.clip((w.min() / w[i]) * (best - q[i]), -cap, cap))
        if not math.isclose(t, best - q[i], abs_tol=1e-12) and f(q[i] + t) > f(q[i]):
            t = 0.0
        q[i] += t
    return q


def _ccd_case(name, task, k=0):
    chain = shipped(name)
    rng = np.random.default_rng(40 + k)
    seed = chain.mid() + rng.uniform(-0.4, 0.4, chain.dof)
    T = chain.fk(chain.clip(seed + rng.uniform(-0.6, 0.6, chain.dof)))
    if task == "pose":
        return chain, seed, T
    if task == "position+axis":
        return chain, seed, IKTarget(T[:3, 3], axis=T[:3, 2])
    return chain, seed, T[:3, 3]


@pytest.mark.parametrize(("name", "task", "k"), [
    ("so101", "position", 0), ("so101", "position", 1), ("koch", "position", 0),
    ("ur5", "pose", 0), ("panda", "pose", 1), ("ur5", "position+axis", 0)])
def test_a_ccd_sweep_sets_each_joint_to_its_best_value_last_to_first(name, task, k):
    chain, seed, target = _ccd_case(name, task, k)
    want = _ccd_sweep(chain, seed, target)
    got = _one(chain, target, seed, "ccd", task=task).q
    assert np.allclose(got, want, atol=1e-6, rtol=0), got - want


def test_ccd_weighs_orientation_by_the_orientation_scale():
    chain, seed, T = _ccd_case("ur5", "pose")
    a = _one(chain, T, seed, "ccd", orientation_scale=0.05).q
    b = _one(chain, T, seed, "ccd", orientation_scale=0.8).q
    assert np.allclose(b, _ccd_sweep(chain, seed, T, scale=0.8), atol=1e-6, rtol=0)
    assert np.abs(a - b).max() > 1e-3


def test_a_ccd_sweep_with_weights_and_a_step_cap_is_relaxed_and_capped():
    chain, seed, p = _ccd_case("so101", "position")
    w = np.array([1.0, 2.0, 1.0, 5.0, 1.0])
    want = _ccd_sweep(chain, seed, p, w=w, cap=0.08)
    got = _one(chain, p, seed, "ccd", weights=w, max_joint_step=0.08).q
    assert np.allclose(got, want, atol=1e-6, rtol=0), got - want
    assert np.abs(got - seed).max() <= 0.08 + 1e-12


def _planar(limits2=(-3.0, 3.0)) -> Chain:
    """A 2R arm whose forearm sits 10 cm above the elbow (so the elbow sees the tool and
    the target off its plane of motion)."""
    return Chain.from_dh([DHRow(0.3), DHRow(0.2, 0.0, 0.1)], limits=[(-3.0, 3.0), limits2],
                         name="2r")


@pytest.mark.parametrize(("limits2", "best", "want"), [
    ((0.2, 6.2), -0.3, 2 * math.pi - 0.3), ((-6.2, -0.2), 0.3, 0.3 - 2 * math.pi)])
def test_ccd_reaches_its_best_angle_the_other_way_round_when_the_limits_demand_it(
        limits2, best, want):
    # the elbow's best angle is only inside its limits one turn away
    chain = _planar(limits2)
    seed = np.array([0.4, 0.5 if best < 0 else -0.5])
    p = chain.fk([0.4, best])[:3, 3]
    got = _one(chain, p, seed, "ccd").q
    assert got[1] == pytest.approx(want, abs=1e-9)
    assert _error(chain, got, p) < 1e-9


def test_a_heavy_joint_does_not_take_a_partial_move_the_long_way_round():
    # the same elbow, weighted 4x: a quarter of the long way round (≈1.4 rad) would leave it
    # further from its best angle than it started, so it stays, and the error does not grow
    chain = _planar((0.2, 6.2))
    seed = np.array([0.4, 0.5])
    p = chain.fk([0.4, -0.3])[:3, 3]
    got = _one(chain, p, seed, "ccd", weights=[1.0, 4.0]).q
    assert got[1] == 0.5
    assert _error(chain, got, p) <= _error(chain, seed, p)
    assert np.allclose(got, _ccd_sweep(chain, seed, p, w=[1.0, 4.0]), atol=1e-6, rtol=0)


@pytest.mark.parametrize("turn", [math.pi, math.pi / 2])
def test_a_ccd_joint_whose_best_turn_has_a_zero_sine_or_cosine_still_turns(turn):
    # the target straight behind the elbow (k3 = 0) or square to its link (k2 - k1 = 0): one
    # coefficient of the objective vanishes, the joint still changes it
    chain = two_link()
    seed = np.array([0.3, 0.6])
    o = 0.3 * np.array([math.cos(0.3), math.sin(0.3), 0.0])
    v = chain.fk(seed)[:3, 3] - o
    c, s = math.cos(turn), math.sin(turn)
    p = o + 2.0 * np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], 0.0])
    got = _one(chain, p, seed, "ccd").q
    assert np.allclose(got, _ccd_sweep(chain, seed, p), atol=1e-6, rtol=0), got
    assert abs(math.remainder(got[1] - seed[1] - turn, 2 * math.pi)) < 1e-9


def test_a_heavy_joint_takes_a_partial_move_the_short_way_with_the_tool_far_along_its_axis():
    # the forearm rises 30 cm above a 5 cm elbow link: the part of the objective that the
    # elbow cannot change (along its axis) is 36 times the part it can, and must not count
    chain = Chain.from_dh([DHRow(0.3), DHRow(0.05, 0.0, 0.3)], limits=[(-3.0, 3.0)] * 2,
                          name="2r-tall")
    seed = np.array([0.4, 0.2])
    p = chain.fk([0.4, 1.0])[:3, 3]
    got = _one(chain, p, seed, "ccd", weights=[1.0, 4.0]).q
    assert np.allclose(got, _ccd_sweep(chain, seed, p, w=[1.0, 4.0]), atol=1e-6, rtol=0)
    assert got[1] == pytest.approx(0.2 + 0.8 / 4, abs=1e-9)  # a quarter of the way


@pytest.mark.parametrize(("name", "task"), [("so101", "position"), ("ur5", "pose"),
                                            ("koch", "position")])
def test_a_ccd_sweep_in_narrow_limits_stops_each_joint_at_its_better_limit(name, task):
    chain, seed, target = _ccd_case(name, task, 2)
    narrow = chain.with_limits(np.column_stack([seed - 0.05, seed + 0.05]))
    want = _ccd_sweep(narrow, seed, target)
    got = _one(narrow, target, seed, "ccd", task=task).q
    assert np.allclose(got, want, atol=1e-6, rtol=0), got - want
    assert np.sum(np.isclose(np.abs(got - seed), 0.05, atol=1e-9)) >= 2  # limits were met


def test_ccd_stops_a_joint_at_the_better_limit_when_its_best_angle_is_outside():
    chain = _planar((-0.5, 0.5))
    seed = np.array([0.1, 0.2])
    for want_elbow in (1.2, -1.4):  # beyond the upper / the lower limit
        p = chain.fk([0.1, want_elbow])[:3, 3]
        got = _one(chain, p, seed, "ccd").q
        assert got[1] == pytest.approx(0.5 if want_elbow > 0 else -0.5, abs=1e-12)
        assert np.allclose(got, _ccd_sweep(chain, seed, p), atol=1e-6, rtol=0)


@pytest.mark.parametrize(("limits2", "best", "want"), [((-2.0, 1.5), 2.8, 1.5),
                                                      ((-1.5, 2.0), -2.8, -1.5)])
def test_ccd_picks_the_better_limit_by_the_objective_when_a_limit_lies_past_a_quarter_turn(
        limits2, best, want):
    # the best elbow angle is out of reach either way round; the nearer limit in angle (1.3
    # rad off, against 1.48 the other way) wins, although the other limit is past π/2
    chain = _planar(limits2)
    seed = np.array([0.1, 0.0])
    p = chain.fk([0.1, best])[:3, 3]
    got = _one(chain, p, seed, "ccd").q
    assert got[1] == pytest.approx(want, abs=1e-12)
    assert np.allclose(got, _ccd_sweep(chain, seed, p), atol=1e-6, rtol=0)


def _polar() -> Chain:
    """A yaw joint carrying a horizontal telescope (prismatic, m) 10 cm off its axis (so how
    far it slides changes where the yaw has to point)."""
    return Chain.from_dh([DHRow(0.1, math.pi / 2, 0.1, 0.0),
                          DHRow(0.0, 0.0, 0.0, 0.0, "prismatic")],
                         limits=[(-3.0, 3.0), (0.05, 0.4)], name="polar")


@pytest.mark.parametrize(("w", "cap", "ang"), [
    (None, None, 0.9), ([3.0, 1.0], None, 0.9), ([1.0, 2.0], 0.04, 0.9),  # slides in to 5 cm
    (None, None, -1.2), ([1.0, 3.0], None, -1.2), ([1.0, 1.0], 0.03, -1.2)])  # slides out
def test_a_ccd_sweep_slides_a_prismatic_joint_by_the_error_along_its_axis(w, cap, ang):
    # the telescope points at -1.37 rad; a target at 0.9 rad is behind it (the slide stops on
    # its 5 cm limit), one at -1.2 rad nearly ahead (it slides out, relaxed and capped)
    chain = _polar()
    seed = np.array([0.2, 0.15])
    p = np.array([0.35 * math.cos(ang), 0.35 * math.sin(ang), 0.1])
    want = _ccd_sweep(chain, seed, p, w=w, cap=math.inf if cap is None else cap)
    got = _one(chain, p, seed, "ccd", weights=w, max_joint_step=cap).q
    assert np.allclose(got, want, atol=1e-6, rtol=0), got - want
    assert chain.within_limits(got)


def test_ccd_solves_a_chain_with_a_prismatic_joint():
    chain = _polar()
    p = np.array([0.25 * math.cos(-1.1), 0.25 * math.sin(-1.1), 0.1])
    res = solve_ik(chain, p, seed=[0.2, 0.15], method="ccd", restarts=0, explain=False)
    assert res.success and res.q[1] == pytest.approx(math.sqrt(0.25**2 - 0.1**2), abs=1e-4)
