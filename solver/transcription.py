"""Direct transcription of a planning problem into a CasADi NLP (built once per structure).

Decision vector, ordered stage by stage so the KKT matrix is banded (which keeps MUMPS' fill
linear in N): ``[X_0, U_0, X_1, U_1, ..., U_{N-1}, X_N]`` with
``X_k = (q (n), qdot (n), x, y, phi)`` at ``t_k`` and ``U_k = (qddot (n), v, omega)`` held
constant on ``[t_k, t_{k+1})``.

Steps are exact for the zero-order-hold controls, so integrating the returned commands from the
first state reproduces every returned state (to the equality tolerance of the solve):
- arm: double integrator ``q+ = q + qdot h + qddot h^2 / 2``, ``qdot+ = qdot + qddot h``;
- base: the unicycle arc for constant (v, omega), written with ``sinc(omega h / 2)`` so it is
  smooth through omega = 0: the chord has length ``v h sinc(omega h / 2)`` along the mean
  heading ``phi + omega h / 2``. The nonholonomic constraint holds by construction.

The Hessian of the Lagrangian is block diagonal over the stages and the constraint Jacobian
block banded; both are assembled from per-stage SX derivatives (``_stage_derivatives``) mapped
over the stages, whose outputs are the matrices' nonzeros in CasADi's own order, and evaluate as
fast as an expanded SX graph (CasADi's own derivatives of the whole NLP took 0.6 s to build at
N = 100, and above 600 intervals, where the graph had to stay MX, evaluated 3-10x slower). What
does not depend on N (the stage symbols, their derivatives, the stage functions) is built once
per structure in a process (``_StageCache``), with the stage functions mapped over pieces of
every size a path is cut in (``_pieces``): a new sample count lays out indices and calls them
(bench/builds.py, collision rows on: 12000 samples 0.35 s, 20000 0.65 s, 100 samples 0.012 s).

Everything that varies between requests of one structure is a parameter (step lengths,
reference poses, weights) or a bound (limits, tolerances, a fixed start, the winding number of a
cyclic heading), so one built solver serves every request with the same sample count and modes.
"""

from __future__ import annotations

import bisect
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from typing import TypeVar

import casadi as ca
import numpy as np

from robots.frames import unicycle_step_sx
from robots.model import RobotModel
from solver.clearance import ClearanceKey, ClearanceModel
from solver.compiled import StageCompiler
from solver.corners import sharp_corners
from solver.metrics import shoulder_distances_m
from solver.problem import (
    SHOULDER_MARGIN_M,
    SINGULARITY_MARGIN,
    BetweenSamples,
    OrientationMode,
    PlanningProblem,
    TrackingMode,
    midpoint_references,
)

INF = float("inf")
T = TypeVar("T")

# The tracking tolerance at each interval's midpoint, as a multiple of the samples' own.
BETWEEN_SAMPLES_TOLERANCE_FACTOR = 2.0

# Only for CasADi's own derivatives (``block_derivatives=False``, the tests' reference).
EXPAND_MAX_INTERVALS = 600

# A warm start begins near the previous optimum with its multipliers: a small barrier and
# little push away from the bounds keep Ipopt there.
WARM_START_OPTIONS: dict[str, object] = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9,
    "ipopt.mu_init": 1e-6,
    # The inequality rows' slacks would otherwise be pushed 1e-3 inside their bounds (Ipopt's
    # default), a step off the previous plan that the first iterations spend undoing.
    "ipopt.warm_start_slack_bound_push": 1e-5,
}

# Refining a plan interpolated from a coarser grid: the start is near the optimum but has no
# multipliers, so Ipopt starts cold with a small barrier (11 instead of 97 iterations on the
# ellipse at N = 1600).
REFINE_OPTIONS: dict[str, object] = {"ipopt.mu_init": 1e-4}

START_OPTIONS: dict[str, dict[str, object]] = {
    "cold": {}, "warm": WARM_START_OPTIONS, "refine": REFINE_OPTIONS}

# Ipopt settings. Feasibility is demanded tightly (the dynamics must replay to 1e-9), while
# optimality only to 1e-5: the last digits of the cost are not worth ~10 iterations.
IPOPT_OPTIONS: dict[str, object] = {
    "print_time": False,
    "error_on_fail": False,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.linear_solver": "mumps",
    "ipopt.tol": 1e-5,
    "ipopt.constr_viol_tol": 1e-9,
    "ipopt.acceptable_tol": 1e-4,
    "ipopt.acceptable_constr_viol_tol": 1e-8,
    "ipopt.acceptable_iter": 10,
    # The cost is O(1) while the barrier terms of ~2000 bounds start at mu = 0.1: scaling the
    # cost up lets it steer from the first iterations (fewer iterations on the seed paths).
    "ipopt.obj_scaling_factor": 10.0,
    # MUMPS' permuting scaling (a weighted matching, once per solve: 7.0 of a warm solve's
    # ~58 ms at 100 samples) and the refinement step that every back-solve repeats buy
    # nothing here: the seed ellipse's layers take the same iterations without them, the
    # saved hard cases the same outcomes; warm 88 -> 76 ms, cold 396 -> 321 ms of Ipopt CPU
    # with collision rows (bench/SERVICE.md, "The price of an Ipopt iteration").
    "ipopt.mumps_permuting_scaling": 0,
    "ipopt.min_refinement_steps": 0,
    # MUMPS' approximate minimum fill ordering (AMF) instead of its automatic choice: the same
    # iterations, less fill on these block-banded KKT systems. 12000 samples (bench.long_jobs'
    # circle, collision off / on): the fine level's Ipopt 12.0 -> 9.8 s / 21.1 -> 16.2 s; at
    # 100 samples the automatic choice is AMF already (bench/README.md, "MUMPS' ordering on
    # long paths").
    "ipopt.mumps_pivot_order": 2,
}


# The shoulder term's weight against the wrist's and the elbow's: each is normalised to 1 at
# its singularity, but at the default weight the shoulder's alone moved nothing (the
# ellipse's wrist stayed 0.04 m from the shoulder's axis); ten times: 0.09 m, and the
# infinity symbol's arm no longer crosses the axis (0.08 m); warm re-plans 1 cm up 10 / 9
# iterations (11 / 9 without the shoulder's part).
SHOULDER_PENALTY_GAIN = 10.0


def _singularity_penalty(q: ca.SX, q_side: ca.SX, shoulder_m: ca.SX,
                         shoulder_side_m: ca.SX) -> ca.SX:
    """Sum over the elbow (q3) and wrist (q5) of (m - s sin q_j)^2 / m^2 where positive
    (1 at the singularity, 0 from |sin q_j| = m on), s the side of the singularity the
    posture reference ``q_side`` (the guess) is on: each sample is pushed off to its side;
    plus SHOULDER_PENALTY_GAIN (M - s d)^2 / M^2 where positive for the wrist's signed
    distance d (``shoulder_m``, m) from the shoulder's axis, s the side of the guess'
    (``shoulder_side_m``), M = SHOULDER_MARGIN_M.

    Why one-sided: an even penalty of sin q has its maximum, zero slope and negative
    curvature at the singularity, where the seed paths' guesses sit; on the infinity symbol
    (weight 0.1) Ipopt then regularised the Hessian at 111 of 144 iterations (10 of 49 at
    weight 0). This one is convex near the singularity: 15 of 46. The wrist takes the sign
    of the guess' sin q5 (0, a flat 1, only exactly at the singularity); the elbow only a
    guess at least m off it, since the guesses cross it at full stretch (the infinity's tops:
    pushed to the guess' sides there, its elbow came down to 0.006 instead of 0.11). The
    seed paths' guesses keep one side of the shoulder (the plans crossed it on their own)."""
    m, big_m = SINGULARITY_MARGIN, SHOULDER_MARGIN_M
    s_wrist, s_elbow = ca.sin(q_side[4]), ca.sin(q_side[2])
    side_wrist = ca.sign(s_wrist)
    side_elbow = ca.if_else(ca.fabs(s_elbow) >= m, ca.sign(s_elbow), 0)
    side_shoulder = ca.sign(shoulder_side_m)
    return ((ca.fmax(m - side_wrist * ca.sin(q[4]), 0) ** 2
             + ca.fmax(m - side_elbow * ca.sin(q[2]), 0) ** 2) / (m * m)
            + SHOULDER_PENALTY_GAIN * ca.fmax(big_m - side_shoulder * shoulder_m, 0) ** 2
            / (big_m * big_m))


def command_step_bounds(problem: PlanningProblem) -> np.ndarray:
    """The largest step (v m/s, omega rad/s) between successive base commands.

    A base driver ramps to each new command at its acceleration limit a, so a step dv sent
    as it is lags the planned path by dv^2 / (2 a); a turn-rate step lags the heading by
    dw^2 / (2 alpha), which moves the tool by up to the arm's reach times that. Bounding the
    steps keeps both within ``limits.base_ramp_error_m`` (inf: off): 0.063 m/s, 0.060 rad/s
    at 1 mm on the MiR. The returned stream (:mod:`solver.base_commands`) centres each ramp
    on its sample, so a ramping driver strays by dv^2 / (8 a) plus about a dt^2 / 8 for its
    50 Hz ticks in each channel, both at once at the tool: 0.47 mm on the seed triangle.
    Bounds for 1 mm at the tool by that account (0.08 m/s, 0.067 rad/s) do not plan
    robustness case 052 (a fixed start across the path on 0.59 s samples); 0.113 m/s and
    0.107 rad/s do, and stray 1.6 mm at the tool on the triangle.
    """
    lim = problem.limits
    assert lim is not None
    e = lim.base_ramp_error_m
    return np.array([np.sqrt(2.0 * lim.v_accel_max_m_s2 * e),
                     np.sqrt(2.0 * lim.omega_accel_max_rad_s2 * e / ramp_lever_m(problem))])


def ramp_lever_m(problem: PlanningProblem) -> float:
    """The farthest the tool can be from the base's origin (m, in the floor plane at most the
    arm's reach plus its mount's offset): a heading lag of d rad moves it by up to this x d."""
    return problem.robot.reach_bound_m() + float(np.hypot(*problem.robot.spec.mount_xyz_m[:2]))


