"""``solve_ik``: one entry point that picks the task, the method and the branch, and never pretends.

Order of work for one call:

1. the target and task are checked and resolved (:mod:`.tasks`);
2. the fast reach test (:mod:`.reach`) rejects targets that no joint values can reach;
3. ``method="auto"``: the closed form when the chain's geometry has one for this task, otherwise
   Levenberg–Marquardt with restarts (the numeric method the benchmark shows best);
4. closed forms: every branch is wrapped into the limits, verified with forward kinematics and
   the one nearest the seed (weighted) is returned; geometry that only nearly fits a family is
   polished by a few LM iterations;
5. numeric methods: the first attempt starts at the seed, then up to ``restarts`` random starts
   inside the limits (deterministic for a given ``rng``) until one meets the tolerances.

``q`` is always inside the limits; ``success`` is True only when the forward kinematics of ``q``
meets both tolerances. With numba installed the LM loop and the hot closed forms run compiled
(:mod:`.fast`): the LM is one source for both engines (the same answer to the bit), the
closed forms' numpy code is their reference and fallback.
"""

from __future__ import annotations

import dataclasses
import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from armctl.kinematics.ik import _cf_core, fast
from armctl.kinematics.ik.analytic.families import solve_family
from armctl.kinematics.ik.analytic.geometry import ArmGeometry, detect_geometry
from armctl.kinematics.ik.model import KinModel
from armctl.kinematics.ik.numeric import (
    DEFAULT_ITERATIONS,
    DEFAULT_RESTARTS,
    METHODS,
    Attempt,
    Params,
    run_attempt,
    unit_scales,
)
from armctl.kinematics.ik.reach import Reach
from armctl.kinematics.ik.tasks import IKInputError, Task, errors, errors_batch, make_task

if TYPE_CHECKING:
    from armctl.kinematics.chain import ChainLike
    from armctl.kinematics.ik.diagnose import Diagnosis
    from armctl.kinematics.ik.tasks import IKTargetLike

__all__ = ["ALL_METHODS", "IKResult", "Solver", "analytic_solutions", "solve_ik", "solver_for"]

ALL_METHODS = ("auto", "analytic", *METHODS)
USE_FAST = True  # use the compiled kernels once loaded (tests flip this: the same answers)


@dataclass
class IKResult:
    """Outcome of one IK solve.

    Attributes:
        q: joint vector (rad / m), always inside the joint limits.
        success: True only when both errors are within the tolerances.
        position_error: distance (m) between the TCP at ``q`` and the target position.
        orientation_error: rad; rotation angle (pose), angle between axes (position+axis),
            pitch difference (position+pitch); 0 for a position task.
        iterations: total numeric iterations (0 for a pure closed form).
        method: the method that produced ``q`` ("analytic:<family>", "lm", ...).
        message: what happened, in plain words (why it failed, when it did).
        task: the task that was solved.
        solutions: closed forms only: every verified solution inside the limits, nearest first.
        diagnosis: a failure only: why the target cannot be reached
            (:class:`~armctl.kinematics.ik.diagnose.Diagnosis`), when ``explain`` was on.
    """

    q: np.ndarray
    success: bool
    position_error: float
    orientation_error: float
    iterations: int
    method: str
    message: str
    task: str = ""
    solutions: tuple[np.ndarray, ...] = field(default=(), repr=False)
    diagnosis: Diagnosis | None = None

    def __bool__(self) -> bool:  # pragma: no cover - convenience
        return self.success


