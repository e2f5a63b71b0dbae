"""The ``mmplan`` command: ``plan``, ``view``, ``serve``, ``example``, ``report``.

Run ``mmplan --help`` or ``mmplan plan --help`` for the options, examples and exit codes.
"""

from __future__ import annotations

import argparse
import email.utils
import inspect
import json
import os
import sys
import textwrap
import threading
import time
from pathlib import Path
from typing import Any, TextIO

from app import __version__, examples

EXAMPLES = """examples:
  mmplan example ellipse > ellipse.json
  mmplan plan ellipse.json                        # plans in this process -> ellipse.plan.json
  mmplan plan ellipse.json -o - | jq .metrics     # the plan on stdout
  mmplan plan ellipse.json --url http://127.0.0.1:8000 --retries 10
  mmplan view ellipse.plan.json                   # -> ellipse.plan.html (finds ellipse.json)
  mmplan view plan.json --request ellipse.json -o plan.html
  mmplan serve --port 8000 --workers 2            # then open http://127.0.0.1:8000/viewer
"""

# Exit codes of `mmplan plan` and `mmplan view` (documented in --help; scripts rely on them).
EXIT_OK = 0  # a plan was made (plan) / the page was written (view)
EXIT_NO_PLAN = 1  # the planner answered that no plan can be made (unreachable, infeasible, ...)
EXIT_INVALID = 2  # unreadable or invalid input: a file, a field of the request, an unknown robot
EXIT_UNREACHABLE = 3  # --url: no connection, or no answer within --timeout
EXIT_BUSY = 4  # --url: 503 busy, still after --retries waits of Retry-After
EXIT_SERVICE_ERROR = 5  # --url: 5xx, or an answer that is not mmplan's; or an internal error
EXIT_INTERRUPTED = 130  # Ctrl-C

EXIT_CODES = f"""exit codes:
  {EXIT_OK}    a plan was made (plan), the page was written (view)
  {EXIT_NO_PLAN}    no plan can be made: the answer says why (unreachable, infeasible, time_limit)
  {EXIT_INVALID}    invalid input: unreadable file, invalid request field, unknown robot
  {EXIT_UNREACHABLE}    --url: the service cannot be reached, or did not answer within --timeout
  {EXIT_BUSY}    --url: the service stayed busy (503) through --retries waits of Retry-After
  {EXIT_SERVICE_ERROR}    --url: the service failed (5xx) or gave an answer that is not a plan;
       or an internal error (MMPLAN_DEBUG=1 shows its traceback)
  {EXIT_INTERRUPTED}  interrupted (Ctrl-C)
"""

# Bounds of the waits on a busy service: a Retry-After above this is cut down to it.
MAX_RETRY_WAIT_S = 60.0
DEFAULT_RETRIES = 5


