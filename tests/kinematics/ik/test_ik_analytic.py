"""Closed forms: every branch comes back, each one verified, and the seed picks among them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ik_helpers import random_q, shipped, two_link

from armctl.kinematics.ik import analytic_solutions, solve_ik
from armctl.kinematics.ik.analytic.subproblems import pk1, pk2
from armctl.kinematics.ik.analytic.subproblems import two_link as two_link_solve
from armctl.kinematics.spatial import rotation_about


def _same_config(a, b, tol=1e-6):
    d = np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi
    return np.abs(d).max() < tol


def test_two_link_planar_closed_form_both_elbows():
    l1, l2 = 0.3, 0.2
    for q1, q2 in [(0.3, 0.9), (-1.0, -0.4), (2.0, 1.5)]:
        x = l1 * math.cos(q1) + l2 * math.cos(q1 + q2)
        y = l1 * math.sin(q1) + l2 * math.sin(q1 + q2)
        sols = two_link_solve(complex(x, y), complex(l1, 0), complex(l2, 0))
        assert len(sols) == 2
        assert any(_same_config(s, (q1, q2)) for s in sols)
        assert any(_same_config(s, (q1 + 2 * math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2)),
                                    -q2)) for s in sols)
    assert two_link_solve(complex(0.6, 0), complex(l1, 0), complex(l2, 0)) == []  # too far
    assert two_link_solve(complex(0.05, 0), complex(l1, 0), complex(l2, 0)) == []  # dead zone


def test_two_link_chain_returns_both_elbows_and_the_seed_picks():
    chain = two_link()
    up, down = np.array([0.4, 1.1]), None
    p = chain.fk(up)[:3, 3]
    sols = analytic_solutions(chain, p)
    assert len(sols) == 2
    down = next(s for s in sols if not _same_config(s, up))
    assert down[1] == pytest.approx(-1.1, abs=1e-9)
    for branch in (up, down):
        res = solve_ik(chain, p, seed=branch + 0.05)
        assert res.success and _same_config(res.q, branch), (branch, res.q)


def test_paden_kahan_subproblems_recover_rotations():
    rng = np.random.default_rng(0)
    for _ in range(20):
        w1, w2 = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        p = rng.normal(size=3)
        t1, t2 = rng.uniform(-3, 3, 2)
        turned = rotation_about(w1, t1) @ p
        assert pk1(w1, p, turned) == pytest.approx(math.remainder(t1, 2 * math.pi))
        q = rotation_about(w1, t1) @ rotation_about(w2, t2) @ p
        sols = pk2(w1, w2, p, q)
        assert any(_same_config(s, (t1, t2), 1e-7) for s in sols)
        for a, b in sols:
            assert np.allclose(rotation_about(w1, a) @ rotation_about(w2, b) @ p, q, atol=1e-9)


@pytest.mark.parametrize(("name", "max_branches"), [("puma560", 8), ("ur5", 8), ("wx250s", 8)])
def test_six_dof_closed_forms_return_every_branch(name, max_branches):
    chain = shipped(name)
    rng = np.random.default_rng(11)
    counts = []
    for _ in range(30):
        q = random_q(chain, rng)
        T = chain.fk(q)
        sols = analytic_solutions(chain, T)
        assert any(_same_config(s, q) for s in sols), "the generating q must be among them"
        for s in sols:
            assert chain.within_limits(s)
            assert np.allclose(chain.fk(s), T, atol=1e-7)
        # distinct configurations (2π aliases of one joint are the same branch)
        distinct = []
        for s in sols:
            if not any(_same_config(s, d) for d in distinct):
                distinct.append(s)
        counts.append(len(distinct))
    assert max(counts) == max_branches  # all of shoulder x elbow x wrist show up


@pytest.mark.parametrize(("name", "task"), [("puma560", "pose"), ("ur5", "pose"),
                                            ("so101", "position+pitch"),
                                            ("omx", "position+pitch")])
def test_closest_branch_to_the_seed_wins(name, task):
    from ik_helpers import target_for

    chain = shipped(name)
    rng = np.random.default_rng(3)
    picked_other = 0
    for _ in range(10):
        T = target_for(chain, random_q(chain, rng), task)
        sols = analytic_solutions(chain, T)
        for s in sols:
            res = solve_ik(chain, T, seed=s + rng.uniform(-0.02, 0.02, chain.dof))
            assert res.success
            dist = [np.abs(res.q - o).max() for o in sols]
            assert np.abs(res.q - s).max() <= min(dist) + 1e-9
            picked_other += len(sols) > 1
    assert picked_other > 0  # the test saw targets with several branches


def test_joint_weights_steer_the_branch_choice():
    chain = two_link()
    p = chain.fk([0.4, 1.1])[:3, 3]
    a, b = analytic_solutions(chain, p)
    seed = (a + b) / 2  # equally far in total; weights decide
    d = np.abs(a - seed), np.abs(b - seed)
    heavy = 0 if abs(d[0][0] - d[1][0]) > 1e-3 else 1
    w = np.ones(2)
    w[heavy] = 100.0
    res = solve_ik(chain, p, seed=seed, weights=w)
    cheaper = a if (w * (a - seed) ** 2).sum() < (w * (b - seed) ** 2).sum() else b
    assert np.allclose(res.q, cheaper)


def test_yaw_planar_pitch_task_lists_shoulder_and_elbow_branches():
    chain = shipped("px100")
    q = np.array([0.3, 0.2, 0.3, 0.4])
    from ik_helpers import target_for

    sols = analytic_solutions(chain, target_for(chain, q, "position+pitch"))
    assert any(_same_config(s, q) for s in sols)
    assert 1 <= len(sols) <= 4
