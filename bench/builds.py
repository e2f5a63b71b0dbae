"""NLP builds per new sample count (issue 15: none may cost more than a second).

    python -m bench.builds --ref REV --out bench/results/builds.json
                           [--samples 100 1200 12000 20000] [--collision on off] [--repeats 3]
                           [--memory 12000]

Times ``Transcription(key, robot)`` for the long job of :mod:`bench.long_jobs` (a 1.5 m circle
over 600 s, full orientation, cyclic, the request's defaults; collision avoidance on or off),
built from its /plan request as ``mmplan plan`` builds it. No stage compiler is passed, so the
stage functions stay in CasADi's virtual machine (``MMPLAN_COMPILE=off``: compiled ones are
cached on disk, and what a build pays for them is loading them, not this assembly).

With ``--ref REV`` the module ``solver/transcription.py`` of that git revision is loaded beside
the working tree's and both build each case in turn, ``--repeats`` times, in this one process:
the ratio of their medians is what a loaded machine's absolute times cannot give. Every build is
dropped (and collected) before the next, so neither reuses the other's sparsity patterns, and
each repeat plans a sample count of its own (N, N-1, ...). The working tree's is timed twice:
``new`` with its stage cache emptied (the first sample count of these modes in a process) and
``new_cached`` right after a 100-sample build of the same modes (a new sample count of a known
structure: the long job's fine level after its coarse one, a service worker's next request),
and so is the reference's (``ref_cached``) when it has a stage cache: ``ratio_cached`` compares
those two.
``--memory N`` also builds N samples once per variant in a fresh interpreter each and reports its
peak RSS (``VmHWM``) before and after the build.
"""

from __future__ import annotations

import argparse
import gc
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

os.environ.setdefault("MMPLAN_COMPILE", "off")

ROOT = Path(__file__).resolve().parents[1]


def _problem(n_samples: int, collision: bool) -> Any:
    """The long job's problem, by the request path the CLI takes."""
    from app.convert import request_to_problem
    from app.schemas import PlanRequest
    from app.settings import Settings
    from bench.long_jobs import circle_request

    settings = Settings()
    req = PlanRequest.model_validate(circle_request(n_samples, collision))
    return request_to_problem(req, max_samples=settings.max_samples,
                              max_solve_time_s=settings.max_solve_time_s)


def _reference(rev: str) -> ModuleType:
    """``solver/transcription.py`` as it was at ``rev``, as a module of its own."""
    src = subprocess.run(["git", "show", f"{rev}:solver/transcription.py"], cwd=ROOT,
                         check=True, capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "transcription_ref.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("transcription_ref", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def _build_s(module: ModuleType, problem: Any, cold: bool = True) -> tuple[float, int, int]:
    """One build's wall time (s) and its Jacobian's and Hessian's nonzeros; ``cold``: with
    the module's stage cache (if it has one) emptied first, as for the first structure of
    its modes in a process."""
    if cold and hasattr(module, "_StageCache"):
        module._StageCache.clear()
    key = module.StructureKey.of(problem)
    t0 = time.perf_counter()
    tr = module.Transcription(key, problem.robot)
    elapsed = time.perf_counter() - t0
    nnz_j = tr.solver.get_function("nlp_jac_g").sparsity_out(1).nnz()
    nnz_h = tr.solver.get_function("nlp_hess_l").sparsity_out(0).nnz()
    del tr
    gc.collect()
    return elapsed, nnz_j, nnz_h


def _peak_kib() -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))