# The joints a second plan holds off their singularity by bounds (solver.solve's
# _hold_margins): the elbow (q3), not the wrist (q5). Measured with bounds on every cold
# solve (bench/ROBUSTNESS.md): the wrist's too cost 15 % more iterations on the robustness
# suite for 4 more plans at the margin, and where a guess's wrist is clear but the path
# wants it singular (the infinity symbol from its wrist_2 ~ -0.3 guess) its solve failed.
# The wrist is the guess's to keep clear (the clear-wrist seeds) and the cost term's.
MARGIN_BOUND_JOINTS = (2,)


def singularity_margin_bounds(q_side_rad: np.ndarray, q_lo_rad: np.ndarray,
                              q_hi_rad: np.ndarray, joints: tuple[int, ...] = MARGIN_BOUND_JOINTS
                              ) -> tuple[np.ndarray, np.ndarray]:
    """Joint bounds (N+1, n) rad that keep ``joints`` (a UR arm's elbow 2, wrist 4, whose
    sines vanish at its singularities) at least the margin off their singularities
    (|sin q| >= SINGULARITY_MARGIN) on the side the posture ``q_side_rad`` (N+1, n), the
    solve's start, takes at each sample where it is that clear: the interval
    [k pi + a, (k + 1) pi - a], a = asin(margin), holding it, within the limits.

    Why bounds besides the cost term: the term is bounded (1 a sample at the singularity), so
    a plan may cross a singularity its start keeps clear of, for little cost: the seed
    triangle's elbow went through sin q3 = 0 twice, from a guess at |sin q3| >= 0.75, for 1 %
    of the cost (9.653 against 9.744 held off it). Samples where the start is within the
    margin (a guess stretched to a far target) keep only the term, and so does a joint whose
    start crosses its singularity (clear samples on both sides: bounds would pin where the
    plan crosses)."""
    a = float(np.arcsin(SINGULARITY_MARGIN))
    lo, hi = q_lo_rad.copy(), q_hi_rad.copy()
    for j in joints:
        q = q_side_rad[:, j]
        s = np.sin(q)
        clear = np.abs(s) >= SINGULARITY_MARGIN
        if np.any(s[clear] > 0) and np.any(s[clear] < 0):
            continue
        k = np.floor(q / np.pi)
        # Never past the start itself (rounding at the margin) nor beyond the limits; a start
        # outside the limits (a warm plan of wider ones) whose interval misses them: none.
        new_lo = np.maximum(lo[:, j], np.minimum(k * np.pi + a, q))
        new_hi = np.minimum(hi[:, j], np.maximum((k + 1) * np.pi - a, q))
        held = clear & (new_lo <= new_hi)
        lo[held, j], hi[held, j] = new_lo[held], new_hi[held]
    return lo, hi


# How far (rad) past the margin bound a plan's elbow must go for a second plan: not for the
# last digits of a plan that the cost term left at the margin.
MARGIN_SLACK_RAD = 0.01


def elbow_enters_margin(q_side_rad: np.ndarray, q_rad: np.ndarray) -> bool:
    """Whether the plan's joints ``q_rad`` (N+1, n) bring a bounded joint (the elbow) within
    the singularity margin (by more than MARGIN_SLACK_RAD), or across, at a sample where the
    start ``q_side_rad`` keeps it clear on one side: where :func:`singularity_margin_bounds`
    would bind."""
    lo, hi = singularity_margin_bounds(q_side_rad, np.full_like(q_side_rad, -INF),
                                       np.full_like(q_side_rad, INF))
    return bool(np.any(q_rad < lo - MARGIN_SLACK_RAD) or np.any(q_rad > hi + MARGIN_SLACK_RAD))


def shoulder_margin_bounds(kin: RobotModel, q_side_rad: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Bounds (N+1,) each, m, on the shoulder's rows (:meth:`RobotModel.shoulder_distance_sx`,
    signed) that keep the wrist at least SHOULDER_MARGIN_M off the shoulder's axis on the
    side the posture ``q_side_rad`` (N+1, n), the solve's start, takes at each sample where it
    is that clear; free elsewhere, and everywhere when the start itself crosses the axis
    (clear samples on both sides), as :func:`singularity_margin_bounds` does for the elbow."""
    d = shoulder_distances_m(kin, q_side_rad)
    lo, hi = np.full(d.size, -INF), np.full(d.size, INF)
    clear = np.abs(d) >= SHOULDER_MARGIN_M
    if np.any(d[clear] > 0) and np.any(d[clear] < 0):
        return lo, hi
    lo[clear & (d > 0)] = SHOULDER_MARGIN_M
    hi[clear & (d < 0)] = -SHOULDER_MARGIN_M
    return lo, hi


def shoulder_enters_margin(kin: RobotModel, q_side_rad: np.ndarray, q_rad: np.ndarray
                           ) -> bool:
    """Whether the plan's joints ``q_rad`` (N+1, n) bring the wrist within the shoulder's
    margin (by more than 1 mm), or across its axis, at a sample where the start
    ``q_side_rad`` keeps it clear on one side: where :func:`shoulder_margin_bounds` would
    bind."""
    lo, hi = shoulder_margin_bounds(kin, q_side_rad)
    d = shoulder_distances_m(kin, q_rad)
    return bool(np.any(d < lo - 1e-3) or np.any(d > hi + 1e-3))


@dataclass(frozen=True)
class _BlockEntries:
    """A sparse derivative's entries, each a value local to its column's block.

    Block k < N holds the columns of ``(X_k, U_k)``, block N those of ``X_N``. ``vals`` is an
    SX column of candidate values, a function of one block's ``inputs`` and of ``shared``;
    entry i sits at (``rows[i]``, ``cols[i]``) with the value ``vals[loc[i]]`` of its column's
    block. Entries met more than once at one position are summed in the order given here.
    """

    inputs: list[ca.SX]
    shared: list[ca.SX]
    vals: ca.SX
    rows: np.ndarray
    cols: np.ndarray
    loc: np.ndarray


class _Values:
    """Candidate values of a derivative's entries: SX columns, indexed in the order added."""

    def __init__(self) -> None:
        self._parts: list[ca.SX] = []
        self._n = 0

    def add(self, v: ca.SX) -> np.ndarray:
        """Adds the entries of the SX vector ``v`` (a row is taken as a column: the nonzeros
        of a single-row block, one clearance group's midpoint row, come as one); their
        indices."""
        first = self._n
        self._parts.append(ca.vec(v))
        self._n += int(v.numel())
        return np.arange(first, self._n)

    def sx(self) -> ca.SX:
        return ca.vertcat(*self._parts)


class _EntryList:
    """Collects a derivative's entries (see :class:`_BlockEntries`)."""

    def __init__(self) -> None:
        self._rows: list[np.ndarray] = []
        self._cols: list[np.ndarray] = []
        self._loc: list[np.ndarray] = []

    def add(self, rows: np.ndarray, cols: np.ndarray, loc: np.ndarray | int) -> None:
        """Entries at (rows, cols), ravelled alike, with the values ``loc``: one index for
        them all, or one per entry (ravelled the same way)."""
        rows, cols = np.asarray(rows).ravel(), np.asarray(cols).ravel()
        self._rows.append(rows)
        self._cols.append(cols)
        self._loc.append(np.full(rows.size, loc) if np.ndim(loc) == 0
                         else np.asarray(loc).ravel())

    def build(self, vals: ca.SX, inputs: list[ca.SX], shared: list[ca.SX]) -> _BlockEntries:
        return _BlockEntries(inputs, shared, vals, np.concatenate(self._rows),
                             np.concatenate(self._cols), np.concatenate(self._loc))


@dataclass(frozen=True)
class _Local:
    """Entries of one kind in a stage block: rows from the first row of their kind in the
    block, columns from the block's first, and their values' indices."""

    rows: np.ndarray
    cols: np.ndarray
    loc: np.ndarray

    @staticmethod
    def of(m: ca.SX, values: _Values) -> _Local:
        """The nonzeros of the SX matrix ``m``, added to ``values``."""
        r, c = (np.array(v, dtype=np.int64) for v in m.sparsity().get_triplet())
        return _Local(r, c, values.add(m.nz[:]))


@dataclass(frozen=True)
class _HessianStage:
    """The Hessian's stage-level part (any sample count): candidate values, the symbols they
    read besides the stage's, and the entries of a stage block, the last node's and the
    jerk term's values (c of the previous and next pair, and their negatives)."""

    vals: ca.SX
    sigma: ca.SX
    lam_tr: ca.SX
    lam_dyn: ca.SX
    lam_mid: ca.SX
    h_prev: ca.SX
    h_next: ca.SX
    jerk_wt: ca.SX
    stage: _Local
    last: _Local
    jerk: tuple[int, int, int, int]


@dataclass(frozen=True)
class _JacobianStage:
    """The Jacobian's stage-level part (any sample count): candidate values, the step before
    a block (``h_prev``), the entries of the node rows, defects and midpoint rows in their
    stage, the index of 1 / h_prev and those of the constants +1 and -1."""

    vals: ca.SX
    h_prev: ca.SX
    node: _Local | None
    dyn: _Local
    mid: _Local | None
    inv_h: int
    plus: int
    minus: int


