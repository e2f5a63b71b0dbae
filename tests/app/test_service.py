"""The service as deployed: `mmplan serve` in its own process on a loopback port, driven over
real HTTP. /health stays fast while a slow solve runs; logs carry request ids; the CLI."""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from app.examples import example
from solver.trajectories import ellipse

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def server(service):
    return service


def _request(n_samples: int) -> dict:
    t, p, o = ellipse(n_samples=n_samples)
    return {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                           "orientations": o.tolist()}, "cyclic": True}


def test_health_stays_fast_while_a_slow_solve_runs(server, tmp_path):
    url = server.url
    # The slow solve is posted from another process, so that this one only measures /health.
    req_path = tmp_path / "slow.json"
    req_path.write_text(json.dumps(_request(300)))
    poster = subprocess.Popen(
        [sys.executable, "-c", "import httpx, sys; r = httpx.post(sys.argv[1] + '/plan', "
         "content=open(sys.argv[2], 'rb').read(), headers={'content-type': "
         "'application/json'}, timeout=300); print(r.status_code); "
         "print(r.json().get('solver', {}).get('solve_time_s'))", url, str(req_path)],
        stdout=subprocess.PIPE, text=True)
    end = time.monotonic() + 30
    while httpx.get(url + "/health", timeout=5).json()["busy"] < 1:
        assert time.monotonic() < end, "the solve never started"
        time.sleep(0.02)
    latencies = []
    with httpx.Client(timeout=5) as c:
        while poster.poll() is None and len(latencies) < 300:
            t0 = time.perf_counter()
            r = c.get(url + "/health")
            latencies.append(time.perf_counter() - t0)
            assert r.status_code == 200
            if not r.json()["busy"]:
                break
            time.sleep(0.02)
    out, _ = poster.communicate(timeout=300)
    code, solve_time = out.split()
    assert code == "200"
    assert len(latencies) >= 10, "the solve ended before /health could be measured"
    lat_ms = sorted(1e3 * x for x in latencies)
    print(f"/health during a {float(solve_time):.1f} s solve: {len(lat_ms)} calls, median "
          f"{statistics.median(lat_ms):.1f} ms, max {lat_ms[-1]:.1f} ms; slowest "
          f"{[round(x, 1) for x in lat_ms[-5:]]}")
    # Every answer within 100 ms but for scheduler hiccups of a shared 2-core machine: a solve
    # on the event loop would show as answers as slow as the solve itself (seconds).
    within = sum(x < 100.0 for x in lat_ms) / len(lat_ms)
    assert within >= 0.98, f"only {100 * within:.0f}% of /health calls took < 100 ms"
    assert lat_ms[-1] < 300.0


def test_logs_have_request_id_status_and_solve_time(server):
    rid = "ci-check-123"
    r = httpx.post(server.url + "/plan", json=example("ellipse"), timeout=120,
                   headers={"X-Request-ID": rid})
    assert r.status_code == 200 and r.headers["x-request-id"] == rid
    time.sleep(0.2)
    # One access line (a solve past 2 s also logs its progress, on mmplan.progress).
    lines = [ln for ln in server.log.read_text().splitlines()
             if f"request_id={rid}" in ln and " mmplan.http " in ln]
    assert len(lines) == 1, server.log.read_text()[-2000:]
    line = lines[0]
    for key in ("path=/plan", "http_status=200", "plan_status=solved", "solve_time_s=",
                "build_time_s=", "duration_ms=", "samples=100"):
        assert key in line, line


def test_cli_example_and_plan_via_url(server, tmp_path):
    req_path = tmp_path / "ellipse.json"
    res = subprocess.run([sys.executable, "-m", "app.cli", "example", "ellipse"], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0
    req_path.write_text(res.stdout)
    assert json.loads(res.stdout)["cyclic"] is True
    out_path = tmp_path / "plan.json"
    res = subprocess.run([sys.executable, "-m", "app.cli", "plan", str(req_path), "-o",
                          str(out_path), "--url", server.url], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "status: solved" in res.stderr and "position error: max" in res.stderr
    plan = json.loads(out_path.read_text())
    assert len(plan["joints"]["positions"]) == 100
    assert f"plan_id: {plan['plan_id']}" in res.stderr


def test_cli_plan_in_process_and_its_exit_codes(tmp_path):
    from solver.trajectories import line

    t, p, o = line((0.6, 0.4, 1.2), (0.9, 0.5, 1.3), 4.0, 21)
    req = {"trajectory": {"times": t.tolist(), "positions": p.tolist()}}
    good = tmp_path / "line.json"
    good.write_text(json.dumps(req))
    out = tmp_path / "plan.json"
    res = subprocess.run([sys.executable, "-m", "app.cli", "plan", str(good), "-o", str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "status: solved" in res.stderr and "solver:" in res.stderr
    assert len(json.loads(out.read_text())["base"]["poses"]) == 21
    req["trajectory"]["times"][3] = "soon"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(req))
    res = subprocess.run([sys.executable, "-m", "app.cli", "plan", str(bad)], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "trajectory.times.3" in res.stderr


def test_sigterm_stops_the_service_and_its_workers(server):
    proc = server.proc
    pids = [int(x) for x in subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True,
                                            text=True).stdout.split()]
    proc.send_signal(signal.SIGTERM)
    proc.wait(20)
    time.sleep(0.5)
    for pid in pids:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        # a zombie that is already reaped by init is fine; a live process is not
        state = Path(f"/proc/{pid}/stat").read_text().split()[2] if Path(
            f"/proc/{pid}/stat").exists() else "X"
        assert state in ("Z", "X"), f"child {pid} still running after SIGTERM"
