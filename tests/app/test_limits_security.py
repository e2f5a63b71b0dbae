"""Input limits and security defaults of the running service (`mmplan serve` with no MMPLAN_*
setting but the port, a small sample cap and a short solve cap), over real HTTP on loopback,
and schemathesis against it with every check. Forced internal errors and the no-file-access
proof run in process, where they can be arranged and watched.

MMPLAN_FUZZ_EXAMPLES sets schemathesis' examples per operation (default 40, a few hundred
cases in all, about a minute); e.g. MMPLAN_FUZZ_EXAMPLES=500 for a long run."""

from __future__ import annotations

import json
import logging
import os
import sys
import urllib.parse
from pathlib import Path

import httpx
import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from schemathesis.config import PositiveDataAcceptanceConfig

from app.main import create_app
from app.routes import plan as plan_route
from app.settings import Settings
from app.workers import JobFailedError
from bench.service import start_service, stop_service

MAX_SAMPLES = 60
MIB = 1024 * 1024
JSON = {"content-type": "application/json"}
FUZZ_EXAMPLES = int(os.environ.get("MMPLAN_FUZZ_EXAMPLES", "40"))


@pytest.fixture(scope="module")
def svc(tmp_path_factory):
    s = start_service(tmp_path_factory.mktemp("limits") / "server.log", defaults=True,
                      MMPLAN_MAX_SAMPLES=str(MAX_SAMPLES), MMPLAN_MAX_SOLVE_TIME_S="3")
    yield s
    stop_service(s)


@pytest.fixture(scope="module")
def http(svc):
    with httpx.Client(base_url=svc.url, timeout=60) as c:
        yield c


def line(n: int = 11, **extra) -> dict:
    t = [0.4 * k for k in range(n)]
    p = [[0.6 + 0.02 * k, 0.4, 1.2] for k in range(n)]
    return {"trajectory": {"times": t, "positions": p}, **extra}


def assert_clear_error(r: httpx.Response, code: int, status: str) -> dict:
    assert r.status_code == code, r.text[:500]
    assert r.headers["content-type"].startswith("application/json")
    body = r.json()
    assert body["status"] == status and body["message"], body
    assert "Traceback" not in r.text and 'File "' not in r.text
    return body


# --------------------------------------------------------------------------- security defaults