class CliError(Exception):
    """A failure told to the user in one line, with the exit code it maps to."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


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


def read_json(path: str, what: str = "file") -> Any:
    """A JSON file ('-' for stdin); unreadable or invalid JSON is a CliError (exit 2)."""
    try:
        text = sys.stdin.read() if path == "-" else Path(path).read_text()
        return json.loads(text)
    except (OSError, UnicodeDecodeError) as exc:
        # A UnicodeDecodeError has no strerror: its own text says where the bytes are bad.
        reason = getattr(exc, "strerror", None) or exc
        raise CliError(f"cannot read {what} {path}: {reason}", EXIT_INVALID) from exc
    except ValueError as exc:
        raise CliError(f"{what} {path} is not JSON: {exc}", EXIT_INVALID) from exc


def _positive_float(text: str) -> float:
    """An argparse type: a finite number above 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def _non_negative_int(text: str) -> int:
    """An argparse type: a whole number >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _write_text(path: Path, text: str) -> None:
    try:
        path.write_text(text)
    except OSError as exc:
        raise CliError(f"cannot write {path}: {exc.strerror or exc}", EXIT_INVALID) from exc


class Progress:
    """One refreshed status line on stderr while a plan runs: time elapsed, budget left and,
    when the planner reports them through :meth:`iteration`, Ipopt's iteration and primal
    infeasibility. Silent unless ``enabled`` (stderr a terminal and no ``--quiet``).

    A ticker thread refreshes the line twice a second; while CasADi holds the GIL (an in-process
    solve) it cannot run, so :meth:`iteration` refreshes the line itself.
    """

    def __init__(self, enabled: bool, budget_s: float | None, stream: TextIO | None = None,
                 interval_s: float = 0.5) -> None:
        self.enabled = enabled
        self.budget_s = budget_s
        self.stream = stream or sys.stderr
        self.interval_s = interval_s
        self.label = "planning"
        self._t0 = time.perf_counter()
        self._iteration: tuple[int, float] | None = None
        self._last_draw = 0.0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> Progress:
        self._t0 = time.perf_counter()
        if self.enabled:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(1.0)
        if self.enabled:
            with self._lock:
                self.stream.write("\r\x1b[K")
                self.stream.flush()

    def elapsed_s(self) -> float:
        return time.perf_counter() - self._t0

    def line(self) -> str:
        """The status text, e.g. 'planning: 3.2 s, 26.8 s of the budget left, iteration 37,
        infeasibility 1.2e-04'."""
        parts = [f"{self.label}: {self.elapsed_s():.1f} s"]
        if self.budget_s is not None:
            parts.append(f"{max(0.0, self.budget_s - self.elapsed_s()):.1f} s of the budget left")
        if self._iteration is not None:
            k, inf_pr = self._iteration
            parts.append(f"iteration {k}, infeasibility {inf_pr:.1e}")
        return ", ".join(parts)

    def iteration(self, iteration: int, inf_pr: float, **_: Any) -> None:
        """The planner's progress hook: called per Ipopt iteration (extra keywords ignored)."""
        self._iteration = (int(iteration), float(inf_pr))
        if self.enabled and time.perf_counter() - self._last_draw > 0.1:
            self._draw()

    def note(self, text: str) -> None:
        """A line of its own (a retry, a warning), printed when enabled."""
        if self.enabled:
            with self._lock:
                self.stream.write(f"\r\x1b[K{text}\n")
                self.stream.flush()

    def _draw(self) -> None:
        with self._lock:
            self._last_draw = time.perf_counter()
            self.stream.write(f"\r\x1b[K{self.line()}")
            self.stream.flush()

    def _tick(self) -> None:
        while not self._stop.wait(self.interval_s):
            self._draw()


def _plan_local(raw: Any, progress: Progress) -> tuple[int, dict[str, Any]]:
    from pydantic import ValidationError

    from app.convert import field_loc, plan_job, request_to_problem, ros_options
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
    # the planner's iteration hook, once plan_job takes one (``progress(iteration, inf_pr)``)
    hook = ({"progress": progress.iteration}
            if "progress" in inspect.signature(plan_job).parameters else {})
    outcome = plan_job(problem, note=note, ros=ros_options(req), **hook)
    return outcome.http_status, json.loads(outcome.body)


def retry_after_s(value: str | None, default_s: float = 1.0) -> float:
    """Seconds to wait from a Retry-After header (delta-seconds or an HTTP date), bounded to
    [0, MAX_RETRY_WAIT_S]; ``default_s`` when the header is missing or unreadable."""
    if not value:
        return default_s
    try:
        wait_s = float(value)
    except ValueError:
        try:
            when = email.utils.parsedate_to_datetime(value)
        except (TypeError, ValueError):
            return default_s
        wait_s = when.timestamp() - time.time()
    return min(MAX_RETRY_WAIT_S, max(0.0, wait_s))


def _post_once(raw: Any, url: str, timeout_s: float) -> tuple[int, dict[str, Any] | None, Any]:
    """One POST /plan: (HTTP status, JSON body or None, the response); transport failures are
    CliErrors (unreachable: exit 3; a broken answer: exit 5)."""
    import httpx

    endpoint = url.rstrip("/") + "/plan"
    try:
        response = httpx.post(endpoint, json=raw, timeout=httpx.Timeout(timeout_s, connect=10.0))
    except (httpx.UnsupportedProtocol, httpx.InvalidURL) as exc:
        raise CliError(f"--url {url}: not an http(s) URL ({exc})", EXIT_INVALID) from exc
    except httpx.ConnectError as exc:
        raise CliError(f"cannot reach the service at {url}: {_reason(exc)} "
                       "(is `mmplan serve` running there?)", EXIT_UNREACHABLE) from exc
    except httpx.TimeoutException as exc:
        raise CliError(f"no answer from {url} within {timeout_s:g} s (--timeout)",
                       EXIT_UNREACHABLE) from exc
    except httpx.HTTPError as exc:
        raise CliError(f"the service at {url} broke off the answer: {_reason(exc)}",
                       EXIT_SERVICE_ERROR) from exc
    try:
        body = response.json()
    except ValueError:
        body = None
    return response.status_code, body if isinstance(body, dict) else None, response