class Solver:
    """Everything IK precomputes for one chain: the compiled model, its family, its reach."""

    def __init__(self, chain: ChainLike | KinModel):
        self.model = chain if isinstance(chain, KinModel) else KinModel.from_chain(chain)
        self.chain = None if isinstance(chain, KinModel) else chain  # for the reach figure
        self.geometry: ArmGeometry | None = detect_geometry(self.model)
        self.reach = Reach(self.model)
        # default Jacobian column scales (None on an all-revolute chain: nothing to scale)
        self.unit_col = (unit_scales(self.model, self.reach.outer) if self.model._has_pri
                         else None)
        self._tasks = self._analytic_tasks()
        self._relaxed_solver: Solver | None = None  # the limits opened (diagnose builds it)

    def analytic_tasks(self) -> tuple[str, ...]:
        """Tasks the closed form of this chain's family serves."""
        return self._tasks

    def _analytic_tasks(self) -> tuple[str, ...]:
        """Tasks the closed form of this chain's family serves."""
        g = self.geometry
        if g is None:
            return ()
        if g.family in ("planar", "yaw_planar"):
            k = len(g.pitch)
            if k == 2:
                return ("position",)
            tasks = ["pose", "position", "position+pitch"]
            if g.family == "planar":
                tasks.remove("pose")
            return tuple(tasks)
        return ("pose",)


_CACHE: weakref.WeakKeyDictionary[ChainLike | KinModel, Solver] = weakref.WeakKeyDictionary()
_ID_CACHE: dict[int, tuple[object, Solver]] = {}  # kept by identity only


def solver_for(chain: ChainLike | KinModel | Solver) -> Solver:
    """The (cached) :class:`Solver` of a chain."""
    if isinstance(chain, Solver):
        return chain
    try:
        s = _CACHE.get(chain)
        if s is None:
            s = _CACHE[chain] = Solver(chain)
        return s
    except TypeError:  # not weak-referenceable / not hashable
        hit = _ID_CACHE.get(id(chain))
        if hit is not None and hit[0] is chain:
            return hit[1]
        s = Solver(chain)
        _ID_CACHE[id(chain)] = (chain, s)
        return s


# ------------------------------------------------------------------------ helpers
def _fit_limits(Q: np.ndarray, seed: np.ndarray, model: KinModel
                ) -> tuple[np.ndarray, np.ndarray]:
    """Shift revolute angles by 2πk into the limits, nearest the seed; (Q', inside mask).

    A joint that no turn brings inside keeps its value nearest the seed (the one a failure
    message names: "would be at 1.400", not the same angle a turn further away). The wrap is
    the closed forms' own (:func:`._cf_core.wrap_near`)."""
    lo, hi, rev, s = model.lower_l, model.upper_l, model.rev_l, seed.tolist()
    rows = [[_cf_core.wrap_near(x, s[j], lo[j], hi[j]) if rev[j] else x
             for j, x in enumerate(row)] for row in Q.tolist()]
    Qw = np.array(rows, dtype=float).reshape(Q.shape)
    inside = ((Qw >= model.lower - 1e-9) & (Qw <= model.upper + 1e-9)).all(axis=1)
    return Qw, inside


def _limit_words(q: np.ndarray, model: KinModel) -> str:
    """Name the worst limit violation of an out-of-limits closed-form branch."""
    over = np.maximum(q - model.upper, model.lower - q)
    i = int(np.argmax(over))
    return (f"{model.names[i]} would be at {q[i]:.3f} (limits {model.lower[i]:.3f} .. "
            f"{model.upper[i]:.3f})")


@dataclass
class _Ctx:
    """Per-call settings shared by the method runners."""

    solver: Solver
    task: Task
    seed: np.ndarray
    prm: Params
    restarts: int | None
    rng_arg: int | np.random.Generator | None
    target: IKTargetLike | None = None

    @property
    def model(self) -> KinModel:
        return self.solver.model

    @property
    def geometry(self) -> ArmGeometry:
        """The chain's closed-form family (the closed forms run only on a chain that has one)."""
        g = self.solver.geometry
        if g is None:
            raise IKInputError(_no_closed_form(self.solver, self.task.kind))
        return g

    def result(self, q: ArrayLike, pe: float, oe: float, iters: int, method: str, message: str,
               solutions: Sequence[np.ndarray] = ()) -> IKResult:
        """The :class:`IKResult` of joints ``q`` whose errors are ``pe`` m and ``oe`` rad."""
        ok = pe <= self.prm.tol_p and oe <= self.prm.tol_o
        return IKResult(np.asarray(q, float), bool(ok), float(pe), float(oe), int(iters), method,
                        message, self.task.kind, tuple(solutions))