def _listening_addresses(pid: int) -> list[str]:
    """host:port of every listening TCP socket of process ``pid`` (from /proc)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table, width in (("tcp", 8), ("tcp6", 32)):
        path = Path(f"/proc/{pid}/net/{table}")
        if not path.exists():
            continue
        for row in path.read_text().splitlines()[1:]:
            f = row.split()
            if f[3] != "0A" or f[9] not in inodes:  # 0A: LISTEN
                continue
            hex_ip, hex_port = f[1].split(":")
            raw = bytes.fromhex(hex_ip)
            if width == 8:
                host = ".".join(str(b) for b in raw[::-1])
            else:  # four little-endian 32-bit words
                host = ":".join(raw[i:i + 4][::-1].hex() for i in range(0, 16, 4))
            out.append(f"{host}:{int(hex_port, 16)}")
    return out


def test_binds_loopback_only_by_default(svc):
    port = int(svc.url.rsplit(":", 1)[1])
    addresses = _listening_addresses(svc.proc.pid)
    assert addresses == [f"127.0.0.1:{port}"], addresses
    assert "http://127.0.0.1:" in svc.log.read_text()


def test_no_cors_unless_configured(http):
    origin = {"Origin": "http://evil.example"}
    r = http.get("/health", headers=origin)
    assert r.status_code == 200 and "access-control-allow-origin" not in r.headers
    r = http.options("/plan", headers={**origin, "Access-Control-Request-Method": "POST"})
    assert "access-control-allow-origin" not in r.headers
    assert r.status_code == 405


PATH_LIKE = ["../robots/urdf/ur5e_mir100.urdf", "/etc/passwd", "robots/urdf/ur5e_mir100.urdf",
             "ur5e_mir100.urdf", "file:///etc/passwd", "~/.ssh/id_rsa", "..", ".",
             "ur5e_mir100/../ur10e_mir100", "C:\\Windows\\win.ini", "ur5e_mir100\x00.urdf",
             "<robot name='r'><link name='base_link'/></robot>", "%2e%2e%2fetc%2fpasswd"]


def _segment(name: str) -> str:
    """``name`` as one path segment; dots encoded too, or the client resolves '.' and '..'."""
    return urllib.parse.quote(name, safe="").replace(".", "%2E")


@pytest.mark.parametrize("name", PATH_LIKE)
def test_path_like_robot_names_are_404_over_http(http, name):
    body = assert_clear_error(http.post("/plan", json=line(robot=name)), 404, "unknown_robot")
    assert "ur5e_mir100" in body["known_robots"]
    r = http.get("/robots/" + _segment(name))
    assert r.status_code == 404 and r.json()["status"] in ("unknown_robot", "not_found")


def test_urdf_text_in_a_request_is_an_unknown_field(http):
    req = line(urdf="<robot name='r'><link name='base_link'/></robot>")
    body = assert_clear_error(http.post("/plan", json=req), 422, "invalid_request")
    assert ["body", "urdf"] in [d["loc"] for d in body["detail"]]


class _NoPool:
    """A pool that must never be asked: the requests below never reach a worker."""

    def __init__(self) -> None:
        self.calls = 0

    def stats(self) -> dict:
        return {"workers": 1, "workers_alive": 1, "busy": 0, "queued": 0, "capacity": 1}

    async def run(self, *args, **kwargs):
        self.calls += 1
        raise AssertionError("a worker was asked")


_FILE_EVENTS = ("open", "os.listdir", "os.scandir", "os.chdir", "os.rename", "os.remove",
                "shutil.", "tempfile.")
_WATCH: dict = {"on": False, "events": []}


def _audit(event: str, args: tuple) -> None:
    if _WATCH["on"] and event.startswith(_FILE_EVENTS):
        _WATCH["events"].append((event, repr(args)[:200]))


def test_robot_names_and_urdf_text_from_requests_touch_no_file():
    """Every file access of this process (all threads) while the requests are served is seen
    by an audit hook: there must be none."""
    sys.addaudithook(_audit)
    pool = _NoPool()
    with TestClient(create_app(Settings(workers=1), pool=pool)) as c:
        c.post("/plan", json=line(robot="warm-up"))  # lazy imports may open files once
        c.get("/robots/warm-up")
        _WATCH["events"].clear()
        _WATCH["on"] = True
        try:
            codes = []
            for name in PATH_LIKE:
                codes.append(c.post("/plan", json=line(robot=name)).status_code)
                codes.append(c.get("/robots/" + _segment(name)).status_code)
            codes.append(c.post("/plan", json=line(urdf="<robot name='r'/>")).status_code)
        finally:
            _WATCH["on"] = False
    assert set(codes) <= {404, 422}, codes
    assert _WATCH["events"] == []
    assert pool.calls == 0


def test_a_forced_internal_error_answers_a_generic_500(monkeypatch, caplog):
    secret = "secret detail at /work/main/solver/problem.py line 42"

    def boom(*args, **kwargs):
        raise RuntimeError(secret)

    monkeypatch.setattr(plan_route, "request_to_problem", boom)
    with caplog.at_level(logging.ERROR, logger="mmplan.http"), TestClient(
            create_app(Settings(workers=1), pool=_NoPool()),
            raise_server_exceptions=False) as c:
        r = c.post("/plan", json=line(), headers={"X-Request-ID": "bug-1"})
    body = assert_clear_error(r, 500, "internal_error")
    assert "request_id=bug-1" in body["message"]
    for leak in ("secret", "RuntimeError", "/work", "problem.py", "Traceback"):
        assert leak not in r.text
    # the details are in the server's log, under the request id
    logged = "\n".join(rec.getMessage() + (logging.Formatter().formatException(rec.exc_info)
                                            if rec.exc_info else "")
                       for rec in caplog.records)
    assert "request_id=bug-1" in logged and secret in logged and "Traceback" in logged


def test_a_job_failing_in_the_worker_answers_a_generic_500():
    class FailingPool(_NoPool):
        async def run(self, *args, **kwargs):
            raise JobFailedError("ValueError: secret /work/main/x.py",
                                 'Traceback (most recent call last):\n  File "/work/x.py"')

    with TestClient(create_app(Settings(workers=1), pool=FailingPool())) as c:
        r = c.post("/plan", json=line(), headers={"X-Request-ID": "bug-2"})
    body = assert_clear_error(r, 500, "internal_error")
    assert "request_id=bug-2" in body["message"]
    assert "secret" not in r.text and "ValueError" not in r.text and "/work" not in r.text


# --------------------------------------------------------------------------- input limits


def test_body_over_8_mib_by_default_is_413(http):
    # declared length over the limit: refused before the body is read
    r = http.post("/plan", content=b" " * (8 * MIB + 1), headers=JSON)
    body = assert_clear_error(r, 413, "body_too_large")
    assert str(8 * MIB) in body["message"]

    # no length declared (chunked): refused once 8 MiB have arrived
    def chunks():
        for _ in range(9):
            yield b" " * MIB

    r = http.post("/plan", content=chunks(), headers=JSON)
    assert_clear_error(r, 413, "body_too_large")
    # just under the limit is read and judged on its content
    req = json.dumps(line()).encode()
    padded = req + b" " * (8 * MIB - len(req))
    r = http.post("/plan", content=padded, headers=JSON)
    assert r.status_code == 200, r.text[:500]


def test_too_many_samples_is_422(http):
    body = assert_clear_error(http.post("/plan", json=line(MAX_SAMPLES + 1)), 422,
                              "invalid_request")
    assert body["detail"][0]["loc"] == ["body", "trajectory", "times"]
    assert "too many samples" in body["detail"][0]["msg"] and str(MAX_SAMPLES) in body["message"]


@pytest.mark.parametrize("field, bad_item", [("times", None), ("positions", [0]),
                                             ("orientations", "x")])
def test_a_million_invalid_items_answer_with_the_first_one_at_once(http, field, bad_item):
    # Not a timing test: before fail_fast every item became an error (50 listed, the message
    # "and 999995 more"), about 8 s of the event loop's time for a 6 MB body.
    body = line()
    body["trajectory"][field] = [bad_item] * 1_000_000
    out = assert_clear_error(http.post("/plan", content=json.dumps(body).encode(),
                                       headers=JSON), 422, "invalid_request")
    assert [d["loc"] for d in out["detail"]] == [["body", "trajectory", field, 0]]
    assert "more" not in out["message"]


@pytest.mark.parametrize("content_type", [None, "text/plain", "application/xml",
                                          "application/x-www-form-urlencoded",
                                          "multipart/form-data; boundary=x", "text/json",
                                          "application/jsonx"])
def test_wrong_content_type_is_415_naming_it(http, content_type):
    headers = {} if content_type is None else {"content-type": content_type}
    r = http.post("/plan", content=json.dumps(line()).encode(), headers=headers)
    body = assert_clear_error(r, 415, "unsupported_media_type")
    assert "application/json" in body["message"]
    assert (content_type or "no Content-Type") in body["message"]


@pytest.mark.parametrize("content_type", ["application/json; charset=utf-8",
                                          "Application/JSON", "application/problem+json"])
def test_json_content_types_are_accepted(http, content_type):
    r = http.post("/plan", content=json.dumps(line(robot="nope")).encode(),
                  headers={"content-type": content_type})
    assert r.status_code == 404  # read as JSON: got as far as the robot name


def test_deeply_nested_json_is_a_clear_400(http):
    for raw in (b"[" * 100_000 + b"]" * 100_000, b'{"a":' * 5000 + b"1" + b"}" * 5000):
        body = assert_clear_error(http.post("/plan", content=raw, headers=JSON), 400,
                                  "malformed_json")
        assert "nested too deeply" in body["message"]
    # nesting the schema does not allow, at a depth the reader can take
    raw = b'{"trajectory": {"times": ' + b"[" * 500 + b"]" * 500 + b"}}"
    assert_clear_error(http.post("/plan", content=raw, headers=JSON), 422, "invalid_request")


def _with_times(first: str, second: str = "1") -> bytes:
    return (b'{"trajectory": {"times": [' + first.encode() + b", " + second.encode() +
            b'], "positions": [[0.6, 0.4, 1.2], [0.6, 0.4, 1.2]]}}')


def test_huge_numbers_are_clear_4xx(http):
    body = assert_clear_error(http.post("/plan", content=_with_times("9" * 5000),
                                        headers=JSON), 400, "malformed_json")
    assert "digits" in body["message"]
    for token in ("9" * 4000, "1e400", "-1e999999"):
        r = http.post("/plan", content=_with_times(token), headers=JSON)
        body = assert_clear_error(r, 422, "invalid_request")
        assert body["detail"][0]["loc"] == ["body", "trajectory", "times", 0]
    raw = json.dumps(line(max_iterations=10**300)).encode()
    body = assert_clear_error(http.post("/plan", content=raw, headers=JSON), 422,
                              "invalid_request")
    assert ["body", "max_iterations"] in [d["loc"] for d in body["detail"]]
    # tiny numbers underflow to 0.0 and are judged as such (times not increasing)
    r = http.post("/plan", content=_with_times("0", "1e-99999"), headers=JSON)
    body = assert_clear_error(r, 422, "invalid_request")
    assert "increasing" in body["message"]


def test_numbers_past_physical_sizes_are_422_naming_the_field(http):
    # found by schemathesis: such a request reached the planner and failed there (a 500)
    found = {"trajectory": {
        "positions": [[0.0, 0.0, 0.0], [1.898855015062518e+301, 4.479771002409289e+16, 0.0]],
        "times": [-1.7976931348623157e+308, 3988477873154113.0],
        "orientations": [[0.0, 0.842, 0.0, 2.6710283103945645e+260],
                         [0.1807, 0.0, -6.121892233127767e+16, 0.0]]}, "boundary": "free"}
    body = assert_clear_error(http.post("/plan", json=found), 422, "invalid_request")
    locs = [d["loc"] for d in body["detail"]]
    assert ["body", "trajectory", "times", 0] in locs
    assert ["body", "trajectory", "positions", 1, 0] in locs
    assert ["body", "trajectory", "orientations", 0, 3] in locs
    for extra in ({"weights": {"smoothness": 1e300}}, {"limits": {"qdot_max_rad_s": 1e300}},
                  {"start": {"base": [0, 0, -1e200]}}):
        body = assert_clear_error(http.post("/plan", json=line(**extra)), 422,
                                  "invalid_request")
    # absolute time stamps are fine; a span of more than 10^6 s is not
    req = line()
    req["trajectory"]["times"] = [1.7e9 + t for t in req["trajectory"]["times"]]
    assert http.post("/plan", json=req).status_code == 200
    req["trajectory"]["times"][-1] = 1.7e9 + 2e6
    body = assert_clear_error(http.post("/plan", json=req), 422, "invalid_request")
    assert body["detail"][0]["loc"] == ["body", "trajectory", "times"]
    assert "spans" in body["message"]


def test_huge_arrays_give_small_clear_answers(http):
    # a million time stamps: over the schema's hard ceiling, answered in a few hundred bytes
    raw = (b'{"trajectory": {"times": [' + b",".join([b"0"] * 1_000_001) +
           b'], "positions": [[0, 0, 0], [0, 0, 0]]}}')
    r = http.post("/plan", content=raw, headers=JSON)
    assert_clear_error(r, 422, "invalid_request")
    assert len(r.content) < 2000
    # 100 000 wrong values: the array stops at its first (fail_fast), the answer stays small
    # (the cap of 50 details for many invalid fields: tests/app/test_errors.py)
    raw = json.dumps({"trajectory": {"times": [True] * 100_000,
                                     "positions": [[0, 0, 0]] * 2}}).encode()
    r = http.post("/plan", content=raw, headers=JSON)
    body = assert_clear_error(r, 422, "invalid_request")
    assert [d["loc"] for d in body["detail"]][:1] == [["body", "trajectory", "times", 0]]
    assert len(r.content) < 2000


GARBAGE = [
    b'{"robot": "\xc3\x28"}',                       # invalid UTF-8
    b"\xff\xfe\x00\x00garbage",                     # a BOM, then nonsense
    '{"robot": "\u202eur5e\u0000"}'.encode(),       # a raw NUL inside a string
    b'{"robot": "\\ud800", "trajectory": 1}',       # a lone surrogate escape
    '{"trajectory": {"times": [0, 1], "positions": [[0, 0, 0], [0, 0, 0]]}, '
    '"r\u00f6b\u00f6t\U0001f916": 1}'.encode(),   # unknown key, not ASCII
    b"\x00" * 64,
    "\U0001f916" .encode() * 100,
]


@pytest.mark.parametrize("raw", GARBAGE, ids=range(len(GARBAGE)))
def test_unicode_garbage_is_a_clear_4xx(http, raw):
    r = http.post("/plan", content=raw, headers=JSON)
    assert r.status_code in (400, 422), r.text[:500]
    assert_clear_error(r, r.status_code, "malformed_json" if r.status_code == 400
                       else "invalid_request")


def test_unicode_robot_names_are_404_with_the_known_ones(http):
    for name in ("\U0001f916", "ur5e_mir100\u200b", "\u202eur5e_mir100", "ｕｒ５ｅ＿ｍｉｒ１００"):
        body = assert_clear_error(http.post("/plan", json=line(robot=name)), 404,
                                  "unknown_robot")
        assert "ur5e_mir100" in body["known_robots"]


def test_the_service_is_still_well_after_all_this(http):
    r = http.get("/health")
    assert r.status_code == 200 and r.json()["status"] == "ok"
    assert http.post("/plan", json=line()).status_code == 200


# --------------------------------------------------------------------------- schemathesis


# The schema is the committed openapi/openapi.json (the drift test keeps it the app's own, and
# the first test below checks that the running service serves exactly it). It is loaded at
# import because schemathesis' fixture-based loader does not work with this pytest; the cases
# go to the running service through base_url.
COMMITTED = Path(__file__).resolve().parents[2] / "openapi" / "openapi.json"
SCHEMA = schemathesis.openapi.from_dict(json.loads(COMMITTED.read_text()))
# A body valid by the schema may still be a plan request the service must refuse (times not
# increasing, a cyclic path that is not closed, a target out of reach): 422, documented, is an
# acceptable answer to "positive" data, as is 503 when the one worker and its queue are busy.
SCHEMA.config.checks.positive_data_acceptance = PositiveDataAcceptanceConfig(
    expected_statuses=["2xx", "404", "422", "503"])
_CALLS: dict[str, int] = {}


def test_the_running_service_serves_the_committed_spec(http):
    assert http.get("/openapi.json").json() == json.loads(COMMITTED.read_text())


@SCHEMA.parametrize()
@settings(max_examples=FUZZ_EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_schemathesis_against_the_running_service(case, svc):
    # every check schemathesis has (its default), over real HTTP
    response = case.call_and_validate(base_url=svc.url, timeout=60)
    key = f"{case.method} {case.path} {response.status_code}"
    _CALLS[key] = _CALLS.get(key, 0) + 1


def test_schemathesis_ran_a_few_hundred_cases():
    total = sum(_CALLS.values())
    print(f"\nschemathesis: {total} calls to the running service: "
          + ", ".join(f"{k} x{v}" for k, v in sorted(_CALLS.items())))
    if total == 0:
        pytest.skip("the schemathesis test did not run in this session")
    assert not any(k.endswith(tuple(f" 5{d}{e}" for d in "0123456789" for e in "0123456789"))
                   for k in _CALLS)
    assert total >= min(200, 5 * FUZZ_EXAMPLES)
