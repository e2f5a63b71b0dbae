"""Clearance in the NLP: smooth distances between the robot's spheres, its body, the floor and
the request's obstacles, as constraint rows at every sample and every interval's midpoint.

The robot's collision model is :class:`robots.geometry.RobotGeometry`: spheres on the arm's
links, boxes (and covering spheres) fixed to the base. One row per pair that can touch:

- ``self``: two arm spheres, ``|p_a - p_b|^2 >= (r_a + r_b + m)^2`` (base frame);
- ``body``: an arm sphere and a body box (the MiR, the top module), in the base frame;
- ``floor``: an arm sphere's height, ``z_a >= r_a + m``;
- ``obstacle``: an arm sphere and an obstacle; ``base_obstacle``: a body sphere and one.

In the NLP the rows are gathered into a few groups per node (the whole robot against its own
body, itself, the floor and every obstacle; the tool and the floor; the tool and each
obstacle: the tool's rows apart, since the task may waive them), each one constraint
``softmin_beta(d_i - R_i) >= 0`` over its rows' distances ``d_i`` and required distances
``R_i``: a log-sum-exp soft minimum is never above the true minimum, so it is conservative,
and by at most ``log(m) / beta`` when m rows are equally tight (at :data:`SOFTMIN_BETA` 1.9
cm for the robot's 42 rows, 2.1 cm with one obstacle's, 3.4 cm with 32 obstacles'; in
practice only the rows within about a centimetre of the tightest count). One row per group
instead of one per pair keeps the KKT system near its size without clearance (ellipse, 100
samples: 86 pair rows per stage made each iteration 12x slower); the obstacles share the
robot's group since a group per obstacle cost iterations too (the ten low and lane tasks of
bench/collision.py: 355 -> 277 iterations, task08 101 -> 30). The Hessian gets the soft
minima's own curvature (:meth:`ClearanceModel.softmin_curvature`).

A built NLP serves any obstacles of the same shapes in the same order (their sizes and places
are parameters): a box with half extents ``e`` turned by ``yaw``, a sphere (its centre; the
radius is in the required distance), an upright cylinder (radius ``e_x``, half height
``e_z``). Each row evaluates its own shape's distance only. Box and cylinder distances use
``max(d, 0)`` smoothed as ``(d + sqrt(d^2 + eps^2)) / 2`` (and a cylinder's radial distance
``sqrt(x^2 + y^2 + eps^2)``): smooth everywhere, never
below the exact distance, and above it by at most :data:`SMOOTHING_EXCESS_M`, which every
required distance adds, so the smooth rows are conservative.

Between samples: rows hold at each sample and at each interval's midpoint state (the exact
zero-order-hold motion at t_k + h/2), so checked instants are h/2 apart. A point moving at
speed V between two checked instants is within V h/4 of one of them: at the seed's 0.2 s
samples the default 2 cm margin covers any sphere moving at up to 0.4 m/s. The plan's
``metrics.clearance_min_m`` comes from a dense evaluation (8 instants per interval, exact
distances) and says what is left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from functools import lru_cache

import casadi as ca
import numpy as np
import pinocchio as pin

from robots.frames import unicycle_steps
from robots.geometry import RobotGeometry, robot_geometry
from robots.model import RobotModel
from solver.compiled import StageCompiler
from solver.metrics import Batched
from solver.problem import Obstacle, ObstacleShape, PlanningProblem
from solver.result import Diagnostic

SMOOTHING_M = 1e-3
# sqrt(x^2 + y^2 + eps^2) exceeds the radial distance by < eps, each smoothed max by < eps / 2.
SMOOTHING_EXCESS_M = 2.5 * SMOOTHING_M
OBSTACLE_PARAMS = 10  # centre (3), half extents (3), cos yaw, sin yaw, rho, is_cylinder
DENSE_STEPS = 8  # instants per interval of the dense evaluation behind the returned metrics
SOFTMIN_BETA = 200.0  # 1/m: the soft minimum's sharpness (log 2 / beta = 3.5 mm)


class RowKind(str, Enum):
    SELF = "self"
    BODY = "body"
    FLOOR = "floor"
    OBSTACLE = "obstacle"
    BASE_OBSTACLE = "base_obstacle"


@dataclass(frozen=True)
class ClearanceKey:
    """What the clearance rows of an NLP depend on (its structure, not the numbers)."""

    enabled: bool = False
    self_collision: bool = False
    floor: bool = False
    # Each obstacle's shape, in the request's order: a row evaluates only its own shape's
    # distance (a parametric box-or-cylinder row cost both, and twice the operations).
    obstacle_shapes: tuple[ObstacleShape, ...] = ()

    @property
    def n_obstacles(self) -> int:
        return len(self.obstacle_shapes)

    @staticmethod
    def of(problem: PlanningProblem) -> ClearanceKey:
        c = problem.collision
        if not c.enabled:
            return ClearanceKey()
        return ClearanceKey(True, bool(c.self_collision), bool(problem.environment.floor),
                            _shapes(problem))


@dataclass(frozen=True)
class Row:
    """One clearance row: sphere ``a`` (an arm sphere; a body sphere for base_obstacle) and
    ``b`` (an arm sphere, a body box or an obstacle index; -1 for the floor)."""

    kind: RowKind
    a: int
    b: int

    def name(self, geometry: RobotGeometry) -> str:
        if self.kind is RowKind.BASE_OBSTACLE:
            return f"{geometry.body_spheres[self.a].name} / obstacle {self.b}"
        a = geometry.arm_spheres[self.a].name
        other = {RowKind.SELF: lambda: geometry.arm_spheres[self.b].name,
                 RowKind.BODY: lambda: geometry.body_boxes[self.b].name,
                 RowKind.FLOOR: lambda: "floor",
                 RowKind.OBSTACLE: lambda: f"obstacle {self.b}"}[self.kind]()
        return f"{a} / {other}"


def clearance_rows(geometry: RobotGeometry, key: ClearanceKey) -> tuple[Row, ...]:
    """The rows of ``key``'s NLP, in a fixed order."""
    if not key.enabled:
        return ()
    rows = [Row(RowKind.BODY, a, b) for a, b in geometry.body_pairs]
    if key.self_collision:
        rows += [Row(RowKind.SELF, a, b) for a, b in geometry.self_pairs]
    if key.floor:
        rows += [Row(RowKind.FLOOR, a, -1) for a in geometry.floor_spheres]
    for j in range(key.n_obstacles):
        rows += [Row(RowKind.OBSTACLE, a, j) for a in range(len(geometry.arm_spheres))]
        rows += [Row(RowKind.BASE_OBSTACLE, a, j) for a in range(len(geometry.body_spheres))]
    return tuple(rows)


