"""The one LM source (``armctl/kinematics/ik/_lm_core.py``), called directly, against hand work.

The residual of each task kind is checked row by row against geometry written with numpy
(cross products, projections) in frames where every component is non-zero: a tilted up
axis, a base off the origin, a tool axis along y or skewed, so that no term of the scalar
code vanishes. The loop runs on planar arms about z (one or two links) whose fk and
Jacobian are closed forms here, so one damped step is the normal equations solved by numpy,
and the damping adaptation, the limit rule, the restarts and the success test with its
tolerances are followed iteration by iteration. Units: m, rad; world frame. Milliseconds in
all: these tests come first in the mutation run (tools/mutation.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from armctl.kinematics._chain_core import fk_jac_into
from armctl.kinematics.ik import _lm_core
from armctl.kinematics.ik.tasks import Task, errors, residual
from armctl.kinematics.spatial import rotation_about, roty

POSE, POSITION, AXIS, PITCH = 0, 1, 2, 3  # the task kinds of _lm_core
I9 = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
Z = (0.0, 0.0, 1.0)


def _unit(*v: float) -> np.ndarray:
    a = np.array(v, float)
    return a / np.linalg.norm(a)


def _pose(R: np.ndarray, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _core_residual(kind, T, J, p_t, *, R_t=I9, tool=Z, axis=Z, up=Z, base=(0.0, 0.0, 0.0),
                   pitch=0.0, scale=1.0):
    """(rows, pe, oe, e, Jr) of ``_lm_core.residual``; its buffers start as NaN, so an entry
    it should write and does not shows."""
    n = J.shape[1]
    e, Jr = [math.nan] * 6, [math.nan] * (6 * n)
    m, pe, oe = _lm_core.residual(
        kind, T.ravel().tolist(), J.ravel().tolist(), list(map(float, p_t)), R_t,
        list(map(float, tool)), list(map(float, axis)), list(map(float, up)),
        list(map(float, base)), float(pitch), float(scale), e, Jr)
    return m, pe, oe, np.array(e), np.array(Jr).reshape(6, n)


def _turn_rows(J: np.ndarray, a: np.ndarray, scale: float) -> np.ndarray:
    """d(axis)/dq of a tool axis a turned by the joints' ω columns: ω × a, times ``scale``."""
    return scale * np.cross(J[3:].T, a).T


# --- residual: position + axis --------------------------------------------------------------

@pytest.mark.parametrize("tool", [(0.0, 1.0, 0.0), (0.0, 0.0, -1.0),
                                  tuple(_unit(0.36, -0.48, 0.8))])
def test_axis_residual_rows_and_error_for_any_tool_axis(tool):
    rng = np.random.default_rng(7)
    R = rotation_about(_unit(1.0, 2.0, 3.0), 0.7)
    T = _pose(R, (0.2, -0.1, 0.3))
    J = rng.normal(size=(6, 3))
    p_t, axis, scale = np.array([0.25, -0.05, 0.28]), _unit(-0.3, 0.5, 0.81), 0.4
    m, pe, oe, e, Jr = _core_residual(AXIS, T, J, p_t, tool=tool, axis=axis, scale=scale)
    a = R @ np.array(tool)
    assert m == 6
    assert pe == pytest.approx(np.linalg.norm(p_t - T[:3, 3]), abs=1e-15)
    # the angle between the tool axis and the wanted one, from sin and cos (no acos)
    assert oe == pytest.approx(math.atan2(np.linalg.norm(np.cross(a, axis)), a @ axis), abs=1e-14)
    np.testing.assert_allclose(e, np.r_[p_t - T[:3, 3], scale * (axis - a)], rtol=0, atol=1e-14)
    np.testing.assert_allclose(Jr[:3], J[:3], rtol=0, atol=0)
    np.testing.assert_allclose(Jr[3:], _turn_rows(J, a, scale), rtol=0, atol=1e-14)


