"""The seed's reference trajectories (world frame), as its code builds them, and a few more.

Each returns ``(t_s, positions_world_m, orientations_xyzw)`` with ``n_samples`` samples over
``duration_s``; closed paths repeat the first sample at the end, as the seed's 100 samples do.
The seed holds the tool at R = [[-1, 0, 0], [0, 0, 1], [0, 1, 0]]: tool z along world +y.
"""

from __future__ import annotations

import numpy as np

from robots.frames import matrix_to_quat_xyzw

SEED_ROTATION = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
TOOL_DOWN_ROTATION = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])

Trajectory = tuple[np.ndarray, np.ndarray, np.ndarray]


def _constant_orientation(n: int, R: np.ndarray) -> np.ndarray:
    return np.repeat(matrix_to_quat_xyzw(R)[None], n, axis=0)


def ellipse(center_m: tuple[float, float, float] = (0.1, 0.4, 1.5), semi_x_m: float = 0.8,
            semi_z_m: float = 0.3, duration_s: float = 20.0, n_samples: int = 100) -> Trajectory:
    """The seed's ellipse in a vertical x-z plane: x = cx + a cos(wt), z = cz + b sin(wt)."""
    t = np.linspace(0.0, duration_s, n_samples)
    w = 2 * np.pi / duration_s
    cx, cy, cz = center_m
    p = np.column_stack([cx + semi_x_m * np.cos(w * t), np.full_like(t, cy),
                         cz + semi_z_m * np.sin(w * t)])
    return t, p, _constant_orientation(n_samples, SEED_ROTATION)


def infinity(center_m: tuple[float, float, float] = (-0.5, 0.1, 1.5), semi_x_m: float = 0.5,
             semi_z_m: float = 0.3, duration_s: float = 20.0, n_samples: int = 100
             ) -> Trajectory:
    """The seed's infinity symbol: two tangent ellipses (centres cx -+ semi_x), one per half.

    With the defaults the ellipses are centred at x = 0 and x = -1 and touch at x = -0.5; the
    first half runs round the right one, the second round the left one in the other sense.
    """
    t = np.linspace(0.0, duration_s, n_samples)
    s = 4 * np.pi * t / duration_s  # two laps of an angle, one per ellipse
    cx, cy, cz = center_m
    first = s <= 2 * np.pi
    x = np.where(first, cx + semi_x_m - semi_x_m * np.cos(s),
                 cx - semi_x_m + semi_x_m * np.cos(s - 2 * np.pi))
    z = cz + semi_z_m * np.sin(s)
    p = np.column_stack([x, np.full_like(t, cy), z])
    return t, p, _constant_orientation(n_samples, SEED_ROTATION)


def triangle(vertices_m: tuple[tuple[float, float, float], ...] = (
        (0.1, 0.4, 1.4), (0.746, 0.4, 1.831), (1.393, 0.4, 1.4)),
        duration_s: float = 20.0, n_samples: int = 100) -> Trajectory:
    """The seed's triangle: constant speed along the closed polygon through ``vertices_m``."""
    v = np.asarray(vertices_m, dtype=float)
    loop = np.vstack([v, v[:1]])
    seg = np.linalg.norm(np.diff(loop, axis=0), axis=1)
    s_knots = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, duration_s, n_samples)
    s = t / duration_s * s_knots[-1]
    p = np.column_stack([np.interp(s, s_knots, loop[:, i]) for i in range(3)])
    return t, p, _constant_orientation(n_samples, SEED_ROTATION)


def line(start_m: tuple[float, float, float], end_m: tuple[float, float, float],
         duration_s: float, n_samples: int, rotation: np.ndarray = SEED_ROTATION
         ) -> Trajectory:
    """A straight line with a smooth (cosine) speed profile, at rest at both ends."""
    t = np.linspace(0.0, duration_s, n_samples)
    s = 0.5 - 0.5 * np.cos(np.pi * t / duration_s)
    a, b = np.asarray(start_m, float), np.asarray(end_m, float)
    p = a[None] + s[:, None] * (b - a)[None]
    return t, p, _constant_orientation(n_samples, rotation)


def horizontal_circle(center_m: tuple[float, float, float] = (0.0, 0.0, 0.5),
                      radius_m: float = 0.8, duration_s: float = 30.0, n_samples: int = 150,
                      rotation: np.ndarray = TOOL_DOWN_ROTATION) -> Trajectory:
    """A closed circle in a horizontal plane, tool pointing down (a printing or painting pass)."""
    t = np.linspace(0.0, duration_s, n_samples)
    a = 2 * np.pi * t / duration_s
    cx, cy, cz = center_m
    p = np.column_stack([cx + radius_m * np.cos(a), cy + radius_m * np.sin(a),
                         np.full_like(t, cz)])
    return t, p, _constant_orientation(n_samples, rotation)


SEED_TRAJECTORIES = {"ellipse": ellipse, "infinity": infinity, "triangle": triangle}