def obstacle_parameters(obstacles: tuple[Obstacle, ...]) -> np.ndarray:
    """(K * OBSTACLE_PARAMS,) parameters of the obstacles' parametric shapes."""
    out = []
    for o in obstacles:
        shape = ObstacleShape(o.shape)
        half, rho, cyl = np.zeros(3), 0.0, 0.0
        if shape is ObstacleShape.BOX:
            half = 0.5 * np.asarray(o.size_m, dtype=float)
        elif shape is ObstacleShape.SPHERE:
            rho = float(o.radius_m)  # type: ignore[arg-type]
        else:
            half = np.array([float(o.radius_m), 0.0, 0.5 * float(o.height_m)])  # type: ignore[arg-type]
            cyl = 1.0
        yaw = float(o.yaw_rad) if shape is ObstacleShape.BOX else 0.0
        out.append(np.concatenate([np.asarray(o.center_m, dtype=float), half,
                                   [math.cos(yaw), math.sin(yaw), rho, cyl]]))
    return np.concatenate(out) if out else np.zeros(0)


def _smax(d: ca.SX, eps: float) -> ca.SX:
    return 0.5 * (d + ca.sqrt(d * d + eps * eps)) if eps > 0 else ca.fmax(d, 0)


def _box_sq(p_local: ca.SX, half: ca.SX, eps: float) -> ca.SX:
    """Squared distance (smoothed) from a point to a centred, axis-aligned box."""
    return sum(_smax(p_local[i] - half[i], eps) ** 2 + _smax(-p_local[i] - half[i], eps) ** 2
               for i in range(3))


def _cylinder_sq(p_local: ca.SX, half: ca.SX, eps: float) -> ca.SX:
    """Squared distance (smoothed) from a point to a centred upright cylinder."""
    radial = ca.sqrt(p_local[0] ** 2 + p_local[1] ** 2 + eps * eps) - half[0]
    return (_smax(radial, eps) ** 2 + _smax(p_local[2] - half[2], eps) ** 2
            + _smax(-p_local[2] - half[2], eps) ** 2)


def _obstacle_sq(shape: ObstacleShape, p_world: ca.SX, par: ca.SX, eps: float) -> ca.SX:
    """Squared distance (smoothed) from a world point to the obstacle's core: its centre (a
    sphere, whose radius the required distance holds), its box or its cylinder."""
    d = p_world - par[0:3]
    if shape is ObstacleShape.SPHERE:
        return ca.sumsqr(d)
    if shape is ObstacleShape.CYLINDER:  # upright: no yaw
        return _cylinder_sq(d, par[3:6], eps)
    c, s = par[6], par[7]
    local = ca.vertcat(c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2])
    return _box_sq(local, par[3:6], eps)