# --- residual: position + pitch -------------------------------------------------------------

UP = _unit(0.2, -0.3, 0.93)  # a tilted arm: no component of up is 0
BASE = np.array([0.05, -0.02, 0.1])


def _pitch_axis(p_t, pitch: float, up=UP, base=BASE) -> np.ndarray:
    """The wanted approach direction make_task builds: pitch below the horizontal, facing
    away from the base axis towards the target."""
    rel = np.asarray(p_t) - base
    h = rel - up * (up @ rel)
    return math.cos(pitch) * h / np.linalg.norm(h) - math.sin(pitch) * up


@pytest.mark.parametrize("tool", [(0.0, 1.0, 0.0), tuple(_unit(0.36, -0.48, 0.8))])
@pytest.mark.parametrize("pitch", [0.4, -1.1, 2.6])
def test_pitch_residual_pulls_the_axis_to_the_wanted_pitch_in_its_own_vertical_plane(tool, pitch):
    R = rotation_about(_unit(-0.4, 1.0, 0.3), 1.2)
    T = _pose(R, (0.25, 0.12, 0.3))
    J = np.random.default_rng(3).normal(size=(6, 2))
    p_t, scale = np.array([0.3, 0.05, 0.25]), 0.7
    axis = _pitch_axis(p_t, pitch)
    m, pe, oe, e, Jr = _core_residual(PITCH, T, J, p_t, tool=tool, axis=axis, up=UP,
                                      base=BASE, pitch=pitch, scale=scale)
    a = R @ np.array(tool)
    h = a - UP * (UP @ a)  # the approach's horizontal part: it fixes the vertical plane
    hu = h / np.linalg.norm(h)
    # the approach's own pitch: below the horizontal, + facing away from the base axis
    out = 1.0 if h @ (T[:3, 3] - BASE) >= 0 else -1.0
    own = math.atan2(-(a @ UP), out * np.linalg.norm(h))
    assert m == 6
    assert pe == pytest.approx(np.linalg.norm(p_t - T[:3, 3]), abs=1e-15)
    assert oe == pytest.approx(abs(math.remainder(own - pitch, 2 * math.pi)), abs=1e-12)
    # the nearest direction with the wanted pitch in that plane, on the wanted axis' side
    side = 1.0 if hu @ axis >= 0 else -1.0
    want = abs(math.cos(pitch)) * side * hu - math.sin(pitch) * UP
    np.testing.assert_allclose(e, np.r_[p_t - T[:3, 3], scale * (want - a)], rtol=0, atol=1e-13)
    np.testing.assert_allclose(Jr[:3], J[:3], rtol=0, atol=0)
    np.testing.assert_allclose(Jr[3:], _turn_rows(J, a, scale), rtol=0, atol=1e-14)
    # the numpy reference (tasks.py) gives the same rows and error
    task = Task(kind="position+pitch", p=p_t, tool_axis=np.array(tool), axis=axis, pitch=pitch,
                up=UP, base_point=BASE)
    e_np, Jr_np = residual(task, T, J, scale)
    np.testing.assert_allclose(e, e_np, rtol=0, atol=1e-13)
    np.testing.assert_allclose(Jr, Jr_np, rtol=0, atol=1e-14)
    assert oe == pytest.approx(errors(task, T)[1], abs=1e-12)


