"""mmplan's planner core: problem spec -> transcription -> Ipopt solve -> result and metrics."""

from solver.problem import (
    Boundary,
    FixedStart,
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