def _run_analytic(ctx: _Ctx, polish: bool = True, all_branches: bool = False
                  ) -> tuple[IKResult | None, str]:
    """Closed form: (result or None, words for the failure)."""
    res, why = _run_analytic_once(ctx, polish, all_branches)
    geo, task = ctx.geometry, ctx.task
    if res is None and geo.wrist and geo.family == "yaw_planar" and task.kind != "pose" \
            and task.roll is None and not task.roll_grid:
        # nothing at the seed's wrist roll (a TCP off the roll axis moves with it, and the
        # limits bite): try the other rolls too, still nearest-the-seed first
        j = geo.wrist[0]
        task.roll_grid = tuple(np.linspace(ctx.model.lower[j], ctx.model.upper[j], 61).tolist())
        res2, why2 = _run_analytic_once(ctx, polish, all_branches)
        task.roll_grid = ()
        if res2 is not None:
            return res2, why2
    return res, why


def _run_analytic_once(ctx: _Ctx, polish: bool, all_branches: bool
                       ) -> tuple[IKResult | None, str]:
    model, task, geo = ctx.model, ctx.task, ctx.geometry
    if (not all_branches and geo.family == "yaw_planar" and geo.has_yaw
            and len(geo.pitch) == 3 and not task.roll_grid
            and task.kind in ("pose", "position", "position+pitch")):
        # the closed forms' core (compiled once the kernels are loaded, else CPython: the same
        # answer); anything unusual falls through to the numpy code below, with its messages
        q, pe, oe, found = fast.closed_form_yaw_planar(model, geo, task, ctx.seed, ctx.prm,
                                                       compiled=USE_FAST)
        if found:
            return ctx.result(q, pe, oe, 0, f"analytic:{geo.family}",
                              f"solved in closed form ({geo.family})"), ""
    if not all_branches and task.kind == "pose" and (
            geo.family == "ur" or (geo.family == "spherical" and geo.zyz is not None)):
        core = fast.closed_form_ur if geo.family == "ur" else fast.closed_form_spherical
        q, pe, oe, found = core(model, geo, task, ctx.seed, ctx.prm, compiled=USE_FAST)
        if found:
            return ctx.result(q, pe, oe, 0, f"analytic:{geo.family}",
                              f"solved in closed form ({geo.family})"), ""
    task.local_p, task.local_R = geo.to_s(task.p, task.R)
    task.local_up_sign = geo.up_sign(task.up)
    cands = solve_family(geo, task, ctx.seed)
    name = f"analytic:{geo.family}"
    if not len(cands):
        return None, "; ".join(cands.why) or "no closed-form solution"
    if not all_branches:
        # hot path, in plain floats: wrap into the limits nearest the seed, sort by weighted
        # distance, verify with fk nearest-first and return the first that holds
        for row in cands.nearest_inside(ctx.seed.tolist(), model, ctx.prm.w.tolist()):
            q = np.array(row)
            pe_i, oe_i = errors(task, model.fk(q))
            if pe_i <= ctx.prm.tol_p and oe_i <= ctx.prm.tol_o:
                return ctx.result(q, pe_i, oe_i, 0, name,
                                  f"solved in closed form ({geo.family})"), ""
    Qraw, inside = _fit_limits(cands.matrix(), ctx.seed, model)
    Q = np.clip(Qraw, model.lower, model.upper)
    cost = ((Q - ctx.seed) ** 2 @ ctx.prm.w)
    order = np.flatnonzero(inside)
    order = order[np.argsort(cost[order])].tolist()
    if all_branches:
        # verify every branch inside the limits, return them all (nearest first)
        Ts = model.fk_batch(Q[order]) if order else np.empty((0, 4, 4))
        pe, oe = errors_batch(task, Ts)
        good = [i for i, a, b in zip(order, pe, oe) if a <= ctx.prm.tol_p and b <= ctx.prm.tol_o]
        if good:
            sols = _dedupe(Q[good])
            i = good[0]
            T = model.fk(Q[i])
            return ctx.result(Q[i], *errors(task, T), 0, name,
                              f"solved in closed form ({geo.family}); {len(sols)} distinct "
                              "solution(s) inside the limits", sols), ""
    pe, oe = errors_batch(task, model.fk_batch(Q))
    if polish and not geo.exact and inside.any():
        # nearly-family geometry: the closed form lands close; LM finishes it
        idx = np.flatnonzero(inside)
        idx = idx[np.argsort(pe[idx] + oe[idx] * ctx.prm.scale)]
        for i in idx[:4]:
            if pe[i] > 0.01:
                continue
            a = run_attempt("lm", model, task, Q[i], _with_iters(ctx.prm, 30))
            if a.ok(ctx.prm):
                return ctx.result(a.q, a.pe, a.oe, a.iterations, name + "+lm",
                                  f"solved in closed form ({geo.family}), polished numerically"), ""
    if not inside.any():
        over = np.maximum(Qraw - model.upper, model.lower - Qraw).max(axis=1)
        best = int(np.argmin(over))
        return None, ("every solution needs a joint outside its limits: "
                      + _limit_words(Qraw[best], model))
    why = "; ".join(cands.why)
    i = int(np.argmin(pe + ctx.prm.scale * oe))
    return None, why or (f"no solution reaches the target: the nearest is {pe[i] * 1000:.2f} mm "
                         f"and {oe[i]:.3f} rad off")


