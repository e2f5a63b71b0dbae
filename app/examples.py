"""Ready-to-POST /plan requests: the seed's trajectories (ellipse, infinity, triangle) and a
print along the edge of a table that the robot must keep clear of (table)."""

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
    "table": "A 0.8 m print along the near edge of a table (1.2 x 0.8 x 0.7 m box) with a "
             "0.15 m nozzle pointing down, 20 s, 101 samples, from rest to rest: the base drives "
             "beside the table, every part of the robot 2 cm clear of it.",
}


def _table() -> dict[str, Any]:
    t = np.linspace(0.0, 20.0, 101)
    s = 0.5 - 0.5 * np.cos(np.pi * t / 20.0)  # from rest to rest
    positions = np.column_stack([0.8 + 0.8 * s, np.full(t.size, -0.22),
                                 0.72 + 0.03 * np.sin(8 * np.pi * s)])
    down = [1.0, 0.0, 0.0, 0.0]  # [x, y, z, w]: tool z axis pointing down
    return {
        "robot": "ur5e_mir100_tool150",
        "trajectory": {"times": _rounded(t), "positions": _rounded(positions),
                       "orientations": [down] * t.size},
        "orientation": "tool_axis",
        "environment": {"floor": True, "obstacles": [
            {"shape": "box", "center": [1.2, 0.0, 0.35], "size": [1.2, 0.8, 0.7], "yaw": 0.0}]},
        "collision": {"enabled": True, "clearance_m": 0.02},
    }


def _rounded(a: np.ndarray, digits: int = 9) -> list[Any]:
    r = np.round(np.asarray(a, dtype=float), digits)
    r[r == 0.0] = 0.0  # no "-0.0" in the JSON
    return r.tolist()


@cache
def _build(name: str) -> dict[str, Any]:
    if name == "table":
        return _table()
    t, p, o = SEED_TRAJECTORIES[name]()
    return {
        "robot": "ur5e_mir100",
        "trajectory": {"times": _rounded(t), "positions": _rounded(p),
                       "orientations": _rounded(o)},
        "orientation": "full",
        "cyclic": True,
    }


def names() -> list[str]:
    return sorted(DESCRIPTIONS)


def example(name: str) -> dict[str, Any]:
    """A fresh copy of the request for ``name``; KeyError when there is none."""
    if name not in DESCRIPTIONS:
        raise KeyError(name)
    import copy

    return copy.deepcopy(_build(name))