def child(variant: str, rev: str, n_samples: int, collision: bool) -> dict[str, Any]:
    """Peak RSS before and after one build in this (fresh) process."""
    import solver.transcription as current

    module = _reference(rev) if variant == "ref" else current
    problem = _problem(n_samples, collision)
    before = _peak_kib()
    elapsed, _, _ = _build_s(module, problem)
    return {"variant": variant, "samples": n_samples, "collision": collision,
            "build_s": elapsed, "peak_before_mib": before / 1024,
            "peak_after_mib": _peak_kib() / 1024}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, nargs="+", default=[100, 1200, 12000, 20000])
    ap.add_argument("--collision", nargs="+", choices=["on", "off"], default=["off", "on"])
    ap.add_argument("--ref", help="git revision whose transcription is built beside this one")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--memory", type=int, nargs="*", default=[])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--child", nargs=4, metavar=("VARIANT", "REV", "N", "COLLISION"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        variant, rev, n, coll = args.child
        print(json.dumps(child(variant, rev, int(n), coll == "on")))
        return 0

    import solver.transcription as current

    variants: dict[str, ModuleType] = {"new": current}
    if args.ref:
        variants = {"ref": _reference(args.ref), "new": current}
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                          capture_output=True, text=True).stdout.strip()
    out: dict[str, Any] = {"head": head, "ref": args.ref, "repeats": args.repeats,
                           "compile": os.environ["MMPLAN_COMPILE"],
                           "load_before": os.getloadavg(), "cases": [], "memory": []}
    for module in variants.values():  # warm-up: CasADi's first calls of a process
        _build_s(module, _problem(100, True))
    # "new": the working tree's, its stage cache emptied first (the first sample count of
    # these modes in the process); "new_cached": after another sample count of the same modes
    # (a coarse level, an earlier request), as a new sample count of a known structure is.
    runs = [(name, module, True) for name, module in variants.items()]
    if "ref" in variants and hasattr(variants["ref"], "_StageCache"):
        runs.append(("ref_cached", variants["ref"], False))
    runs.append(("new_cached", current, False))
    for coll in args.collision:
        for n in args.samples:
            times: dict[str, list[float]] = {name: [] for name, _, _ in runs}
            nnz: dict[str, tuple[int, int]] = {}
            for r in range(args.repeats):
                # A sample count of its own per repeat: nothing of the previous one is reused.
                problem = _problem(n - r, coll == "on")
                for name, module, cold in runs:
                    if not cold:  # another sample count of these modes first
                        _build_s(module, _problem(100, coll == "on"), cold=True)
                    elapsed, nnz_j, nnz_h = _build_s(module, problem, cold)
                    times[name].append(elapsed)
                    nnz[name] = (nnz_j, nnz_h)
            row: dict[str, Any] = {"samples": n, "collision": coll == "on",
                                   "jac_nnz": nnz["new"][0], "hess_nnz": nnz["new"][1]}
            for name in times:
                row[f"{name}_s"] = times[name]
                row[f"{name}_median_s"] = statistics.median(times[name])
            if "ref" in variants:
                row["ratio"] = row["new_median_s"] / row["ref_median_s"]
                row["ratio_cached"] = row["new_cached_median_s"] / row.get(
                    "ref_cached_median_s", row["ref_median_s"])
                row["same_nnz"] = nnz["ref"] == nnz["new"]
            out["cases"].append(row)
            print(f"{n:>6} collision={coll:<3} " + "  ".join(
                f"{name} {row[f'{name}_median_s']:.3f} s" for name in times)
                + (f"  ratios {row['ratio']:.2f} / {row['ratio_cached']:.2f}"
                   if "ratio" in row else ""), flush=True)
    for n in args.memory:
        for coll in args.collision:
            for name in variants:
                cmd = [sys.executable, "-m", "bench.builds", "--child", name,
                       args.ref or "HEAD", str(n), coll]
                res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True)
                row = json.loads(res.stdout.strip().splitlines()[-1])
                out["memory"].append(row)
                print(f"memory {name} {n} collision={coll}: peak {row['peak_before_mib']:.0f}"
                      f" -> {row['peak_after_mib']:.0f} MiB", flush=True)
    out["load_after"] = os.getloadavg()
    if args.out:
        args.out.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