def _dedupe(Q: np.ndarray) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for q in Q:
        if all(np.abs(q - o).max() > 1e-6 for o in out):
            out.append(q)
    return out


def _pose(task: Task) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = task.p
    if task.R is not None:
        T[:3, :3] = task.R
    return T


def _with_iters(prm: Params, n: int) -> Params:
    return dataclasses.replace(prm, max_iter=n)


def _run_numeric(ctx: _Ctx, method: str) -> IKResult:
    model, prm = ctx.model, ctx.prm
    restarts = DEFAULT_RESTARTS[method] if ctx.restarts is None else int(ctx.restarts)
    rng = ctx.rng_arg if isinstance(ctx.rng_arg, np.random.Generator) else \
        np.random.default_rng(0 if ctx.rng_arg is None else ctx.rng_arg)
    if method == "lm":
        # compiled or not, the one LM source gives the same answer (see fast.lm_multi)
        starts = np.vstack([ctx.seed[None, :], model.random_q(rng, restarts)]) if restarts \
            else ctx.seed[None, :]
        q, pe, oe, total, k, ok = fast.lm_multi(model, ctx.task, starts, prm,
                                                compiled=USE_FAST)
        if ok:
            note = "" if k == 0 else f" after {k} restart(s)"
            return ctx.result(q, pe, oe, total, method, f"solved ({method}){note}")
        closest = Attempt(np.asarray(q), pe, oe, total)
        return _numeric_failure(ctx, method, restarts, closest, total)
    best: Attempt | None = None
    total = 0
    for k in range(restarts + 1):
        q0 = ctx.seed if k == 0 else model.random_q(rng)
        a = run_attempt(method, model, ctx.task, q0, prm)
        total += a.iterations
        if a.ok(prm):
            note = "" if k == 0 else f" after {k} restart(s)"
            return ctx.result(a.q, a.pe, a.oe, total, method, f"solved ({method}){note}")
        if best is None or a.pe + prm.scale * a.oe < best.pe + prm.scale * best.oe:
            best = a
    assert best is not None
    return _numeric_failure(ctx, method, restarts, best, total)


def _numeric_failure(ctx: _Ctx, method: str, restarts: int, best: Attempt, total: int
                     ) -> IKResult:
    msg = (f"no solution within tolerance found by {method} from the seed and {restarts} "
           f"random restart(s); the closest is {best.pe * 1000:.2f} mm off")
    if ctx.task.kind != "position":
        msg += f" and {best.oe:.4f} rad off in orientation"
    return ctx.result(best.q, best.pe, best.oe, total, method, msg)


def _positive(x: ArrayLike, n: int, what: str) -> np.ndarray:
    try:
        v = np.asarray(x, float).reshape(-1)
    except (TypeError, ValueError):
        v = np.full(0, math.nan)
    if v.shape != (n,) or not np.all(np.isfinite(v)) or not np.all(v > 0):
        raise IKInputError(f"{what} must be {n} positive numbers, got {x!r}")
    return v