def _reason(exc: Exception) -> str:
    text = str(exc) or type(exc).__name__
    return text.splitlines()[0][:200]


def _plan_remote(raw: Any, url: str, timeout_s: float, retries: int,
                 progress: Progress) -> tuple[int, dict[str, Any]]:
    """POST /plan, waiting out 503s (Retry-After, at most ``retries`` times)."""
    for attempt in range(retries + 1):
        code, body, response = _post_once(raw, url, timeout_s)
        if code != 503:
            break
        if attempt == retries:
            raise CliError(f"the service at {url} is busy (503) and stayed so through "
                           f"{retries} retries; try later or raise --retries", EXIT_BUSY)
        wait_s = retry_after_s(response.headers.get("Retry-After"))
        progress.note(f"service busy (503): retrying in {wait_s:.0f} s "
                      f"({attempt + 1}/{retries})")
        time.sleep(wait_s)
    if body is None:
        text = " ".join(response.text.split())[:120]
        raise CliError(f"the service at {url} answered HTTP {code} without a JSON body "
                       f"(is it mmplan?): {text!r}", EXIT_SERVICE_ERROR)
    if code >= 500 or (code == 404 and body.get("status") != "unknown_robot"):
        message = body.get("message") or body.get("detail") or body
        raise CliError(f"the service at {url} failed: HTTP {code} {body.get('status', '')}: "
                       f"{message}".replace("  ", " "), EXIT_SERVICE_ERROR)
    return code, body


def exit_code(code: int, body: dict[str, Any]) -> int:
    """The exit code of a planner answer (HTTP status and JSON body)."""
    if code == 200:
        return EXIT_OK
    if body.get("status") in ("invalid_request", "unknown_robot") or code in (400, 404, 413):
        return EXIT_INVALID
    return EXIT_NO_PLAN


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
        if m.get("clearance_min_m") is not None:
            lines.append(f"clearance: min {1e3 * m['clearance_min_m']:.1f} mm")
        lines.append(f"solver: {s.get('iterations')} iterations ({s.get('ipopt_status')}), "
                     f"build {s.get('build_time_s', 0):.2f} s, "
                     f"solve {s.get('solve_time_s', 0):.2f} s")
        if body.get("plan_id"):
            lines.append(f"plan_id: {body['plan_id']} (warm_start_plan_id of a re-plan)")
    for d in (body.get("detail") or [])[:10]:
        if isinstance(d, dict) and "loc" in d:
            lines.append(f"  {'.'.join(str(p) for p in d['loc'] if p != 'body')}: {d.get('msg')}")
    for d in (body.get("diagnostics") or [])[:10]:
        lines.append(f"  {d.get('kind')}: {d.get('message')}")
    lines.append(f"wall time: {wall_s:.2f} s")
    return "\n".join(lines)


def default_plan_path(request: str) -> Path:
    """Where ``mmplan plan`` writes without ``-o``: beside the request, ``<stem>.plan.json``
    (``ellipse.json`` and ``ellipse.request.json`` give ``ellipse.plan.json``); ``plan.json``
    in the current directory for stdin."""
    if request == "-":
        return Path("plan.json")
    path = Path(request)
    stem = path.stem.removesuffix(".request")
    return path.with_name(f"{stem}.plan.json")


def _budget_s(raw: Any, local: bool) -> float | None:
    """The plan's time budget for the progress line: the request's, else the local default."""
    if isinstance(raw, dict) and isinstance(raw.get("max_solve_time_s"), (int, float)):
        return float(raw["max_solve_time_s"])
    if not local:
        return None
    from app.settings import Settings

    return Settings().max_solve_time_s