class ClearanceModel:
    """The clearance rows of one NLP structure: the function, its bounds per request, and the
    exact numeric distances behind the metrics and diagnostics."""

    def __init__(self, robot: RobotModel, key: ClearanceKey,
                 compiler: StageCompiler | None = None) -> None:
        """``compiler`` compiles the exact distances (None: the process's, at first use)."""
        self.key = key
        self.geometry = robot_geometry(robot.spec) if key.enabled else None
        self.rows = clearance_rows(self.geometry, key) if self.geometry is not None else ()
        self.n_rows = len(self.rows)
        self._robot = robot
        self.n_par = OBSTACLE_PARAMS * key.n_obstacles
        self.n_nlp_par = self.n_par + self.n_rows  # the NLP's clearance parameters
        self.n_nlp_rows = len(self.groups())  # the NLP's clearance rows per node
        self._compiler = compiler
        self._exact: Batched | None = None  # the exact rows, built at first use
        # Rows whose values are squared centre distances (a floor row's is a height).
        self._squared = np.array([r.kind is not RowKind.FLOOR for r in self.rows], dtype=bool)

    def groups(self) -> list[np.ndarray]:
        """Row indices of each NLP constraint group, in a fixed order (see the module doc)."""
        g = self.geometry
        if g is None:
            return []
        tool = set(g.tool_spheres)
        keys: list[tuple[str, int]] = []
        for row in self.rows:
            is_tool = row.a in tool and row.kind in (RowKind.OBSTACLE, RowKind.FLOOR)
            if not is_tool:
                keys.append(("robot", -1))
            else:
                keys.append(("tool_floor", -1) if row.kind is RowKind.FLOOR
                            else ("tool_obstacle", row.b))
        order = sorted(set(keys), key=lambda k: (k[1], k[0]))
        return [np.array([i for i, k in enumerate(keys) if k == key]) for key in order]

    @property
    def n_groups(self) -> int:
        return len(self.groups())

    def nlp_function(self) -> ca.Function:
        """``clearance_g(x, params)``: per group, the soft minimum of its rows' clearance less
        their required distances, >= 0 when clear; params = obstacles then required (n_rows)."""
        n = self._robot.n_joints
        x = ca.SX.sym("x", 2 * n + 3)
        par = ca.SX.sym("params", self.n_par + self.n_rows)
        if not self.rows:
            return ca.Function("clearance_g", [x, par], [ca.SX(0, 1)])
        slack = self._slacks(x, par)
        out = []
        for idx in self.groups():
            si = slack[idx.tolist()]
            low = ca.mmin(si)  # a shift for a stable log-sum-exp; its derivative cancels
            out.append(low - ca.log(ca.sum1(ca.exp(-SOFTMIN_BETA * (si - low)))) / SOFTMIN_BETA)
        return ca.Function("clearance_g", [x, par], [ca.vertcat(*out)])

    def _slacks(self, x: ca.SX, par: ca.SX) -> ca.SX:
        """(n_rows,) each row's smooth clearance less its required distance (m) at state x."""
        n = self._robot.n_joints
        values = self._values(x[:n], x[2 * n:], par[:self.n_par], SMOOTHING_M)
        slack = []
        for i, v in enumerate(ca.vertsplit(values)):
            squared = self.rows[i].kind is not RowKind.FLOOR
            d = ca.sqrt(v + SMOOTHING_M ** 2) if squared else v
            slack.append(d - par[self.n_par + i])
        return ca.vertcat(*slack)

    def softmin_curvature(self, x: ca.SX, par: ca.SX, lam: ca.SX, z: ca.SX) -> ca.SX:
        """The soft minima's own curvature in the Lagrangian, w.r.t. the variables ``z``.

        ``x`` (the state, an expression of ``z``), ``par`` as in :meth:`nlp_function`, ``lam``
        the groups' multipliers (CasADi's sign: <= 0 on a row held at its lower bound). A
        group's soft minimum g = -log(sum_i exp(-beta s_i)) / beta of slacks s_i has the
        Hessian sum_i p_i H(s_i) - beta Cov_p(grad s) with softmax weights p. The second term,
        beta times the spread of the rows' gradients where several are near their bound, is
        what bends most (beta = 200 / m against the rows' own ~1-5 / m): without it, Ipopt
        steps past the row that takes over and backtracks. Kept: -min(lam, 0) beta Cov_p,
        positive semidefinite, so it never adds negative curvature; the rows' own curvature
        (forward kinematics) stays out, as in the Hessian's clearance rows before.
        """
        nz = int(z.numel())
        if not self.rows:
            return ca.SX(nz, nz)
        n = self._robot.n_joints
        # The rows depend on q and the base pose only: the spread is taken over those 9
        # coordinates and carried to z by the state's Jacobian A.
        used = list(range(n)) + list(range(2 * n, 2 * n + 3))
        xs = ca.SX.sym("x", 2 * n + 3)
        lam_s = ca.SX.sym("lam", self.n_groups)
        par_s = ca.SX.sym("params", self.n_nlp_par)
        slack = self._slacks(xs, par_s)
        J = ca.jacobian(slack, xs[used])
        spread = ca.SX(len(used), len(used))
        for g, idx in enumerate(self.groups()):
            si, Ji = slack[idx.tolist()], J[idx.tolist(), :]
            e = ca.exp(-SOFTMIN_BETA * (si - ca.mmin(si)))
            p = e / ca.sum1(e)
            mean = Ji.T @ p
            cov = Ji.T @ (Ji * ca.repmat(p, 1, len(used))) - mean @ mean.T
            spread += -ca.fmin(lam_s[g], 0) * SOFTMIN_BETA * cov
        M = ca.Function("softmin_spread", [xs, par_s, lam_s], [spread])(x, par, lam)
        A = ca.jacobian(x[used], z)
        return A.T @ M @ A

    def nlp_parameters(self, problem: PlanningProblem) -> np.ndarray:
        """The obstacles' shape parameters, then each row's required distance (m), with the
        smoothing's excess added so that the smooth rows stay conservative."""
        return np.concatenate([obstacle_parameters(problem.environment.obstacles),
                               self.required_m(problem) + SMOOTHING_EXCESS_M])

    def function(self, eps: float = SMOOTHING_M) -> ca.Function:
        """``clearance(x, obstacles)``: the rows' values at a state x = (q, qdot, x, y, phi)."""
        n = self._robot.n_joints
        x = ca.SX.sym("x", 2 * n + 3)
        par = ca.SX.sym("obstacles", self.n_par)
        values = self._values(x[:n], x[2 * n:], par, eps) if self.rows else ca.SX(0, 1)
        return ca.Function("clearance", [x, par], [values])

    def _values(self, q: ca.SX, pose: ca.SX, par: ca.SX, eps: float) -> ca.SX:
        g = self.geometry
        assert g is not None
        arm_b = self._robot.points_base_sx(q, [(s.link, s.center_m) for s in g.arm_spheres])
        c, s = ca.cos(pose[2]), ca.sin(pose[2])
        Rz = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
        origin = ca.vertcat(pose[0], pose[1], 0)
        body_b = np.array([sp.center_m for sp in g.body_spheres], dtype=float).reshape(-1, 3).T
        out = []
        for row in self.rows:
            pa = ca.SX(body_b[:, row.a]) if row.kind is RowKind.BASE_OBSTACLE else arm_b[:, row.a]
            if row.kind is RowKind.SELF:
                out.append(ca.sumsqr(pa - arm_b[:, row.b]))
            elif row.kind is RowKind.BODY:
                box = g.body_boxes[row.b]
                R = pin.rpy.rpyToMatrix(*box.rpy_rad)
                local = ca.SX(R.T) @ (pa - ca.SX(np.asarray(box.center_m)))
                out.append(_box_sq(local, ca.SX(0.5 * np.asarray(box.size_m)), eps))
            elif row.kind is RowKind.FLOOR:
                out.append(pa[2])
            else:
                p_world = origin + Rz @ pa
                out.append(_obstacle_sq(self.key.obstacle_shapes[row.b], p_world,
                                        par[OBSTACLE_PARAMS * row.b:
                                            OBSTACLE_PARAMS * (row.b + 1)], eps))
        return ca.vertcat(*out)

    # ---- per request ------------------------------------------------------------------------
    def required_m(self, problem: PlanningProblem) -> np.ndarray:
        """(n_rows,) the distance each row's centre pair must keep: radii plus margin."""
        g = self.geometry
        tool = set(g.tool_spheres) if g is not None else set()
        radii = {o: _rho(ob) for o, ob in enumerate(problem.environment.obstacles)}
        out = np.zeros(self.n_rows)
        for i, row in enumerate(self.rows):
            ra = (g.body_spheres if row.kind is RowKind.BASE_OBSTACLE
                  else g.arm_spheres)[row.a].radius_m
            margin = _margin(row, tool, problem)
            if row.kind is RowKind.SELF:
                other = g.arm_spheres[row.b].radius_m
            elif row.kind in (RowKind.OBSTACLE, RowKind.BASE_OBSTACLE):
                other = radii[row.b]
            else:
                other = 0.0
            out[i] = ra + other + margin
        return out

    def lower_bounds(self, problem: PlanningProblem) -> tuple[np.ndarray, np.ndarray]:
        """lbg of the groups at the samples (N+1, n_groups) and midpoints (N, n_groups): 0, or
        -inf for a tool group where the task puts the tool at that obstacle or the floor."""
        relaxed_rows = self.task_contacts(problem)
        groups = self.groups()
        relaxed = np.column_stack([relaxed_rows[:, idx].any(axis=1) for idx in groups]) \
            if groups else np.zeros((problem.t_s.size, 0), dtype=bool)
        nodes = np.where(relaxed, -np.inf, 0.0)
        mids = np.where(relaxed[:-1] | relaxed[1:], -np.inf, 0.0)
        return nodes, mids

    def task_contacts(self, problem: PlanningProblem) -> np.ndarray:
        """(N+1, n_rows) True where a tool row is waived: the requested tool point is itself
        within the tool sphere's reach of that obstacle or the floor. Never at a sample off
        the path (a run-up's, a run-out's): its target is a placeholder, not a contact; a free
        knot's is the request's interpolant, as between the samples either side."""
        out = np.zeros((problem.t_s.size, self.n_rows), dtype=bool)
        g = self.geometry
        if g is None:
            return out
        reach = self._tool_reach_m()
        target = problem.positions_world_m
        margin = problem.collision.tool_clearance_m
        for i, row in enumerate(self.rows):
            if row.a not in reach or row.kind not in (RowKind.OBSTACLE, RowKind.FLOOR):
                continue
            if row.kind is RowKind.FLOOR:
                dist = target[:, 2]
            else:
                dist = obstacle_distance_m(problem.environment.obstacles[row.b], target)
            out[:, i] = dist < reach[row.a] + margin
        out[~problem.followed_mask] = False
        return out

    def _tool_reach_m(self) -> dict[int, float]:
        """How far each tool sphere reaches from the end-effector point (centre offset +
        radius), at the nominal posture (the tool spheres are rigid with the end effector)."""
        g = self.geometry
        assert g is not None
        model = self._robot
        q = np.asarray(model.spec.q_nominal_rad, dtype=float)
        ee = model.ee_base(q)
        out = {}
        pin.framesForwardKinematics(model.model, model.data, q)
        for a in g.tool_spheres:
            s = g.arm_spheres[a]
            M = model.data.oMf[model.model.getFrameId(s.link)]
            centre = M.translation + M.rotation @ np.asarray(s.center_m)
            out[a] = float(np.linalg.norm(centre - ee.translation) + s.radius_m)
        return out

    def margins_m(self, problem: PlanningProblem) -> np.ndarray:
        """(n_rows,) the clearance each row keeps beyond touching (see ``Collision``)."""
        tool = set(self.geometry.tool_spheres) if self.geometry is not None else set()
        return np.array([_margin(r, tool, problem) for r in self.rows])

    # ---- numbers for metrics and diagnostics ------------------------------------------------
    def distances_m(self, problem: PlanningProblem, states: np.ndarray) -> np.ndarray:
        """(K, n_rows) exact clearance of each row (centre distance less the required
        distance without the margin: the gap between the surfaces) at states (K, nx)."""
        values = self._exact_values(states, obstacle_parameters(problem.environment.obstacles))
        contact = self.required_m(problem) - self.margins_m(problem)  # radii only
        dist = np.where(self._squared, np.sqrt(np.maximum(values, 0.0)), values)
        return dist - contact

    def _exact_values(self, states: np.ndarray, par: np.ndarray) -> np.ndarray:
        """(K, n_rows) the rows' exact values (:meth:`function` without smoothing) at states
        (K, nx), the obstacles' parameters ``par`` shared, by :class:`Batched` (compiled, no
        DM: the virtual machine with a DM in and out took ~7 us a state, 1 us now)."""
        if self._exact is None:
            self._exact = Batched(self.function(eps=0.0), shared=(1,), compiler=self._compiler)
        return self._exact(states, par)[0]