class _StepOptions(TypedDict):
    """The step keywords of :class:`~armctl.kinematics.ik.numeric.Params`, checked."""

    beta: float | None
    col: np.ndarray | None
    max_step: float | None


def _step_options(solver: Solver, step_size: float | str | None, column_scale: ArrayLike | None,
                  max_joint_step: float | None
                  ) -> _StepOptions:
    """β, column scales and the CCD step cap, checked (see :func:`solve_ik`)."""
    n = solver.model.dof
    if step_size is None or step_size == "adaptive":
        beta = None
    else:
        try:
            beta = float(step_size)
        except (TypeError, ValueError):
            beta = math.nan
        if not 0.0 < beta <= 1.0:
            raise IKInputError(f"step_size must be 'adaptive' or a number in (0, 1], "
                               f"got {step_size!r}")
    if column_scale is None:
        col = solver.unit_col
    else:
        col = _positive(column_scale, n, "column_scale")
        col = None if bool(np.all(col == 1.0)) else col  # all ones: no scaling
    cap = None
    if max_joint_step is not None:
        cap = float(_positive([max_joint_step], 1, "max_joint_step")[0])
    return {"beta": beta, "col": col, "max_step": cap}


def _prepare(chain: ChainLike | KinModel | Solver, target: IKTargetLike,
             seed: ArrayLike | None, task: str, method: str, weights: ArrayLike | None,
             tol_position: float, tol_orientation: float, max_iterations: int | None,
             restarts: int | None, rng: int | np.random.Generator | None,
             orientation_scale: float, step_size: float | str | None = None,
             column_scale: ArrayLike | None = None, max_joint_step: float | None = None
             ) -> _Ctx:
    """Check and resolve every argument of :func:`solve_ik` into a :class:`_Ctx`."""
    solver = solver_for(chain)
    model = solver.model
    n = model.dof
    if method not in ALL_METHODS:
        raise IKInputError(f"unknown IK method {method!r}; choose one of {', '.join(ALL_METHODS)}")
    t = make_task(model, target, task)
    if seed is None:
        q_seed = model.mid()
    else:
        q_seed = np.asarray(seed, float).reshape(-1)
        if q_seed.shape != (n,) or not np.all(np.isfinite(q_seed)):
            raise IKInputError(f"seed must be {n} finite joint values, got {seed!r}")
        q_seed = model.clip(q_seed)
    w = np.ones(n) if weights is None else _positive(weights, n, "weights")
    if not (tol_position > 0 and tol_orientation > 0 and orientation_scale > 0):
        raise IKInputError("tolerances and orientation_scale must be positive")
    t.lower, t.upper, t.weights = model.lower, model.upper, w
    if t.roll is not None:
        g = solver.geometry
        if not (g and g.family == "yaw_planar" and g.wrist):
            raise IKInputError("roll is the wrist-roll joint angle of a desktop arm; this chain "
                               "has no such joint: give a full rotation (task 'pose') instead")
    for name, value, low in (("max_iterations", max_iterations, 0), ("restarts", restarts, 0)):
        if value is not None and not (isinstance(value, (int, np.integer))
                                      and not isinstance(value, bool) and value >= low):
            raise IKInputError(f"{name} must be a whole number >= {low}, got {value!r}")
    m = method if method in METHODS else "lm"
    prm = Params(tol_position, tol_orientation, orientation_scale, w,
                 DEFAULT_ITERATIONS[m] if max_iterations is None else int(max_iterations),
                 **_step_options(solver, step_size, column_scale, max_joint_step))
    return _Ctx(solver, t, q_seed, prm, restarts, rng, target)


