"""The answer's JSON (``app.convert.dumps``, ``result_to_body``, ``plan_job``): numpy arrays
written as numbers, NaN and Inf as null, the dict form made of plain lists, and the service's
bytes the same answer as that dict."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from app.convert import dumps, duration, durations, plan_job, request_to_problem, result_to_body
from app.schemas import PlanRequest
from solver.trajectories import ellipse


def test_dumps_writes_arrays_scalars_and_views_as_plain_json_numbers():
    a = np.arange(12, dtype=float).reshape(3, 4)
    body = {"rows": a, "column": a[:, 1], "every_other": a[::2], "n": np.int64(7),
            "x": np.float32(0.5), "t": (1.0, 2)}
    assert json.loads(dumps(body)) == {"rows": a.tolist(), "column": [1.0, 5.0, 9.0],
                                       "every_other": a[::2].tolist(), "n": 7, "x": 0.5,
                                       "t": [1.0, 2]}


def test_dumps_writes_nan_and_infinity_as_null_in_floats_and_arrays():
    body = {"f": math.nan, "g": -math.inf, "a": np.array([1.0, np.nan, np.inf]),
            "s": np.float64(np.nan)}
    assert json.loads(dumps(body)) == {"f": None, "g": None, "a": [1.0, None, None], "s": None}


def test_dumps_refuses_what_json_cannot_hold():
    with pytest.raises(TypeError):
        dumps({"x": object()})


@pytest.mark.parametrize("t_s", [0.0, 1.5, 2.0000000005, 2.0000000015, 19.8, 1e6 - 1e-9, -3.0])
def test_durations_round_each_time_as_duration_does(t_s):
    assert durations(np.array([t_s, t_s])) == [duration(t_s)] * 2


@pytest.fixture(scope="module")
def planned():
    """A short ellipse (cyclic, 30 samples) planned through plan_job, and its request."""
    t, p, o = ellipse(n_samples=30)
    req = PlanRequest.model_validate({"trajectory": {"times": t.tolist(),
                                                     "positions": p.tolist(),
                                                     "orientations": o.tolist()},
                                      "cyclic": True})
    problem = request_to_problem(req, max_samples=20000, max_solve_time_s=120)
    outcome = plan_job(problem, plan_id="f" * 32, max_warm_start_bytes=2**30)
    assert outcome.http_status == 200, outcome.body[:500]
    return problem, outcome


def test_plan_jobs_bytes_are_result_to_bodys_dict_with_the_plan_id(planned):
    from solver.solve import plan

    problem, outcome = planned
    answer = json.loads(outcome.body)
    assert answer.pop("plan_id") == "f" * 32
    # The same problem again (its NLP cached): the same plan, apart from the timings.
    code, body = result_to_body(plan(problem, warm_start=None), problem)
    assert code == 200
    for d in (answer, body):
        d.pop("solver")
    assert answer.keys() == body.keys()
    assert answer["joints"] == body["joints"] and answer["ros"] == body["ros"]


def test_result_to_body_holds_plain_lists_and_numbers(planned):
    from solver.solve import plan

    problem, _ = planned
    _, body = result_to_body(plan(problem), problem)

    def plain(x: object) -> bool:
        if isinstance(x, dict):
            return all(isinstance(k, str) and plain(v) for k, v in x.items())
        if isinstance(x, list):
            return all(plain(v) for v in x)
        return x is None or type(x) in (str, int, float, bool)

    assert plain(body)
    # the request's samples, and those the plan inserted between them (their indices; free
    # knots too)
    inserted = body["inserted_samples"] + body["knot_samples"]
    assert len(body["times"]) == problem.t_s.size + len(inserted)
    assert all(isinstance(k, int) and 0 < k < len(body["times"]) - 1 for k in inserted)
    assert [t for k, t in enumerate(body["times"]) if k not in set(inserted)] == (
        pytest.approx(problem.t_s.tolist()))


def _standard_library_plain(x: object) -> object:
    """The answer as the standard library's encoder took it before orjson: numpy made plain
    Python, non-finite floats None (written independently of app.convert)."""
    if isinstance(x, dict):
        return {k: _standard_library_plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_standard_library_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _standard_library_plain(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def test_the_whole_answer_parses_to_what_the_standard_library_writes(planned):
    from solver.solve import plan

    problem, _ = planned
    _, body = result_to_body(plan(problem), problem, plain=False)
    expected = json.loads(json.dumps(_standard_library_plain(body), allow_nan=False))
    assert json.loads(dumps(body)) == expected


@pytest.mark.parametrize("given,expected", [(None, "auto"), ("auto", "auto"), ("on", "on"),
                                            ("off", "off"), (True, "on"), (False, "off")])
def test_between_samples_reads_off_auto_on_and_the_earlier_booleans(given, expected):
    from solver.problem import BetweenSamples

    t, p, o = ellipse(n_samples=10)
    body = {"trajectory": {"times": t.tolist(), "positions": p.tolist()}}
    if given is not None:
        body["tracking"] = {"between_samples": given}
    problem = request_to_problem(PlanRequest.model_validate(body), max_samples=100,
                                 max_solve_time_s=10)
    assert problem.tracking.between_samples is BetweenSamples(expected)


def test_a_plan_held_between_samples_warm_starts_the_next_request_through_plan_job():
    # 'auto' inserted samples between the triangle's (singularity term off: nothing refuses
    # it), so its warm start has their structure; the next layer, an 'auto' request on the
    # same samples, must take it (inserting them too) and answer with them.
    from solver.trajectories import SEED_TRAJECTORIES

    t, p, o = SEED_TRAJECTORIES["triangle"]()

    def problem_at(dz_m: float):
        req = PlanRequest.model_validate(
            {"trajectory": {"times": t.tolist(), "positions": (p + [0, 0, dz_m]).tolist(),
                            "orientations": o.tolist()},
             "cyclic": True, "weights": {"singularity": 0.0},
             "tracking": {"between_samples": "auto"}})
        return request_to_problem(req, max_samples=20000, max_solve_time_s=120)

    first = plan_job(problem_at(0.0), plan_id="a" * 32, max_warm_start_bytes=2**30)
    first_body = json.loads(first.body)
    assert "planned again with samples inserted" in first_body["message"]
    again = plan_job(problem_at(0.01), warm_start=first.warm_start)
    body = json.loads(again.body)
    assert again.warm_started and "warm start ignored" not in body["message"]
    assert body["inserted_samples"] == first_body["inserted_samples"] != []
    # without the singularity term its accelerations chatter: free knots too, found again
    assert body["knot_samples"] == first_body["knot_samples"] != []


@pytest.mark.parametrize(("extra", "run_out_samples"), [
    ({"approach_s": 3.0}, 5),                        # a run-up: it ends at rest, smoothly
    ({"approach_s": 3.0, "run_out_s": 0.0}, 0),      # asked for none: at its last sample
    ({"end_at_rest": True}, 5), ({}, 0)])
def test_a_closed_path_that_must_end_at_rest_gets_the_default_run_out(extra, run_out_samples):
    t, p, o = ellipse(n_samples=51)  # 0.4 s apart: the 2 s run-out is 5 samples
    req = PlanRequest.model_validate({"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                                                     "orientations": o.tolist()},
                                      "cyclic": True, **extra})
    problem = request_to_problem(req, max_samples=20000, max_solve_time_s=10.0)
    after = np.flatnonzero(problem.tracked_mask)[-1]
    assert problem.t_s.size - 1 - after == run_out_samples