def worst_shortfall_m(model: ClearanceModel, problem: PlanningProblem,
                      states: np.ndarray) -> float:
    """How far (m) the states (K, nx) at the samples fall short of the required clearance at
    worst, 0 when clear; rows the task waives are left out."""
    if not model.n_rows:
        return 0.0
    tool = set(model.geometry.tool_spheres) if model.geometry is not None else set()
    margins = np.array([_margin(r, tool, problem) for r in model.rows])
    short = margins[None, :] - model.distances_m(problem, states)
    short[model.task_contacts(problem)] = 0.0
    return float(max(short.max(), 0.0))


def _margin(row: Row, tool: set[int], problem: PlanningProblem) -> float:
    """The clearance a row keeps beyond touching (m), by kind (see ``Collision``)."""
    col = problem.collision
    if row.kind is RowKind.SELF:
        return col.self_clearance_m
    if row.a in tool and row.kind in (RowKind.OBSTACLE, RowKind.FLOOR):
        return col.tool_clearance_m
    return col.clearance_m


def _rho(o: Obstacle) -> float:
    return float(o.radius_m) if ObstacleShape(o.shape) is ObstacleShape.SPHERE else 0.0


def obstacle_distance_m(o: Obstacle, points_world: np.ndarray) -> np.ndarray:
    """Exact distances (K,) from world points (K, 3) to an obstacle's surface (0 inside)."""
    d = np.asarray(points_world, dtype=float) - np.asarray(o.center_m, dtype=float)
    shape = ObstacleShape(o.shape)
    if shape is ObstacleShape.SPHERE:
        return np.maximum(np.linalg.norm(d, axis=1) - float(o.radius_m), 0.0)  # type: ignore[arg-type]
    if shape is ObstacleShape.CYLINDER:
        radial = np.maximum(np.linalg.norm(d[:, :2], axis=1) - float(o.radius_m), 0.0)  # type: ignore[arg-type]
        axial = np.maximum(np.abs(d[:, 2]) - 0.5 * float(o.height_m), 0.0)  # type: ignore[arg-type]
        return np.hypot(radial, axial)
    c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
    local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])
    excess = np.maximum(np.abs(local) - 0.5 * np.asarray(o.size_m, dtype=float), 0.0)
    return np.linalg.norm(excess, axis=1)