# ------------------------------------------------------------------------ public
def solve_ik(
    chain: ChainLike | KinModel | Solver,
    target: IKTargetLike,
    *,
    seed: ArrayLike | None = None,
    task: str = "auto",
    method: str = "auto",
    weights: ArrayLike | None = None,
    tol_position: float = 1e-4,
    tol_orientation: float = 1e-3,
    max_iterations: int | None = None,
    restarts: int | None = None,
    rng: int | np.random.Generator | None = None,
    orientation_scale: float = 0.2,
    step_size: float | str = "adaptive",
    column_scale: ArrayLike | None = None,
    max_joint_step: float | None = None,
    explain: bool = True,
) -> IKResult:
    """Joint values that put the TCP on ``target`` inside the joint limits, or an honest failure.

    Args:
        chain: a :class:`~armctl.kinematics.chain.Chain` (or anything with its interface).
        target: 4x4 world←TCP pose, 3-vector position (m) or :class:`IKTarget`.
        seed: start / reference joint vector (rad, m); default the middle of the limits. Among
            several solutions the one nearest the seed (weighted) wins: least motion.
        task: "auto" | "pose" | "position" | "position+pitch" | "position+axis" (see tasks).
        method: "auto" | "analytic" | "lm" | "pinv" | "jt" | "ccd".
        weights: per-joint weights (> 0): the price of moving each joint, used to pick the
            nearest branch and inside the numeric steps (heavy joints move less).
        tol_position: m. tol_orientation: rad.
        max_iterations: per numeric attempt (default per method: lm 60, pinv 60, jt 1500, ccd 300).
        restarts: random restarts after the seeded attempt (default per method: lm 60, ...).
        rng: seed or numpy Generator for the restarts (default 0: deterministic).
        orientation_scale: metres per radian when orientation rows meet position rows in the
            numeric methods (0.2: a 1 mrad error weighs like 0.2 mm).
        step_size: β of the Jacobian methods (lm, pinv, jt): "adaptive" (each method's own rule)
            or a fixed fraction in (0, 1] of the full step: smaller converges more slowly but
            more smoothly.
        column_scale: per-joint Jacobian column scales (> 0); a larger scale lets a joint take
            more of the motion. Default: 1 for revolute joints, the arm's reach (m) for
            prismatic ones, so metres and radians weigh alike.
        max_joint_step: ccd: the largest change of one joint per update (rad, m).
        explain: on a failure, find out why (:mod:`.diagnose`): ``result.diagnosis`` and a
            ``message`` that leads with the reason. Off: the solver's own words only (cheaper
            in a loop that expects misses).

    Returns:
        :class:`IKResult`. Unreachable targets return ``success=False`` with the reason in
        ``message`` and ``diagnosis`` (``armctl.errors.UnreachableError(result=res)`` raises
        one with the diagnosis's fields).
    """
    ctx = _prepare(chain, target, seed, task, method, weights, tol_position, tol_orientation,
                   max_iterations, restarts, rng, orientation_scale, step_size, column_scale,
                   max_joint_step)
    res, reach_why = _solve(ctx, method)
    if not res.success and explain:
        _explain(ctx, res, reach_why)
    return res


def _solve(ctx: _Ctx, method: str) -> tuple[IKResult, str | None]:
    """The solve itself, without the diagnosis: (result, the reach test's words or None)."""
    solver, model, t, q_seed = ctx.solver, ctx.model, ctx.task, ctx.seed
    m_eff = method
    why = solver.reach.check(t.p)
    if why is not None:
        return _closest_to_unreachable(ctx, why, method), why

    has_closed = t.kind in solver.analytic_tasks()
    if method == "analytic" and not has_closed:
        raise IKInputError(_no_closed_form(solver, t.kind))
    if method in ("auto", "analytic") and has_closed:
        res, why = _run_analytic(ctx)
        if res is not None:
            return res, None
        # non-redundant tasks: the closed form lists every solution, so none means none
        # (near-family geometry differs by < 1e-4 from its ideal: polishing covers that)
        g = ctx.geometry
        free_roll = t.roll is None and g.family == "yaw_planar" and bool(g.wrist)
        complete = t.kind == "pose" or (t.kind == "position+pitch" and not free_roll)
        if method == "analytic" or complete:
            T = model.fk(q_seed)
            pe, oe = errors(t, T)
            name = f"analytic:{g.family}"
            if pe <= ctx.prm.tol_p and oe <= ctx.prm.tol_o:
                why = "the seed already meets the target"  # a success is not told as a miss
            return ctx.result(q_seed, pe, oe, 0, name, why), None
        m_eff = "lm"
    elif method in ("auto", "analytic"):
        m_eff = "lm"
    return _run_numeric(ctx, m_eff), None


