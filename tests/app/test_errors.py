"""The one builder of error bodies (app/errors.py): every error has the same keys, the schema's."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from app import errors
from app.main import create_app
from app.schemas import ErrorResponse
from app.settings import Settings

KEYS = ["status", "message", "detail", "diagnostics", "solver", "known_robots"]


class _NoPool:
    """Stands in for the worker pool: these requests never reach a worker."""

    def stats(self) -> dict[str, int]:
        return {"workers": 1, "workers_alive": 1, "busy": 0, "queued": 0, "capacity": 1}

    async def run(self, *args, **kwargs):
        raise AssertionError("a worker was asked")


def test_an_error_body_has_every_key_of_the_schema_in_its_order():
    body = errors.error_body("busy", "all busy")
    assert list(body) == KEYS == list(ErrorResponse.model_fields)
    assert body == {"status": "busy", "message": "all busy", "detail": None,
                    "diagnostics": None, "solver": None, "known_robots": None}


def test_an_error_body_refuses_a_key_the_schema_lacks():
    with pytest.raises(TypeError, match="colour"):
        errors.error_body("busy", "all busy", colour="red")


def test_an_invalid_field_names_its_location_as_fastapi_does():
    exc = errors.invalid_field("trajectory.positions.3", "needs 3 values")
    assert (exc.http_status, exc.status) == (422, "invalid_request")
    assert exc.body["message"] == "trajectory.positions.3: needs 3 values"
    assert exc.body["detail"] == [{"loc": ["body", "trajectory", "positions", 3],
                                   "msg": "needs 3 values", "type": "value_error"}]


def test_a_busy_answer_carries_retry_after_and_logs_its_own_status():
    exc = errors.busy("the solver pool is not running", 7, log_status="unavailable")
    response = exc.response()
    assert response.status_code == 503 and response.headers["retry-after"] == "7"
    assert exc.status == "busy" and exc.log_status == "unavailable"


def test_the_detail_of_a_huge_invalid_body_is_capped_and_the_message_gives_the_total():
    raw = [{"loc": ("body", "trajectory", "times", k), "msg": "bad", "type": "float_type"}
           for k in range(errors.MAX_DETAIL + 30)]
    exc = errors.invalid_body(raw)
    assert exc.http_status == 422 and len(exc.body["detail"]) == errors.MAX_DETAIL
    assert "(and 75 more)" in exc.message and f"first {errors.MAX_DETAIL}" in exc.message


@pytest.mark.parametrize(("method", "path", "kwargs", "code"), [
    ("get", "/robots/r2d2", {}, 404),
    ("get", "/examples/square", {}, 404),
    ("get", "/plans/" + "0" * 32, {}, 404),
    ("get", "/plans/xyz", {}, 422),
    ("get", "/nowhere", {}, 404),
    ("delete", "/plan", {}, 405),
    ("post", "/plan", {"content": b"{", "headers": {"content-type": "application/json"}}, 400),
    ("post", "/plan", {"content": b"{}", "headers": {"content-type": "text/plain"}}, 415),
    ("post", "/plan", {"json": {"trajectory": {"times": [0, 1]}}}, 422),
    ("post", "/plan", {"json": {"robot": "r2d2", "trajectory": {
        "times": [0, 1], "positions": [[0.6, 0.4, 1.2], [0.7, 0.4, 1.2]]}}}, 404),
    ("post", "/plan", {"json": {"trajectory": {
        "times": [0, 1, 2], "positions": [[0.6, 0.4, 1.2], [0.7, 0.4, 1.2]]}}}, 422),
])
def test_every_error_answer_of_the_http_process_is_one_error_body(method, path, kwargs, code):
    with TestClient(create_app(Settings(workers=1), pool=_NoPool())) as c:
        r = getattr(c, method)(path, **kwargs)
    assert r.status_code == code, r.text
    body = json.loads(r.content)
    assert list(body) == KEYS
    ErrorResponse.model_validate(body)