@pytest.mark.parametrize("ahead", [0.01, -0.01])
def test_the_approach_faces_away_or_back_as_seen_from_the_base_axis_not_the_origin(ahead):
    """The TCP sits ``ahead`` m in front of the base point along the approach's horizontal
    direction, and the base point lies 0.5 m off the origin: only the base decides."""
    R = rotation_about(_unit(-0.4, 1.0, 0.3), 1.2)
    tool = np.array([0.0, 1.0, 0.0])
    a = R @ tool
    h = a - UP * (UP @ a)
    hu = h / np.linalg.norm(h)
    base = -0.5 * np.sign(h)  # seen from the origin the TCP is on the other side
    p = base + ahead * hu + 0.2 * UP
    pitch = 0.3
    _, _, oe, _, _ = _core_residual(PITCH, _pose(R, p), np.zeros((6, 1)), p, tool=tool,
                                    axis=_pitch_axis(p + hu, pitch, base=base), up=UP,
                                    base=base, pitch=pitch)
    own = math.atan2(-(a @ UP), math.copysign(np.linalg.norm(h), ahead))
    assert oe == pytest.approx(abs(math.remainder(own - pitch, 2 * math.pi)), abs=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_vertical_approach_is_pulled_to_the_wanted_axis_itself(sign):
    """Along ±up the approach has no azimuth of its own: the target's radial plane is used."""
    R = rotation_about(_unit(0.7, -0.2, 0.5), 0.9)
    tool = R.T @ (sign * UP)  # so the approach R · tool is ±up (to rounding)
    T = _pose(R, (0.25, 0.12, 0.3))
    J = np.random.default_rng(5).normal(size=(6, 2))
    p_t, pitch, scale = np.array([0.3, 0.05, 0.25]), 0.4, 0.7
    axis = _pitch_axis(p_t, pitch)
    _, _, oe, e, _ = _core_residual(PITCH, T, J, p_t, tool=tool, axis=axis, up=UP, base=BASE,
                                    pitch=pitch, scale=scale)
    a = R @ tool
    np.testing.assert_allclose(e[3:], scale * (axis - a), rtol=0, atol=1e-13)
    assert oe == pytest.approx(abs(-sign * math.pi / 2 - pitch), abs=1e-7)  # up: pitch -π/2


def _frame_with_first_column(a) -> np.ndarray:
    """A frame whose x column is ``a`` (the tool axis used below is x): residual reads only
    that column of the rotation for this tool axis."""
    T = np.eye(4)
    T[:3, 0] = a
    return T


def test_a_horizontal_part_of_1e_9_m_counts_as_a_vertical_approach():
    a = (1e-9, 0.0, -1.0)  # |horizontal part| = sqrt(1e-18) = 1e-9 exactly
    T = _frame_with_first_column(a)
    T[:3, 3] = (0.0, 0.3, 0.1)
    p_t, pitch = np.array([0.0, 0.3, 0.1]), 1.2
    axis = np.array([0.0, math.cos(pitch), -math.sin(pitch)])  # radial is +y here
    _, _, _, e, _ = _core_residual(PITCH, T, np.zeros((6, 1)), p_t, tool=(1.0, 0.0, 0.0),
                                   axis=axis, pitch=pitch)
    # the wanted axis itself, not the direction with the pitch in the approach's (x) plane
    np.testing.assert_allclose(e[3:], axis - np.array(a), rtol=0, atol=1e-15)


def test_an_approach_across_the_radial_direction_counts_as_facing_outwards():
    """Ties of the two side tests go to the front: h · r = 0 and h · axis = 0 exactly."""
    a = np.array([0.0, 0.6, -0.8])  # horizontal part (0, 0.6, 0) ⟂ the radial direction x
    T = _pose(np.column_stack([a, (1.0, 0.0, 0.0), np.cross(a, (1.0, 0.0, 0.0))]),
              (0.3, 0.0, 0.1))
    pitch = math.atan2(0.8, 0.6)  # the approach's own pitch, measured facing outwards
    axis = np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
    J = np.random.default_rng(1).normal(size=(6, 2))
    _, pe, oe, e, _ = _core_residual(PITCH, T, J, T[:3, 3], tool=(1.0, 0.0, 0.0), axis=axis,
                                     pitch=pitch)
    assert (pe, oe) == (0.0, 0.0)
    np.testing.assert_allclose(e, np.zeros(6), rtol=0, atol=1e-15)  # already on target
    task = Task(kind="position+pitch", p=T[:3, 3], tool_axis=np.array([1.0, 0.0, 0.0]),
                axis=axis, pitch=pitch)
    np.testing.assert_allclose(e, residual(task, T, J, 1.0)[0], rtol=0, atol=1e-15)


def test_the_pitch_error_is_the_short_way_round():
    T = _pose(roty(1.0), (0.3, 0.0, 0.1))  # approach x: pitch 1 rad below the horizontal
    _, _, oe, _, _ = _core_residual(PITCH, T, np.zeros((6, 1)), (0.3, 0.0, 0.1),
                                    tool=(1.0, 0.0, 0.0), axis=(-math.cos(3.0), 0.0, math.sin(3.0)),
                                    pitch=-3.0)
    assert oe == pytest.approx(2 * math.pi - 4.0, abs=1e-12)  # not 4 rad


# --- the loop on planar arms about z ---------------------------------------------------------

def _tx(length: float) -> list[float]:
    """A translation along x, flat (rows 0..2 of the chain's constants are read)."""
    return [1.0, 0.0, 0.0, length, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]


ONE = (0.2,)  # link lengths (m)
TWO = (0.3, 0.2)


def _F(links) -> list[float]:
    return [x for L in (0.0, *links) for x in _tx(L)]


def _planar(links, q):
    """Hand fk and world Jacobian (position rows) of a planar arm about z: p, J (3 x n)."""
    ang = np.cumsum(q)
    joints = np.vstack([[0.0, 0.0], np.cumsum([[L * math.cos(t), L * math.sin(t)]
                                              for L, t in zip(links, ang)], axis=0)])
    p = joints[-1]
    J = np.array([[-(p[1] - o[1]) for o in joints[:-1]], [p[0] - o[0] for o in joints[:-1]],
                  [0.0] * len(q)])
    return np.r_[p, 0.0], J


def _lm(links, p_t, starts, lower, upper, *, kind=POSITION, w=None, col=None, beta=1.0,
        max_iter=50, tol_p=1e-9, tol_o=1e-9, scale=1.0, tool=Z, axis=Z):
    n = len(links)
    return _lm_core.lm_multi(
        _F(links), [True] * n, list(lower), list(upper), list(w or [1.0] * n), kind,
        list(map(float, p_t)), I9, list(tool), list(axis), list(Z), [0.0, 0.0, 0.0], 0.0,
        scale, tol_p, tol_o, max_iter, [list(map(float, s)) for s in starts],
        list(col or [1.0] * n), beta)


def _damped(J, e, w, col, mu, E, blocked=()):
    """One damped step: dq = col · argmin |e - Js x|² + λ Σ w x² over the free joints,
    Js = J · col, λ = mu (|Js|²_F / n + 1e-12) + 1e-3 |e|² (|Js|_F over all joints)."""
    n = J.shape[1]
    Js = J * col
    lam = mu * (float(np.sum(Js * Js)) / n + 1e-12) + 1e-3 * E
    free = [i for i in range(n) if i not in blocked]
    A = Js[:, free].T @ Js[:, free] + lam * np.diag(np.asarray(w, float)[free])
    dq = np.zeros(n)
    dq[free] = np.linalg.solve(A, Js[:, free].T @ e) * np.asarray(col, float)[free]
    return dq


@pytest.mark.parametrize(("w", "col", "beta", "offset"), [
    ((1.0, 1.0), (1.0, 1.0), 1.0, (0.04, -0.03, 0.0)),
    ((2.0, 0.5), (1.5, 0.7), 0.6, (-0.02, 0.05, 0.0)),
    # a tiny scaled Jacobian near the target: the 1e-12 floor of λ is a third of it
    ((1.0, 1.0), (1e-6, 1e-6), 1.0, (1e-7, -5e-8, 0.0)),
])
def test_one_step_is_the_damped_normal_equation_solve(w, col, beta, offset):
    q0 = np.array([0.3, 0.5])
    p0, J = _planar(TWO, q0)
    p_t = p0 + np.array(offset)
    e = p_t - p0
    dq = _damped(J, e, w, np.array(col), 1e-3, float(e @ e))
    q, pe, oe, its, k, ok = _lm(TWO, p_t, [q0], (-3.0, -3.0), (3.0, 3.0), w=w, col=col,
                                beta=beta, max_iter=1)
    p1 = _planar(TWO, q0 + beta * dq)[0]
    assert np.linalg.norm(p_t - p1) < np.linalg.norm(e)  # the step is taken
    np.testing.assert_allclose(np.array(q) - q0, beta * dq, rtol=1e-7, atol=0)
    assert pe == pytest.approx(np.linalg.norm(p_t - p1), rel=1e-6)
    assert (oe, its, k, ok) == (0.0, 1, 0, False)


@pytest.mark.parametrize("side", ["upper", "lower"])
def test_a_joint_within_1e_12_rad_of_its_limit_does_not_step_further_out(side):
    """Joint 0 sits at the edge of the 1e-12 band and its free step points out: it is held,
    and joint 1 takes the step solved without it (λ from the full Jacobian)."""
    limit = 0.3
    q0 = np.array([limit - 1e-12 if side == "upper" else limit + 1e-12, 0.5])
    lower, upper = ((-3.0, -3.0), (limit, 3.0)) if side == "upper" else ((limit, -3.0), (3.0, 3.0))
    p0, J = _planar(TWO, q0)
    p_t = _planar(TWO, (limit + 0.1 if side == "upper" else limit - 0.1, 0.5))[0]
    e = p_t - p0
    free = _damped(J, e, (1.0, 1.0), np.ones(2), 1e-3, float(e @ e))
    assert free[0] > 0 if side == "upper" else free[0] < 0  # it points out of the limits
    dq = _damped(J, e, (1.0, 1.0), np.ones(2), 1e-3, float(e @ e), blocked=(0,))
    q, *_ = _lm(TWO, p_t, [q0], lower, upper, max_iter=1)
    assert q[0] == q0[0]
    assert q[1] == pytest.approx(q0[1] + dq[1], rel=1e-12)
    assert np.linalg.norm(p_t - _planar(TWO, q)[0]) < np.linalg.norm(e)


def test_a_start_against_its_limit_ends_after_one_rejected_step():
    """The target lies beyond the limit: the step is all blocked, nothing moves, the error
    does not drop, and the attempt ends (a restart is the cure); every start is tried."""
    p_t = (0.2 * math.cos(1.5), 0.2 * math.sin(1.5), 0.0)
    q, pe, oe, its, k, ok = _lm(ONE, p_t, [[1.0]] * 3, (-1.0,), (1.0,))
    assert (q, oe, its, k, ok) == ([1.0], 0.0, 3, 2, False)
    assert pe == pytest.approx(2 * 0.2 * math.sin(0.25), rel=1e-12)  # the chord to the target


def test_the_iterations_of_every_start_add_up_and_the_first_success_returns():
    p_t = (0.2 * math.cos(0.7), 0.2 * math.sin(0.7), 0.0)
    alone = _lm(ONE, p_t, [[-0.9]], (-1.0,), (1.0,), max_iter=2)
    assert alone[3:] == (2, 0, False)
    q, pe, oe, its, k, ok = _lm(ONE, p_t, [[-0.9], [0.7], [0.0]], (-1.0,), (1.0,), max_iter=2)
    assert q == [0.7] and (its, k, ok) == (2, 1, True)  # the third start is never run
    assert pe < 1e-15 and oe == 0.0


def test_damping_grows_eightfold_on_each_rejected_step_and_shrinks_fivefold_on_a_taken_one():
    """One link (0.2 m) reaching for a point 0.6 m away, 1 rad round: the nearly Gauss-Newton
    first step overshoots. By hand: dq = J·e / (|J|² + λ), J·e = 0.2·0.6·sin(1 - q)."""
    L, r, th = 0.2, 0.6, 1.0
    p_t = (r * math.cos(th), r * math.sin(th), 0.0)

    def step(q: float, mu: float) -> float:
        E = L * L + r * r - 2 * L * r * math.cos(th - q)
        lam = mu * (L * L + 1e-12) + 1e-3 * E
        return L * r * math.sin(th - q) / (L * L + lam)

    q4 = step(0.0, 1e-3 * 8**3)  # mu 1e-3 → 8e-3 → 0.064 → 0.512: three rejections
    q6 = q4 + step(q4, 0.512 * 0.2 * 8)  # taken (mu 0.1024), rejected (0.8192), taken
    expected = [0.0, 0.0, 0.0, q4, q4, q6]
    for iters, want in enumerate(expected, start=1):
        q, _, _, its, _, ok = _lm(ONE, p_t, [[0.0]], (-3.0,), (3.0,), max_iter=iters)
        assert q[0] == pytest.approx(want, abs=1e-14), iters
        assert (its, ok) == (iters, False)


def test_a_start_on_the_target_meets_zero_tolerances_without_an_iteration():
    """The tolerances are inclusive (pe <= tol_p, oe <= tol_o) and a position task has no
    orientation error, so tol_o = 0 is met."""
    q0 = [0.3, 0.5]
    Ts, T, J = [0.0] * 32, [0.0] * 16, [0.0] * 12
    fk_jac_into(_F(TWO), [True, True], q0, Ts, T, J)
    out = _lm(TWO, (T[3], T[7], T[11]), [q0], (-3.0, -3.0), (3.0, 3.0), tol_p=0.0, tol_o=0.0)
    assert out == (q0, 0.0, 0.0, 0, 0, True)


def test_a_target_that_gives_no_finite_error_returns_the_first_start():
    q, _, _, _, k, ok = _lm(TWO, (math.nan, 0.0, 0.0), [[0.3, 0.5], [0.1, 0.2]], (-3.0, -3.0),
                            (3.0, 3.0), max_iter=3)
    assert (q, k, ok) == ([0.3, 0.5], 1, False)


def test_a_failure_returns_the_start_with_the_least_position_plus_scaled_orientation_error():
    """No iteration (max_iter 0): each start is scored as it is, pe + scale · oe."""
    p_t, scale = (0.5, 0.0, 0.0), 0.5  # q = 0 reaches it, tool x along (1, 0, 0)
    worse, best = (0.0, 0.3), (0.1, -0.1)  # pe 0.06 m, oe 0.3 rad; pe 0.03 m, oe 0
    q, pe, oe, its, k, ok = _lm(TWO, p_t, [worse, best], (-3.0, -3.0), (3.0, 3.0), kind=AXIS,
                                max_iter=0, scale=scale, tool=(1.0, 0.0, 0.0),
                                axis=(1.0, 0.0, 0.0))
    assert q == list(best) and (its, k, ok) == (0, 1, False)
    assert pe == pytest.approx(np.linalg.norm(_planar(TWO, best)[0] - p_t), rel=1e-12)
    assert oe == pytest.approx(0.0, abs=1e-15)


def test_of_two_equally_good_failures_the_first_is_returned():
    mirror = [(0.2, 0.3), (-0.2, -0.3)]  # mirror images about the x axis: the same error
    first = _lm(TWO, (0.5, 0.0, 0.0), mirror[:1], (-3.0, -3.0), (3.0, 3.0), max_iter=0)
    second = _lm(TWO, (0.5, 0.0, 0.0), mirror[1:], (-3.0, -3.0), (3.0, 3.0), max_iter=0)
    assert first[1] == second[1]
    q, *_ = _lm(TWO, (0.5, 0.0, 0.0), mirror, (-3.0, -3.0), (3.0, 3.0), max_iter=0)
    assert q == list(mirror[0])
