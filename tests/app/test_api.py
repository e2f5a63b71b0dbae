"""The HTTP API with a real worker pool and the real planner: every status code of /plan, the
answer's layout, the other routes, and the pool's faults as a client sees them."""

from __future__ import annotations

import json
import math
import os
import signal
import threading
import time

import pytest
from fastapi.testclient import TestClient
from worker_jobs import sleep_job

from app.main import create_app
from app.settings import Settings
from app.workers import WorkerPool
from solver.trajectories import ellipse, line

SETTINGS = Settings(workers=1, queue_size=1, max_samples=500, max_body_bytes=2 * 1024 * 1024,
                    max_solve_time_s=60, grace_s=2.0, grace_per_sample_s=0.0, retry_after_s=7)


@pytest.fixture(scope="module")
def pool():
    with WorkerPool(SETTINGS.workers, SETTINGS.queue_size) as p:
        yield p


@pytest.fixture(scope="module")
def client(pool):
    with TestClient(create_app(SETTINGS, pool=pool)) as c:
        yield c


def line_request(n: int = 21, **extra) -> dict:
    """A short reachable straight line: a fast real plan."""
    t, p, o = line((0.6, 0.4, 1.2), (0.9, 0.5, 1.3), 4.0, n)
    return {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                           "orientations": o.tolist()}, **extra}


def wait_busy(pool: WorkerPool, timeout_s: float = 10.0) -> None:
    end = time.monotonic() + timeout_s
    while pool.stats()["busy"] < 1:
        assert time.monotonic() < end, "the worker never started the job"
        time.sleep(0.01)


def long_request() -> dict:
    """The seed's ellipse on 481 samples: a plan of seconds, still running when a test kills
    or stops its worker (the 100-sample ellipse may be done by then, and a stopped idle worker
    would hang every later test)."""
    t, p, o = ellipse(n_samples=481)
    return {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                           "orientations": o.tolist()}, "cyclic": True}


def post_in_thread(client: TestClient, body: dict) -> tuple[threading.Thread, dict]:
    out: dict = {}

    def run() -> None:
        out["response"] = client.post("/plan", json=body)

    th = threading.Thread(target=run)
    th.start()
    return th, out


# ----------------------------------------------------------------------------- plain routes


