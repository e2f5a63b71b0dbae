"""Re-plan saved robustness cases and print what comes back.

    python -m bench.cases.reproduce bench/cases/*.json [--variants] [--max-solve-time 60]

Each JSON file is a ``evaluation.generate.Case`` (``Case.save``), optionally with an
``"overrides"`` object of PlanningProblem fields (``max_iterations``, ``position_tolerance_m``,
``orientation_tolerance_deg``). ``--variants`` also plans the case without its fixed start and
in the other orientation modes: a variant that is more constrained yet solves shows the case is
reachable (a tool_axis plan is also a free plan; a plan from the fixed start is also one without).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from evaluation.generate import Case
from evaluation.recheck import plan_violations
from solver import OrientationMode, Tracking, plan


def _overrides(path: Path) -> dict:
    raw = json.loads(path.read_text()).get("overrides") or {}
    out: dict = {}
    if "max_iterations" in raw:
        out["max_iterations"] = int(raw["max_iterations"])
    if "position_tolerance_m" in raw or "orientation_tolerance_deg" in raw:
        out["tracking"] = Tracking(
            position_tolerance_m=float(raw.get("position_tolerance_m", 1e-3)),
            orientation_tolerance_deg=float(raw.get("orientation_tolerance_deg", 0.5)))
    return out


def _show(label: str, case: Case, **kw: object) -> None:
    problem = case.problem(**kw)
    r = plan(problem)
    print(f"  {label:<22} {r.status.value:<16} success={r.success} it={r.iterations} "
          f"{r.solve_time_s:.2f} s")
    print(f"    {r.message[:400]}")
    for d in r.diagnostics:
        span = f"t = {d.t_s[0]:.3f} .. {d.t_s[-1]:.3f} s" if d.t_s else ""
        print(f"    - {d.kind}: {span} value={d.value} limit={d.limit}")
    if r.success:
        print(f"    re-check: {plan_violations(r.problem or problem, r) or 'passes'}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--variants", action="store_true")
    ap.add_argument("--max-solve-time", type=float, default=60.0)
    args = ap.parse_args()
    for f in args.files:
        path = Path(f)
        case = Case.load(path)
        s = case.summary()
        print(f"{s['case_id']}: {s['kind']} n={s['n_samples']} {s['duration_s']:.1f} s "
              f"{s['orientation']} cyclic={s['cyclic']} boundary={s['boundary']} "
              f"fixed_start={s['fixed_start']} (joints {s['fixed_start_joints']})")
        kw = dict(_overrides(path), max_solve_time_s=args.max_solve_time)
        _show("as generated", case, **kw)
        if args.variants:
            if case.start is not None:
                _show("without fixed start", case, start=None, **kw)
            for mode in OrientationMode:
                if mode is case.orientation or (mode is not OrientationMode.FREE
                                                and case.orientations_xyzw is None):
                    continue
                _show(f"orientation={mode.value}", case, orientation=mode, **kw)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