class _StageCache:
    """What a transcription builds whatever its sample count (the stage symbols, their
    derivatives, the stage functions), kept per structure less N and robot, so that a new
    sample count of a known structure only lays out its indices (the SX work: 0.3 s with
    collision rows)."""

    # Structures kept (least recently used dropped), as many as a Planner keeps NLPs; one
    # takes 5-7 MiB (measured with collision rows, an obstacle and between-sample rows), one
    # of long paths about 3 MiB more for its mapped pieces (the long job's circle, both modes
    # after 1200-20000 samples: 7.8 -> 13.8 MiB retained for the two).
    SIZE = 16
    _entries: OrderedDict[tuple[object, ...], _StageCache] = OrderedDict()

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot  # held, so that its id is not reused while this lives
        self.items: dict[tuple[object, ...], object] = {}

    @classmethod
    def of(cls, key: StructureKey, robot: RobotModel) -> _StageCache:
        # The stage functions do not depend on the sample count or the jerk term's presence.
        k = (replace(key, n_intervals=0, jerk=False), id(robot))
        hit = cls._entries.get(k)
        if hit is None:
            hit = cls._entries[k] = cls(robot)
            while len(cls._entries) > cls.SIZE:
                cls._entries.popitem(last=False)
        cls._entries.move_to_end(k)
        return hit

    @classmethod
    def clear(cls) -> None:
        cls._entries.clear()

    def get(self, k: tuple[object, ...], make: Callable[[], T]) -> T:
        if k not in self.items:
            self.items[k] = make()
        return self.items[k]  # type: ignore[return-value]


# Stage functions are mapped over pieces of successive stages: whole chunks of this many, then
# the rest's binary digits (``_pieces``), each size's mapped function kept in the stage cache.
# CasADi builds a new mapped function's patterns nonzero by nonzero (about 60 ns each, inputs
# and outputs), which every new sample count paid in full for its stage counts (0.4 s of a 1.2 s
# build at 12000 samples with collision rows, the cost's maps 0.08 s at 20000).
MAP_CHUNK = 512


def _pieces(n: int) -> list[int]:
    """The sizes n successive stages are mapped in: whole chunks of MAP_CHUNK, then the
    rest's binary digits, largest first (no size new to a later sample count)."""
    full, rest = divmod(n, MAP_CHUNK)
    return [MAP_CHUNK] * full + [1 << b for b in range(rest.bit_length() - 1, -1, -1)
                                 if rest >> b & 1]


def _mapped(f: ca.Function, n: int, n_shared: int = 0) -> ca.Function:
    """``f`` over n stages; its last ``n_shared`` inputs are passed once for all of them.

    Given one column to a plain map, they would be repeated n times first: a pattern of n
    copies, 0.1 s for the Hessian's 52 shared parameters at 12000 samples."""
    k = f.n_in()
    return f.map(f"map{n}_{f.name()}", "serial", n, list(range(k - n_shared, k)), [])


def _map_of(f: ca.Function, n: int, n_shared: int, column: bool) -> ca.Function:
    """``f`` over n stages (see :func:`_mapped`); with ``column`` its outputs stacked stage by
    stage into one column within the function, so that a build reshapes no chunk (0.06 s at
    20000 samples with collision rows)."""
    if n == 1:
        return f
    mapped = _mapped(f, n, n_shared)
    if not column:
        return mapped
    x = [ca.MX.sym(mapped.name_in(i), mapped.sparsity_in(i)) for i in range(mapped.n_in())]
    return ca.Function(f"col_{mapped.name()}", x, [ca.vec(mapped.call(x)[0])])


# An MX argument of n stages: one matrix of n columns, or the columns of several side by side.
Columns = ca.MX | tuple[ca.MX, ...]


@dataclass(frozen=True)
class _From:
    """The columns of ``arg`` from column ``first`` on, as an argument of stages."""

    arg: Columns
    first: int


Arg = Columns | _From


def _block_values(vals: ca.SX, loc: np.ndarray, nz: np.ndarray) -> ca.SX:
    """One block's nonzeros: ``vals[loc[i]]`` summed into nonzero ``nz[i]``, in order."""
    if nz[-1] + 1 == nz.size:  # no position met twice
        return vals[loc.tolist()]
    terms: list[ca.SX | None] = [None] * (int(nz[-1]) + 1)
    for k, i in zip(nz.tolist(), loc.tolist(), strict=True):
        t = terms[k]
        terms[k] = vals[i] if t is None else t + vals[i]
    return ca.vertcat(*terms)


@dataclass(frozen=True)
class StructureKey:
    """What decides the NLP's structure; requests that share it share one built solver."""

    robot: str
    n_intervals: int
    orientation: OrientationMode
    tracking: TrackingMode
    cyclic: bool
    clearance: ClearanceKey = ClearanceKey()
    between_samples: bool = False  # exact tracking at each interval's midpoint too
    # The jerk term (weights.jerk > 0): it couples successive controls in the Hessian, entries
    # that at weight 0 would only be zeros for MUMPS to factorise.
    jerk: bool = False
    # The shoulder singularity measure as a row at every node (free unless a second plan
    # holds its margin: solver.solve._hold_margins); never from a request alone.
    shoulder_rows: bool = False

    @staticmethod
    def of(problem: PlanningProblem) -> StructureKey:
        assert problem.orientation is not None
        return StructureKey(problem.robot.name, problem.n_intervals, problem.orientation,
                            problem.tracking.mode, bool(problem.cyclic),
                            ClearanceKey.of(problem),
                            problem.tracking.between_samples is BetweenSamples.ON,
                            problem.weights.jerk > 0)


@dataclass(frozen=True)
class _StageSymbols:
    """The SX pieces of one stage that the block derivatives are built from.

    ``node_rows``: the constraint rows at a node (tracking in exact mode, the shoulder's
    measure with ``shoulder_rows``, then clearance), a function of the state; ``mid_rows``:
    the rows at the interval's midpoint state (tracking against the request's interpolant
    there, then clearance), a function of the state, control and step; the first
    ``n_mid_curved`` of them keep their curvature.
    """

    xs: ca.SX
    us: ca.SX
    hs: ca.SX
    p_ref: ca.SX
    R9: ca.SX
    qref: ca.SX
    node_wt: ca.SX
    wts: ca.SX
    ori_scale: ca.SX
    obs: ca.SX
    p_mid: ca.SX
    R9_mid: ca.SX
    node_cost: ca.SX
    ctrl_cost: ca.SX
    track: list[ca.SX]
    mid_rows: ca.SX
    n_mid_curved: int
    step: ca.Function


@dataclass(frozen=True)
class _NLPSymbols:
    """The MX decision vector, its stage views and the parameters of the whole NLP."""

    w: ca.MX
    Xs: ca.MX  # nx x (N+1)
    Us: ca.MX  # nu x N
    h: ca.MX
    P_ref: ca.MX
    R_refs: ca.MX
    wts: ca.MX
    Q_ref: ca.MX
    node_wt: ca.MX
    ori_scale: ca.MX
    obs: ca.MX
    P_mid: ca.MX  # 3 x N: the reference at each interval's midpoint (linear interpolant)
    R_mid: ca.MX  # 9 x N: the reference rotation there (slerp), column-major
    jerk_wt: ca.MX  # Weights.jerk
    p: ca.MX