@lru_cache(maxsize=32)
def clearance_model(robot: RobotModel, key: ClearanceKey) -> ClearanceModel:
    """One :class:`ClearanceModel` per robot and key and process."""
    return ClearanceModel(robot, key)


def measured_key(problem: PlanningProblem) -> ClearanceKey:
    """The rows a plan's clearance is measured on: the problem's own, or with collision off,
    every row there would be (the metrics say how close such a plan comes)."""
    env = problem.environment
    if problem.collision.enabled:
        return ClearanceKey.of(problem)
    return ClearanceKey(True, True, bool(env.floor), _shapes(problem))


def _shapes(problem: PlanningProblem) -> tuple[ObstacleShape, ...]:
    return tuple(ObstacleShape(o.shape) for o in problem.environment.obstacles)


def dense_motion(t_s: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                 base: np.ndarray, cmd: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Times (M,) and states (M, nx) at ``steps`` instants per interval and the last sample,
    along the plan's exact zero-order-hold motion (double integrator, unicycle arcs)."""
    h = np.diff(t_s)
    frac = np.arange(steps) / steps
    k = np.repeat(np.arange(h.size), steps)
    tau = (h[:, None] * frac[None, :]).ravel()
    qs = q[k] + qd[k] * tau[:, None] + 0.5 * qdd[k] * tau[:, None] ** 2
    qds = qd[k] + qdd[k] * tau[:, None]
    poses = unicycle_steps(base[k], cmd[k, 0], cmd[k, 1], tau)
    states = np.vstack([np.hstack([qs, qds, poses]), np.hstack([q[-1], qd[-1], base[-1]])])
    return np.append(t_s[k] + tau, t_s[-1]), states


def binding_clearance(problem: PlanningProblem, q: np.ndarray, qd: np.ndarray,
                      qdd: np.ndarray, base: np.ndarray, cmd: np.ndarray, within_m: float = 1e-2
                      ) -> list[Diagnostic]:
    """The clearance rows a failed solve's last iterate presses against (within ``within_m``
    of their margin) at the samples and midpoints: which pair, by how much, when."""
    model = clearance_model(problem.robot, ClearanceKey.of(problem))
    if not model.n_rows:
        return []
    t_d, states = dense_motion(problem.t_s, q, qd, qdd, base, cmd, 2)
    short = model.margins_m(problem)[None, :] - model.distances_m(problem, states)
    waived = model.task_contacts(problem)
    k_of = np.minimum(np.searchsorted(problem.t_s, t_d, side="right") - 1, waived.shape[0] - 1)
    short[waived[k_of]] = -np.inf
    rows = _RowShortfalls(model.n_rows, -within_m)
    rows.add(t_d, short)
    return rows.diagnostics(model, kind="binding_clearance")


@dataclass(frozen=True)
class ClearanceReport:
    """The smallest clearance over a plan (m; surfaces' gap in the planner's sphere model,
    at samples and between them), its pair and time; and what falls short of the required
    clearance at the constrained instants (samples and midpoints), as diagnostics."""

    min_m: float | None
    pair: str | None
    t_s: float | None
    shortfalls: tuple[Diagnostic, ...]


class _RowShortfalls:
    """Per clearance row, over instants added piece by piece: the most it falls short of its
    margin (m), and the instants (s) where that is more than ``tol_m``: how many, the first
    50, the last."""

    def __init__(self, n_rows: int, tol_m: float) -> None:
        self.tol_m = tol_m
        self.worst = np.full(n_rows, -np.inf)
        self.count = np.zeros(n_rows, dtype=int)
        self.first: dict[int, list[float]] = {}
        self.last: dict[int, float] = {}

    def add(self, t_s: np.ndarray, short: np.ndarray) -> None:
        """Instants (M,) and each row's shortfall there (M, n_rows; -inf: not checked)."""
        if not t_s.size:
            return
        np.maximum(self.worst, short.max(axis=0), out=self.worst)
        over = short > self.tol_m
        self.count += over.sum(axis=0)
        for i in np.flatnonzero(over.any(axis=0)):
            ts = t_s[over[:, i]]
            first = self.first.setdefault(int(i), [])
            first.extend(float(x) for x in ts[:max(0, 50 - len(first))])
            self.last[int(i)] = float(ts[-1])

    def diagnostics(self, model: ClearanceModel, max_rows: int = 4, kind: str = "clearance"
                    ) -> list[Diagnostic]:
        """One diagnostic per row (the worst ``max_rows``) short of its margin by more than
        ``tol_m`` (m; negative: within that much of it), with when; value = the gap left less
        the margin (m, < 0 when short)."""
        out = []
        for i in np.argsort(-self.worst)[:max_rows]:
            worst = self.worst[i]
            if worst <= self.tol_m:
                break
            first, last = self.first[int(i)], self.last[int(i)]
            name = model.rows[i].name(model.geometry)
            if worst > 0:
                what = f"closer than required by {worst * 1e3:.1f} mm"
            else:
                what = f"at its margin (within {-worst * 1e3:.1f} mm)"
            out.append(Diagnostic(kind, f"{name} {what} at t = {first[0]:.3f} .. {last:.3f} s "
                                  f"({self.count[i]} instants)", list(first), float(-worst),
                                  0.0))
        return out


class ClearanceScan:
    """A plan's clearance (see :class:`ClearanceReport`) measured along its dense motion
    piece by piece (each instant once, in order), so that a long plan's states need not be
    held at once: the smallest gap over every instant, and over the constrained ones alone
    (the samples and midpoints: instants 0 and ``steps / 2`` of each interval, and the last
    sample), with what falls short there by more than ``tol_m`` (m). Rows the task waives
    (the tool at its work) are left out: at an instant of interval k, where sample k or k+1
    waives them."""

    def __init__(self, problem: PlanningProblem, steps: int = DENSE_STEPS,
                 tol_m: float = 1e-4) -> None:
        self.problem, self.steps = problem, steps
        self.model = clearance_model(problem.robot, measured_key(problem))
        self._waived = self.model.task_contacts(problem)
        self._margins = self.model.margins_m(problem)
        self._rows = (_RowShortfalls(self.model.n_rows, tol_m) if problem.collision.enabled
                      else None)
        self._best: tuple[float, int, float] | None = None  # gap, row, time
        self._best_checked: tuple[float, int, float] | None = None

    def add(self, t_d: np.ndarray, states: np.ndarray, first: int) -> None:
        """Instants (M,) and states (M, nx) of the plan's dense motion at ``steps`` instants
        per interval, the first of them its ``first``-th instant (0: the first sample)."""
        if not self.model.n_rows or not t_d.size:
            return
        t = self.problem.t_s
        dist = self.model.distances_m(self.problem, states)
        k_of = np.minimum(np.searchsorted(t, t_d, side="right") - 1, t.size - 1)
        waived = self._waived[k_of] | self._waived[np.minimum(k_of + 1, t.size - 1)]
        dist = np.where(waived, np.inf, dist)
        self._best = _smaller(self._best, dist, t_d)
        checked = (first + np.arange(t_d.size)) % (self.steps // 2) == 0
        self._best_checked = _smaller(self._best_checked, dist[checked], t_d[checked])
        if self._rows is not None:
            self._rows.add(t_d[checked], self._margins[None, :] - dist[checked])

    def report(self, constrained: bool = False) -> ClearanceReport:
        """The report over every instant added, or over the constrained ones alone; the
        shortfalls are the constrained instants' either way."""
        best = self._best_checked if constrained else self._best
        if best is None:
            return ClearanceReport(None, None, None, ())
        shortfalls = () if self._rows is None else tuple(self._rows.diagnostics(self.model))
        return ClearanceReport(best[0], self.model.rows[best[1]].name(self.model.geometry),
                               best[2], shortfalls)


def _smaller(best: tuple[float, int, float] | None, dist: np.ndarray, t_d: np.ndarray
             ) -> tuple[float, int, float] | None:
    """The smallest of ``best`` and the (instant, row) entries of ``dist``, as (gap, row,
    time); the earlier one on a tie (the whole plan's argmin)."""
    if not dist.size:
        return best
    j, i = np.unravel_index(int(np.argmin(dist)), dist.shape)
    if best is not None and not dist[j, i] < best[0]:
        return best
    return float(dist[j, i]), int(i), float(t_d[j])


def clearance_report(problem: PlanningProblem, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                     base: np.ndarray, cmd: np.ndarray, tol_m: float = 1e-4,
                     steps: int = DENSE_STEPS) -> ClearanceReport:
    """Measure a plan's clearance (see :class:`ClearanceReport`) at ``steps`` (even) instants
    per interval; rows the task waives (the tool at its work) are left out."""
    scan = ClearanceScan(problem, steps, tol_m)
    scan.add(*dense_motion(problem.t_s, q, qd, qdd, base, cmd, steps), 0)
    return scan.report()


def obstacle_depth_m(o: Obstacle, points_world: np.ndarray) -> np.ndarray:
    """How deep (m) world points (K, 3) lie inside an obstacle: > 0 inside, <= 0 outside."""
    d = np.asarray(points_world, dtype=float) - np.asarray(o.center_m, dtype=float)
    shape = ObstacleShape(o.shape)
    if shape is ObstacleShape.SPHERE:
        return float(o.radius_m) - np.linalg.norm(d, axis=1)  # type: ignore[arg-type]
    if shape is ObstacleShape.CYLINDER:
        radial = float(o.radius_m) - np.linalg.norm(d[:, :2], axis=1)  # type: ignore[arg-type]
        return np.minimum(radial, 0.5 * float(o.height_m) - np.abs(d[:, 2]))  # type: ignore[arg-type]
    c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
    local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])
    return np.min(0.5 * np.asarray(o.size_m, dtype=float) - np.abs(local), axis=1)