def _plan(args: argparse.Namespace) -> int:
    raw = read_json(args.request, "request")
    output = args.output or str(default_plan_path(args.request))
    show = not args.quiet and sys.stderr.isatty()
    started = time.perf_counter()
    with Progress(show, _budget_s(raw, local=not args.url)) as progress:
        if args.url:
            progress.label = f"planning at {args.url}"
            code, body = _plan_remote(raw, args.url, args.timeout, args.retries, progress)
        else:
            code, body = _plan_local(raw, progress)
    wall = time.perf_counter() - started
    code_out = exit_code(code, body)
    # the default file gets plans only: a failed re-plan never overwrites the last good plan
    write = args.output is not None or code_out == EXIT_OK
    text = json.dumps(body, indent=None if args.compact else 1)
    if write and output == "-":
        print(text)
    elif write:
        _write_text(Path(output), text + "\n")
    if not args.quiet:
        where = (f"\nwritten to: {output}" if write and output != "-" else
                 "" if write else f"\nnothing written ({output} is left as it was; -o FILE "
                 "writes the answer anyway)")
        print(summary(code, body, wall) + where, file=sys.stderr)
    return code_out


def default_view_path(plan: str) -> Path:
    """Where ``mmplan view`` writes without ``-o``: ``<plan stem>.html`` beside the plan."""
    return Path("plan.html") if plan == "-" else Path(plan).with_suffix(".html")


def _request_beside(plan: str) -> Path | None:
    """``X.json`` beside a plan named ``X.plan.json`` (as ``mmplan plan X.json`` writes it)."""
    if plan == "-" or not plan.endswith(".plan.json"):
        return None
    candidate = Path(plan[: -len(".plan.json")] + ".json")
    return candidate if candidate.is_file() else None


def _view(args: argparse.Namespace) -> int:
    from app.viewer import PlanDataError, render_html
    from robots.spec import UnknownRobotError

    plan = read_json(args.plan, "plan")
    request_path = args.request or (None if args.no_request else _request_beside(args.plan))
    request = read_json(str(request_path), "request") if request_path else None
    if not isinstance(plan, dict) or (request is not None and not isinstance(request, dict)):
        raise CliError("a plan and a request are JSON objects", EXIT_INVALID)
    try:
        html = render_html(plan, request, max_frames=args.max_frames)
    except (PlanDataError, UnknownRobotError) as exc:
        raise CliError(f"cannot draw {args.plan}: {exc}", EXIT_INVALID) from exc
    output = Path(args.output) if args.output else default_view_path(args.plan)
    _write_text(output, html)
    if not args.quiet:
        with_request = f" with the request {request_path}" if request_path else \
            " (no request: --request adds the requested path and the tracking error)"
        print(f"viewer written to {output} ({len(html) / 1e6:.1f} MB){with_request}; "
              "open it in a browser (works offline)", file=sys.stderr)
    return EXIT_OK


def _example(args: argparse.Namespace) -> int:
    try:
        req = examples.example(args.name)
    except KeyError:
        print(f"no example {args.name!r}; known: {', '.join(examples.names())}", file=sys.stderr)
        return 2
    text = json.dumps(req, indent=1)
    if args.output:
        _write_text(Path(args.output), text + "\n")
    else:
        print(text)
    return 0


def _report(args: argparse.Namespace) -> int:
    from evaluation import report

    argv = ["--out", args.out] + (["--quick"] if args.quick else [])
    if args.physics is not None:
        argv.append("--physics" if args.physics else "--no-physics")
    return int(report.main(argv))


def _add_export_command(sub: argparse._SubParsersAction) -> None:
    """``mmplan export``, when ``app/rosbag_export.py`` is there (and imports): the CLI works
    the same without it."""
    import importlib
    import importlib.util

    if importlib.util.find_spec("app.rosbag_export") is None:
        return
    try:
        module = importlib.import_module("app.rosbag_export")
    except ImportError:  # its optional dependency is missing: no export command
        return
    add = getattr(module, "add_export_command", None)
    if callable(add):
        add(sub)


def _formatter(prog: str) -> argparse.HelpFormatter:
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=32)


