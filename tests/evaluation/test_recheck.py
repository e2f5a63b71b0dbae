"""The independent re-check of the singularity margins and advisories a plan claims."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from evaluation.recheck import (
    SINGULARITY_MARGIN,
    _planned,
    plan_violations,
    singularity_claim_violations,
)
from solver import PlanningProblem, PlanResult, plan
from solver.result import Diagnostic
from solver.trajectories import SEED_TRAJECTORIES


@pytest.fixture(scope="module")
def ellipse() -> tuple[PlanningProblem, PlanResult]:
    # The ellipse with wrist_2 held within +-0.08 rad by the request's limits: the wrist
    # passes near its singularity at every sample whatever the weights.
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    limits = PlanningProblem(t, p, o, cyclic=True).limits
    lo, hi = list(limits.q_min_rad), list(limits.q_max_rad)
    lo[4], hi[4] = -0.08, 0.08
    problem = PlanningProblem(t, p, o, cyclic=True, limits=dataclasses.replace(
        limits, q_min_rad=tuple(lo), q_max_rad=tuple(hi)))
    r = plan(problem)
    assert r.success
    return problem, r


def _without_near_advisories(r: PlanResult) -> PlanResult:
    return dataclasses.replace(r, diagnostics=tuple(
        d for d in r.diagnostics if not d.kind.startswith("near_")))


def _with_advisory(r: PlanResult, advisory: Diagnostic) -> PlanResult:
    others = tuple(d for d in r.diagnostics if d.kind != advisory.kind)
    return dataclasses.replace(r, diagnostics=others + (advisory,))


def test_a_plans_own_singularity_advisories_pass_the_recheck(ellipse) -> None:
    problem, r = ellipse
    assert "near_wrist_singularity" in {d.kind for d in r.diagnostics}
    assert plan_violations(problem, r) == []


def test_a_plan_under_the_margin_without_its_advisory_fails_the_recheck(ellipse) -> None:
    problem, r = ellipse
    violations = plan_violations(problem, _without_near_advisories(r))
    assert any(v.startswith("wrist under the singularity margin") for v in violations)


def test_an_advisory_naming_other_samples_or_another_minimum_fails_the_recheck(ellipse
                                                                               ) -> None:
    problem, r = ellipse
    (wrist,) = [d for d in r.diagnostics if d.kind == "near_wrist_singularity"]
    shifted = dataclasses.replace(wrist, t_s=[t + 0.2 for t in wrist.t_s])
    assert any("names other times" in v
               for v in singularity_claim_violations(problem.t_s, r.q_rad,
                                                     _with_advisory(r, shifted)))
    deeper = dataclasses.replace(wrist, value=wrist.value / 2)
    assert any("claims a minimum" in v
               for v in singularity_claim_violations(problem.t_s, r.q_rad,
                                                     _with_advisory(r, deeper)))


def test_an_advisory_where_every_sample_keeps_the_margin_fails_the_recheck(ellipse) -> None:
    problem, r = ellipse
    q_clear = r.q_rad.copy()
    q_clear[:, [2, 4]] = 1.2  # |sin| 0.93, far from both singularities
    violations = singularity_claim_violations(problem.t_s, q_clear, r)
    assert any(v.startswith("near_wrist_singularity advised, but") for v in violations)


def test_a_misreported_margin_minimum_fails_the_recheck(ellipse) -> None:
    problem, r = ellipse
    metrics = dataclasses.replace(r.metrics, elbow_singularity_margin_min=SINGULARITY_MARGIN)
    wrong = dataclasses.replace(r, trajectory=dataclasses.replace(r.trajectory, metrics=metrics))
    true_min = float(np.min(np.abs(np.sin(r.q_rad[:, 2]))))
    assert true_min != pytest.approx(SINGULARITY_MARGIN)
    assert any(v.startswith("elbow singularity margin claimed")
               for v in singularity_claim_violations(problem.t_s, r.q_rad, wrong))


def test_the_recheck_finds_a_shoulder_singularity_the_plan_does_not_name() -> None:
    from evaluation.recheck import SHOULDER_MARGIN_M, shoulder_distances_m

    q = np.tile([0.0, -1.0, 1.2, 0.0, 1.2, 0.0], (5, 1))
    q[2] = [0.3, -2.5, 1.98, 0.52, 1.0, 0.0]
    d = shoulder_distances_m("ur5e_mir100", q)
    assert d[2] < 0.01 < SHOULDER_MARGIN_M < d[0]
    metrics = SimpleNamespace(wrist_singularity_margin_min=float(np.abs(np.sin(q[:, 4])).min()),
                              elbow_singularity_margin_min=float(np.abs(np.sin(q[:, 2])).min()),
                              shoulder_singularity_margin_min_m=float(d.min()))
    silent = SimpleNamespace(metrics=metrics, diagnostics=[])
    t_s = np.arange(5.0)
    (v,) = singularity_claim_violations(t_s, q, silent, "ur5e_mir100")
    assert "shoulder under the singularity margin at 1 samples (from t = 2.000 s)" in v
    advised = SimpleNamespace(metrics=metrics, diagnostics=[SimpleNamespace(
        kind="near_shoulder_singularity", t_s=[2.0], value=float(d.min()))])
    assert singularity_claim_violations(t_s, q, advised, "ur5e_mir100") == []


def test_the_plans_inserted_samples_are_checked_against_the_requests_chords_and_slerps() -> None:
    # Turning orientations (a random walk of rotations), samples and free knots inserted by the
    # planner's own function: the re-check's targets are its own, and agree to rounding.
    from scipy.spatial.transform import Rotation

    from solver.subdivide import inserted

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 6.0, 13)
    p = np.column_stack([0.8 + 0.1 * t, 0.2 + 0.05 * np.sin(t), 1.0 + 0 * t])
    steps = Rotation.from_rotvec(rng.normal(0.0, 0.3, (t.size, 3)))
    q = np.array([np.prod([steps[j] for j in range(k + 1)]).as_quat() for k in range(t.size)])
    request = PlanningProblem(t, p, q)
    planned = inserted(inserted(request, 0.5 * (t[:-1] + t[1:]), knots=True),
                       t[:-1] + 0.2 * np.diff(t))
    ours, problems = _planned(request, SimpleNamespace(problem=planned))
    assert problems == [] and ours.t_s.size == planned.t_s.size
    np.testing.assert_array_equal(ours.knot_mask, planned.knot_mask)
    k = int(np.flatnonzero(planned.knot_mask)[2])
    turned = planned.orientations_xyzw.copy()
    turned[k] = (Rotation.from_rotvec([0.0, 0.0, np.radians(0.01)])
                 * Rotation.from_quat(turned[k])).as_quat()
    moved = planned.positions_world_m.copy()
    moved[k, 2] += 1e-6
    relabelled = planned.inserted_mask.copy()
    relabelled[0] = True
    for bad, says in ((dict(orientations_xyzw=turned), "orientations"),
                      (dict(positions_world_m=moved), "chords"),
                      (dict(inserted=relabelled), "marks")):
        got = _planned(request, SimpleNamespace(problem=dataclasses.replace(planned, **bad)))[1]
        assert len(got) == 1 and says in got[0], got


def _ramp_bound(problem: PlanningProblem, error_m: float) -> PlanningProblem:
    return dataclasses.replace(problem, limits=dataclasses.replace(
        problem.limits, base_ramp_error_m=error_m))


def test_base_command_steps_beyond_the_ramp_bound_without_their_advisory_fail_the_recheck(
        ellipse) -> None:
    problem, r = ellipse
    assert not [v for v in plan_violations(problem, r) if "base_ramp_error" in v]
    # 1 um: sqrt(2 x 2 m/s^2 x 1e-6 m) = 2 mm/s a step, which the plan's steps exceed
    tight = _ramp_bound(problem, 1e-6)
    (missing,) = [v for v in plan_violations(tight, r) if "base_ramp_error" in v]
    assert missing.startswith("base command steps beyond limits.base_ramp_error_m")
    du = np.abs(np.diff(r.base_cmd[:-1], axis=0))
    over = problem.t_s[1:-1][(du[:, 0] > 2e-3) | (du[:, 1] > 1e-2)]
    partial = Diagnostic("base_ramp_error", "steps", [float(over[0])], 0.0, 1e-6)
    (left_out,) = [v for v in plan_violations(tight, _with_advisory(r, partial))
                   if "base_ramp_error" in v]
    assert left_out.startswith("base_ramp_error leaves out")
