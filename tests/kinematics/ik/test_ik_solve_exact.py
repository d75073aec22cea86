"""solve_ik and analytic_solutions, exactly: which branch, which 2π alias, which words.

The expected answers come from the textbook two-link formulas, a brute force over the 2π
aliases of each joint and forward kinematics, never from the solver under test. Every case
is a closed form or one short descent: milliseconds each.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from ik_helpers import check_errors, shipped, target_for, two_link

from armctl.errors import IKInputError
from armctl.kinematics.chain import Chain
from armctl.kinematics.ik import IKTarget, analytic_solutions, pitch_of, solve_ik
from armctl.kinematics.ik.solve import solver_for

L1, L2 = 0.3, 0.2  # the two-link arm of ik_helpers.two_link
FULL = (-math.pi, math.pi)
TASKS = ("pose", "position", "position+pitch", "position+axis")


def _arm(*limits) -> Chain:
    return two_link(L1, L2, limits=list(limits) if limits else None)


def _xy(q) -> np.ndarray:
    """Two-link forward kinematics by hand (m)."""
    return np.array([L1 * math.cos(q[0]) + L2 * math.cos(q[0] + q[1]),
                     L1 * math.sin(q[0]) + L2 * math.sin(q[0] + q[1]), 0.0])


def _elbows(p) -> list[np.ndarray]:
    """Both textbook elbow branches reaching p (angles in (-π, π])."""
    c2 = (p[0] ** 2 + p[1] ** 2 - L1 ** 2 - L2 ** 2) / (2 * L1 * L2)
    out = []
    for q2 in (math.acos(c2), -math.acos(c2)):
        q1 = math.atan2(p[1], p[0]) - math.atan2(L2 * math.sin(q2), L1 + L2 * math.cos(q2))
        out.append(np.array([q1, q2]))
    return out


def _alias_inside(q, seed, limits) -> np.ndarray | None:
    """Per joint, the 2π alias inside the limits nearest the seed (brute force), or None."""
    out = []
    for v, s, (lo, hi) in zip(q, seed, limits):
        inside = [v + 2 * math.pi * k for k in range(-3, 4)
                  if lo - 1e-9 <= v + 2 * math.pi * k <= hi + 1e-9]
        if not inside:
            return None
        out.append(min(inside, key=lambda a: abs(a - s)))
    return np.array(out)


def _expected(p, seed, limits, w=(1.0, 1.0)) -> list[np.ndarray]:
    """Every elbow branch brought inside the limits, nearest the seed (weighted) first."""
    sols = [a for a in (_alias_inside(b, seed, limits) for b in _elbows(p)) if a is not None]
    return sorted(sols, key=lambda a: float(np.dot(w, (a - np.asarray(seed)) ** 2)))


def _strictly_inside(chain: Chain, q) -> bool:
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    return bool(np.all(q >= lo) and np.all(q <= hi))


def _closed_form_refuses(chain: Chain, target, words: str) -> None:
    """solve_ik(method="analytic") and analytic_solutions both refuse, with these words."""
    for call in (lambda: solve_ik(chain, target, method="analytic"),
                 lambda: analytic_solutions(chain, target)):
        with pytest.raises(IKInputError) as err:
            call()
        assert str(err.value) == words


# ------------------------------------------------------------------ which tasks, which family
@pytest.mark.parametrize(("name", "served"), [
    ("two-link", ("position",)),
    ("three-link", ("position", "position+pitch")),
    ("px100", ("pose", "position", "position+pitch")),
    ("ur5", ("pose",)),
    ("puma560", ("pose",)),
    ("panda", ()),
])
def test_the_closed_form_serves_exactly_its_family_tasks(name, served):
    if name == "two-link":
        chain = _arm()
    elif name == "three-link":
        # upright (x-z plane): a pitch about the horizontal axes means something
        upright = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
        chain = Chain.from_dh([(L1, 0, 0, 0), (L2, 0, 0, 0), (0.1, 0, 0, 0)], base=upright,
                              limits=[FULL] * 3)
    else:
        chain = shipped(name)
    assert solver_for(chain).analytic_tasks() == served
    q = chain.mid() + 0.3
    for task in TASKS:
        target = target_for(chain, q, task)
        if task in served:
            res = solve_ik(chain, target, task=task, method="analytic", explain=False)
            assert res.success and res.method.startswith("analytic:"), (task, res.message)
            assert res.iterations == 0 and res.message.startswith("solved in closed form")
            assert max(check_errors(chain, target, task, res.q)) <= 1e-3
        else:
            with pytest.raises(IKInputError, match="use method 'lm'"):
                solve_ik(chain, target, task=task, method="analytic")


def test_no_closed_form_says_what_the_family_serves_and_to_use_lm():
    px = shipped("px100")
    target = target_for(px, px.mid(), "position+axis")
    want = ("the yaw_planar closed form serves tasks pose, position, position+pitch, "
            "not 'position+axis'; use method 'lm'")
    _closed_form_refuses(px, target, want)


def test_a_six_dof_pose_without_a_closed_form_is_sent_to_lm_which_solves_it():
    # a generic 6R arm: no parallel pitch axes, no spherical wrist, no UR wrist
    chain = Chain.from_dh([(0.1, 0.7, 0.05, 0), (0.25, -0.4, 0.02, 0), (0.05, 1.1, 0.1, 0),
                           (0.02, -0.9, 0.15, 0), (0.03, 0.6, 0.05, 0), (0.0, 0.3, 0.08, 0)],
                          limits=[FULL] * 6)
    q = np.array([0.3, -0.2, 0.5, 0.1, -0.4, 0.2])
    T = chain.fk(q)
    want = ("this 6-joint chain belongs to no closed-form family "
            "(yaw + planar, spherical wrist, UR); use method 'lm'")
    _closed_form_refuses(chain, T, want)
    res = solve_ik(chain, T, method="lm", seed=q + 0.05, restarts=0, explain=False)
    assert res.success and max(check_errors(chain, T, "pose", res.q)) <= 1e-3


# ------------------------------------------------------------------ 2π aliases and the limits
WRAP_CASES = {
    # the alias nearest the seed is above the upper limit: one turn down fits
    "turn-down": ([(-3.0, 3.0), FULL], (-2.0, 0.8), (2.5, 0.8)),
    # ... below the lower limit: one turn up fits
    "turn-up": ([(-3.0, 3.0), FULL], (2.0, 0.8), (-2.5, 0.8)),
    # limits wider than a turn: two aliases fit, the one nearest the seed wins
    "wide-limits": ([(-6.0, 6.0), FULL], (0.4, 0.8), (-3.0, 0.8)),
    # the turned alias lands exactly on a limit: still inside
    "turn-onto-lower": ([(-3.0, 3.0), FULL], (-3.0, 0.8), (2.5, 0.8)),
    "turn-onto-upper": ([(-3.0, 3.0), FULL], (3.0, 0.8), (-2.5, 0.8)),
}


@pytest.mark.parametrize("case", WRAP_CASES)
def test_closed_form_branches_are_brought_inside_the_limits_nearest_the_seed(case):
    limits, q_true, seed = WRAP_CASES[case]
    chain = _arm(*limits)
    p = _xy(q_true)
    want = _expected(p, seed, limits)
    assert want, "the case must have a solution inside the limits"
    sols = analytic_solutions(chain, p, seed=seed)
    assert len(sols) == len(want)
    for got, exp in zip(sols, want):  # nearest first
        assert got == pytest.approx(exp, abs=1e-9)
        assert _strictly_inside(chain, got)
        assert np.linalg.norm(chain.fk(got)[:3, 3] - p) < 1e-9
    res = solve_ik(chain, p, seed=seed, explain=False)
    assert res.success and res.method == "analytic:planar" and res.iterations == 0
    assert res.q == pytest.approx(want[0], abs=1e-9)
    assert _strictly_inside(chain, res.q)


def test_weights_order_the_solutions_and_pick_the_branch():
    chain = _arm()
    p = _xy((0.4, 1.1))
    seed = (1.1, 0.6)  # elbow-up is nearer in the elbow, elbow-down in the shoulder
    orders = []
    for w in ((1.0, 20.0), (20.0, 1.0)):
        want = _expected(p, seed, [FULL, FULL], w)
        sols = analytic_solutions(chain, p, seed=seed, weights=w)
        assert len(sols) == len(want) == 2
        assert np.allclose(sols, want, atol=1e-9, rtol=0)
        res = solve_ik(chain, p, seed=seed, weights=w, explain=False)
        assert res.q == pytest.approx(want[0], abs=1e-9)
        orders.append(tuple(np.round(want[0], 6)))
    assert orders[0] != orders[1], "the weights must change which branch is nearest"
    # a 2-D row of weights is the same request
    assert analytic_solutions(chain, p, seed=seed, weights=[[1.0, 20.0]])[0] == \
        pytest.approx(_expected(p, seed, [FULL, FULL], (1.0, 20.0))[0], abs=1e-9)


def test_branches_on_a_joint_limit_are_kept_and_never_rounded_past_it():
    # the elbow exactly at +limit in one branch and -limit in the other
    chain = _arm(FULL, (-1.1, 1.1))
    p = _xy((0.4, 1.1))
    up, down = _elbows(p)
    assert len(analytic_solutions(chain, p)) == 2
    for branch in (up, down):
        res = solve_ik(chain, p, seed=branch * 0.9, explain=False)
        assert res.success and res.q == pytest.approx(branch, abs=1e-9)
    # the shoulder exactly on its limit, reached from seeds on either side of it
    for lim in (0.2, 0.4, 1.1, 1.2):
        chain = _arm((-lim, lim), FULL)
        for sign in (1.0, -1.0):
            for q2 in (0.5, 1.0):
                p = _xy((sign * lim, q2))
                for seed in ((lim - 0.1, q2), (0.1 - lim, q2), (lim - 0.1, -q2)):
                    res = solve_ik(chain, p, seed=seed, explain=False)
                    assert res.success and _strictly_inside(chain, res.q), (lim, sign, seed)
                    for s in analytic_solutions(chain, p, seed=seed):
                        assert _strictly_inside(chain, s), (lim, sign, seed, s)


def test_analytic_solutions_lists_a_double_root_once():
    chain = _arm()
    p = _xy((0.7, 0.0))  # arm stretched: both elbows coincide
    sols = analytic_solutions(chain, p)
    assert len(sols) == 1
    assert sols[0] == pytest.approx([0.7, 0.0], abs=1e-7)


# ------------------------------------------------------------------ refusals and their words
REFUSALS = {
    # one branch misses the shoulder limit by 0.4 rad, the other misses by more: name the first
    "nearest-miss": ([(0.0, 1.0), (0.5, 3.0)], (1.4, 2.5),
                     "joint1 would be at 1.400 (limits 0.000 .. 1.000)"),
    # both branches a little above the upper limit (no turn helps)
    "both-above": ([(0.0, 1.0), FULL], (1.3, 0.3),
                   "joint1 would be at 1.300 (limits 0.000 .. 1.000)"),
    # both a little below the lower limit
    "both-below": ([(0.0, 1.0), FULL], (-0.3, -0.3),
                   "joint1 would be at -0.300 (limits 0.000 .. 1.000)"),
    # pointing backwards into the 0.28 rad gap of a (-3, 3) shoulder: 0.1 rad over is nearest
    "in-the-gap": ([(-3.0, 3.0), FULL], (3.1, 0.1),
                   "joint1 would be at 3.100 (limits -3.000 .. 3.000)"),
}


@pytest.mark.parametrize("case", REFUSALS)
def test_a_target_every_branch_reaches_only_outside_the_limits_is_refused(case):
    limits, q_true, words = REFUSALS[case]
    chain = _arm(*limits)
    p = _xy(q_true)
    assert _expected(p, chain.mid(), limits) == []  # brute force: no alias fits
    assert analytic_solutions(chain, p) == []
    res = solve_ik(chain, p, method="analytic", explain=False)
    assert not res.success
    assert res.message == "every solution needs a joint outside its limits: " + words
    assert res.q == pytest.approx(chain.mid()) and _strictly_inside(chain, res.q)
    assert res.position_error == pytest.approx(np.linalg.norm(chain.fk(res.q)[:3, 3] - p))


def test_a_refusal_from_a_seed_outside_the_limits_returns_the_seed_clipped_into_them():
    limits, q_true, words = REFUSALS["nearest-miss"]
    chain = _arm(*limits)
    res = solve_ik(chain, _xy(q_true), seed=(2.0, 4.0), method="analytic", explain=False)
    assert not res.success and res.message.endswith(words)
    assert res.q == pytest.approx([1.0, 3.0]) and _strictly_inside(chain, res.q)


def test_a_pose_whose_wrist_is_out_of_reach_says_so_and_keeps_the_seed():
    chain = shipped("puma560")
    T = chain.fk(chain.mid())
    T[:3, 3] += [0.2, 0.0, 0.0]  # inside the reach shell, but no wrist position reaches it
    res = solve_ik(chain, T, explain=False)
    assert not res.success and res.method == "analytic:spherical"
    assert res.message.startswith("the wrist centre is ")
    assert res.message.endswith(" m beyond the arm's reach")
    assert res.q == pytest.approx(chain.mid())
    pe, oe = check_errors(chain, T, "pose", res.q)
    assert (res.position_error, res.orientation_error) == pytest.approx((pe, oe), abs=1e-7)


# ------------------------------------------------------------------ unreachable: the closest pose
@pytest.mark.parametrize("method", ["auto", "lm"])
def test_an_unreachable_position_returns_the_closest_pose_and_the_distance(method):
    chain = _arm()
    angle = 0.7
    p = 0.8 * np.array([math.cos(angle), math.sin(angle), 0.0])  # 0.3 m past the 0.5 m arm
    res = solve_ik(chain, p, method=method, explain=False)
    assert not res.success and res.method == method and res.task == "position"
    assert res.q.dtype == float and _strictly_inside(chain, res.q)
    assert res.q == pytest.approx([angle, 0.0], abs=1e-6)  # stretched towards the target
    assert res.position_error == pytest.approx(0.3, abs=1e-9)
    assert res.orientation_error == 0.0
    assert isinstance(res.iterations, int) and res.iterations > 0
    assert res.message.startswith("the target is out of reach")
    assert res.message.endswith("; the closest pose found leaves the tool 300.0 mm from the target")


def test_an_unreachable_pose_trades_position_for_orientation_from_the_seed():
    chain = _arm()
    seed = np.array([0.7, 0.0])  # already stretched towards the target: 300 mm short
    T = np.eye(4)
    T[:3, 3] = 0.8 * np.array([math.cos(0.7), math.sin(0.7), 0.0])
    c, s = math.cos(1.7), math.sin(1.7)  # the tool turned 1 rad past the seed's
    T[:2, :2] = [[c, -s], [s, c]]
    res = solve_ik(chain, T, seed=seed, explain=False)
    assert not res.success and _strictly_inside(chain, res.q)
    pe0, oe0 = check_errors(chain, T, "pose", seed)
    pe, oe = check_errors(chain, T, "pose", res.q)
    assert (pe0, oe0) == pytest.approx((0.3, 1.0))
    # bending the elbow turns the tool towards the target for a little distance: better
    # than the seed in the solver's measure (m + 0.2 m/rad), not only in position
    assert pe + 0.2 * oe < pe0 + 0.2 * oe0 - 0.02 and pe > pe0
    assert (res.position_error, res.orientation_error) == pytest.approx((pe, oe), abs=1e-9)
    assert res.task == "pose" and res.method == "auto"
    assert res.message.endswith(f"the closest pose found leaves the tool {pe * 1000:.1f} mm "
                                "from the target")


def test_the_explanation_of_an_unreachable_target_keeps_the_distance():
    chain = _arm()
    p = 0.8 * np.array([math.cos(0.7), math.sin(0.7), 0.0])
    res = solve_ik(chain, p)
    assert not res.success and res.diagnosis is not None
    assert res.message.endswith("; the closest pose found leaves the tool 300.0 mm from the target")


# ------------------------------------------------------------------ numeric: restarts
@pytest.mark.parametrize("method", ["lm", "pinv"])
def test_a_seed_stuck_on_the_limits_is_rescued_by_a_restart_and_the_message_says_so(method):
    chain = _arm((-3.0, 3.0), (-3.0, 3.0))
    p = _xy((0.82, -1.38))
    seed = (-2.75, -2.9)  # the descent from here runs into both limits and stays there
    alone = solve_ik(chain, p, seed=seed, method=method, restarts=0, explain=False)
    assert not alone.success and _strictly_inside(chain, alone.q)
    pe = float(np.linalg.norm(chain.fk(alone.q)[:3, 3] - p))
    assert pe > 0.1
    assert alone.message == (f"no solution within tolerance found by {method} from the seed and "
                             f"0 random restart(s); the closest is {pe * 1000:.2f} mm off")
    rescued = solve_ik(chain, p, seed=seed, method=method, restarts=3, explain=False)
    assert rescued.success and _strictly_inside(chain, rescued.q)
    assert re.fullmatch(rf"solved \({method}\) after [123] restart\(s\)", rescued.message)
    assert np.linalg.norm(chain.fk(rescued.q)[:3, 3] - p) <= 1e-4
    assert rescued.iterations > alone.iterations  # the seeded attempt counts too


def test_when_no_attempt_succeeds_the_closest_of_all_attempts_is_returned():
    lims = [(0.0, 1.0), (-2.5, 2.5)]
    chain = _arm(*lims)
    p = _xy((1.36, 2.4))  # the shoulder would need 1.36 rad: out of its limits
    seed = (0.65, -1.33)  # its descent ends folded the wrong way (elbow at -2.5)
    # brute force: the closest the limits allow
    g1, g2 = np.meshgrid(np.linspace(*lims[0], 201), np.linspace(*lims[1], 1001))
    best = np.hypot(L1 * np.cos(g1) + L2 * np.cos(g1 + g2) - p[0],
                    L1 * np.sin(g1) + L2 * np.sin(g1 + g2) - p[1]).min()
    alone = solve_ik(chain, p, seed=seed, method="lm", restarts=0, explain=False)
    assert alone.position_error > best + 0.1
    res = solve_ik(chain, p, seed=seed, method="lm", restarts=10, explain=False)
    assert not res.success and _strictly_inside(chain, res.q)
    assert best - 2e-3 <= res.position_error <= best + 1e-6
    assert res.message.endswith(f"the closest is {res.position_error * 1000:.2f} mm off")


# ------------------------------------------------------------------ near-family: polished
def test_near_family_geometry_is_polished_to_a_tight_tolerance():
    chain = shipped("so101")  # matches the yaw_planar family only to ~4e-6
    q = np.array([0.3, 0.5, 0.6, 0.4, 0.2])
    T = chain.fk(q)
    plain = solve_ik(chain, T, explain=False)
    assert plain.success and plain.method == "analytic:yaw_planar" and plain.iterations == 0
    assert plain.message == "solved in closed form (yaw_planar)"
    tight = solve_ik(chain, T, tol_position=1e-8, tol_orientation=1e-8, explain=False)
    assert tight.success and tight.method == "analytic:yaw_planar+lm"
    assert tight.message == "solved in closed form (yaw_planar), polished numerically"
    assert 1 <= tight.iterations <= 30
    assert _strictly_inside(chain, tight.q)
    pe, oe = check_errors(chain, T, "pose", tight.q)
    assert pe <= 1e-8 and oe <= 1e-7
    assert tight.position_error == pytest.approx(pe, abs=1e-10)


def test_a_position_off_the_seed_wrist_roll_is_still_solved_in_closed_form():
    chain = shipped("so101")
    # the seed's (middle) wrist roll cannot place this point, other rolls can
    q = np.array([1.847, 0.81, 1.117, 1.309, -1.225])
    p = chain.fk(q)[:3, 3]
    res = solve_ik(chain, p, explain=False)
    assert res.success and res.method == "analytic:yaw_planar" and res.iterations == 0
    assert _strictly_inside(chain, res.q)
    assert check_errors(chain, p, "position", res.q)[0] <= 1e-4


# ------------------------------------------------------------------ option errors name the option
BAD_OPTIONS = [
    ({"weights": [1.0]}, r"weights must be 2 positive numbers, got \[1.0\]"),
    ({"weights": [1.0, -1.0]}, "weights must be 2 positive numbers"),
    ({"weights": [1.0, math.nan]}, "weights must be 2 positive numbers"),
    ({"weights": "heavy"}, "weights must be 2 positive numbers, got 'heavy'"),
    ({"column_scale": [1.0, 0.0]}, "column_scale must be 2 positive numbers"),
    ({"max_joint_step": 0.0}, "max_joint_step must be 1 positive numbers"),
    ({"max_joint_step": "big"}, "max_joint_step must be 1 positive numbers"),
    ({"step_size": 0.0}, r"step_size must be 'adaptive' or a number in \(0, 1\], got 0.0"),
    ({"step_size": 1.5}, "step_size must be 'adaptive' or a number"),
    ({"step_size": "fast"}, "step_size must be 'adaptive' or a number"),
    ({"method": "newton"},
     "unknown IK method 'newton'; choose one of auto, analytic, lm, pinv, jt, ccd"),
    ({"seed": [0.0]}, "seed must be 2 finite joint values"),
    ({"seed": [0.0, math.inf]}, "seed must be 2 finite joint values"),
    ({"tol_position": 0.0}, "tolerances and orientation_scale must be positive"),
    ({"tol_orientation": -1e-3}, "tolerances and orientation_scale must be positive"),
    ({"orientation_scale": 0.0}, "tolerances and orientation_scale must be positive"),
]


@pytest.mark.parametrize(("kwargs", "words"), BAD_OPTIONS)
def test_a_bad_option_is_refused_naming_it(kwargs, words):
    chain = _arm()
    with pytest.raises(IKInputError, match=words):
        solve_ik(chain, _xy((0.4, 1.1)), **kwargs)


def test_a_roll_on_an_arm_without_a_wrist_roll_is_refused():
    chain = shipped("px100")
    p = chain.fk(chain.mid())[:3, 3]
    with pytest.raises(IKInputError, match="roll is the wrist-roll joint angle"):
        solve_ik(chain, IKTarget(p, pitch=0.0, roll=0.3))


def test_good_option_forms_are_accepted():
    chain = _arm()
    p = _xy((0.4, 1.1))
    for kwargs in ({"weights": (1, 2)}, {"weights": np.array([1.0, 2.0])},
                   {"column_scale": [1.0, 2.0], "method": "lm"}, {"step_size": 1.0},
                   {"step_size": 0.5, "method": "lm"}, {"max_joint_step": 0.2, "method": "ccd"}):
        res = solve_ik(chain, p, seed=(0.3, 1.0), explain=False, **kwargs)
        assert res.success, (kwargs, res.message)


def test_a_seed_that_already_meets_the_target_is_not_told_as_a_miss(monkeypatch):
    # when the closed form finds nothing for a complete task, the seed is the answer; if the
    # seed meets the target, the result is a success and says so (not the closed form's words)
    import armctl.kinematics.ik.solve as solve_mod

    monkeypatch.setattr(solve_mod, "_run_analytic",
                        lambda ctx, **kw: (None, "that approach pitch cannot be expressed"))
    chain = shipped("so101")
    seed = chain.mid() + 0.2
    T = chain.fk(seed)
    m = solver_for(chain).model
    target = IKTarget(T[:3, 3], pitch=pitch_of(T, m.approach, m.up, m.points0[0]))
    res = solve_ik(chain, target, seed=seed, method="analytic")
    assert res.success and res.message == "the seed already meets the target"
    miss = solve_ik(chain, target, seed=seed + 0.1, method="analytic", explain=False)
    assert not miss.success and "cannot be expressed" in miss.message
