"""Schema fuzzing with schemathesis, in-process over ASGI: positive and negative cases generated
from the app's own OpenAPI document, a bounded number per operation, no 5xx and every answer
documented. Real solves run for generated requests that pass validation, so the server's
sample and time caps are kept small here."""

from __future__ import annotations

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from app.main import create_app
from app.settings import Settings
from app.workers import WorkerPool

SETTINGS = Settings(workers=1, queue_size=4, max_samples=40, max_solve_time_s=3.0,
                    grace_s=20.0, grace_per_sample_s=0.0)
POOL = WorkerPool(SETTINGS.workers, SETTINGS.queue_size)  # started by the fixture below
APP = create_app(SETTINGS, pool=POOL)
SCHEMA = schemathesis.openapi.from_asgi("/openapi.json", APP)
CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance,
          response_schema_conformance]


@pytest.fixture(scope="module", autouse=True)
def running_pool():
    POOL.start()
    yield POOL
    POOL.stop()


@SCHEMA.parametrize()
@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_no_server_errors_and_documented_answers(case):
    case.call_and_validate(checks=CHECKS)


# Requests that get past validation: increasing times, positions around the robot's workspace,
# any options. They reach the planner, which must answer 200 or 422, never a 5xx.
_quat = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda q: sum(c * c for c in q) > 0.01)


@st.composite
def plausible_requests(draw):
    n = draw(st.integers(2, 12))
    dts = draw(st.lists(st.floats(0.05, 1.0), min_size=n - 1, max_size=n - 1))
    times = [0.0]
    for dt in dts:
        times.append(times[-1] + dt)
    start = [draw(st.floats(-1.0, 1.0)), draw(st.floats(-1.0, 1.0)), draw(st.floats(0.3, 1.9))]
    positions = [[c + draw(st.floats(-0.1, 0.1)) for c in start] for _ in range(n)]
    req = {"trajectory": {"times": times, "positions": positions}}
    if draw(st.booleans()):
        q = draw(_quat)
        req["trajectory"]["orientations"] = [q] * n
        req["orientation"] = draw(st.sampled_from(["full", "tool_axis", "free"]))
    if draw(st.booleans()):
        req["cyclic"] = True
        positions[-1] = list(positions[0])
    req["boundary"] = draw(st.sampled_from(["rest", "free"]))
    if draw(st.booleans()):
        req["tracking"] = {"mode": draw(st.sampled_from(["exact", "weighted"])),
                           "position_tolerance_m": draw(st.floats(1e-4, 0.05))}
    if draw(st.booleans()):
        req["weights"] = {"smoothness": draw(st.floats(0, 100)),
                          "base_motion": draw(st.floats(0, 100))}
    if draw(st.booleans()):
        req["limits"] = {"qdot_max_rad_s": draw(st.floats(0.05, 3.0)),
                         "v_forward_max_m_s": draw(st.floats(0.0, 1.5))}
    if draw(st.booleans()):
        req["start"] = {"base": [draw(st.floats(-2, 2)), draw(st.floats(-2, 2)),
                                 draw(st.floats(-3.2, 3.2))]}
    req["max_solve_time_s"] = 2.0
    return req


@pytest.fixture(scope="module")
def client(running_pool):
    with TestClient(APP) as c:
        yield c


@given(req=plausible_requests())
@settings(max_examples=15, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_plausible_requests_reach_the_planner_without_5xx(client, req):
    r = client.post("/plan", json=req)
    assert r.status_code in (200, 422), r.text
    body = r.json()
    if r.status_code == 200:
        n = len(req["trajectory"]["times"])
        assert len(body["joints"]["positions"]) == n and len(body["base"]["velocities"]) == n
        assert len(body["ros"]["joint_trajectory"]["points"]) == n
    else:
        assert body["status"] and body["message"]
