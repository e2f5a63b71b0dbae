"""The ``mmplan`` command: ``serve``, ``plan`` and ``example``.

    mmplan serve [--host H] [--port P] [--workers N]   run the HTTP service (settings: MMPLAN_*)
    mmplan plan request.json -o plan.json             plan locally (or --url of a service)
    mmplan example ellipse > request.json             print a ready-to-POST request

``plan`` exits 0 with a plan, 1 when no plan could be made, 2 on invalid input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from app import __version__, examples


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from app.logs import configure
    from app.main import create_app
    from app.settings import Settings

    overrides = {k: v for k, v in (("host", args.host), ("port", args.port),
                                    ("workers", args.workers)) if v is not None}
    settings = Settings(**overrides)
    configure(settings.log_level)
    app = create_app(settings)
    print(f"mmplan {__version__}: http://{settings.host}:{settings.port}/docs "
          f"({settings.workers} solver workers)", file=sys.stderr, flush=True)
    uvicorn.run(app, host=settings.host, port=settings.port, log_config=None,
                log_level=settings.log_level, timeout_graceful_shutdown=5)
    return 0


def _read_json(path: str) -> Any:
    text = sys.stdin.read() if path == "-" else Path(path).read_text()
    return json.loads(text)


def _plan_local(raw: Any) -> tuple[int, dict[str, Any]]:
    from pydantic import ValidationError

    from app.convert import field_loc, plan_job, request_to_problem
    from app.schemas import PlanRequest
    from app.settings import Settings
    from robots.spec import UnknownRobotError
    from solver.problem import ProblemError

    settings = Settings()
    try:
        req = PlanRequest.model_validate(raw)
    except ValidationError as exc:
        detail = [{"loc": ["body", *e["loc"]], "msg": e["msg"], "type": e["type"]}
                  for e in exc.errors()]
        return 422, {"status": "invalid_request", "message": f"{exc.error_count()} invalid "
                     "field(s)", "detail": detail}
    try:
        problem = request_to_problem(req, max_samples=settings.max_samples,
                                     max_solve_time_s=settings.max_solve_time_s)
    except UnknownRobotError as exc:
        return 404, {"status": "unknown_robot", "message": str(exc), "known_robots": exc.known}
    except ProblemError as exc:
        return 422, {"status": "invalid_request", "message": f"{exc.field}: {exc.reason}",
                     "detail": [{"loc": field_loc(exc.field), "msg": exc.reason,
                                 "type": "value_error"}]}
    note = ("warm_start_plan_id needs the service (--url): planned cold"
            if req.warm_start_plan_id is not None else "")
    outcome = plan_job(problem, note=note)
    return outcome.http_status, json.loads(outcome.body)


def _plan_remote(raw: Any, url: str, timeout_s: float) -> tuple[int, dict[str, Any]]:
    import httpx

    response = httpx.post(url.rstrip("/") + "/plan", json=raw, timeout=timeout_s)
    try:
        body = response.json()
    except ValueError:
        body = {"status": "http_error", "message": response.text[:500]}
    return response.status_code, body


def summary(code: int, body: dict[str, Any], wall_s: float) -> str:
    """A few lines for a person: status, tracking errors, times."""
    lines = [f"status: {body.get('status')} (HTTP {code})"]
    if body.get("message"):
        lines.append(f"message: {body['message']}")
    if code == 200:
        m = body.get("metrics", {})
        s = body.get("solver", {})
        n = len(body.get("times", []))
        lines.append(f"samples: {n} over {body['times'][-1] - body['times'][0]:.3f} s")
        if "position_error_norm_max_m" in m:
            lines.append(f"position error: max {1e3 * m['position_error_norm_max_m']:.3f} mm")
        if "orientation_error_max_deg" in m:
            lines.append(f"orientation error: max {m['orientation_error_max_deg']:.3f} deg")
        lines.append(f"solver: {s.get('iterations')} iterations ({s.get('ipopt_status')}), "
                     f"build {s.get('build_time_s', 0):.2f} s, "
                     f"solve {s.get('solve_time_s', 0):.2f} s")
        if body.get("plan_id"):
            lines.append(f"plan_id: {body['plan_id']} (warm_start_plan_id of a re-plan)")
    for d in (body.get("detail") or [])[:10]:
        lines.append(f"  {'.'.join(str(p) for p in d['loc'] if p != 'body')}: {d['msg']}")
    for d in (body.get("diagnostics") or [])[:10]:
        lines.append(f"  {d.get('kind')}: {d.get('message')}")
    lines.append(f"wall time: {wall_s:.2f} s")
    return "\n".join(lines)


def _plan(args: argparse.Namespace) -> int:
    try:
        raw = _read_json(args.request)
    except (OSError, ValueError) as exc:
        print(f"cannot read {args.request}: {exc}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    if args.url:
        code, body = _plan_remote(raw, args.url, args.timeout)
    else:
        code, body = _plan_local(raw)
    wall = time.perf_counter() - started
    text = json.dumps(body, indent=None if args.compact else 1)
    if args.output == "-":
        print(text)
    elif args.output:
        Path(args.output).write_text(text + "\n")
    print(summary(code, body, wall), file=sys.stderr)
    if code == 200:
        return 0
    return 1 if body.get("status") not in ("invalid_request", "unknown_robot") else 2


def _example(args: argparse.Namespace) -> int:
    try:
        req = examples.example(args.name)
    except KeyError:
        print(f"no example {args.name!r}; known: {', '.join(examples.names())}", file=sys.stderr)
        return 2
    text = json.dumps(req, indent=1)
    if args.output:
        Path(args.output).write_text(text + "\n")
    else:
        print(text)
    return 0


def _report(args: argparse.Namespace) -> int:
    from evaluation import report

    argv = ["--out", args.out] + (["--quick"] if args.quick else [])
    return int(report.main(argv))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mmplan", description=__doc__.split("\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"mmplan {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("serve", help="run the HTTP service (settings from MMPLAN_* variables)")
    p.add_argument("--host", help="default MMPLAN_HOST or 127.0.0.1")
    p.add_argument("--port", type=int, help="default MMPLAN_PORT or 8000")
    p.add_argument("--workers", type=int, help="solver processes; default MMPLAN_WORKERS")
    p.set_defaults(func=_serve)

    p = sub.add_parser("plan", help="plan a request file and print a summary")
    p.add_argument("request", help="request JSON file ('-' for stdin)")
    p.add_argument("-o", "--output", help="write the answer JSON here ('-' for stdout)")
    p.add_argument("--url", help="a running service (e.g. http://127.0.0.1:8000) instead of "
                   "planning in this process")
    p.add_argument("--timeout", type=float, default=600.0, help="HTTP timeout with --url (s)")
    p.add_argument("--compact", action="store_true", help="no indentation in the output")
    p.set_defaults(func=_plan)

    p = sub.add_parser("example", help="print a ready-to-POST example request")
    p.add_argument("name", choices=examples.names())
    p.add_argument("-o", "--output", help="write it to this file instead of stdout")
    p.set_defaults(func=_example)

    p = sub.add_parser("report", help="the evaluation report against the seed's method")
    p.add_argument("--out", required=True, help="directory for report.md, report.json, PNGs")
    p.add_argument("--quick", action="store_true", help="skip the slow SLSQP baseline (CI)")
    p.set_defaults(func=_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
