"""`mmplan plan` and `mmplan view`: the plan goes to a file by default; a service that is down,
busy or failing gives one line and its own exit code (a stub HTTP server plays the service);
progress shows only on a terminal; `view` writes the page."""

from __future__ import annotations

import io
import json
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from app import cli, examples

FAKE_PLAN = {"status": "solved", "message": "planned", "times": [0.0, 1.0],
             "metrics": {"position_error_norm_max_m": 0.0005}, "solver": {"iterations": 3}}


def small_ellipse() -> dict:
    request = examples.example("ellipse")
    request["trajectory"] = {k: v[::3] for k, v in request["trajectory"].items()}
    return request


@pytest.fixture()
def request_file(tmp_path) -> Path:
    path = tmp_path / "ellipse.json"
    path.write_text(json.dumps(small_ellipse()))
    return path


class StubService:
    """A tiny HTTP server answering POST /plan from a script of (status, headers, body, delay).

    Leaving the ``with`` block wakes a delayed answer, which then writes nothing, and waits for
    every request thread: a thread that outlived its test once wrote to a client that had given
    up and printed a BrokenPipeError traceback into a later test's stderr."""

    def __init__(self, answers: list[tuple[int, dict, object, float]]) -> None:
        self.answers = answers
        self.posts = 0
        self.closing = threading.Event()
        stub = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:  # noqa: N802 - http.server's name
                self.rfile.read(int(self.headers.get("Content-Length", 0)))
                status, headers, body, delay_s = stub.answers[min(stub.posts,
                                                                  len(stub.answers) - 1)]
                stub.posts += 1
                if stub.closing.wait(delay_s):
                    return  # the test is over; its client gave up on this answer
                data = body.encode() if isinstance(body, str) else json.dumps(body).encode()
                self.send_response(status)
                for key, value in headers.items():
                    self.send_header(key, value)
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *args: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.server.daemon_threads = False  # server_close() joins the request threads
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self) -> StubService:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.closing.set()
        self.server.shutdown()
        self.server.server_close()


def _run(capsys, argv: list[str]) -> tuple[int, str]:
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def test_plan_writes_the_plan_beside_the_request_by_default(request_file, capsys):
    code, err = _run(capsys, ["plan", str(request_file)])
    assert code == cli.EXIT_OK
    written = request_file.with_name("ellipse.plan.json")
    plan = json.loads(written.read_text())
    # the request's 34 samples and any the plan inserted between them
    assert plan["status"].startswith("solved")
    assert len(plan["times"]) == 34 + len(plan["inserted_samples"]) + len(plan["knot_samples"])
    assert f"written to: {written}" in err
    assert "\r" not in err  # stderr is not a terminal here: no progress line


def test_a_failed_plan_leaves_the_default_file_alone(request_file, capsys):
    request = json.loads(request_file.read_text())
    request["trajectory"]["positions"] = [[p[0], p[1], 9.0] for p in
                                          request["trajectory"]["positions"]]  # 9 m up
    request_file.write_text(json.dumps(request))
    previous = request_file.with_name("ellipse.plan.json")
    previous.write_text("{}")
    code, err = _run(capsys, ["plan", str(request_file)])
    assert code == cli.EXIT_NO_PLAN and "unreachable" in err
    assert previous.read_text() == "{}" and "nothing written" in err


def test_service_down_is_one_line_and_exit_3(request_file, capsys):
    with socket.socket() as s:  # a port with nothing listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code, err = _run(capsys, ["plan", str(request_file), "--url", f"http://127.0.0.1:{port}"])
    assert code == cli.EXIT_UNREACHABLE == 3
    assert err.count("\n") == 1 and "cannot reach the service" in err


def test_service_silent_past_the_timeout_is_exit_3(request_file, capsys):
    with StubService([(200, {}, FAKE_PLAN, 3.0)]) as stub:
        code, err = _run(capsys, ["plan", str(request_file), "--url", stub.url,
                                  "--timeout", "0.5"])
    assert code == cli.EXIT_UNREACHABLE and "within 0.5 s" in err


def test_busy_service_is_retried_after_retry_after_then_exit_4(request_file, capsys):
    busy = (503, {"Retry-After": "0"}, {"status": "busy", "message": "queue full"}, 0.0)
    with StubService([busy]) as stub:
        code, err = _run(capsys, ["plan", str(request_file), "--url", stub.url,
                                  "--retries", "2"])
    assert code == cli.EXIT_BUSY == 4
    assert stub.posts == 3  # the first try and two retries
    assert err.count("\n") == 1 and "busy (503)" in err


def test_busy_then_free_service_gives_the_plan(request_file, tmp_path, capsys):
    busy = (503, {"Retry-After": "0"}, {"status": "busy"}, 0.0)
    with StubService([busy, (200, {}, FAKE_PLAN, 0.0)]) as stub:
        code, _ = _run(capsys, ["plan", str(request_file), "--url", stub.url,
                                "-o", str(tmp_path / "out.json")])
    assert code == cli.EXIT_OK and stub.posts == 2
    assert json.loads((tmp_path / "out.json").read_text()) == FAKE_PLAN