def targets_in_obstacles(problem: PlanningProblem) -> Diagnostic | None:
    """Requested tool points so deep inside an obstacle that the arm behind the tool would be
    inside it too (deeper than the tool's collision spheres reach), with when and which."""
    if not (problem.collision.enabled and problem.environment.obstacles):
        return None
    model = clearance_model(problem.robot, ClearanceKey.of(problem))
    reach = max(model._tool_reach_m().values(), default=0.0)
    t = problem.t_s
    for j, o in enumerate(problem.environment.obstacles):
        depth = obstacle_depth_m(o, problem.positions_world_m)
        bad = depth > reach
        if np.any(bad):
            ts = t[bad]
            return Diagnostic(
                "in_collision", f"the path runs {depth.max():.3f} m deep into obstacle {j} "
                f"({ObstacleShape(o.shape).value}) at t = {ts[0]:.3f} .. {ts[-1]:.3f} s "
                f"({ts.size} samples), deeper than the tool reaches ({reach:.3f} m): the arm "
                "would be inside it", [float(x) for x in ts[:50]], float(depth.max()), reach)
    return None


def start_in_obstacles(problem: PlanningProblem) -> Diagnostic | None:
    """A fixed start (``start.base``, with ``start.joints`` if given) whose base or arm is
    inside an obstacle or closer to it than the clearance its rows keep, with which and how
    far: sample 0 is held there, so no plan can leave from it (without this check its solve
    failed on the limits, never naming the start). The tool's rows that the task waives at
    sample 0 (a print starting on a table) are left out, as the NLP leaves them."""
    start = problem.start
    if not (problem.collision.enabled and problem.environment.obstacles and start is not None
            and start.base_pose_world is not None):
        return None
    model = clearance_model(problem.robot, ClearanceKey.of(problem))
    if model.geometry is None:
        return None
    n = problem.robot.n_joints
    arm = start.q_rad is not None
    q = np.asarray(start.q_rad if arm else problem.robot.spec.q_nominal_rad, dtype=float)
    state = np.concatenate([q, np.zeros(n), np.asarray(start.base_pose_world, dtype=float)])
    margins = model.margins_m(problem)
    short = margins - model.distances_m(problem, state[None, :])[0]
    kinds = (RowKind.BASE_OBSTACLE, RowKind.OBSTACLE) if arm else (RowKind.BASE_OBSTACLE,)
    waived = model.task_contacts(problem)[0]
    bad = [(float(short[i]), i) for i, r in enumerate(model.rows)
           if r.kind in kinds and not waived[i] and short[i] > 1e-6]
    if not bad:
        return None
    depth, i = max(bad)
    row, margin = model.rows[i], float(margins[i])
    field = "start.base" if row.kind is RowKind.BASE_OBSTACLE else "start.joints"
    where = (f"inside obstacle {row.b} ({field}: {row.name(model.geometry)} "
             f"{depth - margin:.3f} m deep)" if depth > margin else
             f"{margin - depth:.3f} m from obstacle {row.b}, closer than its {margin:.3f} m "
             f"of clearance ({field}: {row.name(model.geometry)})")
    return Diagnostic("in_collision", f"the fixed start is {where}: no plan can leave from "
                      "there", [float(problem.t_s[0])], depth, 0.0)