class Transcription:
    """The NLP of one :class:`StructureKey`, with index maps to fill bounds and read results.

    ``start`` picks how its solves begin (Ipopt options fixed at build): ``"cold"`` from an
    initial guess, ``"warm"`` from a previous plan with its multipliers, ``"refine"`` from a
    coarser plan resampled onto this grid (see ``START_OPTIONS``). ``block_derivatives=False``
    leaves the derivatives to CasADi (slower; kept as the reference the block ones are tested
    against).
    """

    def __init__(self, key: StructureKey, robot: RobotModel, start: str = "cold",
                 callback_factory: Callable[[int, int, int], ca.Callback] | None = None,
                 block_derivatives: bool = True, compiler: StageCompiler | None = None
                 ) -> None:
        t0 = time.perf_counter()
        # Compiled stage functions have no derivatives of their own: only the block path,
        # which supplies every derivative itself, can use them.
        self._compiler = compiler if block_derivatives else None
        self.stage_keys: list[tuple[str, str]] = []  # (name, digest) for compiler.ready
        self.compiled = self._compiler is not None and self._compiler.enabled
        if robot.name != key.robot:
            raise ValueError(f"the key is of robot {key.robot!r}, the model of {robot.name!r}")
        self.key = key
        self.clearance = ClearanceModel(robot, key.clearance)
        self._layout(robot.model.nq, key.n_intervals)
        self._cache = _StageCache.of(key, robot)
        # Each MX argument's split into the columns of the pieces its stages are mapped in,
        # by the part split and its offsets: made once a build (see _columns).
        self._splits: dict[tuple[int, tuple[int, ...]], tuple[ca.MX, list[ca.MX]]] = {}
        st = self._cache.get(("symbols",), lambda: self._stage_symbols(robot))
        sym = self._nlp_symbols()
        cost = self._cost(st, sym)
        g_all = self._constraints(st, sym)
        nlp = {"x": sym.w, "p": sym.p, "f": cost, "g": g_all}
        opts: dict[str, object] = dict(IPOPT_OPTIONS)
        if block_derivatives:
            # Derivatives assembled from per-stage SX blocks (see _stage_derivatives): they
            # build in a fraction of a second at any N and evaluate as fast as expanded SX.
            hess, jac = self._stage_derivatives(st, sym, g_all)
            # no_nlp_grad: the Lagrangian's gradient only feeds lam_p, which nothing reads,
            # and the compiled stage functions could not give it.
            opts.update({"hess_lag": hess, "jac_g": jac, "grad_f": self._gradient(st, sym, cost),
                         "expand": False, "no_nlp_grad": True, "calc_lam_p": False})
        else:
            # Expanded to SX, function evaluations are 2-4x cheaper but the build grows with
            # N (0.9 s at N = 100, 2 s at 400); above this size the MX graph's fast build wins.
            opts.setdefault("expand", self.N <= EXPAND_MAX_INTERVALS)
        opts.update(START_OPTIONS[start])  # how the solves of this instance begin
        self.n_p = int(sym.p.shape[0])
        self.callback = None
        if callback_factory is not None:
            self.callback = callback_factory(self.n_w, self.n_g, self.n_p)
            opts.update({"iteration_callback": self.callback, "iteration_callback_step": 1})
        self.solver = ca.nlpsol("mmplan", "ipopt", nlp, opts)
        del self._splits
        self.build_time_s = time.perf_counter() - t0

    def _stage(self, f: ca.Function, name_signature: tuple[str, bytes]
               ) -> tuple[ca.Function, str | None]:
        """A stage function as it will be evaluated: compiled when the compiler has it, with
        the compiled library's digest (None: ``f`` itself). ``name_signature``: f's key in
        the stage cache, where its digest is kept too, per compiler and flags (serializing
        the stage functions for it took 0.05 s a build at 12000 samples)."""
        if self._compiler is None or not self._compiler.enabled:
            self.compiled = False
            return f, None
        compiler = self._compiler
        key = self._cache.get(("digest", *name_signature, compiler.settings.cc,
                               *compiler.settings.flags), lambda: compiler.digest(f))
        self.stage_keys.append((f.name(), key))
        out = self._compiler.function(f, key)
        self.compiled = self.compiled and out is not f
        return out, (key if out is not f else None)

    def _stage_function(self, name: str, inputs: list[ca.SX], shared: list[ca.SX],
                        out: Callable[[], ca.SX], compile_: bool, signature: bytes
                        ) -> tuple[ca.Function, tuple[str, bytes, str | None]]:
        """The SX function ``out()`` of ``inputs`` and ``shared`` as it will be evaluated,
        kept in the stage cache by ``name`` and ``signature`` (what tells functions of one
        name apart), with its key for mapped functions (name, signature, compiled library)."""
        f = self._cache.get(("function", name, signature),
                            lambda: ca.Function(name, [*inputs, *shared], [out()]))
        library = None
        if compile_:
            f, library = self._stage(f, (name, signature))
        return f, (name, signature, library)

    def _mapped_call(self, name: str, inputs: list[tuple[ca.SX, Arg]],
                     shared: list[tuple[ca.SX, ca.MX]], out: Callable[[], ca.SX], n: int,
                     compile_: bool = True, signature: bytes = b"",
                     column: bool = False) -> list[ca.MX]:
        """``out()`` of one stage over n stages, each SX input of ``inputs`` fed by its
        argument's n columns in turn, each of ``shared`` by its argument once: the outputs of
        the pieces it is mapped in (``_mapped_runs``), side by side, or with ``column`` each
        a column of its stages' outputs stacked stage by stage.

        Empty inputs (no clearance parameters, no midpoint rows) are left out: an empty
        argument cost a mapped call 15 ms at 12000 samples.
        """
        inputs = [(x, a) for x, a in inputs if x.numel()]
        shared = [(x, a) for x, a in shared if x.numel()]
        f, key = self._stage_function(name, [x for x, _ in inputs], [x for x, _ in shared],
                                      out, compile_, signature)
        return self._mapped_runs([(f, key, n)], [a for _, a in inputs],
                                 [a for _, a in shared], column)

    def _mapped_runs(self, runs: list[tuple[ca.Function, tuple[object, ...], int]],
                     args: list[Arg], fixed: list[ca.MX], column: bool) -> list[ca.MX]:
        """Runs of successive stages, each of its own function (with its key from
        ``_stage_function``) over its count of stages, fed by the columns of ``args`` in
        turn (together all of them) and by ``fixed`` once: the outputs piece by piece.

        Each run is mapped in the pieces of :func:`_pieces`, by mapped functions kept in the
        stage cache per function and size: a new sample count maps no new function. Every
        argument is split once into the pieces' columns (slices one by one took 0.19 s at
        12000 samples, 0.14 s at 20000)."""
        calls = [(f, key, size) for f, key, n in runs for size in _pieces(n)]
        offsets = np.cumsum([0, *(size for _, _, size in calls)]).tolist()
        columns = [self._columns(a, offsets) for a in args]
        out: list[ca.MX] = []
        for i, (f, key, size) in enumerate(calls):
            g = self._cache.get(("map", *key, size, column),
                                partial(_map_of, f, size, len(fixed), column))
            out.append(g(*[c[i] for c in columns], *fixed))
        return out

    def _columns(self, arg: Arg, offsets: list[int]) -> list[ca.MX]:
        """The columns ``offsets[i]:offsets[i + 1]`` of ``arg`` (counted from its first),
        each part of it split once a build at those offsets (a piece across two parts is
        their pieces side by side; columns past the last offset are left out)."""
        if isinstance(arg, _From):
            offsets = [o + arg.first for o in offsets]
            arg = arg.arg
        parts = arg if isinstance(arg, tuple) else (arg,)
        out: list[list[ca.MX]] = [[] for _ in offsets[:-1]]
        start = 0
        for part in parts:
            end = start + part.size2()
            if offsets[0] < end and start < offsets[-1]:
                cuts = sorted({start, end, *(o for o in offsets if start < o < end)})
                k = (id(part), tuple(cuts))
                if k not in self._splits:  # the part too, so that its id stays its own
                    self._splits[k] = (part, ca.horzsplit(part, [c - start for c in cuts])
                                       if len(cuts) > 2 else [part])
                for c0, piece in zip(cuts[:-1], self._splits[k][1], strict=True):
                    if offsets[0] <= c0 < offsets[-1]:
                        out[bisect.bisect_right(offsets, c0) - 1].append(piece)
            start = end
        assert start >= offsets[-1], "the argument has a column for every stage"
        return [p[0] if len(p) == 1 else ca.horzcat(*p) for p in out]

    def _layout(self, n: int, N: int) -> None:
        """Sizes and where each stage's states and controls sit in the decision vector."""
        self.n = n
        self.nx = 2 * n + 3
        self.nu = n + 2
        self.N = N
        stride = self.nx + self.nu
        self.n_w = (N + 1) * self.nx + N * self.nu
        self._x_start = np.arange(N + 1) * stride
        self._u_start = np.arange(N) * stride + self.nx
        self.has_ori = self.key.orientation is not OrientationMode.FREE
        self.exact = self.key.tracking is TrackingMode.EXACT
        self.between = self.exact and self.key.between_samples

    def _stage_symbols(self, kin: RobotModel) -> _StageSymbols:
        """The SX functions of one stage, inlined at every stage (see :class:`_StageSymbols`)."""
        n = self.n
        xs = ca.SX.sym("x", self.nx)
        us = ca.SX.sym("u", self.nu)
        hs = ca.SX.sym("h")
        q, qd, pose = xs[:n], xs[n:2 * n], xs[2 * n:]
        qdd, v, om = us[:n], us[n], us[n + 1]
        x_next = ca.vertcat(q + qd * hs + 0.5 * qdd * hs * hs, qd + qdd * hs,
                            unicycle_step_sx(pose, v, om, hs))
        step = ca.Function("step", [xs, us, hs], [x_next])

        p_ref = ca.SX.sym("p_ref", 3)
        R9 = ca.SX.sym("R9", 9)
        ep, eo = self._tracking_errors(kin, xs, p_ref, R9)
        wts_s = ca.SX.sym("wts", 6)
        qref_s = ca.SX.sym("qref", n)
        nw_s = ca.SX.sym("nw")
        os_s = ca.SX.sym("os")
        obs = ca.SX.sym("obs", self.clearance.n_nlp_par)
        node_cost = wts_s[4] * nw_s * ca.sumsqr(xs[:n] - qref_s)
        node_cost += wts_s[5] * nw_s * _singularity_penalty(
            xs[:n], qref_s, kin.shoulder_distance_sx(xs[:n]), kin.shoulder_distance_sx(qref_s))
        if not self.exact:
            node_cost += wts_s[2] * nw_s * (ca.sumsqr(ep) + os_s * eo)
        ctrl_cost = hs * (wts_s[0] * ca.sumsqr(us[:n])
                          + wts_s[1] * (us[n] ** 2 + wts_s[3] * us[n + 1] ** 2))
        track = ([ep, eo] if self.has_ori else [ep]) if self.exact else []
        half = 0.5 * hs
        x_mid = ca.vertcat(q + qd * half + 0.5 * qdd * half * half, qd + qdd * half,
                           unicycle_step_sx(pose, v, om, half))
        p_mid = ca.SX.sym("p_mid", 3)
        R9_mid = ca.SX.sym("R9_mid", 9)
        mid: list[ca.SX] = []
        if self.between:
            ep_m, eo_m = self._tracking_errors(kin, x_mid, p_mid, R9_mid)
            mid = [ep_m, eo_m] if self.has_ori else [ep_m]
        n_mid_curved = sum(int(m.numel()) for m in mid)
        if self.key.shoulder_rows:  # before the clearance rows: it keeps its curvature
            track.append(kin.shoulder_distance_sx(q))
        if self.clearance.n_nlp_rows:
            clr = self.clearance.nlp_function()
            track.append(clr(xs, obs))
            mid.append(clr(x_mid, obs))
        mid_rows = ca.vertcat(*mid) if mid else ca.SX(0, 1)
        return _StageSymbols(xs, us, hs, p_ref, R9, qref_s, nw_s, wts_s, os_s, obs, p_mid,
                             R9_mid, node_cost, ctrl_cost, track, mid_rows, n_mid_curved, step)

    def _tracking_errors(self, kin: RobotModel, x: ca.SX, p_ref: ca.SX, R9: ca.SX
                         ) -> tuple[ca.SX, ca.SX]:
        """Position error (3, m, world) and orientation error of the end effector at state x."""
        n = self.n
        pose = x[2 * n:]
        p_base, R_base = kin.fk_base(x[:n])
        c, s = ca.cos(pose[2]), ca.sin(pose[2])
        Rz = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
        p_world = ca.vertcat(pose[0], pose[1], 0) + Rz @ p_base
        R_world = Rz @ R_base
        R_ref = ca.reshape(R9, 3, 3)
        if self.key.orientation is OrientationMode.FULL:
            # 3 - tr(Rd^T R) = 2 (1 - cos angle): zero only at the target, no 180-degree twin.
            eo = 3.0 - ca.sum1(ca.sum2(R_ref * R_world))
        elif self.key.orientation is OrientationMode.TOOL_AXIS:
            eo = 1.0 - ca.dot(R_ref[:, 2], R_world[:, 2])
        else:
            eo = ca.SX(0)
        return p_world - p_ref, eo

    def _nlp_symbols(self) -> _NLPSymbols:
        """The decision vector and parameters.

        MX with mapped SX stage functions: the graph does not grow with N, so the NLP builds
        in a fraction of a second at any sample count, while each stage still evaluates as
        SX. Its derivatives are assembled from stage blocks too (``_stage_derivatives``).
        """
        N, n, stride = self.N, self.n, self.nx + self.nu
        w = ca.MX.sym("w", self.n_w)
        W = ca.reshape(w[:N * stride], stride, N)
        Xs = ca.horzcat(W[:self.nx, :], w[N * stride:])
        Us = W[self.nx:, :]
        h = ca.MX.sym("h", 1, N)
        P_ref = ca.MX.sym("P_ref", 3, N + 1)
        R_refs = ca.MX.sym("R_ref", 9, N + 1)
        wts = ca.MX.sym("weights", 6)  # w1, w2, w3, c, posture, singularity
        Q_ref = ca.MX.sym("Q_ref", n, N + 1)  # posture reference per node
        node_wt = ca.MX.sym("node_wt", 1, N + 1)  # trapezoid weights of the nodes, seconds
        ori_scale = ca.MX.sym("ori_scale")  # m^2 per unit of e_ori in the weighted cost
        obs = ca.MX.sym("clearance", self.clearance.n_nlp_par)
        mid_n = N if self.between else 0
        P_mid = ca.MX.sym("P_mid", 3, mid_n)
        R_mid = ca.MX.sym("R_mid", 9, mid_n if self.has_ori else 0)
        jerk_wt = ca.MX.sym("jerk_wt")
        p = ca.vertcat(ca.vec(h), ca.vec(P_ref),
                       ca.vec(R_refs) if self.has_ori else ca.MX(0, 1), wts, ca.vec(node_wt),
                       ori_scale, ca.vec(Q_ref), obs, ca.vec(P_mid), ca.vec(R_mid), jerk_wt)
        # The rotations of a free orientation and the midpoints' references without
        # between-sample rows are not parameters: no stage function reads them.
        return _NLPSymbols(w, Xs, Us, h, P_ref, R_refs, wts, Q_ref, node_wt, ori_scale, obs,
                           P_mid, R_mid, jerk_wt, p)

    def _stage_cost_inputs(self, st: _StageSymbols, sym: _NLPSymbols
                           ) -> tuple[list[tuple[ca.SX, ca.MX]], list[tuple[ca.SX, ca.MX]],
                                      list[tuple[ca.SX, ca.MX]], list[tuple[ca.SX, ca.MX]]]:
        """The node cost's per-node and shared inputs, then the control cost's."""
        refs = [(st.p_ref, sym.P_ref)] + ([(st.R9, sym.R_refs)] if self.has_ori else [])
        return ([(st.xs, sym.Xs), *refs, (st.qref, sym.Q_ref), (st.node_wt, sym.node_wt)],
                [(st.wts, sym.wts), (st.ori_scale, sym.ori_scale)],
                [(st.us, sym.Us), (st.hs, sym.h)], [(st.wts, sym.wts)])

    def _jerk_differences(self, sym: _NLPSymbols, pairs: np.ndarray) -> ca.MX:
        """(n, M) the arm's acceleration change over each pair (k, k+1) of ``pairs``."""
        a = sym.Us[:self.n, :]
        return a[:, pairs[:, 1].tolist()] - a[:, pairs[:, 0].tolist()]

    def _cost(self, st: _StageSymbols, sym: _NLPSymbols) -> ca.MX:
        N = self.N
        node_in, node_shared, ctrl_in, ctrl_shared = self._stage_cost_inputs(st, sym)
        # Not compiled: CasADi's own derivatives (block_derivatives=False) read them.
        # Each cost's pieces side by side, summed as one row (the sum's order is the NLP's).
        node = ca.horzcat(*self._mapped_call("node_cost", node_in, node_shared,
                                             lambda: st.node_cost, N + 1, compile_=False))
        ctrl = ca.horzcat(*self._mapped_call("ctrl_cost", ctrl_in, ctrl_shared,
                                             lambda: st.ctrl_cost, N, compile_=False))
        cost = ca.sum2(node) + ca.sum2(ctrl)
        pairs = self._jerk_pairs()
        if pairs.size:
            diff = self._jerk_differences(sym, pairs)
            cost += sym.jerk_wt * ca.sum2(ca.sum1(diff * diff) * self._jerk_scale(sym.h, pairs))
        return cost

    def _gradient(self, st: _StageSymbols, sym: _NLPSymbols, cost: ca.MX) -> ca.Function:
        """The cost and its gradient in the decision vector, from each stage cost's SX
        gradient (in its state or its control) and the jerk term's differences: CasADi's own
        reverse mode through the mapped cost took 32 ms a call at 12000 samples and 0.1 s of
        the build."""
        N, n = self.N, self.n
        node_in, node_shared, _, _ = self._stage_cost_inputs(st, sym)
        pairs = self._jerk_pairs()
        jerk_in: list[tuple[ca.SX, Arg]] = []
        if pairs.size:
            # d/da_k of jerk_wt sum_m s_m |a_m1 - a_m0|^2: +2 jerk_wt s_m d_m where k = m1,
            # -2 jerk_wt s_m d_m where k = m0, gathered by a constant incidence matrix.
            scaled = self._jerk_differences(sym, pairs) * ca.repmat(
                self._jerk_scale(sym.h, pairs), n, 1)
            m = np.arange(pairs.shape[0])
            incidence = ca.DM.triplet(m.tolist() * 2, pairs[:, 1].tolist() + pairs[:, 0].tolist(),
                                      ca.DM([1.0] * m.size + [-1.0] * m.size), pairs.shape[0], N)
            jerk_in = [(ca.SX.sym("g_jerk", n), 2.0 * sym.jerk_wt * ca.mtimes(scaled, incidence))]

        def stage_gradient() -> ca.SX:
            """(X_k, U_k)'s part of the gradient, its accelerations' with the jerk term's."""
            g_u = ca.gradient(st.ctrl_cost, st.us)
            if jerk_in:
                g_u = ca.vertcat(g_u[:n] + jerk_in[0][0], g_u[n:])
            return ca.vertcat(ca.gradient(st.node_cost, st.xs), g_u)

        # Stage k's part in its place in the decision vector (the nodes' inputs: N of N + 1
        # columns), then the last node's.
        stages = self._mapped_call(
            "cost_grad", [(st.xs, sym.Xs), (st.us, sym.Us), (st.hs, sym.h), *node_in[1:],
                          *jerk_in], node_shared, stage_gradient, N,
            signature=b"jerk" if jerk_in else b"", column=True)
        last = self._mapped_call("node_cost_grad", [(x, _From(a, N)) for x, a in node_in],
                                 node_shared, lambda: ca.gradient(st.node_cost, st.xs), 1)
        grad = ca.vertcat(*stages, *last)
        return ca.Function("nlp_grad_f", [sym.w, sym.p], [cost, grad], ["x", "p"],
                           ["f", "grad_f_x"])

    def _jerk_pairs(self) -> np.ndarray:
        """(M, 2) the successive intervals (k, k+1) whose acceleration change is penalised;
        a cyclic plan's last and first too (the motion goes on); none without the term."""
        N = self.N
        if N < 2 or not self.key.jerk:
            return np.zeros((0, 2), dtype=int)
        pairs = [(k, k + 1) for k in range(N - 1)]
        if self.key.cyclic and N > 2:
            pairs.append((N - 1, 0))
        return np.array(pairs, dtype=int)

    @staticmethod
    def _jerk_scale(h: ca.MX, pairs: np.ndarray) -> ca.MX:
        """1 / h_mid per pair: (delta qdd / h_mid)^2 h_mid is the jerk integral over h_mid."""
        return 2.0 / (h[:, pairs[:, 0].tolist()] + h[:, pairs[:, 1].tolist()])

    def _constraints(self, st: _StageSymbols, sym: _NLPSymbols) -> ca.MX:
        """All constraints in blocks, with the index maps ``g_*`` that bounds() fills."""
        N, n, nx = self.N, self.n, self.nx
        Xs, Us = sym.Xs, sym.Us
        g: list[ca.MX] = []
        rows = 0
        self.g_pos = np.zeros((N + 1, 3), dtype=int) - 1
        self.g_ori = np.zeros(N + 1, dtype=int) - 1
        self.g_clr = np.zeros((N + 1, 0), dtype=int)
        self.g_sh = np.zeros(0, dtype=int)
        n_node = sum(int(t.numel()) for t in st.track)
        self._g_node0, self._n_node = rows, n_node
        if n_node:
            refs = [(st.p_ref, sym.P_ref)] + ([(st.R9, sym.R_refs)] if self.has_ori else [])
            g += self._mapped_call("node_g", [(st.xs, Xs), *refs], [(st.obs, sym.obs)],
                                   lambda: ca.vertcat(*st.track), N + 1, column=True)
            base = rows + np.arange(N + 1)[:, None] * n_node
            n_tr = (4 if self.has_ori else 3) if self.exact else 0
            if self.exact:
                self.g_pos = base + np.arange(3)[None, :]
                if self.has_ori:
                    self.g_ori = base[:, 0] + 3
            if self.key.shoulder_rows:
                self.g_sh = base[:, 0] + n_tr
                n_tr += 1
            self.g_clr = base + n_tr + np.arange(self.clearance.n_nlp_rows)[None, :]
            rows += n_node * (N + 1)
        x_next_s = ca.SX.sym("x_next", nx)
        # Defects divided by the step length (rates, not increments): with fine time grids the
        # raw increments couple accelerations to positions by h^2 / 2 only, and Ipopt's
        # steps degenerate (650 samples over 14 s took 500+ iterations before this).
        # The states' inputs: N of their N + 1 columns, X_{k+1} from the second on.
        g += self._mapped_call(
            "defect", [(st.xs, Xs), (st.us, Us), (st.hs, sym.h), (x_next_s, _From(Xs, 1))],
            [], lambda: (x_next_s - st.step(st.xs, st.us, st.hs)) / st.hs, N, column=True)
        self.g_dyn = rows + np.arange(N)[:, None] * nx + np.arange(nx)[None, :]
        rows += nx * N
        n_mid = int(st.mid_rows.numel())
        self.g_mid = np.zeros((N, 0), dtype=int)
        self.g_mid_pos = np.zeros((N, 0), dtype=int)
        self.g_mid_ori = np.zeros(0, dtype=int)
        self.g_mid_clr = np.zeros((N, 0), dtype=int)
        if n_mid:
            refs = ([(st.p_mid, sym.P_mid)]
                    + ([(st.R9_mid, sym.R_mid)] if self.has_ori else [])) if self.between else []
            g += self._mapped_call(
                "mid_g", [(st.xs, Xs), (st.us, Us), (st.hs, sym.h), *refs],
                [(st.obs, sym.obs)], lambda: st.mid_rows, N, column=True)
            self.g_mid = rows + np.arange(N)[:, None] * n_mid + np.arange(n_mid)[None, :]
            if self.between:
                self.g_mid_pos = self.g_mid[:, :3]
                if self.has_ori:
                    self.g_mid_ori = self.g_mid[:, 3]
            self.g_mid_clr = self.g_mid[:, st.n_mid_curved:]
            rows += n_mid * N
        # Base accelerations on successive commands (bounds scale with time).
        self.g_acc = np.zeros((max(N - 1, 0), 2), dtype=int)
        if N >= 2:
            g.append(ca.vec(Us[n:, 1:] - Us[n:, :-1]))
            self.g_acc = rows + np.arange(N - 1)[:, None] * 2 + np.arange(2)[None, :]
            rows += 2 * (N - 1)
        self.g_cyc = np.zeros(0, dtype=int)
        self.g_acc_wrap = np.zeros(0, dtype=int)
        if self.key.cyclic:
            g.append(Xs[:, N] - Xs[:, 0])
            self.g_cyc = np.arange(rows, rows + nx)
            rows += nx
            g.append(Us[n:, 0] - Us[n:, N - 1])
            self.g_acc_wrap = np.arange(rows, rows + 2)
            rows += 2
        self.n_g = rows
        return ca.vertcat(*g)

    def _stage_derivatives(self, st: _StageSymbols, sym: _NLPSymbols, g_all: ca.MX
                           ) -> tuple[ca.Function, ca.Function]:
        """Hessian of the Lagrangian and constraint Jacobian, assembled from stage blocks.

        The decision vector is ``[z_0, ..., z_{N-1}, X_N]`` with ``z_k = (X_k, U_k)``. Every
        nonlinear term (node and control costs, node rows at node k, the step and the
        midpoint rows of interval k) depends on one ``z_k`` only (the defect is linear in
        ``X_{k+1}``), so the Hessian is block diagonal but for the jerk term's couplings of
        successive controls, and the Jacobian block banded. Every nonzero of either is a value
        of its column's block (``_BlockEntries``), computed by SX functions mapped over the
        blocks in the matrix's own order (``_assemble``). Exact, not an approximation: a test
        compares both with CasADi's own derivatives.
        """
        return self._hessian(st, sym), self._jacobian(st, sym, g_all)

    def _block_inputs(self, s: _StageSymbols, sym: _NLPSymbols, h_prev: ca.SX,
                      h_next: ca.SX | None = None) -> list[tuple[ca.SX, Columns]]:
        """A block's SX inputs with their MX arguments (N+1 columns, block k's in column k):
        state, control, step, ``h_prev`` the step before the block's interval (block 0: the
        last one, the cyclic wrap's), ``h_next`` the one after (block N-1: the first one), the
        node's reference and the interval's midpoint references.

        Block N has no control, interval or midpoint: zeros, or the last step (its values
        read none of them, and nothing divides by zero), beside the others' columns (not
        concatenated with them: 7 ms each at 20000 samples). References no row reads (rotations
        of a free orientation, midpoints without between-sample rows) are left out: a
        constant placeholder passed to a mapped function cost its call 60-75 ms at 12000
        samples.
        """
        N, h = self.N, sym.h
        last = h[:, N - 1]
        pairs: list[tuple[ca.SX, Columns]] = [
            (s.xs, sym.Xs), (s.us, (sym.Us, ca.MX.zeros(self.nu, 1))),
            (s.hs, ca.horzcat(h, last)), (h_prev, ca.horzcat(last, h))]
        if h_next is not None:
            pairs.append((h_next, ca.horzcat(h[:, 1:], h[:, 0], last)))
        pairs.append((s.p_ref, sym.P_ref))
        if self.has_ori:
            pairs.append((s.R9, sym.R_refs))
        if self.between:
            pairs.append((s.p_mid, (sym.P_mid, ca.MX.zeros(3, 1))))
            if self.has_ori:
                pairs.append((s.R9_mid, (sym.R_mid, ca.MX.zeros(9, 1))))
        return pairs

    def _assemble(self, name: str, n_rows: int, e: _BlockEntries, args: list[Columns],
                  shared: list[ca.MX]) -> ca.MX:
        """The n_rows x n_w matrix of ``e``, its nonzeros computed in CasADi's column-major
        order; ``args`` (N+1 columns, block k's in column k) and ``shared`` feed ``e.inputs``
        and ``e.shared``.

        Sorted by column, then row, the entries fall into the blocks in turn. Successive
        blocks with the same values in the same places (all but the first and the last two,
        on a long path) share one SX function mapped over them, whose outputs are then the
        matrix's nonzeros as they stand: CasADi is handed neither a permutation of them nor a
        pattern to sort (at 12000 samples with collision rows, the permutation and the sort
        took 0.8 s of a 1.7 s build).
        """
        N, stride = self.N, self.nx + self.nu
        key = e.cols.astype(np.int64, copy=False) * n_rows + e.rows
        order = np.argsort(key, kind="stable")
        key, loc = key[order], e.loc[order]
        starts = np.searchsorted(key, np.arange(N + 2) * stride * n_rows)  # of each block
        counts = np.diff(starts)
        assert counts.all(), "every block has entries (its defect's or its node's)"
        new = key[1:] != key[:-1]
        rel: np.ndarray | None = None  # each entry's nonzero in its block, if not its place
        if new.all():
            row, per_col = e.rows[order], np.bincount(e.cols, minlength=self.n_w)
        else:  # positions met twice (one interval, cyclic): summed
            first_of = np.concatenate([[True], new])
            out = np.cumsum(first_of) - 1
            col, row = np.divmod(key[first_of], n_rows)
            per_col = np.bincount(col, minlength=self.n_w)
            rel = out - np.repeat(out[starts[:-1]], counts)
        # The pattern in CasADi's compressed form (sizes, column offsets, rows), read through
        # a memoryview of one int64 array: from two lists it took 0.1 s more at 20000 samples
        # with collision rows (their Python ints alone 120 MB of fresh memory), from numpy
        # arrays 20x as long.
        sp = ca.Sparsity.compressed(memoryview(np.concatenate(
            [[n_rows, self.n_w, 0], np.cumsum(per_col), row], dtype=np.int64)))
        # Runs of blocks: of one size, each matching the one before place by place (same
        # value, same nonzero); sizes compared first, then the entries, a row per block.
        first: list[int] = []
        size_change = [0, *(np.flatnonzero(counts[1:] != counts[:-1]) + 1).tolist(), N + 1]
        for g0, g1 in zip(size_change[:-1], size_change[1:], strict=True):
            span = slice(starts[g0], starts[g1])
            blocks = loc[span].reshape(g1 - g0, counts[g0])
            differ = (blocks[1:] != blocks[:-1]).any(axis=1)
            if rel is not None:
                nz = rel[span].reshape(g1 - g0, counts[g0])
                differ |= (nz[1:] != nz[:-1]).any(axis=1)
            first += [g0, *(g0 + 1 + np.flatnonzero(differ)).tolist()]
        keep = [i for i, x in enumerate(e.inputs) if x.numel()]  # see _mapped_call
        keep_shared = [i for i, x in enumerate(e.shared) if x.numel()]
        runs: list[tuple[ca.Function, tuple[object, ...], int]] = []
        for i, (b0, b1) in enumerate(zip(first, [*first[1:], N + 1], strict=True)):
            e0, e1 = starts[b0], starts[b0 + 1]
            block_loc = loc[e0:e1]
            block_nz = np.arange(e1 - e0) if rel is None else rel[e0:e1]
            # Single blocks compiled too: left to CasADi's SX machine, the first and last ones
            # took a cold ellipse's Jacobian / Hessian evaluations from 36 / 20 to 45 / 28 ms.
            f, key = self._stage_function(
                f"{name}_{i}", [e.inputs[k] for k in keep], [e.shared[k] for k in keep_shared],
                partial(_block_values, e.vals, block_loc, block_nz), True,
                block_loc.tobytes() + block_nz.tobytes())
            runs.append((f, key, b1 - b0))
        # One concatenation of every run's pieces (per run, then of the runs: 0.1 s more at
        # 20000 samples with collision rows).
        parts = self._mapped_runs(runs, [args[k] for k in keep], [shared[k] for k in keep_shared],
                                  column=True)
        return ca.sparsity_cast(ca.vertcat(*parts), sp)

    def _lambda_blocks(self, lam_g: ca.MX, n_node: int, n_mid: int
                       ) -> tuple[ca.MX, ca.MX, ca.MX]:
        """The multipliers of the node rows (n_node x N+1), defects and midpoint rows."""
        N, nx = self.N, self.nx
        t0 = self._g_node0
        Lt = ca.reshape(lam_g[t0:t0 + n_node * (N + 1)], n_node, N + 1)
        d0 = int(self.g_dyn[0, 0])
        Ld = ca.reshape(lam_g[d0:d0 + nx * N], nx, N)
        m0 = int(self.g_mid[0, 0]) if n_mid else 0
        Lm = ca.reshape(lam_g[m0:m0 + n_mid * N], n_mid, N)
        return Lt, Ld, Lm

    def _hessian(self, s: _StageSymbols, sym: _NLPSymbols) -> ca.Function:
        """The Lagrangian's Hessian: the stage blocks', the last node's and the jerk term's
        entries (see ``_hessian_stage``, ``_jerk_entries``)."""
        nx, N = self.nx, self.N
        hs_ = self._cache.get(("hessian",), lambda: self._hessian_stage(s))
        e = _EntryList()
        # First the jerk term's entries, then the blocks': where they meet (the accelerations'
        # diagonal) the sum is the blocks' value plus the jerk's, as CasADi's sum of the two
        # matrices was, to the last bit.
        self._jerk_entries(e, hs_.jerk)
        x0 = self._x_start
        st = hs_.stage
        e.add(x0[:N, None] + st.rows[None, :], x0[:N, None] + st.cols[None, :],
              np.tile(st.loc, N))
        e.add(x0[N] + hs_.last.rows, x0[N] + hs_.last.cols, hs_.last.loc)
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", self.n_g)
        n_node, n_mid = int(hs_.lam_tr.numel()), int(hs_.lam_mid.numel())
        Lt, Ld, Lm = self._lambda_blocks(lam_g, n_node, n_mid)
        inputs = [*self._block_inputs(s, sym, hs_.h_prev, hs_.h_next), (s.qref, sym.Q_ref),
                  (s.node_wt, sym.node_wt), (hs_.lam_tr, Lt),
                  (hs_.lam_dyn, (Ld, ca.MX.zeros(nx, 1))),
                  (hs_.lam_mid, (Lm, ca.MX.zeros(n_mid, 1)))]
        entries = e.build(hs_.vals, [x for x, _ in inputs],
                          [s.wts, s.ori_scale, s.obs, hs_.sigma, hs_.jerk_wt])
        H = self._assemble("hess", self.n_w, entries, [a for _, a in inputs],
                           [sym.wts, sym.ori_scale, sym.obs, lam_f, sym.jerk_wt])
        return ca.Function("nlp_hess_l", [sym.w, sym.p, lam_f, lam_g], [H],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])

    def _hessian_stage(self, s: _StageSymbols) -> _HessianStage:
        """The Hessian's stage blocks, of the clearance rows only their soft minima's
        curvature.

        The rows' own second derivatives through the forward kinematics of every sphere cost
        40x the rest of the Hessian (ellipse, 100 samples: 1.15 s against 0.03 s over 38
        iterations) and are left out; the node rows' soft minima's
        (``ClearanceModel.softmin_curvature``, positive semidefinite) cost about one Jacobian
        evaluation and cut the iterations where rows bind (task06 of bench/collision.py: 118
        -> 36). The tracking rows keep their curvature.
        """
        nx = self.nx
        xs, us, hs = s.xs, s.us, s.hs
        z = ca.vertcat(xs, us)
        node = ca.vertcat(*s.track) if s.track else ca.SX(0, 1)
        n_node, n_mid = int(node.numel()), int(s.mid_rows.numel())
        n_curved = n_node - self.clearance.n_nlp_rows  # tracking (and shoulder) rows: curved
        defect = -s.step(xs, us, hs) / hs  # the stage's nonlinear part of (X_{k+1} - step) / h
        sigma = ca.SX.sym("sigma")
        lam_tr = ca.SX.sym("lam_tr", n_node)
        lam_dyn = ca.SX.sym("lam_dyn", nx)
        lam_mid = ca.SX.sym("lam_mid", n_mid)
        tracked = (ca.dot(lam_tr[:n_curved], node[:n_curved]) if n_curved else ca.SX(0))
        L_stage = sigma * (s.node_cost + s.ctrl_cost) + tracked + ca.dot(lam_dyn, defect)
        if s.n_mid_curved:
            k = s.n_mid_curved
            L_stage += ca.dot(lam_mid[:k], s.mid_rows[:k])
        L_last = sigma * s.node_cost + tracked
        H_stage = ca.hessian(L_stage, z)[0]
        H_last = ca.hessian(L_last, xs)[0]
        # The node rows' soft minima's own curvature (see ClearanceModel), not the midpoint
        # rows': the midpoint state depends on every variable of the stage, and its term
        # filled the stage block (seed infinity: 4483 -> 18739 Hessian entries). Measured
        # idle, bench/collision.py: node and midpoint terms 1.90x on the seed paths, 1.65x
        # on the ten tasks; node term alone 1.33x and 1.65x.
        if self.clearance.n_nlp_rows:
            c = self.clearance
            H_stage += c.softmin_curvature(xs, s.obs, lam_tr[n_curved:], z)
            H_last += c.softmin_curvature(xs, s.obs, lam_tr[n_curved:], xs)
        h_prev, h_next = ca.SX.sym("h_prev"), ca.SX.sym("h_next")
        jerk_wt = ca.SX.sym("jerk_wt")
        values = _Values()
        # The jerk term's c of the pair before the block's interval and of the one after
        # (see _jerk_entries), then their negatives.
        c_prev = 2.0 * sigma * jerk_wt * (2.0 / (h_prev + hs))
        c_next = 2.0 * sigma * jerk_wt * (2.0 / (hs + h_next))
        jerk = values.add(ca.vertcat(c_prev, c_next, -c_prev, -c_next))
        stage = _Local.of(ca.triu(H_stage), values)
        last = _Local.of(ca.triu(H_last), values)
        return _HessianStage(values.sx(), sigma, lam_tr, lam_dyn, lam_mid, h_prev, h_next,
                             jerk_wt, stage, last, (int(jerk[0]), int(jerk[1]), int(jerk[2]),
                                                    int(jerk[3])))

    def _jerk_entries(self, e: _EntryList, jerk: tuple[int, int, int, int]) -> None:
        """Upper triangle of the jerk term's Hessian: it couples successive intervals, so it
        lies off the stage blocks; it depends on the parameters only (the term is quadratic).

        Pair (a, b) adds c to both accelerations' diagonals and -c between them, with
        c = 2 sigma jerk_wt / h_mid (``_jerk_scale``): in block a the c of its interval and the
        next, in block b that of the previous and its own (``jerk``: the indices of c before,
        c after and their negatives).
        """
        pairs = self._jerk_pairs()
        if not pairs.size:
            return
        l_prev, l_next, l_off_prev, l_off_next = jerk
        j = np.arange(self.n)[None, :]
        a0 = self._u_start[pairs[:, 0]][:, None] + j
        a1 = self._u_start[pairs[:, 1]][:, None] + j
        e.add(a0, a0, l_next)
        e.add(a1, a1, l_prev)
        # Off the diagonal, in the later control's column: b's (its previous c), except for a
        # cyclic plan's wrap (N-1, 0), which lies in a's (its next c).
        wrap = (pairs[:, 1] < pairs[:, 0])[:, None] & np.ones(self.n, dtype=bool)
        e.add(np.minimum(a0, a1), np.maximum(a0, a1), np.where(wrap, l_off_next, l_off_prev))

    def _jacobian(self, s: _StageSymbols, sym: _NLPSymbols, g_all: ca.MX) -> ca.Function:
        """The constraints' Jacobian: the stage Jacobians of the node rows, the defects and the
        midpoint rows, the defects' 1 / h in the next state and the linear rows' constants."""
        nx, N = self.nx, self.N
        js = self._cache.get(("jacobian",), lambda: self._jacobian_stage(s))
        x0 = self._x_start
        e = _EntryList()
        if js.node is not None:
            first_row = self._g_node0 + np.arange(N + 1)[:, None] * self._n_node
            e.add(first_row + js.node.rows[None, :], x0[:, None] + js.node.cols[None, :],
                  np.tile(js.node.loc, N + 1))  # node k's rows: contiguous
        e.add(self.g_dyn[:, :1] + js.dyn.rows[None, :], x0[:N, None] + js.dyn.cols[None, :],
              np.tile(js.dyn.loc, N))
        # d defect_k / d X_{k+1} = I / h_k: in block k+1, whose previous step h_k is.
        e.add(self.g_dyn, x0[1:, None] + np.arange(nx)[None, :], js.inv_h)
        if js.mid is not None:
            e.add(self.g_mid[:, :1] + js.mid.rows[None, :], x0[:N, None] + js.mid.cols[None, :],
                  np.tile(js.mid.loc, N))
        const_r, const_c, const_v = self._linear_entries()
        if const_r.size:
            # With one interval, a cyclic path's U_0 - U_{N-1} meets U_0 twice: summed.
            e.add(const_r, const_c, np.where(const_v > 0, js.plus, js.minus))
        inputs = self._block_inputs(s, sym, js.h_prev)
        entries = e.build(js.vals, [x for x, _ in inputs], [s.obs])
        J = self._assemble("jac", self.n_g, entries, [a for _, a in inputs], [sym.obs])
        return ca.Function("nlp_jac_g", [sym.w, sym.p], [g_all, J],
                           ["x", "p"], ["g", "jac_g_x"])

    def _jacobian_stage(self, s: _StageSymbols) -> _JacobianStage:
        """The stage Jacobians of the node rows (in the state), the defects' nonlinear part
        and the midpoint rows (in the state and control), and the constant entries' values."""
        xs, us, hs = s.xs, s.us, s.hs
        h_prev = ca.SX.sym("h_prev")
        z = ca.vertcat(xs, us)
        node = ca.vertcat(*s.track) if s.track else ca.SX(0, 1)
        values = _Values()
        j_node = _Local.of(ca.jacobian(node, xs), values) if node.numel() else None
        j_dyn = _Local.of(ca.jacobian(-s.step(xs, us, hs) / hs, z), values)
        j_mid = _Local.of(ca.jacobian(s.mid_rows, z), values) if s.mid_rows.numel() else None
        inv_h = values.add(1.0 / h_prev)
        plus, minus = values.add(ca.SX(ca.DM([1.0, -1.0])))
        return _JacobianStage(values.sx(), h_prev, j_node, j_dyn, j_mid, int(inv_h[0]),
                              int(plus), int(minus))

    def _linear_entries(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows, columns and values of the linear constraints' constant Jacobian entries."""
        N, n, nx = self.N, self.n, self.nx
        const_r: list[np.ndarray] = []
        const_c: list[np.ndarray] = []
        const_v: list[np.ndarray] = []

        def linear(r_: np.ndarray, c_: np.ndarray, v_: float) -> None:
            const_r.append(np.asarray(r_).ravel())
            const_c.append(np.asarray(c_).ravel())
            const_v.append(np.full(np.asarray(r_).size, v_))

        if N >= 2:
            base_u = self._u_start[:, None] + n + np.arange(2)[None, :]
            linear(self.g_acc, base_u[:-1], -1.0)
            linear(self.g_acc, base_u[1:], 1.0)
        if self.key.cyclic:
            linear(self.g_cyc, self._x_start[N] + np.arange(nx), 1.0)
            linear(self.g_cyc, self._x_start[0] + np.arange(nx), -1.0)
            linear(self.g_acc_wrap, self._u_start[0] + n + np.arange(2), 1.0)
            linear(self.g_acc_wrap, self._u_start[N - 1] + n + np.arange(2), -1.0)
        if not const_r:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0)
        return np.concatenate(const_r), np.concatenate(const_c), np.concatenate(const_v)

    # ---- packing -----------------------------------------------------------------------------
    def pack(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Decision vector from states (N+1, nx) and controls (N, nu)."""
        w = np.empty(self.n_w)
        for k, i in enumerate(self._x_start):
            w[i:i + self.nx] = X[k]
        for k, i in enumerate(self._u_start):
            w[i:i + self.nu] = U[k]
        return w

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = np.asarray(w).ravel()
        X = np.stack([w[i:i + self.nx] for i in self._x_start])
        U = np.stack([w[i:i + self.nu] for i in self._u_start])
        return X, U

    # ---- per-request numbers -----------------------------------------------------------------
    def parameters(self, problem: PlanningProblem, q_posture: np.ndarray) -> np.ndarray:
        """Parameter vector; ``q_posture`` (N+1, n) is the posture the cost pulls towards."""
        t = problem.t_s
        h = np.diff(t)
        node_wt = np.zeros(t.size)
        node_wt[:-1] += 0.5 * h
        node_wt[1:] += 0.5 * h
        wt = problem.weights
        tol_rad = np.radians(problem.tracking.orientation_tolerance_deg)
        ori_scale = (problem.tracking.position_tolerance_m / tol_rad) ** 2
        parts = [h, problem.positions_world_m.T.ravel(order="F")]
        if self.has_ori:
            R = problem.target_rotations()  # (N+1, 3, 3); column-major vec per node
            parts.append(np.stack([Rk.ravel(order="F") for Rk in R], axis=1).ravel(order="F"))
        parts += [np.array([wt.smoothness, wt.base_motion, wt.tracking, wt.base_turn_m2,
                            wt.posture, wt.singularity]),
                  node_wt, np.array([ori_scale]), np.asarray(q_posture, dtype=float).ravel(),
                  self.clearance.nlp_parameters(problem)
                  if self.clearance.n_nlp_par else np.zeros(0)]
        if self.between:
            p_mid, R_mid = midpoint_references(problem)
            parts.append(p_mid.ravel())  # node by node: column-major of 3 x N
            if self.has_ori:
                parts.append(np.stack([Rk.ravel(order="F") for Rk in R_mid]).ravel())
        parts.append(np.array([wt.jerk]))
        return np.concatenate(parts)

    def bounds(self, problem: PlanningProblem, winding: int,
               q_side_rad: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """lbx, ubx, lbg, ubg for one request (limits, tolerances, start, boundary, winding);
        with ``q_side_rad`` (N+1, n), the elbow held off its singularity on that posture's
        side where it is clear of it (:func:`singularity_margin_bounds`; a second plan's), and
        with the shoulder's rows the wrist off the shoulder's axis likewise
        (:func:`shoulder_margin_bounds`)."""
        n, N = self.n, self.N
        lim = problem.limits
        assert lim is not None
        h = np.diff(problem.t_s)
        x_lo = np.concatenate([lim.q_min_rad, -np.asarray(lim.qdot_max_rad_s), [-INF] * 3])
        x_hi = np.concatenate([lim.q_max_rad, lim.qdot_max_rad_s, [INF] * 3])
        u_lo = np.concatenate([-np.asarray(lim.qddot_max_rad_s2),
                               [-lim.v_backward_max_m_s, -lim.omega_max_rad_s]])
        u_hi = np.concatenate([lim.qddot_max_rad_s2, [lim.v_forward_max_m_s, lim.omega_max_rad_s]])
        X_lo = np.tile(x_lo, (N + 1, 1))
        X_hi = np.tile(x_hi, (N + 1, 1))
        if q_side_rad is not None:
            X_lo[:, :n], X_hi[:, :n] = singularity_margin_bounds(q_side_rad, X_lo[:, :n],
                                                                 X_hi[:, :n])
        U_lo = np.tile(u_lo, (N, 1))
        U_hi = np.tile(u_hi, (N, 1))
        if not problem.cyclic and problem.boundary.value == "rest":
            for k in (0, N):
                X_lo[k, n:2 * n] = 0.0
                X_hi[k, n:2 * n] = 0.0
            for k in (0, N - 1):
                U_lo[k, n:] = 0.0
                U_hi[k, n:] = 0.0
        if problem.start is not None:
            if problem.start.q_rad is not None:
                X_lo[0, :n] = X_hi[0, :n] = problem.start.q_rad
            if problem.start.base_pose_world is not None:
                X_lo[0, 2 * n:] = X_hi[0, 2 * n:] = problem.start.base_pose_world
        lbx, ubx = self.pack(X_lo, U_lo), self.pack(X_hi, U_hi)

        lbg = np.zeros(self.n_g)
        ubg = np.zeros(self.n_g)
        if self.key.tracking is TrackingMode.EXACT:
            # A box inside the tolerance ball converges far better than the ball itself.
            box = problem.tracking.position_tolerance_m / np.sqrt(3.0)
            lbg[self.g_pos.ravel()] = -box
            ubg[self.g_pos.ravel()] = box
            if self.has_ori:
                # 0.5 % inside the user's tolerance so Ipopt's own tolerances (1e-8 on the
                # cosine, ~1e-4 relative in angle near 0.5 deg) never push it over.
                tol = 0.995 * np.radians(problem.tracking.orientation_tolerance_deg)
                bound = (2.0 * (1.0 - np.cos(tol)) if self.key.orientation is OrientationMode.FULL
                         else 1.0 - np.cos(tol))
                lbg[self.g_ori] = -INF
                ubg[self.g_ori] = bound
        free = ~problem.tracked_mask  # a run-up or run-out: no tracking rows there
        if self.key.tracking is TrackingMode.EXACT and free.any():
            lbg[self.g_pos[free].ravel()], ubg[self.g_pos[free].ravel()] = -INF, INF
            if self.has_ori:
                lbg[self.g_ori[free]], ubg[self.g_ori[free]] = -INF, INF
        if self.between:
            # Between samples, twice the tolerance: the motion may round a corner that the
            # request's piecewise-linear interpolant turns at a sample (the triangle's corners
            # plan at the samples' own tolerance nowhere near its 0.2 s samples).
            wide = BETWEEN_SAMPLES_TOLERANCE_FACTOR
            box = wide * problem.tracking.position_tolerance_m / np.sqrt(3.0)
            lbg[self.g_mid_pos], ubg[self.g_mid_pos] = -box, box
            if self.has_ori:
                tol = 0.995 * wide * np.radians(problem.tracking.orientation_tolerance_deg)
                lbg[self.g_mid_ori] = -INF
                ubg[self.g_mid_ori] = (2.0 * (1.0 - np.cos(tol))
                                       if self.key.orientation is OrientationMode.FULL
                                       else 1.0 - np.cos(tol))
            off_path = ~problem.followed_mask  # a free knot lies on the interpolant
            mid_free = off_path[:-1] | off_path[1:]
            # Next to a corner the tool cannot round (solver.corners) the samples alone hold
            # the position; the orientation is held there as elsewhere.
            corner = mid_free | sharp_corners(problem).interval_mask(N)
            lbg[self.g_mid_pos[corner].ravel()] = -INF
            ubg[self.g_mid_pos[corner].ravel()] = INF
            if self.has_ori:
                ubg[self.g_mid_ori[mid_free]] = INF
        if self.key.shoulder_rows:
            lbg[self.g_sh], ubg[self.g_sh] = -INF, INF
            if q_side_rad is not None:
                lbg[self.g_sh], ubg[self.g_sh] = shoulder_margin_bounds(problem.robot,
                                                                        q_side_rad)
        if self.clearance.n_nlp_rows:
            nodes, mids = self.clearance.lower_bounds(problem)
            lbg[self.g_clr] = nodes
            ubg[self.g_clr] = INF
            lbg[self.g_mid_clr] = mids
            ubg[self.g_mid_clr] = INF
        step = command_step_bounds(problem)
        if N >= 2:
            # A step ramped at the limit takes |du| / a, centred on its sample: within the
            # shorter interval beside it, ramps never overlap (solver/base_commands.py) on an
            # uneven grid either (samples inserted between others; on an even one this is
            # the mean step's bound).
            h_side = np.minimum(h[:-1], h[1:])
            a = np.array([lim.v_accel_max_m_s2, lim.omega_accel_max_rad_s2])
            lbg[self.g_acc] = -np.minimum(h_side[:, None] * a, step)
            ubg[self.g_acc] = np.minimum(h_side[:, None] * a, step)
        if self.key.cyclic:
            offset = np.zeros(self.nx)
            offset[-1] = 2.0 * np.pi * winding
            lbg[self.g_cyc] = offset
            ubg[self.g_cyc] = offset
            a = np.array([lim.v_accel_max_m_s2, lim.omega_accel_max_rad_s2])
            hw = min(h[0], h[-1])
            lbg[self.g_acc_wrap] = -np.minimum(hw * a, step)
            ubg[self.g_acc_wrap] = np.minimum(hw * a, step)
        return lbx, ubx, lbg, ubg