@pytest.mark.parametrize(("status", "body", "expected"), [
    (500, {"status": "worker_died", "message": "a solver process died"}, cli.EXIT_SERVICE_ERROR),
    (502, "<html>bad gateway</html>", cli.EXIT_SERVICE_ERROR),
    (404, "not found", cli.EXIT_SERVICE_ERROR),
    (422, {"status": "infeasible", "message": "no plan", "diagnostics": []}, cli.EXIT_NO_PLAN),
    (422, {"status": "invalid_request", "message": "1 invalid field(s)",
           "detail": [{"loc": ["body", "trajectory"], "msg": "bad"}]}, cli.EXIT_INVALID),
    (404, {"status": "unknown_robot", "message": "unknown robot", "known_robots": []},
     cli.EXIT_INVALID),
])
def test_service_answers_map_to_distinct_exit_codes(request_file, capsys, status, body,
                                                     expected):
    with StubService([(status, {}, body, 0.0)]) as stub:
        code, err = _run(capsys, ["plan", str(request_file), "--url", stub.url, "--quiet"])
    assert code == expected
    if expected == cli.EXIT_SERVICE_ERROR:
        assert err.count("\n") == 1 and f"HTTP {status}" in err


def test_unreadable_request_is_exit_2_in_one_line(tmp_path, capsys):
    code, err = _run(capsys, ["plan", str(tmp_path / "missing.json")])
    assert code == cli.EXIT_INVALID and err.count("\n") == 1
    (tmp_path / "bad.json").write_text("{not json")
    code, err = _run(capsys, ["plan", str(tmp_path / "bad.json")])
    assert code == cli.EXIT_INVALID and "not JSON" in err
    (tmp_path / "binary.json").write_bytes(b"\xff\xfe\x00")  # not UTF-8: no strerror
    code, err = _run(capsys, ["plan", str(tmp_path / "binary.json")])
    assert code == cli.EXIT_INVALID and "cannot read" in err and err.count("\n") == 1


def test_odd_arguments_are_one_line_errors_not_tracebacks(tmp_path, capsys):
    code, err = _run(capsys, ["example", "ellipse", "-o", str(tmp_path / "no" / "x.json")])
    assert code == cli.EXIT_INVALID and "cannot write" in err and err.count("\n") == 1
    for flag, value in (("--retries", "-5"), ("--timeout", "0"), ("--timeout", "nan")):
        with pytest.raises(SystemExit) as exc:
            cli.main(["plan", str(tmp_path / "x.json"), "--url", "http://127.0.0.1:1",
                      flag, value])
        assert exc.value.code == 2 and flag in capsys.readouterr().err


def test_retry_after_reads_seconds_and_dates_within_bounds():
    assert cli.retry_after_s("3") == 3.0
    assert cli.retry_after_s("100000") == cli.MAX_RETRY_WAIT_S
    assert cli.retry_after_s(None) == 1.0 and cli.retry_after_s("soon") == 1.0
    date = time.strftime("%a, %d %b %Y %H:%M:%S GMT", time.gmtime(time.time() + 5))
    assert 3.0 <= cli.retry_after_s(date) <= 5.5


def test_progress_line_shows_budget_and_iterations_only_when_enabled():
    shown = io.StringIO()
    with cli.Progress(True, budget_s=30.0, stream=shown, interval_s=10.0) as progress:
        progress.iteration(37, 1.2e-4)
    text = shown.getvalue()
    assert "iteration 37, infeasibility 1.2e-04" in text and "s of the budget left" in text
    assert text.endswith("\r\x1b[K")  # the line is cleared for the summary
    quiet = io.StringIO()
    with cli.Progress(False, budget_s=30.0, stream=quiet) as progress:
        progress.iteration(1, 1.0)
        progress.note("busy")
    assert quiet.getvalue() == ""


def test_help_lists_examples_and_every_exit_code(capsys):
    with pytest.raises(SystemExit):
        cli.main(["plan", "--help"])
    out = capsys.readouterr().out
    assert "examples:" in out and "mmplan plan ellipse.json --url" in out
    for code in (0, 1, 2, 3, 4, 5, 130):
        assert f"\n  {code} " in out


def test_view_writes_the_page_and_finds_the_request_beside_the_plan(request_file, capsys):
    assert cli.main(["plan", str(request_file), "--quiet"]) == cli.EXIT_OK
    plan_path = request_file.with_name("ellipse.plan.json")
    code, err = _run(capsys, ["view", str(plan_path)])
    html_path = request_file.with_name("ellipse.plan.html")
    assert code == cli.EXIT_OK and html_path.is_file()
    html = html_path.read_text()
    assert html.startswith("<!doctype html>") and '"requested":[[' in html
    assert f"with the request {request_file}" in err
    code, _ = _run(capsys, ["view", str(plan_path), "--no-request", "-o",
                            str(request_file.with_name("bare.html"))])
    assert code == cli.EXIT_OK
    assert '"requested":null' in request_file.with_name("bare.html").read_text()


def test_view_of_a_failed_plan_is_exit_2(tmp_path, capsys):
    failed = tmp_path / "failed.json"
    failed.write_text(json.dumps({"status": "infeasible", "robot": "ur5e_mir100"}))
    code, err = _run(capsys, ["view", str(failed)])
    assert code == cli.EXIT_INVALID and "infeasible" in err and not (tmp_path /
                                                                       "failed.html").exists()


def test_export_command_is_registered_only_when_its_module_is_there(monkeypatch):
    import importlib.util

    real_find_spec = importlib.util.find_spec

    def without_export(name: str, *args: object):
        return None if name == "app.rosbag_export" else real_find_spec(name, *args)

    def commands() -> set[str]:
        parser = cli.build_parser()
        return set(next(a for a in parser._actions if a.dest == "command").choices)

    monkeypatch.setattr(importlib.util, "find_spec", without_export)
    assert {"plan", "view", "serve", "example", "report"} <= commands()
    assert "export" not in commands()
