"""Inverse kinematics: Cartesian targets to joint values inside the limits, or an honest no.

    from armctl.kinematics.ik import solve_ik, IKTarget
    res = solve_ik(chain, [0.2, 0.0, 0.1])                  # position
    res = solve_ik(chain, IKTarget([0.2, 0, 0.1], pitch=math.pi / 2))  # approach from above
    res = solve_ik(chain, T)                                 # 4x4 pose
    res.q, res.success, res.position_error, res.message, res.diagnosis

See docs/ik.md for tasks, methods, weights and the benchmark.
"""

from armctl.kinematics.ik.diagnose import Diagnosis, diagnose
from armctl.kinematics.ik.path import PathResult, solve_path
from armctl.kinematics.ik.solve import ALL_METHODS, IKResult, Solver, analytic_solutions, solve_ik
from armctl.kinematics.ik.tasks import TASKS, IKInputError, IKTarget, pitch_of

__all__ = [
    "ALL_METHODS",
    "TASKS",
    "Diagnosis",
    "IKInputError",
    "IKResult",
    "IKTarget",
    "PathResult",
    "Solver",
    "analytic_solutions",
    "diagnose",
    "pitch_of",
    "solve_ik",
    "solve_path",
]