def _explain(ctx: _Ctx, res: IKResult, reach_why: str | None) -> None:
    """Attach the diagnosis to a failed result and lead its message with it."""
    from armctl.kinematics.ik.diagnose import explain

    target = ctx.target if ctx.target is not None else _pose(ctx.task)
    diag = explain(ctx.solver, ctx.task, target, ctx.seed, ctx.prm, reach_why)
    closest = (f"the closest pose found leaves the tool {res.position_error * 1000:.1f} mm "
               "from the target")
    if ctx.task.kind != "position":
        closest += f" and {math.degrees(res.orientation_error):.1f}° off in orientation"
    res.diagnosis = diag
    res.message = f"{diag.message}; {closest}"


def solve_plain(solver: Solver, target: IKTargetLike, kind: str, seed: np.ndarray, prm: Params,
                restarts: int) -> IKResult:
    """One solve of ``target`` as task ``kind`` with the adaptive defaults, no diagnosis
    (what the diagnosis uses to try the parts of a target one by one)."""
    t = make_task(solver.model, target, kind)
    t.lower, t.upper, t.weights = solver.model.lower, solver.model.upper, prm.w
    p = dataclasses.replace(prm, max_iter=DEFAULT_ITERATIONS["lm"], beta=None, max_step=None)
    ctx = _Ctx(solver, t, solver.model.clip(seed), p, restarts, 0, target)
    method = "analytic" if kind in solver.analytic_tasks() and kind != "position" else "auto"
    return _solve(ctx, method)[0]


def _closest_to_unreachable(ctx: _Ctx, why: str, method: str) -> IKResult:
    """A target the reach test refused: say why, and return the closest pose found.

    One limit-respecting LM descent from the seed (the residual cannot vanish, so it ends
    where the tool is as near the target as the arm gets from there), so that a user, a
    picture or the jog sees how close the arm could come, not the untouched seed.
    """
    model, t, prm = ctx.model, ctx.task, ctx.prm
    a = run_attempt("lm", model, t, ctx.seed, prm)
    pe0, oe0 = errors(t, model.fk(ctx.seed))
    if a.pe + prm.scale * a.oe < pe0 + prm.scale * oe0:
        q, pe, oe = a.q, a.pe, a.oe
    else:  # the descent did not improve on the seed: keep the seed
        q, pe, oe = ctx.seed.copy(), pe0, oe0
    msg = f"{why}; the closest pose found leaves the tool {pe * 1000:.1f} mm from the target"
    return IKResult(np.asarray(q, float), False, float(pe), float(oe), int(a.iterations),
                    method, msg, t.kind)


def _no_closed_form(solver: Solver, kind: str) -> str:
    g = solver.geometry
    if g is None:
        return (f"this {solver.model.dof}-joint chain belongs to no closed-form family "
                "(yaw + planar, spherical wrist, UR); use method 'lm'")
    return (f"the {g.family} closed form serves tasks {', '.join(solver.analytic_tasks())}, "
            f"not {kind!r}; use method 'lm'")


def analytic_solutions(chain: ChainLike | KinModel | Solver, target: IKTargetLike, *,
                       task: str = "auto", seed: ArrayLike | None = None,
                       weights: ArrayLike | None = None, tol_position: float = 1e-4,
                       tol_orientation: float = 1e-3) -> list[np.ndarray]:
    """Every closed-form solution inside the limits (verified by fk), nearest the seed first."""
    ctx = _prepare(chain, target, seed, task, "analytic", weights, tol_position, tol_orientation,
                   None, None, None, 0.2)
    if ctx.task.kind not in ctx.solver.analytic_tasks():
        raise IKInputError(_no_closed_form(ctx.solver, ctx.task.kind))
    res, _ = _run_analytic(ctx, all_branches=True)
    return list(res.solutions) if res is not None else []
