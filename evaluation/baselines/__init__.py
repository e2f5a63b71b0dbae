"""Baselines mmplan is measured against, each taking a :class:`~solver.problem.PlanningProblem`.

- :mod:`evaluation.baselines.thesis_slsqp`: the seed's method (Bernstein polynomials, penalties,
  SciPy SLSQP), reimplemented with exact CasADi gradients.
- :mod:`evaluation.baselines.ik_per_waypoint`: the seed's KDL comparison, a Newton-Raphson pose IK
  per waypoint on a given base trajectory.

Both return a :class:`~solver.result.PlanResult` whose ``qddot_rad_s2`` rows are accelerations
*at* the time stamps (not held over the interval as mmplan's are): replay them with
``evaluation.execution.replay_result(..., accel="point")``.
"""

from evaluation.baselines.ik_per_waypoint import solve_ik_per_waypoint
from evaluation.baselines.thesis_slsqp import solve_thesis_slsqp

__all__ = ["solve_ik_per_waypoint", "solve_thesis_slsqp"]
