"""mmplan's planner core: problem spec -> transcription -> Ipopt solve -> result and metrics."""

import os

# One BLAS thread unless the caller chose: MUMPS factors the planner's KKT systems as many
# small fronts, where a second OpenBLAS thread spins instead of working. Measured on the
# 3000-sample ten-minute circle (20 Ipopt iterations, idle 2-core machine): 4.05 s wall with
# OpenBLAS's default threads against 3.26 s with one, and the other core free. Set before
# CasADi's Ipopt plugin loads its BLAS (at the first solver built, after this import).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from solver.problem import (
    BetweenSamples,
    Boundary,
    FixedStart,
    Knots,
    OrientationMode,
    PlanningProblem,
    ProblemError,
    Tracking,
    TrackingMode,
    Weights,
)
from solver.result import Metrics, PlanResult, Status
from solver.solve import Planner, plan  # noqa: E402

__all__ = [
    "BetweenSamples",
    "Knots",
    "Boundary",
    "FixedStart",
    "Metrics",
    "OrientationMode",
    "PlanResult",
    "Planner",
    "PlanningProblem",
    "ProblemError",
    "Status",
    "Tracking",
    "TrackingMode",
    "Weights",
    "plan",
]