def _para(text: str) -> str:
    """A description wrapped for the terminal (the raw formatter keeps the epilog's layout)."""
    return textwrap.fill(text, 88)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mmplan", formatter_class=_formatter, epilog=EXAMPLES + "\n" + EXIT_CODES,
        description=_para("Whole-body motion plans for a mobile manipulator (UR arm on a "
                          "differential-drive base): plan, look at, serve."))
    parser.add_argument("--version", action="version", version=f"mmplan {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "plan", help="plan a request (in this process, or with --url by a service)",
        formatter_class=_formatter, epilog=EXAMPLES + "\n" + EXIT_CODES,
        description=_para("Plan a request JSON and write the answer (the plan, or why there "
                          "is none) to a file; a summary goes to stderr, and while it runs a "
                          "progress line when stderr is a terminal."))
    p.add_argument("request", help="request JSON file ('-' for stdin)")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="where the answer JSON goes ('-' for stdout); default <request "
                        "stem>.plan.json beside the request (plan.json for stdin), written "
                        "only when a plan is made")
    p.add_argument("--url", help="a running service (e.g. http://127.0.0.1:8000) instead of "
                   "planning in this process")
    p.add_argument("--timeout", type=_positive_float, default=600.0, metavar="S",
                   help="--url: seconds to wait for the answer (default 600)")
    p.add_argument("--retries", type=_non_negative_int, default=DEFAULT_RETRIES, metavar="N",
                   help=f"--url: retries of a busy service (503), each after its Retry-After "
                        f"(at most {MAX_RETRY_WAIT_S:g} s; default {DEFAULT_RETRIES})")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress line and no summary (errors still go to stderr)")
    p.add_argument("--compact", action="store_true", help="no indentation in the output")
    p.set_defaults(func=_plan)

    p = sub.add_parser(
        "view", help="write a plan's 3-D viewer: one self-contained HTML file",
        formatter_class=_formatter, epilog=EXIT_CODES,
        description=_para("Write one HTML file that draws the plan in 3-D (robot, base path, "
                          "requested and achieved tool path, obstacles) with playback and "
                          "plots. It loads nothing from the network: open it from disk, mail "
                          "it, archive it."))
    p.add_argument("plan", help="plan JSON file (the answer of `mmplan plan` or POST /plan)")
    p.add_argument("--request", metavar="FILE",
                   help="its request JSON: the requested path, tracking error, obstacles "
                        "(default: X.json beside a plan named X.plan.json, when there)")
    p.add_argument("--no-request", action="store_true", help="do not look for the request")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="the HTML file; default the plan's name with .html")
    p.add_argument("--max-frames", type=int, default=1500, metavar="N",
                   help="robot poses embedded (at most 25 per second; default 1500)")
    p.add_argument("-q", "--quiet", action="store_true", help="no message on success")
    p.set_defaults(func=_view)

    p = sub.add_parser("serve", help="run the HTTP service (settings from MMPLAN_* variables)",
                       description="Serve POST /plan, /docs and the viewer at /viewer.")
    p.add_argument("--host", help="default MMPLAN_HOST or 127.0.0.1")
    p.add_argument("--port", type=int, help="default MMPLAN_PORT or 8000")
    p.add_argument("--workers", type=int, help="solver processes; default MMPLAN_WORKERS")
    p.set_defaults(func=_serve)

    p = sub.add_parser("example", help="print a ready-to-POST example request")
    p.add_argument("name", choices=examples.names())
    p.add_argument("-o", "--output", help="write it to this file instead of stdout")
    p.set_defaults(func=_example)

    p = sub.add_parser("report", help="the evaluation report against the seed's method")
    p.add_argument("--out", required=True, help="directory for report.md, report.json, PNGs")
    p.add_argument("--quick", action="store_true", help="skip the slow SLSQP baseline (CI)")
    p.add_argument("--physics", action=argparse.BooleanOptionalAction, default=None,
                   help="the MuJoCo replay (default: in the full report, not with --quick)")
    p.set_defaults(func=_report)

    _add_export_command(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; every failure is one line on stderr and an exit code, never a
    traceback (MMPLAN_DEBUG=1 re-raises internal errors)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except CliError as exc:
        print(f"mmplan: {exc}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print("mmplan: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - the promise: one line, no traceback
        if os.environ.get("MMPLAN_DEBUG"):
            raise
        print(f"mmplan: internal error: {type(exc).__name__}: {_reason(exc)} "
              "(MMPLAN_DEBUG=1 shows the traceback)", file=sys.stderr)
        return EXIT_SERVICE_ERROR


if __name__ == "__main__":
    sys.exit(main())
