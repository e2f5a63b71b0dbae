"""Execution fidelity of a plan answer: ``python -m evaluation.fidelity PLAN.json REQUEST.json``.

Prints a JSON summary: the controller-exact replay (:mod:`evaluation.controller`) and, with
``--physics``, the MuJoCo replay (:mod:`evaluation.physics`). Units are SI; times are on the
request's clock.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from evaluation.controller import (
    MIR_OMEGA_ACCEL_MAX_RAD_S2,
    MIR_V_ACCEL_MAX_M_S2,
    motion_from_answer,
    reference_from_request,
    replay_controllers,
)


def fidelity(answer: dict[str, Any], request: dict[str, Any], physics: bool = False
             ) -> dict[str, Any]:
    """The summary of one plan answer against its request (module docstring)."""
    motion = motion_from_answer(answer)
    ref = reference_from_request(request)
    out: dict[str, Any] = {
        "robot": motion.robot, "samples": int(motion.t_s.size),
        "duration_s": float(motion.t_s[-1] - motion.t_s[0]),
        "base_ramp_limits": {"v_accel_max_m_s2": MIR_V_ACCEL_MAX_M_S2,
                             "omega_accel_max_rad_s2": MIR_OMEGA_ACCEL_MAX_RAD_S2},
        "controller": replay_controllers(motion, ref).summary()}
    if physics:
        from evaluation.physics import replay_physics  # mujoco only when asked for

        out["physics"] = replay_physics(motion, ref).summary()
        out["physics_without_feed_forward"] = replay_physics(
            motion, ref, feed_forward=False).summary()
    return _finite(out)


def _finite(value: Any) -> Any:
    """NaN and infinities as null, so that the output is strict JSON."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.fidelity", description=__doc__)
    parser.add_argument("plan", type=Path, help="the plan answer (JSON the service returns)")
    parser.add_argument("request", type=Path, help="the request it answers")
    parser.add_argument("--physics", action="store_true", help="add the MuJoCo replay")
    args = parser.parse_args(argv)
    answer = json.loads(args.plan.read_text())
    if answer.get("joints") is None:
        print(f"{args.plan}: no trajectory (status {answer.get('status')!r})", file=sys.stderr)
        return 2
    summary = fidelity(answer, json.loads(args.request.read_text()), physics=args.physics)
    json.dump(summary, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