def test_health(client):
    r = client.get("/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok" and body["workers"] == 1 and body["workers_alive"] == 1
    assert body["capacity"] == 2
    assert r.headers["x-request-id"]


def test_request_id_is_echoed(client):
    r = client.get("/health", headers={"X-Request-ID": "robot-pc-42"})
    assert r.headers["x-request-id"] == "robot-pc-42"


def test_robots(client):
    r = client.get("/robots")
    assert r.status_code == 200
    names = [x["name"] for x in r.json()]
    assert "ur5e_mir100" in names
    r = client.get("/robots/ur5e_mir100")
    assert r.status_code == 200
    info = r.json()
    assert info["joint_names"][0] == "shoulder_pan_joint" and len(info["joint_names"]) == 6
    assert info["ee_frame"] == "tool0" and info["base_frame"] == "base_footprint"
    assert len(info["limits"]["qdot_max_rad_s"]) == 6
    assert info["limits"]["v_forward_max_m_s"] == pytest.approx(1.5)
    assert len(info["mount"]["xyz_m"]) == 3
    geometry = info["geometry"]
    assert geometry["robot"] == "ur5e_mir100"
    assert {s["link"] for s in geometry["arm_spheres"]} >= {"upper_arm_link", "forearm_link"}
    assert all(s["radius_m"] > 0 for s in geometry["arm_spheres"] + geometry["body_spheres"])
    assert geometry["body_boxes"] and geometry["self_pairs"]


def test_unknown_robot_route_404(client):
    r = client.get("/robots/r2d2")
    assert r.status_code == 404
    assert r.json()["status"] == "unknown_robot"
    assert "ur5e_mir100" in r.json()["known_robots"]


def test_examples(client):
    r = client.get("/examples")
    assert r.status_code == 200
    assert set(r.json()) == {"ellipse", "infinity", "triangle", "table"}
    table = client.get("/examples/table").json()
    assert table["environment"]["obstacles"][0]["shape"] == "box"
    ell = client.get("/examples/ellipse").json()
    assert ell["cyclic"] is True and len(ell["trajectory"]["times"]) == 100
    assert client.get("/examples/square").status_code == 404


def test_unknown_path_is_json_404(client):
    r = client.get("/nope")
    assert r.status_code == 404 and r.json()["status"] == "not_found"


# ----------------------------------------------------------------------------- plans


def test_plan_ellipse_200_layout_and_cache(client):
    req = client.get("/examples/ellipse").json()
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text
    body = r.json()
    n = len(req["trajectory"]["times"])
    assert body["status"] in ("solved", "solved_acceptable")
    assert body["joint_names"][0] == "shoulder_pan_joint"
    assert body["times"] == pytest.approx(req["trajectory"]["times"])
    for rows, width in ((body["joints"]["positions"], 6), (body["joints"]["velocities"], 6),
                        (body["joints"]["accelerations"], 6), (body["base"]["poses"], 3),
                        (body["base"]["velocities"], 2), (body["end_effector"]["positions"], 3),
                        (body["end_effector"]["orientations"], 4)):
        assert len(rows) == n and all(len(row) == width for row in rows)
    # within the (default) tolerance of the exact tracking mode
    assert body["metrics"]["position_error_norm_max_m"] <= 1e-3 * math.sqrt(3) + 1e-6
    assert body["metrics"]["orientation_error_max_deg"] <= 0.5 + 1e-3
    # cyclic: the command after the last sample is the first command
    assert body["base"]["velocities"][-1] == pytest.approx(body["base"]["velocities"][0])
    ros = body["ros"]
    jt = ros["joint_trajectory"]
    assert jt["joint_names"] == body["joint_names"] and len(jt["points"]) == n
    stamps = [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"]
              for p in jt["points"]]
    assert stamps[0] == 0 and all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    assert stamps[-1] == pytest.approx(20.0)
    assert all(0 <= p["time_from_start"]["nanosec"] < 10**9 for p in jt["points"])
    assert jt["points"][5]["positions"] == pytest.approx(body["joints"]["positions"][5])
    tw = ros["base_commands"]  # the stream on the 50 Hz grid, from the plan's first command
    assert len(tw) > 1 and tw[0]["time_from_start"] == {"sec": 0, "nanosec": 0}
    assert all(c["time_from_start"]["nanosec"] % 20_000_000 == 0 for c in tw)
    assert tw[0]["twist"]["linear"]["x"] == pytest.approx(body["base"]["velocities"][0][0])
    assert tw[0]["twist"]["angular"]["z"] == pytest.approx(body["base"]["velocities"][0][1])
    assert tw[3]["twist"]["linear"]["y"] == 0 and tw[3]["twist"]["angular"]["x"] == 0
    s = body["solver"]
    assert s["iterations"] > 0 and s["ipopt_status"]
    # the same shape again: the worker's cached NLP is reused, no second build
    r2 = client.post("/plan", json=req)
    assert r2.status_code == 200
    assert r2.json()["solver"]["build_time_s"] == 0.0


def test_a_replan_naming_a_plan_id_is_warm_started_and_takes_fewer_iterations(client):
    req = client.get("/examples/ellipse").json()
    first = client.post("/plan", json=req).json()
    plan_id = first["plan_id"]
    assert isinstance(plan_id, str) and len(plan_id) == 32
    # the next layer of a print: the same path 2 cm higher
    shifted = json.loads(json.dumps(req))
    shifted["trajectory"]["positions"] = [[x, y, z + 0.02]
                                          for x, y, z in req["trajectory"]["positions"]]
    cold = client.post("/plan", json=shifted).json()
    warm = client.post("/plan", json={**shifted, "warm_start_plan_id": plan_id}).json()
    assert warm["status"] in ("solved", "solved_acceptable"), warm["message"]
    assert "warm-started" in warm["message"] and "warm-started" not in cold["message"]
    assert warm["solver"]["iterations"] < cold["solver"]["iterations"] / 2
    assert warm["metrics"]["position_error_norm_max_m"] <= 1e-3 * math.sqrt(3) + 1e-6
    # every plan gets its own id, and a warm-started plan can seed the next one
    assert len({plan_id, cold["plan_id"], warm["plan_id"]}) == 3


def test_an_unknown_plan_id_or_another_shape_is_planned_cold_and_says_so(client):
    req = line_request()
    r = client.post("/plan", json={**req, "warm_start_plan_id": "0" * 32})
    assert r.status_code == 200, r.text
    assert "unknown or expired: planned cold" in r.json()["message"]
    other = client.post("/plan", json=line_request(n=31)).json()["plan_id"]
    r = client.post("/plan", json={**req, "warm_start_plan_id": other})
    assert r.status_code == 200, r.text
    assert "another shape" in r.json()["message"]
    # The jerk term on or off is a structure of its own (its Hessian couplings).
    plain = client.post("/plan", json=req).json()["plan_id"]
    r = client.post("/plan", json={**req, "weights": {"jerk": 0.1}, "warm_start_plan_id": plain})
    assert r.status_code == 200, r.text
    assert "another shape" in r.json()["message"] and "jerk" in r.json()["message"]


def test_get_plans_answers_a_recent_plan_byte_for_byte_as_post_plan_did(client):
    posted = client.post("/plan", json=line_request())
    assert posted.status_code == 200, posted.text
    plan_id = posted.json()["plan_id"]
    r = client.get(f"/plans/{plan_id}")
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/json"
    assert r.content == posted.content


def test_get_plans_of_an_unknown_id_is_404_saying_what_the_server_keeps(client):
    r = client.get("/plans/" + "0" * 32)
    assert r.status_code == 404
    body = r.json()
    assert body["status"] == "not_found"
    assert "unknown or expired" in body["message"] and "MMPLAN_WARM_START_PLANS" in body["message"]


def test_get_plans_of_a_malformed_id_is_422_naming_it(client):
    r = client.get("/plans/not-a-plan-id")
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["path", "plan_id"]


def test_a_plan_pushed_out_of_the_recent_plans_is_404_at_get_and_cold_at_warm_start(pool):
    settings = SETTINGS.model_copy(update={"warm_start_plans": 1})
    with TestClient(create_app(settings, pool=pool)) as c:
        first = c.post("/plan", json=line_request()).json()["plan_id"]
        second = c.post("/plan", json=line_request()).json()["plan_id"]
        assert c.get(f"/plans/{second}").status_code == 200
        r = c.get(f"/plans/{first}")
        assert r.status_code == 404 and "1 most recent plans" in r.json()["message"]
        warm = c.post("/plan", json={**line_request(), "warm_start_plan_id": first}).json()
        assert "unknown or expired: planned cold" in warm["message"]


@pytest.mark.parametrize("limits", [{"warm_start_plans": 0}, {"warm_start_mib": 1e-4}])
def test_no_plan_id_is_handed_out_for_a_plan_the_server_cannot_keep(pool, limits):
    settings = SETTINGS.model_copy(update=limits)
    with TestClient(create_app(settings, pool=pool)) as c:
        r = c.post("/plan", json=line_request())
        assert r.status_code == 200, r.text
        assert r.json().get("plan_id") is None
        assert c.get("/plans/" + "0" * 32).status_code == 404
        if limits.get("warm_start_plans") == 0:
            r = c.post("/plan", json={**line_request(), "warm_start_plan_id": "0" * 32})
            assert "warm starts are off" in r.json()["message"]


def test_workers_run_blas_and_openmp_single_threaded(pool):
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        assert pool.run_sync(os.getenv, var, timeout_s=30) == os.environ.get(var, "1")


def test_a_malformed_plan_id_is_422_naming_the_field(client):
    out = _invalid(client, {**line_request(), "warm_start_plan_id": "../../etc/passwd"})
    assert ["body", "warm_start_plan_id"] in _locs(out)


def test_plan_options_are_passed_through(client):
    req = line_request(orientation="tool_axis", boundary="rest",
                       weights={"smoothness": 2.0, "base_motion": 5.0},
                       tracking={"mode": "exact", "position_tolerance_m": 0.002},
                       limits={"qdot_max_rad_s": 2.0, "v_forward_max_m_s": 1.0},
                       max_solve_time_s=30, max_iterations=500)
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["metrics"]["position_error_norm_max_m"] <= 0.002 * math.sqrt(3) + 1e-6
    assert max(max(abs(v) for v in row) for row in body["joints"]["velocities"]) <= 2.0 + 1e-6
    # not cyclic, at rest: no command after the last sample
    assert body["base"]["velocities"][-1] == [0.0, 0.0]


def test_plan_unreachable_422_with_where(client):
    req = line_request()
    req["trajectory"]["positions"][7] = [0.6, 0.4, 4.0]  # 4 m up: out of reach
    r = client.post("/plan", json=req)
    assert r.status_code == 422
    body = r.json()
    assert body["status"] == "unreachable"
    assert body["message"]
    diag = body["diagnostics"][0]
    assert diag["kind"] == "unreachable"
    assert any(abs(t - req["trajectory"]["times"][7]) < 1e-9 for t in diag["t_s"])
    assert diag["value"] > 0


def test_unknown_robot_404(client):
    r = client.post("/plan", json=line_request(robot="r2d2"))
    assert r.status_code == 404
    assert r.json()["status"] == "unknown_robot"
    assert set(r.json()["known_robots"]) >= {"ur5e_mir100", "ur10e_mir100"}


def test_malformed_json_400(client):
    r = client.post("/plan", content=b'{"trajectory": [', headers={"content-type":
                                                                   "application/json"})
    assert r.status_code == 400
    assert r.json()["status"] == "malformed_json"
    deep = b"[" * 100_000 + b"]" * 100_000  # too deep for the JSON reader
    r = client.post("/plan", content=deep, headers={"content-type": "application/json"})
    assert r.status_code == 400
    assert r.json()["status"] == "malformed_json"


def _invalid(client, body=None, raw: bytes | None = None) -> dict:
    if raw is not None:
        r = client.post("/plan", content=raw, headers={"content-type": "application/json"})
    else:
        r = client.post("/plan", json=body)
    assert r.status_code == 422, r.text
    out = r.json()
    assert out["status"] == "invalid_request" and out["detail"]
    return out


def _locs(out: dict) -> list[list]:
    return [d["loc"] for d in out["detail"]]


def test_422_boolean_and_string_where_numbers_belong(client):
    req = line_request()
    req["trajectory"]["times"][1] = True
    req["trajectory"]["positions"][2][0] = "0.5"
    out = _invalid(client, req)
    assert ["body", "trajectory", "times", 1] in _locs(out)
    assert ["body", "trajectory", "positions", 2, 0] in _locs(out)
    req = line_request(max_solve_time_s="10")
    assert ["body", "max_solve_time_s"] in _locs(_invalid(client, req))
    req = line_request(cyclic=1)
    assert ["body", "cyclic"] in _locs(_invalid(client, req))


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity"])
def test_422_non_finite(client, token):
    text = json.dumps(line_request()).replace("4.0]", f"{token}]", 1)
    assert token in text
    out = _invalid(client, raw=text.encode())
    assert out["detail"][0]["type"] == "finite_number"


def test_422_non_increasing_times(client):
    req = line_request()
    req["trajectory"]["times"][5] = req["trajectory"]["times"][4]
    out = _invalid(client, req)
    assert _locs(out) == [["body", "trajectory", "times"]]
    assert "increasing" in out["detail"][0]["msg"]


def test_422_wrong_row_length_and_count(client):
    req = line_request()
    req["trajectory"]["positions"][3] = [0.1, 0.2]
    assert ["body", "trajectory", "positions", 3] in _locs(_invalid(client, req))
    req = line_request()
    req["trajectory"]["orientations"][0] = [0, 0, 1]
    assert ["body", "trajectory", "orientations", 0] in _locs(_invalid(client, req))
    req = line_request()
    req["trajectory"]["positions"].pop()
    out = _invalid(client, req)
    assert _locs(out) == [["body", "trajectory", "positions"]]
    assert "row" in out["detail"][0]["msg"]
    req = line_request(start={"base": [0, 0]})
    assert ["body", "start", "base"] in _locs(_invalid(client, req))
    req = line_request(start={"joints": [0.0] * 5})
    assert ["body", "start", "joints"] in _locs(_invalid(client, req))
    req = line_request(limits={"qdot_max_rad_s": [1.0, 2.0]})
    assert ["body", "limits", "qdot_max_rad_s"] in _locs(_invalid(client, req))
    req = line_request(limits={"q_min_rad": [0.0] * 6, "q_max_rad": [1.0, 1.0, -1.0, 1, 1, 1]})
    out = _invalid(client, req)
    assert ["body", "limits", "q_min_rad"] in _locs(out) and "elbow_joint" in out["message"]


def test_422_too_many_samples(client):
    n = SETTINGS.max_samples + 1
    req = {"trajectory": {"times": [0.01 * k for k in range(n)],
                          "positions": [[0.6, 0.4, 1.2]] * n}}
    out = _invalid(client, req)
    assert _locs(out) == [["body", "trajectory", "times"]]
    assert "too many samples" in out["detail"][0]["msg"]


def test_422_zero_quaternion_unknown_field_bad_enum_and_missing(client):
    req = line_request()
    req["trajectory"]["orientations"][4] = [0, 0, 0, 0]
    out = _invalid(client, req)
    assert _locs(out) == [["body", "trajectory", "orientations"]]
    assert "zero norm" in out["detail"][0]["msg"]
    assert ["body", "colour"] in _locs(_invalid(client, line_request(colour="red")))
    assert ["body", "orientation"] in _locs(_invalid(client, line_request(orientation="up")))
    assert ["body", "trajectory"] in _locs(_invalid(client, {"robot": "ur5e_mir100"}))
    req = line_request(orientation="full")
    del req["trajectory"]["orientations"]
    assert ["body", "orientation"] in _locs(_invalid(client, req))
    req = line_request(tracking={"position_tolerance_m": -1})
    assert ["body", "tracking", "position_tolerance_m"] in _locs(_invalid(client, req))
    req = line_request(tracking={"between_samples": "sometimes"})
    assert ["body", "tracking", "between_samples"] in [loc[:3] for loc in
                                                       _locs(_invalid(client, req))]
    req = line_request(cyclic=True)  # an open line cannot be cyclic
    assert ["body", "cyclic"] in _locs(_invalid(client, req))


def test_quaternions_are_normalised(client):
    req = line_request()
    req["trajectory"]["orientations"] = [[2 * c for c in q] for q in
                                         req["trajectory"]["orientations"]]
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text


def test_413_body_too_large(client):
    r = client.post("/plan", content=b" " * (SETTINGS.max_body_bytes + 1),
                    headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert r.json()["status"] == "body_too_large"


# ----------------------------------------------------------------------------- pool faults


def test_503_when_busy_with_retry_after(client, pool):
    # occupy the worker and the one queue slot, then ask for a plan
    blockers = [threading.Thread(target=pool.run_sync, args=(sleep_job, 1.5),
                                 kwargs={"timeout_s": 30}) for _ in range(2)]
    for th in blockers:
        th.start()
    end = time.monotonic() + 5
    while pool.stats()["busy"] + pool.stats()["queued"] < 2:
        assert time.monotonic() < end
        time.sleep(0.01)
    r = client.post("/plan", json=line_request())
    assert r.status_code == 503
    assert r.headers["retry-after"] == str(SETTINGS.retry_after_s)
    assert r.json()["status"] == "busy"
    assert client.get("/health").status_code == 200
    for th in blockers:
        th.join()
    assert client.post("/plan", json=line_request()).status_code == 200


def test_worker_killed_mid_solve_500_then_next_works(client, pool):
    th, out = post_in_thread(client, long_request())
    wait_busy(pool)
    (pid,) = pool.pids()
    time.sleep(0.2)
    os.kill(pid, signal.SIGKILL)
    th.join(30)
    r = out["response"]
    assert r.status_code == 500
    body = r.json()
    assert body["status"] == "worker_died" and "SIGKILL" in body["message"]
    assert pool.pids() != [pid]
    r = client.post("/plan", json=line_request())
    assert r.status_code == 200, r.text
    assert client.get("/health").json()["workers_alive"] == 1


def test_hung_worker_is_replaced_422_time_limit_then_next_works(client, pool):
    # The same request once first: the worker that replaced the last test's killed one is up
    # and has built this shape's NLPs (the deadline runs from the end of the builds, which
    # are not part of the budget; a worker stopped while building would never time out).
    req = {**long_request(), "max_solve_time_s": 1.0}  # hard limit: 1 s + 2 s grace
    assert client.post("/plan", json=req).status_code in (200, 422)
    th, out = post_in_thread(client, req)
    wait_busy(pool)
    (pid,) = pool.pids()
    os.kill(pid, signal.SIGSTOP)  # a hang: the process is there but makes no progress
    started = time.monotonic()
    th.join(30)
    if pid in pool.pids():  # the pool kept it: let it go on, not hang the tests after this
        os.kill(pid, signal.SIGCONT)
        th.join(60)
    r = out["response"]
    assert r.status_code == 422
    assert r.json()["status"] == "time_limit"
    assert "killed and replaced" in r.json()["message"]
    assert time.monotonic() - started < 10
    assert pid not in pool.pids()
    r = client.post("/plan", json=line_request())
    assert r.status_code == 200, r.text


def test_cors_is_off_by_default_and_on_for_listed_origins(client, pool):
    r = client.get("/health", headers={"Origin": "http://robot-pc:3000"})
    assert "access-control-allow-origin" not in r.headers
    cors = SETTINGS.model_copy(update={"cors_origins": ["http://robot-pc:3000"]})
    with TestClient(create_app(cors, pool=pool)) as c:
        r = c.options("/plan", headers={"Origin": "http://robot-pc:3000",
                                        "Access-Control-Request-Method": "POST"})
        assert r.status_code == 200
        assert r.headers["access-control-allow-origin"] == "http://robot-pc:3000"
        r = c.get("/health", headers={"Origin": "http://elsewhere"})
        assert "access-control-allow-origin" not in r.headers


@pytest.mark.parametrize("obstacle, loc, why", [
    ({"shape": "box", "center": [1, 0, 0.3], "size": [1, -0.5, 1]}, ["size", 1], "greater"),
    ({"shape": "sphere", "center": [1, 0, 0.3], "radius": float("nan")}, ["radius"], "finite"),
    ({"shape": "cylinder", "center": [1, 0, 0.3], "radius": 0.1}, ["height"], "required"),
    ({"shape": "cone", "center": [1, 0, 0.3]}, [], "tag"),
    ({"shape": "box", "center": [1, 0], "size": [1, 1, 1]}, ["center"], "3"),
])
def test_bad_obstacles_get_a_422_naming_the_field(client, obstacle, loc, why):
    req = line_request()
    req["environment"] = {"obstacles": [obstacle]}
    r = client.post("/plan", content=json.dumps(req, allow_nan=True),
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["status"] == "invalid_request"
    hits = [d for d in body["detail"] if d["loc"][:4] == ["body", "environment", "obstacles", 0]]
    assert hits, body["detail"]
    assert any(why in (d["msg"] + d["type"]).lower() and all(x in d["loc"] for x in loc)
               for d in hits), hits


def test_more_obstacles_than_the_limit_get_a_422(client):
    req = line_request()
    box = {"shape": "box", "center": [5, 5, 0.3], "size": [0.1, 0.1, 0.1]}
    req["environment"] = {"obstacles": [box] * 33}
    r = client.post("/plan", json=req)
    assert r.status_code == 422
    assert any(d["loc"][:3] == ["body", "environment", "obstacles"] for d in r.json()["detail"])


def test_robot_info_shows_its_collision_geometry(client):
    g = client.get("/robots/ur5e_mir100").json()["geometry"]
    assert len(g["arm_spheres"]) >= 10 and {b["name"] for b in g["body_boxes"]} >= {
        "mir_body", "top_module"}


def test_a_run_up_begins_before_the_first_time_stamp_from_rest(client):
    req = line_request(approach_s=1.0)
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["times"][0] == pytest.approx(req["trajectory"]["times"][0] - 1.0)
    first = body["ros"]["joint_trajectory"]["points"][0]
    assert first["time_from_start"] == {"sec": 0, "nanosec": 0}
    assert max(abs(v) for v in first["velocities"]) == 0.0


def test_laps_on_an_open_path_get_a_422_naming_laps(client):
    r = client.post("/plan", json=line_request(laps=2))
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "laps"]


def test_a_vanishing_base_acceleration_limit_gets_a_422_naming_it(client):
    # A base that may not accelerate can never change its command; one that barely may asked
    # the answer's 50 Hz command ramps for gigabytes: refused, not a 500.
    for field in ("v_accel_max_m_s2", "omega_accel_max_rad_s2"):
        for value in (0.0, 1e-300, 1e-4):
            r = client.post("/plan", json=line_request(limits={field: value}))
            assert r.status_code == 422
            assert r.json()["detail"][0]["loc"] == ["body", "limits", field]


def test_end_at_rest_that_cannot_be_honoured_gets_a_422_naming_the_field(client):
    # A closed path comes to rest only on a run-out: asked for both rest and none, the
    # service says so instead of returning a plan whose last point moves.
    req = {**long_request(), "end_at_rest": True, "run_out_s": 0.0}
    r = client.post("/plan", json=req)
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "run_out_s"]
    # An open path asked to end moving (boundary free) and at rest: the same.
    r = client.post("/plan", json=line_request(boundary="free", end_at_rest=True))
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "end_at_rest"]
