"""The seed's trajectories (ellipse, infinity, triangle) as ready-to-POST /plan requests."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np

from solver.trajectories import SEED_TRAJECTORIES

DESCRIPTIONS = {
    "ellipse": "The seed's ellipse in a vertical x-z plane (0.8 x 0.3 m, 20 s, 100 samples), "
               "tool held at a fixed orientation, planned as a closed (cyclic) motion.",
    "infinity": "The seed's infinity symbol: two tangent ellipses, 20 s, 100 samples, cyclic.",
    "triangle": "The seed's triangle at constant tool speed, 20 s, 100 samples, cyclic.",
}


def _rounded(a: np.ndarray, digits: int = 9) -> list[Any]:
    r = np.round(np.asarray(a, dtype=float), digits)
    r[r == 0.0] = 0.0  # no "-0.0" in the JSON
    return r.tolist()


@cache
def _build(name: str) -> dict[str, Any]:
    t, p, o = SEED_TRAJECTORIES[name]()
    return {
        "robot": "ur5e_mir100",
        "trajectory": {"times": _rounded(t), "positions": _rounded(p),
                       "orientations": _rounded(o)},
        "orientation": "full",
        "cyclic": True,
    }


def names() -> list[str]:
    return sorted(SEED_TRAJECTORIES)


def example(name: str) -> dict[str, Any]:
    """A fresh copy of the request for ``name``; KeyError when there is none."""
    if name not in SEED_TRAJECTORIES:
        raise KeyError(name)
    import copy

    return copy.deepcopy(_build(name))
