"""The NLP's hand-assembled derivatives against CasADi's own."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from solver import PlanningProblem
from solver.problem import Tracking, TrackingMode
from solver.solve import plan
from solver.trajectories import ellipse
from solver.transcription import StructureKey, Transcription


def _problem(n_intervals: int, cyclic: bool, orientation: str, tracking: str,
             seed: int) -> PlanningProblem:
    """The ellipse on uneven steps (0.5-1.5 x the mean), so that each stage has its own h."""
    t, p, o = ellipse(n_samples=n_intervals + 1)
    steps = np.diff(t).mean() * np.random.default_rng(seed).uniform(0.5, 1.5, n_intervals)
    t_uneven = np.concatenate([[0.0], np.cumsum(steps)])
    return PlanningProblem(t_uneven, p, None if orientation == "free" else o, cyclic=cyclic,
                           orientation=orientation, tracking=Tracking(TrackingMode(tracking)))


@pytest.mark.parametrize("n_intervals", [1, 2, 3, 12])
@pytest.mark.parametrize("cyclic", [True, False])
@pytest.mark.parametrize("orientation", ["full", "tool_axis", "free"])
@pytest.mark.parametrize("tracking", ["exact", "weighted"])
def test_block_hessian_and_jacobian_equal_casadis_own_derivatives(
        n_intervals: int, cyclic: bool, orientation: str, tracking: str) -> None:
    problem = _problem(n_intervals, cyclic, orientation, tracking, seed=n_intervals)
    key = StructureKey.of(problem)
    block = Transcription(key, problem.robot, block_derivatives=True)
    auto = Transcription(key, problem.robot, block_derivatives=False)
    rng = np.random.default_rng(7)
    # Random points, multipliers and postures: every term of the Lagrangian is non-zero.
    for _ in range(3):
        x = rng.standard_normal(block.n_w)
        par = block.parameters(problem, rng.standard_normal((problem.n_intervals + 1, 6)))
        lam_g = rng.standard_normal(block.n_g)
        H_block = ca.DM(block.solver.get_function("nlp_hess_l")(x, par, 0.7, lam_g))
        H_auto = ca.DM(auto.solver.get_function("nlp_hess_l")(x, par, 0.7, lam_g))
        g_block, J_block = block.solver.get_function("nlp_jac_g")(x, par)
        g_auto, J_auto = auto.solver.get_function("nlp_jac_g")(x, par)
        J_block, J_auto = ca.DM(J_block), ca.DM(J_auto)
        assert H_block.sparsity() == H_auto.sparsity()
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
