"""The NLP's hand-assembled derivatives against CasADi's own."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

import solver.guess as guess
import solver.transcription as transcription
from robots.model import load_robot
from solver import PlanningProblem, explain
from solver.compiled import CompilerSettings
from solver.metrics import shoulder_distances_m
from solver.problem import (
    SHOULDER_MARGIN_M,
    Environment,
    Obstacle,
    ObstacleShape,
    Tracking,
    TrackingMode,
    Weights,
)
from solver.solve import plan
from solver.trajectories import ellipse, infinity, triangle
from solver.transcription import (
    SHOULDER_PENALTY_GAIN,
    SINGULARITY_MARGIN,
    StructureKey,
    Transcription,
    _singularity_penalty,
    shoulder_enters_margin,
    shoulder_margin_bounds,
    singularity_margin_bounds,
)
from solver.transcription import _StageCache as StageCache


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
def test_block_gradient_hessian_and_jacobian_equal_casadis_own_derivatives(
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
        f_block, grad_block = block.solver.get_function("nlp_grad_f")(x, par)
        f_auto, grad_auto = auto.solver.get_function("nlp_grad_f")(x, par)
        assert abs(float(f_block - f_auto)) <= 1e-12 * (1.0 + abs(float(f_auto)))
        assert float(ca.norm_inf(grad_block - grad_auto)) <= 1e-12 * (
            1.0 + float(ca.norm_inf(grad_auto)))


@pytest.mark.parametrize("cyclic", [True, False])
def test_the_shoulder_rows_derivatives_equal_casadis_own(cyclic: bool) -> None:
    # The second plan's rows holding the wrist off the shoulder's axis keep their curvature.
    problem = _problem(5, cyclic, "full", "exact", seed=5, environment=Environment(
        obstacles=(Obstacle(ObstacleShape.SPHERE, (1.0, 0.5, 0.4), radius_m=0.3),)))
    key = dataclasses.replace(StructureKey.of(problem), shoulder_rows=True)
    block = Transcription(key, problem.robot, block_derivatives=True)
    auto = Transcription(key, problem.robot, block_derivatives=False)
    assert block.g_sh.shape == (6,) and block.n_g == Transcription(
        StructureKey.of(problem), problem.robot).n_g + 6
    rng = np.random.default_rng(11)
    x = rng.standard_normal(block.n_w)
    par = block.parameters(problem, rng.standard_normal((6, 6)))
    lam_g = rng.standard_normal(block.n_g)
    lam_g[_clearance_rows(block)] = 0.0
    H_block = ca.DM(block.solver.get_function("nlp_hess_l")(x, par, 0.7, lam_g))
    H_auto = ca.DM(auto.solver.get_function("nlp_hess_l")(x, par, 0.7, lam_g))
    assert float(ca.norm_inf(ca.densify(H_block - H_auto))) <= 1e-12 * (
        1.0 + float(ca.norm_inf(H_auto)))
    g_block, J_block = block.solver.get_function("nlp_jac_g")(x, par)
    g_auto, J_auto = auto.solver.get_function("nlp_jac_g")(x, par)
    assert float(ca.norm_inf(ca.densify(ca.DM(J_block) - ca.DM(J_auto)))) <= 1e-12 * (
        1.0 + float(ca.norm_inf(ca.DM(J_auto))))
    # the rows are the shoulder's measure at each node
    X, _ = block.unpack(x)
    np.testing.assert_allclose(np.asarray(g_block).ravel()[block.g_sh],
                               shoulder_distances_m(problem.robot, X[:, :6]), atol=1e-12)


def test_shoulder_rows_hold_the_margin_on_the_starts_side_where_it_is_clear() -> None:
    kin = load_robot("ur5e_mir100")
    q = np.tile([0.0, -1.2, 1.5, -1.9, -1.5, 0.0], (5, 1))
    d = shoulder_distances_m(kin, q)
    assert abs(d[0]) > SHOULDER_MARGIN_M
    lo, hi = shoulder_margin_bounds(kin, q)
    side = np.sign(d[0])
    assert np.all((lo if side > 0 else -hi) == SHOULDER_MARGIN_M)
    assert np.all((hi if side > 0 else -lo) == np.inf)
    # a plan that comes within 1 mm more than the margin enters it; one at it does not
    assert not shoulder_enters_margin(kin, q, q)
    # a start on both sides of the axis holds nothing
    q2 = q.copy()
    q2[3:, 1] = -1.2 + np.pi  # the upper arm over to the other side
    d2 = shoulder_distances_m(kin, q2)
    assert np.sign(d2[0]) != np.sign(d2[-1]) and np.all(np.abs(d2) > SHOULDER_MARGIN_M)
    lo2, hi2 = shoulder_margin_bounds(kin, q2)
    assert np.all(lo2 == -np.inf) and np.all(hi2 == np.inf)
    assert shoulder_enters_margin(kin, q, q2[[0, 0, 0, 3, 4]])


@pytest.mark.parametrize("cyclic", [True, False])
def test_without_the_jerk_term_the_hessian_couples_no_two_intervals(cyclic: bool) -> None:
    # At weight 0 the jerk term's entries would be zeros that MUMPS factorises anyway (cold
    # plans 10-14 % more Ipopt CPU on the seed ellipse); they belong to weights.jerk > 0 only.
    N = 12
    off, on = (_problem(N, cyclic, "full", "exact", seed=5, weights=Weights(jerk=j))
               for j in (0.0, 0.7))
    assert not StructureKey.of(off).jerk and StructureKey.of(on).jerk
    h_off, h_on = (Transcription(StructureKey.of(p), p.robot).solver.get_function(
        "nlp_hess_l").sparsity_out(0) for p in (off, on))
    n_pairs = N if cyclic else N - 1
    assert h_on.nnz() - h_off.nnz() == 6 * n_pairs  # one entry a joint and pair, off the blocks
    block = Transcription(StructureKey.of(off), off.robot, block_derivatives=True)
    auto = Transcription(StructureKey.of(off), off.robot, block_derivatives=False)
    rng = np.random.default_rng(3)
    x, lam_g = rng.standard_normal(block.n_w), rng.standard_normal(block.n_g)
    lam_g[_clearance_rows(block)] = 0.0  # their curvature is left out on purpose (above)
    par = block.parameters(off, rng.standard_normal((N + 1, 6)))
    H_block, H_auto = (ca.DM(t.solver.get_function("nlp_hess_l")(x, par, 0.7, lam_g))
                       for t in (block, auto))
    assert float(ca.norm_inf(ca.densify(H_block - H_auto))) <= 1e-12 * (
        1.0 + float(ca.norm_inf(H_auto)))


def _derivatives(tr: Transcription, problem: PlanningProblem) -> list[np.ndarray]:
    """The Jacobian's and the Hessian's nonzeros at one random point and multipliers."""
    rng = np.random.default_rng(11)
    x = rng.standard_normal(tr.n_w)
    par = tr.parameters(problem, rng.standard_normal((problem.n_intervals + 1, 6)))
    lam_g = rng.standard_normal(tr.n_g)
    _, J = tr.solver.get_function("nlp_jac_g")(x, par)
    H = tr.solver.get_function("nlp_hess_l")(x, par, 0.7, lam_g)
    return [np.array(ca.DM(J).nonzeros()), np.array(ca.DM(H).nonzeros())]


def test_a_sample_count_built_from_the_stage_cache_has_the_cold_builds_derivatives() -> None:
    # The second sample count of a structure reuses the first one's stage functions and
    # runs of equal blocks: to the last bit what a build with nothing cached gives.
    def problem(n: int) -> PlanningProblem:
        return _problem(n, True, "full", "exact", seed=3, between_samples=True,
                        weights=Weights(jerk=0.7), environment=Environment(obstacles=(
                            Obstacle(ObstacleShape.CYLINDER, (1.2, -0.4, 0.0), radius_m=0.3,
                                     height_m=1.0),)))
    StageCache.clear()
    first = problem(4)
    Transcription(StructureKey.of(first), first.robot)
    later = problem(9)
    cached = Transcription(StructureKey.of(later), later.robot)
    StageCache.clear()
    cold = Transcription(StructureKey.of(later), later.robot)
    for a, b in zip(_derivatives(cached, later), _derivatives(cold, later), strict=True):
        np.testing.assert_array_equal(a, b)


def test_stage_functions_mapped_in_chunks_give_the_unchunked_values_to_the_last_bit(
        monkeypatch) -> None:
    # Long paths map their stage functions in chunks of MAP_CHUNK stages and the rest's binary
    # digits (one stage, or several); made small here, a short path has both kinds, and a
    # second sample count reuses the pieces' mapped functions.
    def problem(n: int) -> PlanningProblem:
        return _problem(n, True, "full", "exact", seed=5, between_samples=True,
                        weights=Weights(jerk=0.7), environment=Environment(obstacles=(
                            Obstacle(ObstacleShape.CYLINDER, (1.2, -0.4, 0.0), radius_m=0.3,
                                     height_m=1.0),)))

    def values(tr: Transcription, p: PlanningProblem) -> list[np.ndarray]:
        x = np.random.default_rng(2).standard_normal(tr.n_w)
        g, _ = tr.solver.get_function("nlp_jac_g")(x, tr.parameters(p, np.zeros((
            p.n_intervals + 1, 6))))
        return [*_derivatives(tr, p), np.array(g).ravel()]

    for n in (13, 10):
        p = problem(n)
        StageCache.clear()
        whole = values(Transcription(StructureKey.of(p), p.robot), p)
        monkeypatch.setattr(transcription, "MAP_CHUNK", 4)
        chunked = values(Transcription(StructureKey.of(p), p.robot), p)
        monkeypatch.setattr(transcription, "MAP_CHUNK", 512)
        for a, b in zip(chunked, whole, strict=True):
            np.testing.assert_array_equal(a, b)
    monkeypatch.setattr(transcription, "MAP_CHUNK", 4)
    StageCache.clear()
    first = problem(9)
    Transcription(StructureKey.of(first), first.robot)
    later = problem(13)
    cached = values(Transcription(StructureKey.of(later), later.robot), later)
    StageCache.clear()
    cold = values(Transcription(StructureKey.of(later), later.robot), later)
    for a, b in zip(cached, cold, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_new_sample_count_of_a_known_structure_maps_no_new_function(monkeypatch) -> None:
    # Every piece a path is mapped in has a size of its own sample count's making only once a
    # structure (chunks, the rest's binary digits): CasADi builds a mapped function's
    # patterns nonzero by nonzero, which a new sample count must not pay again.
    def problem(n: int) -> PlanningProblem:
        return _problem(n, True, "full", "exact", seed=5, between_samples=True,
                        weights=Weights(jerk=0.7), environment=Environment(obstacles=(
                            Obstacle(ObstacleShape.CYLINDER, (1.2, -0.4, 0.0), radius_m=0.3,
                                     height_m=1.0),)))

    monkeypatch.setattr(transcription, "MAP_CHUNK", 4)
    StageCache.clear()
    for n in (11, 12, 13, 14):  # every remainder of 4, for stage counts N - 2 ... N + 1
        p = problem(n)
        Transcription(StructureKey.of(p), p.robot)
    maps: list[int] = []
    plain_map = ca.Function.map

    def counted(f: ca.Function, *args: object) -> ca.Function:
        maps.append(1)
        return plain_map(f, *args)

    monkeypatch.setattr(ca.Function, "map", counted)
    p = problem(23)
    Transcription(StructureKey.of(p), p.robot)
    assert not maps


def test_without_the_jerk_term_the_gradient_equals_casadis_own() -> None:
    # The gradient's stage function adds the jerk term's part to the accelerations only with
    # the term (the derivatives test above has it on).
    for cyclic in (True, False):
        p = _problem(12, cyclic, "tool_axis", "weighted", seed=2, weights=Weights(jerk=0.0))
        block = Transcription(StructureKey.of(p), p.robot, block_derivatives=True)
        auto = Transcription(StructureKey.of(p), p.robot, block_derivatives=False)
        rng = np.random.default_rng(5)
        x = rng.standard_normal(block.n_w)
        par = block.parameters(p, rng.standard_normal((13, 6)))
        (f_b, g_b), (f_a, g_a) = (t.solver.get_function("nlp_grad_f")(x, par)
                                  for t in (block, auto))
        assert abs(float(f_b - f_a)) <= 1e-12 * (1.0 + abs(float(f_a)))
        assert float(ca.norm_inf(g_b - g_a)) <= 1e-12 * (1.0 + float(ca.norm_inf(g_a)))


class _ScalingCompiler:
    """A stand-in stage compiler: its "compiled" functions are the SX ones times ``scale``."""

    def __init__(self, flag: str, scale: float) -> None:
        self.settings = CompilerSettings(flags=(flag,))
        self.enabled, self.flag, self.scale = True, flag, scale

    def digest(self, f: ca.Function) -> str:
        return f"{f.name()}{self.flag}"

    def function(self, f: ca.Function, key: str | None = None) -> ca.Function:
        x = [ca.MX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
        return ca.Function(f"{f.name()}_x{self.scale:g}", x, [self.scale * f.call(x)[0]])


def test_chunks_map_the_function_of_their_own_compiler(monkeypatch) -> None:
    # A chunk's mapped function is kept per compiled library: a second compiler's build in
    # the same process must not run the first one's functions on its whole chunks.
    monkeypatch.setattr(transcription, "MAP_CHUNK", 4)
    p = _problem(10, True, "full", "exact", seed=5)
    StageCache.clear()
    x = np.random.default_rng(4).standard_normal(
        Transcription(StructureKey.of(p), p.robot).n_w)
    g = {}
    for flag, scale in (("-O1", 1.0), ("-O3", 2.0)):
        tr = Transcription(StructureKey.of(p), p.robot, compiler=_ScalingCompiler(flag, scale))
        out, _ = tr.solver.get_function("nlp_jac_g")(x, tr.parameters(p, np.zeros((11, 6))))
        g[flag] = np.array(out).ravel()[tr.g_dyn.ravel()]
    np.testing.assert_allclose(g["-O3"], 2.0 * g["-O1"], rtol=1e-12, atol=1e-12)


def test_a_two_sample_cyclic_request_plans_without_raising() -> None:
    # One interval: the wrap of the base commands, U_0 - U_{N-1}, is U_0 - U_0.
    result = plan(_problem(1, True, "full", "exact", seed=0))
    assert result.status is not None and result.message


def test_the_singularity_penalty_pushes_each_sample_to_its_guess_side_of_the_singularity(
        ) -> None:
    q, q_side = ca.SX.sym("q", 6), ca.SX.sym("q_side", 6)
    d, d_side = ca.SX.sym("d"), ca.SX.sym("d_side")
    penalty = ca.Function("penalty", [q, q_side, d, d_side],
                          [_singularity_penalty(q, q_side, d, d_side)])
    guess = np.array([0.3, -1.0, 1.2, 0.0, 1.2, 0.0])  # |sin q3| = |sin q5| = 0.93, sides +
    m, big_m = SINGULARITY_MARGIN, SHOULDER_MARGIN_M

    def at(q3: float, q5: float, side: np.ndarray = guess, d_m: float = 0.3,
           d_side_m: float = 0.3) -> float:
        return float(penalty(np.array([0.3, -1.0, q3, 0.0, q5, 0.0]), side, d_m, d_side_m))

    assert at(1.2, 1.2) == 0.0
    assert at(1.2, np.pi) == pytest.approx(1.0)  # the wrist singular, q5 = pi as 0
    assert at(0.0, 0.0) == pytest.approx(2.0)  # both
    assert at(1.2, np.arcsin(m / 2)) == pytest.approx(0.25)
    assert at(1.2, np.arcsin(m)) == pytest.approx(0.0, abs=1e-12)
    # The other side of the singularity costs more than the singularity itself ...
    assert at(1.2, -np.arcsin(m)) == pytest.approx(4.0)
    # ... unless the guess is on that side, or on neither (exactly singular): flat there.
    wrist_below, singular_guess = guess.copy(), guess.copy()
    wrist_below[4], singular_guess[4] = -1.2, 0.0
    assert at(1.2, -np.arcsin(m), wrist_below) == pytest.approx(0.0, abs=1e-12)
    assert at(1.2, 0.1, singular_guess) == at(1.2, -0.1, singular_guess) == pytest.approx(1.0)
    # An elbow guess within the margin (full stretch, where guesses cross it) picks no side.
    stretched = guess.copy()
    stretched[2] = -0.5 * np.arcsin(m)
    assert at(0.1, 1.2, stretched) == at(-0.1, 1.2, stretched) == pytest.approx(1.0)
    # The shoulder: its own margin (m), its gain, the guess' side however near the axis.
    gain = SHOULDER_PENALTY_GAIN
    assert at(1.2, 1.2, d_m=big_m) == pytest.approx(0.0, abs=1e-12)
    assert at(1.2, 1.2, d_m=0.0) == pytest.approx(gain)
    assert at(1.2, 1.2, d_m=-big_m) == pytest.approx(4.0 * gain)
    assert at(1.2, 1.2, d_m=-big_m, d_side_m=-0.02) == pytest.approx(0.0, abs=1e-12)


def test_the_margin_bounds_hold_each_clear_joint_on_its_own_side_within_the_limits() -> None:
    a = np.arcsin(SINGULARITY_MARGIN)
    lo, hi = np.full((4, 6), -2 * np.pi), np.full((4, 6), 2 * np.pi)
    lo[:, 2], hi[:, 2] = -np.pi, np.pi  # the elbow's limits
    q = np.zeros((4, 6))
    q[:, 2] = [1.2, 2.5, 0.5 * a, a]  # elbow: + side twice, within the margin, at it
    q[:, 4] = [-1.2, 4.0, np.pi + 0.5 * a, -2.0]  # wrist: - side, beyond pi, within, - side
    b_lo, b_hi = singularity_margin_bounds(q, lo, hi, joints=(2, 4))
    np.testing.assert_allclose(b_lo[:, 2], [a, a, -np.pi, a])
    np.testing.assert_allclose(b_hi[:, 2], [np.pi - a, np.pi - a, np.pi, np.pi - a])
    np.testing.assert_allclose(b_lo[:, 4], [-np.pi + a, np.pi + a, -2 * np.pi, -np.pi + a])
    np.testing.assert_allclose(b_hi[:, 4], [-a, 2 * np.pi - a, 2 * np.pi, -a])
    # The other joints keep their limits; every start posture stays inside its bounds.
    np.testing.assert_array_equal(b_lo[:, [0, 1, 3, 5]], lo[:, [0, 1, 3, 5]])
    assert np.all(b_lo <= q) and np.all(q <= b_hi)
    assert np.all(np.abs(np.sin(b_lo[[0, 1, 3], 2])) >= SINGULARITY_MARGIN - 1e-12)
    # A start outside the limits (a warm plan of wider ones) keeps the limits where its
    # interval misses them, never an empty box; a start crossing a singularity, none at all.
    narrow_lo, narrow_hi = lo.copy(), hi.copy()
    narrow_lo[:, 4], narrow_hi[:, 4] = 3.0, 4.0
    b_lo, b_hi = singularity_margin_bounds(q, narrow_lo, narrow_hi, joints=(2, 4))
    assert np.all(b_lo <= b_hi)
    assert b_lo[0, 4] == 3.0 and b_hi[0, 4] == 4.0  # q5 -1.2's interval misses [3, 4]
    assert b_lo[1, 4] == pytest.approx(np.pi + a) and b_hi[1, 4] == 4.0  # 4.0's meets it
    crossing = q.copy()
    crossing[:, 2] = [1.2, -1.2, 0.5, 0.6]
    b_lo, b_hi = singularity_margin_bounds(crossing, lo, hi, joints=(2, 4))
    np.testing.assert_array_equal(b_lo[:, 2], lo[:, 2])
    # By default the elbow alone (MARGIN_BOUND_JOINTS): the wrist keeps its limits.
    b_lo, b_hi = singularity_margin_bounds(q, lo, hi)
    np.testing.assert_array_equal(b_lo[:, 4], lo[:, 4])
    assert b_lo[0, 2] == pytest.approx(a)


def test_the_cost_keeps_the_margin_the_advisories_name() -> None:
    assert SINGULARITY_MARGIN == explain.SINGULARITY_MARGIN


def test_the_default_singularity_weight_keeps_the_triangles_wrist_off_its_singularity(
) -> None:
    # Without the singularity term (weight 0) the triangle's wrist comes down to
    # |sin q5| = 0.0003, under the margin at 17 samples; the default weight keeps it off (on
    # the request's samples alone: samples inserted after the plan move the wrist too, and so
    # do free knots where it chatters).
    t, p, o = triangle()
    samples = Tracking(between_samples="off", knots="off")
    off = plan(PlanningProblem(t, p, o, cyclic=True, weights=Weights(singularity=0.0),
                               tracking=samples))
    r = plan(PlanningProblem(t, p, o, cyclic=True, tracking=samples))
    assert off.success and r.success
    assert np.min(np.abs(np.sin(off.q_rad[:, 4]))) < SINGULARITY_MARGIN
    assert np.min(np.abs(np.sin(r.q_rad[:, 4]))) >= SINGULARITY_MARGIN
    assert "near_wrist_singularity" not in {d.kind for d in r.diagnostics}


def test_the_default_singularity_weight_keeps_the_infinity_symbols_wrist_off_the_shoulder_axis(
        monkeypatch) -> None:
    # From the wrist_2 ~ -0.3 guess (the robot's clear-wrist seeds left out: from those the
    # wrist keeps 0.39 m from the axis without the term) the plan's wrist passes within 0.03 m
    # of the shoulder's axis without the term (its guess keeps 0.03-0.57 m on one side); with
    # it 0.08 m.
    monkeypatch.setattr(guess, "_clear_wrist_seeds", lambda problem: ())
    t, p, o = infinity()
    problem = PlanningProblem(t, p, o, cyclic=True)
    off = plan(PlanningProblem(t, p, o, cyclic=True, weights=Weights(singularity=0.0)))
    r = plan(problem)
    assert off.success and r.success
    d_off = np.abs(shoulder_distances_m(problem.robot, off.q_rad))
    d = np.abs(shoulder_distances_m(problem.robot, r.q_rad))
    assert d_off.min() < 0.5 * SHOULDER_MARGIN_M <= 0.75 * SHOULDER_MARGIN_M <= d.min()
    assert r.metrics.shoulder_singularity_margin_min_m == pytest.approx(d.min(), abs=1e-9)
