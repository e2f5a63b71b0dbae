"""Ipopt option sets compared on the seed ellipse's layers, in one process, interleaved.

    python -m bench.ipopt_options --collision on 'base={}' \\
        'proposed={"ipopt.mumps_permuting_scaling": 0, "ipopt.min_refinement_steps": 0}'

Each ``name=JSON`` set is merged into ``solver.transcription.IPOPT_OPTIONS`` (keys prefixed
``warm:`` into ``WARM_START_OPTIONS`` only; a null value removes the key) while its own
:class:`~solver.solve.Planner` builds its NLPs, so every set keeps its options. Then, layer by
layer (the path 1 cm higher each time, as ``bench.warm_http`` sends it) and set by set, a cold
plan and a warm one from the set's previous layer. Per set it prints the Ipopt iterations and
the CPU time inside Ipopt (``time.thread_time``: the shared machine's load counts less than in
wall time, and the sets see the same load), per solve and per iteration, with the function
evaluations' and the iteration callback's share (``solver.stats()``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

import solver.solve as solve
import solver.transcription as transcription
from app.convert import request_to_problem
from app.schemas import PlanRequest
from bench.warm_http import _request
from solver.problem import PlanningProblem

EVALUATIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
_BASE = (dict(transcription.IPOPT_OPTIONS), dict(transcription.WARM_START_OPTIONS))


def use_options(options: dict[str, Any]) -> None:
    """The module's option dicts as at import, with ``options`` merged in (``warm:`` keys
    into the warm starts' options, a None value removing a key)."""
    for d, base in zip((transcription.IPOPT_OPTIONS, transcription.WARM_START_OPTIONS), _BASE,
                       strict=True):
        d.clear()
        d.update(base)
    for key, value in options.items():
        d = transcription.WARM_START_OPTIONS if key.startswith("warm:") else (
            transcription.IPOPT_OPTIONS)
        key = key.removeprefix("warm:")
        if value is None:
            d.pop(key, None)
        else:
            d[key] = value


class _Timed:
    """A built solver whose calls' CPU time is kept (``cpu_s``, the last call's)."""

    def __init__(self, f: Any) -> None:
        self.f, self.cpu_s = f, 0.0

    def __call__(self, **kw: Any) -> Any:
        c0 = time.thread_time()
        out = self.f(**kw)
        self.cpu_s = time.thread_time() - c0
        return out

    def stats(self) -> dict[str, Any]:
        return self.f.stats()


def _solve_stats(planner: solve.Planner, problem: PlanningProblem, start: str
                 ) -> dict[str, float]:
    """The last solve's CPU time, evaluations and callback (s) of ``planner``'s NLP."""
    built = planner._cache[(transcription.StructureKey.of(problem), start)]
    solver = built.tr.solver
    st = solver.stats()
    return {"ipopt_cpu_s": solver.cpu_s, "iterations": int(st["iter_count"]),
            "evaluations_s": sum(st.get("t_proc_" + k, 0.0) for k in EVALUATIONS),
            "callback_s": st.get("t_proc_callback_fun", 0.0)}


def _timed_planner() -> solve.Planner:
    planner = solve.Planner()
    plan_solve = planner._solve

    def timed(run: Any, built: Any, *args: Any, **kw: Any) -> Any:
        if not isinstance(built.tr.solver, _Timed):
            built.tr.solver = _Timed(built.tr.solver)
        return plan_solve(run, built, *args, **kw)

    planner._solve = timed  # type: ignore[method-assign]
    return planner


def _problem(layer: int, collision: bool) -> PlanningProblem:
    req = PlanRequest.model_validate(_request(100, layer, collision))
    return request_to_problem(req, max_samples=20000, max_solve_time_s=30.0)


def run(sets: dict[str, dict[str, Any]], collision: bool, layers: int) -> dict[str, Any]:
    runs: dict[str, Any] = {}
    for name, options in sets.items():
        use_options(options)
        planner = _timed_planner()
        first = planner.plan(_problem(0, collision))
        planner.plan(_problem(0, collision), warm_start=first)  # builds the warm NLP too
        runs[name] = {"planner": planner, "previous": first, "cold": [], "warm": []}
    use_options({})
    for layer in range(1, layers + 1):
        problem = _problem(layer, collision)
        for r in runs.values():
            cold = r["planner"].plan(problem)
            r["cold"].append({**_solve_stats(r["planner"], problem, "cold"),
                              "success": cold.success})
            warm = r["planner"].plan(problem, warm_start=r["previous"])
            r["warm"].append({**_solve_stats(r["planner"], problem, "warm"),
                              "success": warm.success and warm.warm_started})
            r["previous"] = warm
    return {name: {mode: r[mode] for mode in ("cold", "warm")} for name, r in runs.items()}


def _line(rows: list[dict[str, Any]]) -> str:
    med = {k: statistics.median(r[k] for r in rows)
           for k in ("ipopt_cpu_s", "evaluations_s", "callback_s", "iterations")}
    return (f"iterations {[r['iterations'] for r in rows]}, "
            f"{sum(r['success'] for r in rows)}/{len(rows)} solved; Ipopt "
            f"{med['ipopt_cpu_s'] * 1e3:.1f} ms CPU "
            f"({med['ipopt_cpu_s'] / med['iterations'] * 1e3:.2f} ms an iteration), of which "
            f"evaluations {med['evaluations_s'] * 1e3:.1f}, callback {med['callback_s'] * 1e3:.2f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--collision", choices=("on", "off"), default="on")
    ap.add_argument("--layers", type=int, default=6)
    ap.add_argument("--out", default=None, help="JSON of every solve")
    ap.add_argument("sets", nargs="+", help="name=JSON of Ipopt options")
    args = ap.parse_args(argv)
    sets = {s.split("=", 1)[0]: json.loads(s.split("=", 1)[1]) for s in args.sets}
    result = run(sets, args.collision == "on", args.layers)
    for name, modes in result.items():
        for mode, rows in modes.items():
            print(f"{args.collision} {name} {mode}: {_line(rows)}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"collision": args.collision, "sets": sets, "runs": result}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
