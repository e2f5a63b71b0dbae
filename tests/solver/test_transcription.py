"""The NLP's hand-assembled derivatives against CasADi's own."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from solver import PlanningProblem
from solver.problem import (
    Environment,
    Obstacle,
    ObstacleShape,
    Tracking,
    TrackingMode,
    Weights,
)
from solver.solve import plan
from solver.trajectories import ellipse
from solver.transcription import StructureKey, Transcription


def _problem(n_intervals: int, cyclic: bool, orientation: str, tracking: str,
             seed: int, **extra: object) -> PlanningProblem:
    """The ellipse on uneven steps (0.5-1.5 x the mean), so that each stage has its own h."""
    t, p, o = ellipse(n_samples=n_intervals + 1)
    steps = np.diff(t).mean() * np.random.default_rng(seed).uniform(0.5, 1.5, n_intervals)
    t_uneven = np.concatenate([[0.0], np.cumsum(steps)])
    between = extra.pop("between_samples", False)
    return PlanningProblem(t_uneven, p, None if orientation == "free" else o, cyclic=cyclic,
                           orientation=orientation,
                           tracking=Tracking(TrackingMode(tracking), between_samples=between),
                           **extra)


def _clearance_rows(tr: Transcription) -> np.ndarray:
    return np.concatenate([tr.g_clr.ravel(), tr.g_mid_clr.ravel()]).astype(int)


@pytest.mark.parametrize("n_intervals", [1, 2, 3, 12])
@pytest.mark.parametrize("cyclic", [True, False])
@pytest.mark.parametrize("orientation", ["full", "tool_axis", "free"])
@pytest.mark.parametrize("tracking", ["exact", "weighted"])
def test_block_hessian_and_jacobian_equal_casadis_own_derivatives(
        n_intervals: int, cyclic: bool, orientation: str, tracking: str) -> None:
    # Collision rows, between-sample tracking and the jerk term (its Hessian couples
    # successive intervals) on: every kind of row and term is in the NLP.
    problem = _problem(n_intervals, cyclic, orientation, tracking, seed=n_intervals,
                       between_samples=True, weights=Weights(jerk=0.7),
                       environment=Environment(obstacles=(
                           Obstacle(ObstacleShape.BOX, (1.0, 0.5, 0.4), size_m=(0.4, 0.4, 0.8),
                                    yaw_rad=0.3),)))
    key = StructureKey.of(problem)
    block = Transcription(key, problem.robot, block_derivatives=True)
    auto = Transcription(key, problem.robot, block_derivatives=False)
    rng = np.random.default_rng(7)
    # Random points, multipliers and postures: every term of the Lagrangian is non-zero.
    for _ in range(3):
        x = rng.standard_normal(block.n_w)
        par = block.parameters(problem, rng.standard_normal((problem.n_intervals + 1, 6)))
        lam_g = rng.standard_normal(block.n_g)
        # The block Hessian leaves the clearance rows' curvature out (on purpose, see
        # Transcription._hessian): compare where their multipliers are zero.
        lam_g[_clearance_rows(block)] = 0.0
        H_block = ca.DM(block.solver.get_function("nlp_hess_l")(x, par, 0.7, lam_g))
        H_auto = ca.DM(auto.solver.get_function("nlp_hess_l")(x, par, 0.7, lam_g))
        g_block, J_block = block.solver.get_function("nlp_jac_g")(x, par)
        g_auto, J_auto = auto.solver.get_function("nlp_jac_g")(x, par)
        J_block, J_auto = ca.DM(J_block), ca.DM(J_auto)
        if n_intervals > 1:  # with one interval ours keeps U_0 - U_0's two zero entries
            assert J_block.sparsity() == J_auto.sparsity()
        scale = 1.0 + float(ca.norm_inf(H_auto))
        assert float(ca.norm_inf(ca.densify(H_block - H_auto))) <= 1e-12 * scale
        assert float(ca.norm_inf(ca.densify(J_block - J_auto))) <= 1e-12 * (
            1.0 + float(ca.norm_inf(J_auto)))
        assert float(ca.norm_inf(g_block - g_auto)) <= 1e-12


def test_a_two_sample_cyclic_request_plans_without_raising() -> None:
    # One interval: the wrap of the base commands, U_0 - U_{N-1}, is U_0 - U_0.
    result = plan(_problem(1, True, "full", "exact", seed=0))
    assert result.status is not None and result.message
