"""The solve: named strategies over one budget, each attempt recorded in the result.

``plan(problem)`` is the entry point; a :class:`Planner` holds the per-process cache of built
NLPs (one per :class:`StructureKey` and way of starting), so repeated request shapes skip the
build. The strategies, in the order they are tried (see :class:`~solver.result.Strategy`):

1. ``warm``: from a given plan's primal and dual values;
2. ``coarse_to_fine`` for long trajectories: the path on every few samples first (planned by
   the planner itself, so a very long path descends several levels), then all samples from
   that plan, resampled exactly;
3. the cold initial guesses (``follow``, ``line``, ``park``, ``follow_tool_yaw``) in turn;
4. last resorts when every guess failed: the path without the singularity term,
   coarse-to-fine from every other sample for a shorter path, and for a cyclic one the open
   path's plan closed into a loop;
5. ``singularity_margins``: a plan whose elbow came within its margin where its start kept it
   clear, planned again from that start with the margin as bounds there;
6. ``knots`` (``tracking.knots`` auto, the default): where a plan's held accelerations
   chatter, free knots (untracked samples of the interpolant) at those intervals' midpoints
   and the plan refined onto them from itself, kept if it chatters less, strays no further
   between samples and passes no closer to a singularity;
7. ``between_samples`` (``tracking.between_samples`` auto, the default): where a plan strays
   beyond twice the tolerance between samples, samples inserted on the request's interpolant
   and the plan refined onto them from itself, round after round, each kept unless it fails
   or passes closer to a singularity (the result's ``problem`` has the inserted samples).

The :class:`~solver.budget.Budget` owns the clock: sub-plans get a share of what is left and
their NLP builds are not charged to it. The figures behind the caps and shares are in
:mod:`solver.tuning`.
"""

from __future__ import annotations

import dataclasses
import time
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from robots.frames import laps, matrix_to_quat_xyzw
from robots.model import RobotModel
from solver.budget import Budget, Progress, StopCallback
from solver.clearance import (
    binding_clearance,
    clearance_report,
    start_in_obstacles,
    targets_in_obstacles,
    worst_shortfall_m,
)
from solver.coarse import coarse_indices, from_coarse_plan
from solver.compiled import StageCompiler, default_compiler
from solver.explain import (
    binding_limits,
    command_steps,
    failure_hints,
    plan_advisories,
    ramp_bound_steps,
    unreachable_targets,
)
from solver.guess import guess_strategies, initial_guess
from solver.metrics import (
    DenseMetrics,
    chattering_intervals,
    check_plan,
    compute_metrics,
    dense_metrics,
    ee_poses_world,
)
from solver.problem import (
    SHOULDER_MARGIN_M,
    SINGULARITY_MARGIN,
    BetweenSamples,
    Boundary,
    Knots,
    PlanningProblem,
    TrackingMode,
)
from solver.result import (
    Attempt,
    Diagnostic,
    PlanResult,
    Status,
    Strategy,
    Trajectory,
    WarmStart,
    status_from_ipopt,
)
from solver.subdivide import (
    inserted,
    inserted_as,
    inserted_at,
    midpoint_times,
    parts_for,
    split_times,
)
from solver.transcription import (
    BETWEEN_SAMPLES_TOLERANCE_FACTOR,
    StructureKey,
    Transcription,
    command_step_bounds,
    elbow_enters_margin,
    shoulder_enters_margin,
)
from solver.tuning import TUNING, Repair, Tuning

_FAILURE_WHY = {
    Status.INFEASIBLE: "no plan satisfies the limits and tolerances",
    Status.MAX_ITERATIONS: "iteration budget spent",
    Status.NUMERICAL_ERROR: "the solver failed numerically",
}


@dataclass(frozen=True)
class _Start:
    """Where one solve begins: the primal point, multipliers (None: zeros), the heading laps
    of a cyclic plan, the posture the cost pulls towards, and what the guess cost."""

    x0: np.ndarray
    winding: int
    q_posture: np.ndarray
    guess_time_s: float
    lam_x0: np.ndarray | None = None
    lam_g0: np.ndarray | None = None
    ik_error_m: np.ndarray | None = None
    # Indices of decision variables held at their x0 values (a stretch's edges, _repair).
    held: np.ndarray | None = None


@dataclass(frozen=True)
class _Stretch:
    """A stretch of a refinement planned again (Planner._stretch): its states (M+1, nx),
    controls (M, nu), iterations and status."""

    X: np.ndarray
    U: np.ndarray
    iterations: int
    status: Status


class _Built:
    """A built NLP and the stop callback its solver carries."""

    def __init__(self, key: StructureKey, robot: RobotModel, start: str,
                 compiler: StageCompiler) -> None:
        self.start = start  # how its solves begin: cold, warm or refine
        self.tr = Transcription(key, robot, start=start, callback_factory=StopCallback,
                                compiler=compiler)
        assert isinstance(self.tr.callback, StopCallback)
        self.stop: StopCallback = self.tr.callback
        self.build_time_s = self.tr.build_time_s


class _Run:
    """One plan in progress: its problem, budget, attempts and notes for the message."""

    def __init__(self, problem: PlanningProblem, budget: Budget, dense: bool = True) -> None:
        self.problem = problem
        # The problem the plan to return solves: the no-singularity resort's has the term off.
        self.planned = problem
        self.budget = budget
        self.dense = dense  # the returned plan's dense metrics (not a sub-plan's)
        self.dense_done: _Dense | None = None  # the last solve's, when it measured them
        self.attempts: list[Attempt] = []
        self.notes: list[str] = []
        self.guess_time_s = 0.0
        # Each solve's result (by id) -> its NLP and start, for a second plan from there.
        self.started: dict[int, tuple[_Built, _Start]] = {}

    def adopt(self, sub: PlanResult, as_strategy: Strategy | None = None) -> None:
        """Take a sub-plan's attempts (a coarse level, an open path) into this plan's, as
        ``as_strategy``'s if given."""
        self.attempts.extend(sub.attempts if as_strategy is None else (
            dataclasses.replace(a, strategy=as_strategy) for a in sub.attempts))

    def dense_for(self, result: PlanResult) -> _Dense:
        """``result``'s trajectory with its dense metrics (the last solve's if they are its)."""
        traj = result.trajectory
        assert traj is not None
        if self.dense_done is None or self.dense_done.source is not traj:
            self.dense_done = _with_dense_metrics(self.problem, traj)
        return self.dense_done

    def finish(self, result: PlanResult, warm_started: bool = False) -> PlanResult:
        notes = "".join(f" [{n}]" for n in self.notes)
        traj, advised = result.trajectory, ()
        if traj is not None and self.dense and result.success:  # a failure's is not shown
            d = self.dense_for(result)
            traj, advised = d.trajectory, d.advised
        return dataclasses.replace(
            result, trajectory=traj, message=result.message + notes,
            diagnostics=result.diagnostics + advised,
            attempts=tuple(self.attempts),
            iterations=sum(a.iterations for a in self.attempts),
            guess_time_s=self.guess_time_s, build_time_s=self.budget.build_s,
            solve_time_s=self.budget.spent_s(), warm_started=warm_started,
            problem=self.problem)


class Planner:
    """Plans problems, caching one built NLP per structure (robot, sample count, modes)."""

    def __init__(self, cache_size: int = 16, tuning: Tuning = TUNING,
                 compiler: StageCompiler | None = None) -> None:
        self._cache: OrderedDict[tuple[StructureKey, str], _Built] = OrderedDict()
        self.compiler = compiler or default_compiler()
        self.cache_size = cache_size
        self.tuning = tuning
        self._progress: Progress | None = None

    def plan(self, problem: PlanningProblem,
             warm_start: WarmStart | PlanResult | None = None,
             progress: Progress | None = None) -> PlanResult:
        """Plan ``problem``; never raises for a plan that cannot be made (see ``status``).

        ``progress(iteration, constraint_violation, seconds_left)`` hears of every Ipopt
        iteration of every attempt (a long plan's progress line)."""
        if isinstance(warm_start, PlanResult):
            warm_start = warm_start.warm_start
        self._progress = progress
        try:
            result = self._plan(problem, warm_start, Budget(problem.max_solve_time_s))
            return result if result.problem is not None else dataclasses.replace(
                result, problem=problem)
        finally:
            self._progress = None

    def plan_from_point(self, problem: PlanningProblem, x: np.ndarray,
                        q_posture: np.ndarray) -> PlanResult:
        """One cold solve of ``problem`` from the primal point ``x`` (no multipliers), e.g. a
        plan's own optimum: what a cold plan costs even with a perfect initial guess."""
        run = _Run(problem, Budget(problem.max_solve_time_s))
        built = self._get(StructureKey.of(problem), run, "cold")
        X, _ = built.tr.unpack(x)
        result = self._solve(run, built, _Start(x, laps(X[:, -1]), q_posture, 0.0),
                             Strategy.FOLLOW)
        return run.finish(result)

    # ---- the strategies ---------------------------------------------------------------------
    def _plan(self, problem: PlanningProblem, warm_start: WarmStart | None,
              budget: Budget, dense: bool = True, resorts: bool = True) -> PlanResult:
        unreachable = unreachable_targets(problem)
        if unreachable is not None:
            return _no_plan(problem, Status.UNREACHABLE, unreachable, budget)
        inside = targets_in_obstacles(problem) or start_in_obstacles(problem)
        if inside is not None:
            return _no_plan(problem, Status.IN_COLLISION, inside, budget)
        run = _Run(problem, budget, dense)
        key = StructureKey.of(problem)
        warm_note = ""
        if warm_start is not None and not warm_start.multipliers:
            warm_note = ("the given plan was refined in stretches and has no multipliers of "
                         "its full grid: planned cold")
            warm_start = None
        warm_problem = None if warm_start is None else _warm_problem(problem, warm_start)
        if warm_start is not None and warm_problem is not None:
            wrun = run if warm_problem is problem else _Run(warm_problem, budget, dense)
            warm = self._warm(wrun, warm_start.key, warm_start)
            if warm.success or warm.status is Status.TIME_LIMIT:
                # A warm re-plan keeps its plan's samples: no second plan (a round of them
                # would cost a refinement at every layer of a print).
                wrun.notes.append("warm-started from the given plan")
                if _auto_between(problem) and _straying(wrun, warm) is not None:
                    wrun.notes.append(
                        "a warm re-plan keeps the samples of the plan it starts from: none "
                        "inserted where it strays between them (plan cold to insert them)")
                if (warm.success and _auto_knots(problem)
                        and self._chatter(wrun.planned, warm)[0].any()):
                    wrun.notes.append(
                        "a warm re-plan keeps the samples of the plan it starts from: no free "
                        "knots where its accelerations chatter (plan cold to add them)")
                return wrun.finish(warm, warm_started=True)
            # A warm start from a plan too different to help: plan cold.
            warm_note = f"the warm start ended {warm.status.value}: planned cold"
            run.attempts, run.guess_time_s = wrun.attempts, wrun.guess_time_s
        idx = coarse_indices(problem, self.tuning.refine)
        result = self._coarse_to_fine(run, key, idx, Strategy.COARSE_TO_FINE)
        if result is None:
            result = self._cold(run, key)
            if resorts:
                result = self._last_resorts(run, key, result, idx is None)
        if warm_note:
            run.notes.append(warm_note)
        result = self._hold_margins(run, result)
        first = result
        run, result = self._spread_steps(run, result)
        run, result = self._calm(run, result)
        run, result = self._hold_between(run, result, first)
        return run.finish(result)

    def _hold_margins(self, run: _Run, result: PlanResult) -> PlanResult:
        """A plan whose elbow comes within the singularity margin at samples where its
        solve's start kept it clear, planned again from that start with the margin as bounds
        there (:func:`~solver.transcription.singularity_margin_bounds`); that plan if it
        succeeds, else the first (whose advisories say where it passes close).

        Why a second plan and not bounds on every solve: the cost term is bounded, so a plan
        may cross a singularity for little cost (the seed triangle's elbow went through
        sin q3 = 0 twice from a guess at |sin q3| >= 0.75, for 1 % of the cost); but bounds
        on every cold solve change the interior point's path even where they never bind
        (at the seed's 0.1 mm the ellipse took 48 iterations instead of 29, the infinity
        symbol 62 instead of 31, with the same margins)."""
        problem = run.planned
        entry = run.started.get(id(result))
        if not result.success or problem.weights.singularity == 0 or entry is None:
            return result
        built, start = entry
        q_start = built.tr.unpack(start.x0)[0][:, :built.tr.n]
        # The shoulder's rows for the plan to return only: a coarse level's plan held off the
        # shoulder seeded a refinement that then spent its budget (a two-lap ellipse with a
        # run-up: 986 fine iterations, against 121 from the plan held at the elbow alone).
        shoulder = run.dense and shoulder_enters_margin(problem.robot, q_start, result.q_rad)
        if not (shoulder or elbow_enters_margin(q_start, result.q_rad)):
            return result
        if shoulder:  # its margin needs rows of its own: the same NLP with them
            built = self._get(dataclasses.replace(built.tr.key, shoulder_rows=True), run,
                              built.start)
        # The same start, whose guess (or coarse plan) the first solve has counted already.
        again = self._solve(run, built, dataclasses.replace(start, guess_time_s=0.0),
                            Strategy.SINGULARITY_MARGINS,
                            min(problem.max_iterations, self.tuning.margins_max_iterations),
                            run.budget.share_s(self.tuning.margins_budget_share), margins=True)
        if again.success:
            run.notes.append(MARGINS_ADOPTED + (SHOULDER_TOO if shoulder else ""))
            return again
        run.notes.append(f"{MARGINS_FAILED} {again.status.value}: the plan passes closer")
        return result

    def _spread_steps(self, run: _Run, result: PlanResult) -> tuple[_Run, PlanResult]:
        """A plan of the ramps resort (:meth:`_with_free_ramps`: its base command steps
        beyond the request's bound) refined onto free knots beside those steps with the
        bound held: each interval beside a step du split into ceil(du / bound) parts (at
        most ``tuning.ramps_max_parts``, none shorter than the bound over the acceleration
        limit), the plan resampled exactly and solved from itself, so that the base makes its
        large change of command in steps the ramping driver follows. The run and result to
        return: that plan's if it succeeds (its problem the request's with the knots), else
        the ones given (whose advisory says where the steps exceed the bound)."""
        tuning, problem = self.tuning, run.problem
        lim = problem.limits
        assert lim is not None
        if not (result.success and run.dense and _steps_free(run)):
            return run, result
        traj = result.trajectory
        assert traj is not None
        du, at, _ = command_steps(run.planned, traj.base_cmd)
        step = command_step_bounds(problem)
        ratio = (du / step).max(axis=1)
        if not (ratio > 1.0 + 1e-6).any():
            run.planned = problem  # its steps keep the request's bound after all
            return run, result
        if not _auto_knots(problem):
            run.notes.append(f"{SPREAD_SKIPPED}: tracking.knots is off")
            return run, result
        h = np.diff(run.planned.t_s)
        N = h.size
        beside = np.ones(N)
        np.maximum.at(beside, at - 1, ratio)  # step k at sample k + 1 ends interval k ...
        np.maximum.at(beside, at % N, ratio)  # ... and starts the next (a closed path's wraps)
        # and as many on the intervals either side: the base begins its change sooner and
        # ends it later (on the two beside each step alone case 052's solve was infeasible)
        near = np.arange(N)[:, None] + np.arange(-tuning.ramps_pad_intervals,
                                                 tuning.ramps_pad_intervals + 1)
        near = near % N if problem.cyclic else np.clip(near, 0, N - 1)
        beside = beside[near].max(axis=1)
        accel = np.array([lim.v_accel_max_m_s2, lim.omega_accel_max_rad_s2])
        finest = np.floor(h * np.min(accel / step)).astype(int)  # h / parts >= bound / a
        parts = np.clip(np.minimum(np.ceil(beside - 1e-6).astype(int), finest), 1,
                        tuning.ramps_max_parts)
        on_path = run.planned.followed_mask
        parts[~(on_path[:-1] & on_path[1:])] = 1
        times = split_times(run.planned, parts)
        limit = _sample_limit(problem, tuning, tuning.ramps_max_growth)
        time_s = run.budget.share_s(tuning.knots_budget_share)
        skipped = _split_skipped(run, times, limit, time_s, tuning.between_samples_min_s)
        if skipped:
            run.notes.append(f"{SPREAD_SKIPPED}: {skipped}")
            return run, result
        hrun, again = self._onto_inserted(run, result, times, time_s, knots=True,
                                          strategy=Strategy.SPREAD_STEPS)
        if not again.success:
            run.attempts, run.guess_time_s = hrun.attempts, hrun.guess_time_s
            run.notes.append(f"{SPREAD_FAILED} {again.status.value}: the plan keeps its steps "
                             "(see base_ramp_error)")
            return run, result
        hrun.planned = hrun.problem  # the request's bound holds again
        hrun.notes.append(f"{SPREAD_ADOPTED} ({times.size} knots)")
        return hrun, again

    def _calm(self, run: _Run, result: PlanResult) -> tuple[_Run, PlanResult]:
        """``tracking.knots`` auto: where a returned plan's held accelerations chatter (one
        joint's flips sign ``tuning.knots_min_flip_run`` times running), free knots at the
        midpoints of those intervals (and ``tuning.knots_pad_intervals`` either side),
        untracked, and the plan refined onto them from itself on a share of the budget
        left. The run and result to return: that plan's if it succeeds, chatters less,
        strays between samples not much further and passes no closer to a singularity, else
        the ones given (the message says why)."""
        tuning = self.tuning
        if not (_auto_knots(run.problem) and run.dense and result.success):
            return run, result
        chatter, longest = self._chatter(run.planned, result)
        on_path = run.planned.followed_mask
        if not (chatter & on_path[:-1] & on_path[1:]).any():  # a run-up's is no knot's
            return run, result
        times = _knot_times(run.planned, chatter, tuning.knots_pad_intervals)
        limit = _sample_limit(run.problem, tuning)
        time_s = run.budget.share_s(tuning.knots_budget_share)
        skipped = STEPS_FREE if _steps_free(run) else _split_skipped(
            run, times, limit, time_s, tuning.between_samples_min_s)
        if skipped:
            run.notes.append(f"{KNOTS_SKIPPED} ({longest} flips running): {skipped}")
            return run, result
        hrun, again = self._onto_inserted(run, result, times, time_s, knots=True)
        why = self._calm_refused(run, hrun, result, again, longest)
        if why:
            run.attempts, run.guess_time_s = hrun.attempts, hrun.guess_time_s
            run.notes.append(f"{KNOTS_FAILED} ({longest} flips running) {why}: the plan "
                             "keeps its samples")
            return run, result
        hrun.notes.append(f"{KNOTS_ADOPTED} ({longest} flips running; {times.size} knots)")
        return hrun, again

    def _chatter(self, problem: PlanningProblem, result: PlanResult
                 ) -> tuple[np.ndarray, int]:
        """:func:`~solver.metrics.chattering_intervals` of ``result``, a plan of
        ``problem``, at the tuning's run and floor."""
        assert result.trajectory is not None
        return chattering_intervals(result.trajectory.qddot_rad_s2,
                                    self.tuning.knots_min_flip_run,
                                    self.tuning.knots_floor_rad_s2, problem.cyclic)

    def _calm_refused(self, run: _Run, hrun: _Run, result: PlanResult, again: PlanResult,
                      longest: int) -> str:
        """Why ``again`` (``hrun``'s), ``result`` (``run``'s) refined onto free knots, is not
        the plan to return ("ended ...", "chattered as much ...", "strayed further ...",
        "passed closer to ..."); "" when it is."""
        if not again.success:
            return f"ended {again.status.value}"
        now = self._chatter(hrun.planned, again)[1]
        if now >= longest:
            return f"chattered as much ({now} flips running)"
        was = run.dense_for(result).metrics
        got = hrun.dense_for(again).metrics
        tol = run.problem.tracking
        worse = max((got.position_error_between_max_m - was.position_error_between_max_m)
                    / tol.position_tolerance_m,
                    (got.orientation_error_between_max_deg
                     - was.orientation_error_between_max_deg) / tol.orientation_tolerance_deg)
        if worse > KNOTS_STRAY_SLACK:
            return (f"strayed further between samples "
                    f"({got.position_error_between_max_m * 1e3:.2f} mm and "
                    f"{got.orientation_error_between_max_deg:.2f} deg, was "
                    f"{was.position_error_between_max_m * 1e3:.2f} mm and "
                    f"{was.orientation_error_between_max_deg:.2f} deg)")
        closer = _closer_to_singularities(run.problem, result, again)
        return f"passed closer to {closer}" if closer else ""

    def _hold_between(self, run: _Run, result: PlanResult, first: PlanResult
                      ) -> tuple[_Run, PlanResult]:
        """``tracking.between_samples`` auto: where a returned plan strays beyond twice the
        tolerances between samples, samples inserted on the request's interpolant there
        (:func:`~solver.subdivide.inserted`) and the plan refined onto them from itself, on
        a share of what is left of the budget; round after round
        (``tuning.between_samples_rounds``) while it strays, up to
        ``tuning.between_samples_max_growth`` times the request's samples (and
        ``between_samples_max_samples``). The run and result to return: the last round's
        that succeeds, passes no closer to a singularity than ``first`` (the plan of the
        request's samples) did, and chatters no more than the free knots allow where it has
        them, else the ones before it."""
        tuning = self.tuning
        if not _auto_between(run.problem):
            return run, result
        limit = _sample_limit(run.problem, tuning)
        for _ in range(tuning.between_samples_rounds):
            parts = _straying(run, result, tuning.between_samples_max_parts)
            if parts is None:
                break
            if _steps_free(run):
                run.notes.append(f"{HELD_SKIPPED}: {STEPS_FREE}")
                break
            times = split_times(run.planned, parts)
            if run.planned.t_s.size + times.size > limit:  # then only the midpoints
                times = split_times(run.planned, np.minimum(parts, 2))
            if times.size == 0 or run.planned.t_s.size + times.size > limit:
                run.notes.append(f"{HELD_SKIPPED}: the plan would have more than {limit} "
                                 "samples" if times.size else f"{HELD_SKIPPED}: its intervals "
                                 "are too short to split")
                break
            time_s = run.budget.share_s(tuning.between_samples_budget_share)
            if time_s < tuning.between_samples_min_s:
                run.notes.append(f"{HELD_SKIPPED}: {time_s:.1f} s of the budget left")
                break
            hrun, again = self._onto_inserted(run, result, times, time_s)
            why = self._between_refused(run, first, result, again)
            if why:
                run.attempts, run.guess_time_s = hrun.attempts, hrun.guess_time_s
                run.notes.append(why)
                break
            hrun.notes.append(f"{HELD_ADOPTED} ({times.size} samples inserted)")
            run, result = hrun, again
        return run, result

    def _between_refused(self, run: _Run, first: PlanResult, result: PlanResult,
                         again: PlanResult) -> str:
        """The note why ``again``, a round of ``_hold_between`` from ``result``, is not
        adopted; "" when it is. Against the request's plan ``first``: rounds must not creep
        closer to a singularity one by one; where the plan has free knots, the samples
        inserted must not bring its chatter back (they hold positions between the knots
        again): a run of flips that chatters and is longer than ``result``'s."""
        if not again.success:
            return f"{HELD_FAILED} {again.status.value}: the plan holds its samples"
        closer = _closer_to_singularities(run.problem, first, again)
        if closer:
            return f"{HELD_REFUSED} {closer}"
        if run.planned.knot_mask.any():
            longest = self._chatter(run.planned, again)[1]
            if longest >= max(self.tuning.knots_min_flip_run,
                              self._chatter(run.planned, result)[1] + 1):
                return (f"{HELD_FAILED} with its accelerations chattering ({longest} flips "
                        "running): the plan holds its samples")
        return ""

    def _onto_inserted(self, run: _Run, result: PlanResult, times: np.ndarray, time_s: float,
                       knots: bool = False, strategy: Strategy | None = None
                       ) -> tuple[_Run, PlanResult]:
        """``run``'s plan ``result`` refined onto its samples and samples inserted at
        ``times`` (s; free knots if ``knots``): resampled exactly (its held accelerations and
        arcs split), kept where it meets every row and planned again round the new samples
        (:meth:`_repair`; not for knots: the resampled plan may meet every row, and it is
        the plan that must change), else
        refined whole within ``time_s``; the run of the new samples and its result. The run's
        problem is the request's with the samples (its weights: a plan made without the
        singularity term still owes it its margins), its ``planned`` the planned one's."""
        hrun = _Run(inserted(run.problem, times, knots), run.budget, True)
        if run.planned is not run.problem:
            hrun.planned = inserted(run.planned, times, knots)
        hrun.attempts, hrun.guess_time_s = run.attempts, run.guess_time_s
        hrun.notes = list(run.notes)
        sub = hrun.problem
        tr_plan = result.trajectory
        assert tr_plan is not None
        winding = laps(tr_plan.base_pose_world[:, 2]) if sub.cyclic else 0
        idx = np.searchsorted(sub.t_s, run.problem.t_s)
        guess = from_coarse_plan(sub, idx, tr_plan.q_rad, tr_plan.qdot_rad_s,
                                 tr_plan.base_pose_world, tr_plan.qddot_rad_s2,
                                 tr_plan.base_cmd, winding)
        # A plan held off the singularities (_hold_margins) stays so: the same rows and bounds
        # (else it came closer and was refused: 3 of the robustness plans that strayed).
        entry = run.started.get(id(result))
        shoulder = entry is not None and entry[0].tr.key.shoulder_rows
        key = dataclasses.replace(StructureKey.of(sub), shoulder_rows=shoulder)
        built = self._get(key, hrun, "refine")
        tr = built.tr
        start = _Start(tr.pack(guess.X, guess.U), guess.winding, guess.X[:, :tr.n], 0.0,
                       ik_error_m=guess.ik_error_m)
        repaired = None if knots else self._repair(hrun, built, start, margins=True)
        strategy = strategy or (Strategy.KNOTS if knots else Strategy.BETWEEN_SAMPLES)
        cap = {Strategy.KNOTS: self.tuning.knots_max_iterations,
               Strategy.SPREAD_STEPS: self.tuning.ramps_max_iterations}.get(
                   strategy, self.tuning.between_samples_max_iterations)
        again = repaired or self._solve(hrun, built, start, strategy,
                                        min(sub.max_iterations, cap), time_s, margins=True)
        return hrun, again

    def _warm(self, run: _Run, key: StructureKey, ws: WarmStart) -> PlanResult:
        built = self._get(key, run, "warm")
        X_ws, _ = built.tr.unpack(ws.x)
        start = _Start(ws.x, laps(X_ws[:, -1]), ws.q_posture, 0.0, ws.lam_x, ws.lam_g)
        return self._solve(run, built, start, Strategy.WARM)

    def _cold(self, run: _Run, key: StructureKey) -> PlanResult:
        """The initial guesses in turn, until one solves or the budget is spent."""
        problem, budget, tuning = run.problem, run.budget, self.tuning
        built = self._get(key, run, "cold")
        tried: list[tuple[Strategy, PlanResult]] = []
        for strategy, start in self._guesses(problem, built.tr, budget):
            if tried and budget.spent_s() > tuning.cold_stop_share * budget.limit_s:
                break
            cap = (tuning.alternative_max_iterations if tried
                   else tuning.first_guess_max_iterations)
            result = self._solve(run, built, start, strategy,
                                 min(problem.max_iterations, cap))
            tried.append((strategy, result))
            # max_iterations bounds each solve: one that spends it gives way to the next
            # guess, while the time budget bounds them all.
            if result.success or result.status is Status.TIME_LIMIT:
                break
        if len(tried) > 1:
            run.notes.append("initial guesses tried: " + ", ".join(
                f"{name.value}: {r.status.value}" for name, r in tried))
        solved = next((r for _, r in tried if r.success), None)
        if solved is not None:
            return solved
        if (tried[-1][1].status is Status.TIME_LIMIT
                or budget.spent_s() > tuning.cold_stop_share * budget.limit_s):
            return _out_of_time(problem, tried[0][1])
        return tried[0][1]

    def _guesses(self, problem: PlanningProblem, tr: Transcription, budget: Budget
                 ) -> Iterator[tuple[Strategy, _Start]]:
        """The initial guesses in the order to try them: a guess that puts the robot in
        collision (beyond ``tuning.guess_collision_m``) gives way to the next ones and comes
        last (a folded wrist on the triangle: the follow guess's wrist is inside the forearm's
        spheres at every sample, the parked base's is clear)."""
        deferred: list[tuple[Strategy, _Start]] = []
        for strategy in guess_strategies(problem):
            if deferred and budget.spent_s() > self.tuning.cold_stop_share * budget.limit_s:
                break
            start = self._guess(problem, tr, strategy, budget)
            X, _ = tr.unpack(start.x0)
            if worst_shortfall_m(tr.clearance, problem, X) > self.tuning.guess_collision_m:
                deferred.append((strategy, start))
                continue
            yield strategy, start
        yield from deferred

    def _guess(self, problem: PlanningProblem, tr: Transcription, strategy: Strategy,
               budget: Budget) -> _Start:
        t0 = time.perf_counter()
        guess = initial_guess(problem, strategy, deadline=budget.deadline())
        return _Start(tr.pack(guess.X, guess.U), guess.winding, guess.X[:, : tr.n],
                      time.perf_counter() - t0, ik_error_m=guess.ik_error_m)

    def _last_resorts(self, run: _Run, key: StructureKey, final: PlanResult,
                      short_path: bool) -> PlanResult:
        """The path without the singularity term, with the base's command steps free of
        the ramp bound (where the failed plan pressed against it), coarse-to-fine from every
        other sample (a shorter path), then the open path closed into a loop (a cyclic
        path), while the guesses' plan fails and time is left."""
        problem, budget = run.problem, run.budget
        for strategy in (Strategy.LAST_RESORT_NO_SINGULARITY, Strategy.LAST_RESORT_RAMPS,
                         Strategy.LAST_RESORT_COARSE, Strategy.LAST_RESORT_OPEN):
            if (final.success or final.status is Status.TIME_LIMIT
                    or budget.spent_s() >= self.tuning.cold_stop_share * budget.limit_s):
                break
            last: PlanResult | None = None
            if strategy is Strategy.LAST_RESORT_NO_SINGULARITY:
                last = self._without_singularity_term(run)
            elif strategy is Strategy.LAST_RESORT_RAMPS:
                last = self._with_free_ramps(run, final)
            elif strategy is Strategy.LAST_RESORT_COARSE and short_path:
                idx = coarse_indices(problem, self.tuning.last_resort)
                last = self._coarse_to_fine(run, key, idx, strategy)
            elif strategy is Strategy.LAST_RESORT_OPEN and problem.cyclic:
                last = self._close_open_plan(run, key)
            if last is not None and last.success:
                run.notes.append(f"after the initial guesses failed: {final.status.value}")
                final = last
        return final

    def _without_singularity_term(self, run: _Run) -> PlanResult | None:
        """The path planned without the singularity term, on a share of what is left.

        The term is a preference (away from the singularities where the path allows): where
        it stalls Ipopt from every guess (robustness case 081, a wall raster: 891 iterations
        and no plan; 152 without the term) a plan without it is better than none, and its
        advisories say where it passes close. Its cost is the term-free one."""
        problem, budget = run.problem, run.budget
        if problem.weights.singularity == 0.0:
            return None
        sub_problem = dataclasses.replace(
            problem, weights=dataclasses.replace(problem.weights, singularity=0.0),
            max_solve_time_s=budget.share_s(self.tuning.coarse_budget_share))
        # Its attempts are this resort's (their guesses' names would read as this plan's);
        # the other resorts are this plan's next (run here too, they ran twice).
        sub = self._sub_plan(run, sub_problem, Strategy.LAST_RESORT_NO_SINGULARITY,
                             resorts=False)
        if not sub.success:
            return None
        run.notes.append("planned without the singularity term (weights.singularity 0)")
        run.planned = sub_problem
        return sub

    def _with_free_ramps(self, run: _Run, failed: PlanResult) -> PlanResult | None:
        """The path planned with the base's command steps free of the bound
        ``limits.base_ramp_error_m`` puts on them (the acceleration limits kept), on a share
        of what is left, when the ``failed`` plan's last iterate pressed against that bound.

        The bound (:func:`~solver.transcription.command_step_bounds`, 0.063 m/s and 0.06
        rad/s a step on the MiR at 1 mm) holds whatever the interval, so on sparse samples it
        caps the base's acceleration far below the driver's: a fixed start across the path
        on 0.59 s samples (robustness case 052) has about 0.1 m/s^2 to turn the base and
        fails from every guess, while its plan with free steps takes 2 m/s^2 there.
        :meth:`_spread_steps` then brings it within the bound on free knots where it can;
        else its ``base_ramp_error`` advisory says where its steps exceed the bound and how
        far the ramping driver strays there (better than no plan). Its problem is the
        planned one (``run.planned``); the request's bound stays the one it is measured by."""
        problem, budget = run.problem, run.budget
        lim = problem.limits
        assert lim is not None
        traj = failed.trajectory
        if (not np.isfinite(lim.base_ramp_error_m) or traj is None
                or not ramp_bound_steps(problem, traj.base_cmd, 0.99).any()):
            return None
        sub_problem = dataclasses.replace(
            problem, limits=dataclasses.replace(lim, base_ramp_error_m=float("inf")),
            max_solve_time_s=budget.share_s(self.tuning.coarse_budget_share))
        sub = self._sub_plan(run, sub_problem, Strategy.LAST_RESORT_RAMPS, resorts=False)
        if not sub.success:
            return None
        run.notes.append(f"planned with the base's command steps free of "
                         f"limits.base_ramp_error_m ({lim.base_ramp_error_m * 1e3:g} mm; the "
                         "initial guesses' plans within it failed)")
        run.planned = sub_problem
        return sub

    def _coarse_to_fine(self, run: _Run, key: StructureKey, idx: np.ndarray | None,
                        strategy: Strategy) -> PlanResult | None:
        """Plan the samples ``idx`` first, then all of them from that plan; None when
        coarse-to-fine does not apply or fails otherwise than by the time budget.

        A coarse plan that fails (a coarser step can make a path harder) leaves the rest of
        the budget to the cold strategies, unless it ran out of time and what is left is too
        short for them: then its last iterate seeds the full solve, which stops in time and
        says so. Even with the budget spent the coarse levels run (each stops at once), so
        requests of one structure take one path through the levels.
        """
        if idx is None:
            return None
        problem, budget = run.problem, run.budget
        rc = self._sub_plan(run, _coarse_problem(problem, idx, budget.share_s(
            self.tuning.coarse_budget_share)))
        out_of_time = (rc.status is Status.TIME_LIMIT
                       and budget.limit_s - budget.spent_s() < self.tuning.cold_fallback_min_s)
        if not (rc.success or (out_of_time and rc.trajectory is not None)):
            if strategy is Strategy.COARSE_TO_FINE:
                run.notes.append(f"after a coarse-to-fine attempt that failed in "
                                 f"{rc.iterations} iterations")
            return None
        t0 = time.perf_counter()
        tc = rc.trajectory
        assert tc is not None
        winding = laps(tc.base_pose_world[:, 2]) if problem.cyclic else 0
        guess = from_coarse_plan(problem, idx, tc.q_rad, tc.qdot_rad_s, tc.base_pose_world,
                                 tc.qddot_rad_s2, tc.base_cmd, winding)
        built = self._get(key, run, "refine")
        tr = built.tr
        start = _Start(tr.pack(guess.X, guess.U), guess.winding, guess.X[:, : tr.n],
                       rc.solve_time_s + time.perf_counter() - t0, ik_error_m=guess.ik_error_m)
        result = (self._repair(run, built, start) if rc.success else None) or self._solve(
            run, built, start, strategy)
        if not (result.success or result.status is Status.TIME_LIMIT):
            if strategy is Strategy.COARSE_TO_FINE:
                run.notes.append(f"after a coarse-to-fine attempt that failed in "
                                 f"{result.iterations + rc.iterations} iterations")
            return None
        unfinished = "" if rc.success else f"an unfinished ({rc.status.value}) "
        run.notes.append(f"refined from {unfinished or 'a '}plan of {idx.size} samples, "
                         f"{rc.iterations} iterations")
        return result

    def _repair(self, run: _Run, built: _Built, start: _Start, margins: bool = False
                ) -> PlanResult | None:
        """The resampled coarse plan ``start`` kept where it meets every row of the full grid
        (``built``'s NLP), the stretches round the samples whose rows it breaks planned again
        on their own, each from its start with its first and last states and commands held
        (so the rows that tie it to the kept plan hold); None when those stretches would be
        too many (``tuning.repair``), a row it breaks ties distant samples (a cyclic path's
        wrap), a stretch fails, or the spliced plan fails a row or a check: then the full
        grid is planned as before. Its optimality holds on the stretches; elsewhere it is
        the coarse plan's (a long path's fine level only fixes the tracking between coarse
        samples: the 12000-sample job's breaks 97 of 252k rows, all near one reversal).
        With ``margins`` the stretches hold the elbow off its singularity where their start
        is clear (:meth:`_solve`)."""
        problem, tr = run.problem, built.tr
        lbx, ubx, lbg, ubg = tr.bounds(problem, start.winding, None)
        x0, par = np.clip(start.x0, lbx, ubx), tr.parameters(problem, start.q_posture)
        first, last = _row_samples(tr)
        broken = _broken_rows(tr, x0, par, lbg, ubg)
        if np.any(first[broken] < 0):
            return None
        stretches = _stretches(first[broken], last[broken], problem.n_intervals,
                               self.tuning.repair)
        if stretches is None:
            return None
        X, U = tr.unpack(x0)
        iterations, acceptable = 0, False
        for a, b in stretches:
            sub = self._stretch(run, problem, a, b, X, U, start, margins)
            if sub is None:
                return None
            X[a:b + 1], U[a:b] = sub.X, sub.U
            iterations += sub.iterations
            acceptable |= sub.status is Status.SOLVED_ACCEPTABLE
        w = tr.pack(X, U)
        if np.any(_broken_rows(tr, w, par, lbg, ubg)):
            return None
        status = Status.SOLVED_ACCEPTABLE if acceptable else Status.SOLVED
        result, run.dense_done = _result(
            problem, tr, w, status,
            "Solved_To_Acceptable_Level" if acceptable else "Solve_Succeeded", iterations,
            start, run.dense)
        if not result.success:
            return None
        run.notes.append(_repair_note(problem, stretches))
        run.guess_time_s += start.guess_time_s
        result = dataclasses.replace(
            result, objective=float(tr.solver.get_function("nlp_f")(w, par)),
            # No multipliers of the full grid: its primal point serves a second plan
            # (_hold_between, _hold_margins), not a warm re-plan (WarmStart.multipliers).
            # In the request's structure, with where it inserted samples, as every solve's.
            warm_start=dataclasses.replace(
                _warm_start(tr, w, np.zeros(tr.n_w), np.zeros(tr.n_g), start.q_posture,
                            problem), multipliers=False))
        run.started[id(result)] = (built, start)
        return result

    def _stretch(self, run: _Run, problem: PlanningProblem, a: int, b: int, X: np.ndarray,
                 U: np.ndarray, start: _Start, margins: bool = False) -> _Stretch | None:
        """Samples a..b of ``problem`` planned again from the states ``X`` (N+1, nx) and
        controls ``U`` (N, nu), its first and last states and base commands held, and its
        first and last arm accelerations too unless they are the path's own ends (an open
        path's first and last samples tie to nothing beyond: held, a broken row beside them
        could not be mended); None if it does not solve within its share of the budget and
        ``tuning.alternative_max_iterations``."""
        sub = _stretch_problem(problem, a, b)
        srun = _Run(sub, run.budget, dense=False)
        built = self._get(StructureKey.of(sub), srun, "refine")
        tr = built.tr
        Xh, Uh = np.zeros((b - a + 1, tr.nx)), np.zeros((b - a, tr.nu))
        Xh[[0, -1]] = 1.0
        Uh[[0, -1], tr.n:] = 1.0
        open_ends = not problem.cyclic
        Uh[0, :tr.n] = 0.0 if open_ends and a == 0 else 1.0
        Uh[-1, :tr.n] = 0.0 if open_ends and b == problem.n_intervals else 1.0
        held = np.flatnonzero(tr.pack(Xh, Uh))
        result = self._solve(srun, built, _Start(tr.pack(X[a:b + 1], U[a:b]), 0,
                                                 start.q_posture[a:b + 1], 0.0, held=held),
                             Strategy.COARSE_REPAIR,
                             min(problem.max_iterations, self.tuning.alternative_max_iterations),
                             run.budget.share_s(self.tuning.coarse_budget_share), margins)
        run.attempts.extend(srun.attempts)
        if not result.success or result.warm_start is None:
            return None
        Xs, Us = tr.unpack(result.warm_start.x)
        return _Stretch(Xs, Us, result.iterations, result.status)

    def _close_open_plan(self, run: _Run, key: StructureKey) -> PlanResult | None:
        """Last resort for a cyclic plan: plan the path open, then close that plan's loop.

        Without the wrap (free boundary velocities) a path can solve where every cyclic guess
        fails (robustness case 132: a fixed start 0.8 m from a wall ellipse); its plan, start
        and end apart, then seeds the cyclic solve.
        """
        problem, budget = run.problem, run.budget
        ro = self._sub_plan(run, dataclasses.replace(
            problem, cyclic=False, boundary=Boundary.FREE,
            max_solve_time_s=budget.share_s(self.tuning.coarse_budget_share)))
        if not ro.success or ro.trajectory is None:
            return None
        to = ro.trajectory
        X = np.hstack([to.q_rad, to.qdot_rad_s, to.base_pose_world])
        U = np.hstack([to.qddot_rad_s2[:-1], to.base_cmd[:-1]])
        built = self._get(key, run, "cold")
        # The laps the open plan's heading winds over the path: the loop closes on those.
        start = _Start(built.tr.pack(X, U), laps(X[:, -1]), to.q_rad, ro.solve_time_s)
        result = self._solve(run, built, start, Strategy.LAST_RESORT_OPEN)
        run.notes.append(f"closed from an open plan, {ro.iterations} iterations")
        return result

    # ---- the machinery ----------------------------------------------------------------------
    def _sub_plan(self, run: _Run, sub_problem: PlanningProblem,
                  as_strategy: Strategy | None = None, resorts: bool = True) -> PlanResult:
        """Plan a derived problem on its own share of the budget (with the last resorts if
        ``resorts``); its builds and attempts count towards this plan's (the attempts as
        ``as_strategy``'s if given)."""
        sub = self._plan(sub_problem, None, Budget(sub_problem.max_solve_time_s), dense=False,
                         resorts=resorts)
        run.budget.add_build(sub.build_time_s)
        run.adopt(sub, as_strategy)
        return sub

    def _get(self, key: StructureKey, run: _Run, start: str) -> _Built:
        """The built NLP of ``key`` whose solves begin ``start`` (cold, warm or refine); a new
        build's time goes to the run's budget as build time."""
        ck = (key, start)
        built = self._cache.get(ck)
        if built is not None and not built.tr.compiled and self.compiler.ready(
                built.tr.stage_keys):
            built = None  # its stage functions have been compiled since: rebuild with them
        if built is not None:
            self._cache.move_to_end(ck)
            return built
        built = _Built(key, run.problem.robot, start, self.compiler)
        self._cache[ck] = built
        while len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        run.budget.add_build(built.build_time_s)
        return built

    def _solve(self, run: _Run, built: _Built, start: _Start, strategy: Strategy,
               max_iterations: int | None = None, time_s: float | None = None,
               margins: bool = False) -> PlanResult:
        """One Ipopt solve from ``start`` within what is left of the budget (and ``time_s``
        if given), recorded; with ``margins`` (and the singularity term on) the elbow held
        off its singularity where the start keeps it clear (``singularity_margin_bounds``)."""
        problem, tr = run.problem, built.tr
        t0 = time.perf_counter()
        q_side = None
        if margins and problem.weights.singularity > 0:
            q_side = tr.unpack(start.x0)[0][:, :tr.n]
            if problem.start is not None and problem.start.q_rad is not None:
                q_side[0] = problem.start.q_rad  # sample 0 is held there (a warm plan's may not)
        lbx, ubx, lbg, ubg = tr.bounds(problem, start.winding, q_side)
        if start.held is not None:
            lbx[start.held] = ubx[start.held] = start.x0[start.held]
        zeros_x, zeros_g = np.zeros(tr.n_w), np.zeros(tr.n_g)
        result_s = self.tuning.result_s_per_sample * (problem.n_intervals + 1)
        left_s = run.budget.left_s() if time_s is None else min(run.budget.left_s(), time_s)
        built.stop.arm(max(left_s - result_s, 1e-3),
                       max_iterations or problem.max_iterations, self._progress, lbg, ubg)
        x0, par = np.clip(start.x0, lbx, ubx), tr.parameters(problem, start.q_posture)
        t_ipopt = time.perf_counter()
        sol = tr.solver(x0=x0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg,
                        lam_x0=zeros_x if start.lam_x0 is None else start.lam_x0,
                        lam_g0=zeros_g if start.lam_g0 is None else start.lam_g0)
        ipopt_s = time.perf_counter() - t_ipopt
        stats = tr.solver.stats()
        ipopt_status = str(stats.get("return_status", "unknown"))
        status = status_from_ipopt(ipopt_status)
        if ipopt_status == "User_Requested_Stop":
            status = Status.TIME_LIMIT if built.stop.reason == "time" else Status.MAX_ITERATIONS
        iterations = int(stats.get("iter_count", built.stop.iterations))
        w = np.asarray(sol["x"]).ravel()
        result, run.dense_done = _result(problem, tr, w, status, ipopt_status, iterations,
                                         start, run.dense)
        result = dataclasses.replace(
            result, objective=float(sol["f"]),
            warm_start=_warm_start(tr, w, np.asarray(sol["lam_x"]).ravel(),
                                   np.asarray(sol["lam_g"]).ravel(), start.q_posture,
                                   problem))
        run.guess_time_s += start.guess_time_s
        run.attempts.append(Attempt(strategy, result.status, iterations,
                                    time.perf_counter() - t0 + start.guess_time_s,
                                    problem.n_intervals + 1, ipopt_s))
        run.started[id(result)] = (built, start)
        return result


# The notes a plan's message carries of what its second plan for the elbow's margin did.
MARGINS_ADOPTED = "planned again holding the elbow off its singularity where its start was"
SHOULDER_TOO = " (and the wrist off the shoulder's axis)"
MARGINS_FAILED = "planning again holding the elbow off its singularity ended"

# The notes a plan's message carries of what tracking.between_samples auto did with it.
HELD_ADOPTED = "planned again with samples inserted where it strayed between samples"
HELD_REFUSED = "planning again with samples inserted where it strayed passed closer to"
HELD_FAILED = "planning again with samples inserted where it strayed ended"
HELD_SKIPPED = "no samples inserted where it strays between samples"

# ... and what became of a plan of the ramps resort spread onto free knots.
SPREAD_ADOPTED = ("planned again with free knots beside its base command steps, within "
                  "limits.base_ramp_error_m")
SPREAD_FAILED = "planning again with free knots beside its base command steps ended"
SPREAD_SKIPPED = "no free knots beside its base command steps"
# Why a plan whose base command steps stay free of the bound gets no second plan: its solves
# hold the request's bound, which its steps break.
STEPS_FREE = "its base command steps are free of limits.base_ramp_error_m"

# ... and what tracking.knots auto did with a plan whose accelerations chattered.
KNOTS_ADOPTED = "planned again with free knots where its accelerations chattered"
KNOTS_FAILED = "planning again with free knots where its accelerations chattered"
KNOTS_SKIPPED = "no free knots where its accelerations chatter"
# A plan with free knots may stray this much further between samples (in tolerances) than the
# one without: their chatter was a wobble of its own.
KNOTS_STRAY_SLACK = 0.25


def _out_of_time(problem: PlanningProblem, result: PlanResult) -> PlanResult:
    """``result``, the first guess's failed plan, as a failure of the time budget: the budget
    ended the search for a guess that solves (each guess before the last gave way at its own
    iteration cap, never the request's max_iterations, so that status would mislead). Another
    failure (infeasible, numerical) says more than the budget and stays."""
    if result.status is not Status.MAX_ITERATIONS:
        return result
    why = f"time budget of {problem.max_solve_time_s:g} s spent before a plan was found"
    prefix = _FAILURE_WHY[Status.MAX_ITERATIONS]
    rest = result.message.removeprefix(prefix) if result.message.startswith(prefix) \
        else f": {result.message}"
    return dataclasses.replace(result, status=Status.TIME_LIMIT, message=why + rest)


def _warm_start(tr: Transcription, w: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray,
                q_posture: np.ndarray, problem: PlanningProblem) -> WarmStart:
    """A solve's primal and dual values to warm-start re-plans, in the structure a request
    has: a second plan's shoulder rows (:meth:`Planner._hold_margins`) and their multipliers
    left out, the other rows keep their order. (Kept, the rows free, the seed triangle 1 cm
    higher took 44 iterations instead of 23; held again, 102.) Where ``problem`` (the
    solve's) inserted samples goes with it, for a re-plan to insert them too."""
    at = inserted_at(problem)
    if not tr.key.shoulder_rows:
        return WarmStart(tr.key, w, lam_x, lam_g, q_posture, inserted_at=at)
    return WarmStart(dataclasses.replace(tr.key, shoulder_rows=False), w, lam_x,
                     np.delete(lam_g, tr.g_sh), q_posture, inserted_at=at)


def warm_start_fits(problem: PlanningProblem, warm_start: WarmStart) -> bool:
    """Whether ``warm_start`` can seed ``problem``: a plan of its structure, or of it with the
    samples that plan inserted (:func:`_warm_problem`)."""
    return _warm_problem(problem, warm_start) is not None


def _warm_problem(problem: PlanningProblem, warm_start: WarmStart) -> PlanningProblem | None:
    """The problem a warm start from ``warm_start`` plans: ``problem``, or, with
    tracking.between_samples auto, it with samples inserted where the warm start's plan
    inserted them (the same fractions of the same intervals); None when neither has the warm
    start's structure."""
    if warm_start.key == StructureKey.of(problem):
        return problem
    at = warm_start.inserted_at
    if at is None or problem.inserted is not None:
        return None
    knot = at[:, 2] > 0.5 if at.shape[1] > 2 else np.zeros(at.shape[0], dtype=bool)
    if ((~knot).any() and not _auto_between(problem)) or (
            knot.any() and not _auto_knots(problem)):
        return None
    try:
        sub = inserted_as(problem, at)
    except ValueError:  # another path's intervals, or closer than samples may be
        return None
    return sub if warm_start.key == StructureKey.of(sub) else None


def _auto_between(problem: PlanningProblem) -> bool:
    """Whether ``problem`` asks for tracking between samples ``auto`` (in exact mode)."""
    tol = problem.tracking
    return tol.between_samples is BetweenSamples.AUTO and tol.mode is TrackingMode.EXACT


def _knot_times(problem: PlanningProblem, chatter: np.ndarray, pad: int) -> np.ndarray:
    """The free knots' times (s) for ``problem``'s plan chattering in the intervals
    ``chatter`` (N,): the midpoints of those and ``pad`` intervals either side (round the
    wrap of a closed path), between samples on the path only (a knot's target is the
    interpolant: in a run-up it would be the placeholder's), and not in halves of intervals
    that have a knot already."""
    N = problem.n_intervals
    shifts = np.arange(-pad, pad + 1)
    idx = np.arange(N)[:, None] + shifts[None, :]
    if problem.cyclic:
        near = chatter[idx % N].any(axis=1)
    else:
        inside = (idx >= 0) & (idx < N)
        near = (chatter[np.clip(idx, 0, N - 1)] & inside).any(axis=1)
    on_path, knot = problem.followed_mask, problem.knot_mask
    return midpoint_times(problem, near & on_path[:-1] & on_path[1:]
                          & ~(knot[:-1] | knot[1:]))


def _sample_limit(problem: PlanningProblem, tuning: Tuning, growth: float | None = None
                  ) -> int:
    """How many samples a plan of ``problem`` may have with those it inserts: ``growth``
    (default ``tuning.between_samples_max_growth``) times the request's own (not counting
    any inserted already), and never more than ``between_samples_max_samples`` (the NLP
    builds are not charged to the budget, and the service sizes its timeouts on the
    request)."""
    own = int(np.count_nonzero(~problem.inserted_mask))
    growth = tuning.between_samples_max_growth if growth is None else growth
    return min(int(growth * own), tuning.between_samples_max_samples)


def _split_skipped(run: _Run, times: np.ndarray, limit: int, time_s: float, min_s: float
                   ) -> str:
    """Why ``run``'s plan is not refined onto samples inserted at ``times`` (s; "" when it
    is): none to insert, more than ``limit`` samples with them, or ``time_s`` of the budget
    to do it in, under ``min_s``."""
    return ("its intervals are too short to split" if times.size == 0
            else f"the plan would have more than {limit} samples"
            if run.planned.t_s.size + times.size > limit
            else f"{time_s:.1f} s of the budget left" if time_s < min_s else "")


def _steps_free(run: _Run) -> bool:
    """Whether ``run``'s plan was made with the base's command steps free of the request's
    ``limits.base_ramp_error_m`` (Planner._with_free_ramps) and not brought within it since."""
    lim, planned = run.problem.limits, run.planned.limits
    assert lim is not None and planned is not None
    return planned.base_ramp_error_m != lim.base_ramp_error_m


def _auto_knots(problem: PlanningProblem) -> bool:
    """Whether ``problem`` asks for free knots where a plan chatters (in exact mode)."""
    tol = problem.tracking
    return tol.knots is Knots.AUTO and tol.mode is TrackingMode.EXACT


def _straying(run: _Run, result: PlanResult,
              max_parts: int = TUNING.between_samples_max_parts) -> np.ndarray | None:
    """In how many parts (N,) to split each interval of ``run``'s samples where ``result``,
    a plan ``run`` may return, strays beyond twice the tolerances between them (from its
    dense evaluation; :func:`~solver.subdivide.parts_for`), None where it strays nowhere.
    Intervals beside the corners :mod:`solver.corners` calls too sharp count too: its bound is
    rough, and samples inserted beside them let a plan round them (a 0.4 m square's 90-degree
    corners at 0.2 m/s: 1.48 mm between samples)."""
    if not (run.dense and result.success):
        return None
    ratio = run.dense_for(result).metrics.between_ratio_by_interval
    assert ratio is not None
    straying = ratio > BETWEEN_SAMPLES_TOLERANCE_FACTOR
    if not straying.any():
        return None
    return parts_for(ratio, straying, max_parts)


def _closer_to_singularities(problem: PlanningProblem, first: PlanResult,
                             again: PlanResult) -> str:
    """Which singularities ``again`` passes closer to than ``first`` did, by more than a
    tenth of the margin the singularity term asks for (counted up to that margin), as "the
    wrist singularity (|sin q5| 0.000, was 0.254)"; "" when none, or the term is off. Two
    plans at the singularity (|sin q5| 6e-9 and 1e-9) are not told apart.

    The seed triangle held between samples passes the wrist singularity at every sample,
    from any start and at any weight of the term up to 1: there the samples' plan is kept."""
    assert first.trajectory is not None and again.trajectory is not None
    if problem.weights.singularity == 0.0:
        return ""
    a, b = first.trajectory.metrics, again.trajectory.metrics
    out = []
    for name, was, now, margin, unit in (
            ("the wrist singularity", a.wrist_singularity_margin_min,
             b.wrist_singularity_margin_min, SINGULARITY_MARGIN, "|sin q5| {:.3f}"),
            ("the elbow singularity", a.elbow_singularity_margin_min,
             b.elbow_singularity_margin_min, SINGULARITY_MARGIN, "|sin q3| {:.3f}"),
            ("the shoulder's axis", a.shoulder_singularity_margin_min_m,
             b.shoulder_singularity_margin_min_m, SHOULDER_MARGIN_M, "{:.3f} m")):
        if min(was, margin) - now > 0.1 * margin:
            out.append(f"{name} ({unit.format(now)}, was {unit.format(was)})")
    return ", ".join(out)


# A row broken by more than this is planned again (_repair): Ipopt's acceptable constraint
# violation, 10x what a converged solve meets; the kept plan's rounding reaches ~2e-9 (the
# 12000-sample job's cyclic wrap: its base x after 12000 integrated arcs).
_REPAIR_VIOLATION = 1e-8


def _broken_rows(tr: Transcription, w: np.ndarray, par: np.ndarray, lbg: np.ndarray,
                 ubg: np.ndarray) -> np.ndarray:
    """Which rows of ``tr``'s NLP the point ``w`` breaks by more than _REPAIR_VIOLATION."""
    g = np.asarray(tr.solver.get_function("nlp_g")(w, par)).ravel()
    return ~(np.maximum(lbg - g, g - ubg) <= _REPAIR_VIOLATION)  # NaN: broken


def _row_samples(tr: Transcription) -> tuple[np.ndarray, np.ndarray]:
    """The first and last sample each row of ``tr``'s NLP ties (n_g,) each; -1 for a row
    that ties distant samples (a cyclic path's wrap) or is not mapped here."""
    first, last = np.full(tr.n_g, -1), np.full(tr.n_g, -1)
    k_node, k_int = np.arange(tr.N + 1), np.arange(tr.N)
    for rows, k, span in ((tr.g_pos, k_node, 0), (tr.g_ori[:, None], k_node, 0),
                          (tr.g_sh, k_node, 0), (tr.g_clr, k_node, 0), (tr.g_dyn, k_int, 1),
                          (tr.g_mid, k_int, 1),
                          (tr.g_acc, k_int[:-1], 2)):  # acc: the commands of k and k+1
        rows = np.asarray(rows)
        if rows.size == 0:
            continue
        rows = rows.reshape(len(k), -1)
        ks = np.broadcast_to(k[:, None], rows.shape)
        valid = rows >= 0
        first[rows[valid]] = ks[valid]
        last[rows[valid]] = ks[valid] + span
    return first, last


def _stretches(first: np.ndarray, last: np.ndarray, n_intervals: int, repair: Repair
               ) -> list[tuple[int, int]] | None:
    """Sample ranges (a, b), inclusive, covering the broken rows' samples ``first``..``last``
    with ``repair.pad_samples`` either side, each rounded up to a multiple of
    ``repair.round_to`` samples (so that stretches share built NLPs), merged where they touch
    and rounded again; None when they would cover more than ``repair.max_share`` of the
    samples."""
    n = n_intervals + 1
    cover = np.zeros(n + 1, dtype=int)
    np.add.at(cover, np.maximum(first - repair.pad_samples, 0), 1)
    np.add.at(cover, np.minimum(last + repair.pad_samples + 1, n), -1)
    bad = np.cumsum(cover[:-1]) > 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.view(np.int8), [0]])))
    out: list[tuple[int, int]] = []
    for a, end in zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True):
        while True:  # rounded, then merged with the one before it touches, rounded again
            size = min(-(-(end - a) // repair.round_to) * repair.round_to, n)
            a = max(min(a, n - size), 0)
            if not (out and a <= out[-1][1] + 1):
                break
            a, end = out.pop()[0], max(end, a + size)
        out.append((a, a + size - 1))
    if sum(b - a + 1 for a, b in out) > repair.max_share * n:
        return None
    return out


def _stretch_problem(problem: PlanningProblem, a: int, b: int) -> PlanningProblem:
    """Samples a..b of ``problem`` as a path of their own: open, free at both ends (the
    caller holds its edges), with no fixed start."""
    orientations = (None if problem.orientations_xyzw is None
                    else problem.orientations_xyzw[a:b + 1])
    tracked = None if problem.tracked is None else problem.tracked_mask[a:b + 1]
    return dataclasses.replace(problem, t_s=problem.t_s[a:b + 1],
                               positions_world_m=problem.positions_world_m[a:b + 1],
                               orientations_xyzw=orientations, tracked=tracked, cyclic=False,
                               boundary=Boundary.FREE, start=None,
                               inserted=_sliced(problem.inserted, slice(a, b + 1)))


def _sliced(marks: np.ndarray | None, which: slice | np.ndarray) -> np.ndarray | None:
    """A problem's per-sample labels (``inserted``) for the samples ``which`` of it."""
    return None if marks is None else np.asarray(marks)[which]


def _repair_note(problem: PlanningProblem, stretches: list[tuple[int, int]]) -> str:
    """What the message says of a repaired refinement: where the full grid was planned."""
    t = problem.t_s
    if not stretches:
        return "refined by resampling alone: the coarse plan meets every row of the full grid"
    spans = ", ".join(f"{t[a]:.2f} .. {t[b]:.2f}" for a, b in stretches[:3])
    more = f" and {len(stretches) - 3} more stretches" if len(stretches) > 3 else ""
    n = sum(b - a + 1 for a, b in stretches)
    return (f"refined only at t = {spans} s{more} ({n} of {t.size} samples; elsewhere the "
            f"coarse plan resampled meets every row of the full grid)")


def _coarse_problem(problem: PlanningProblem, idx: np.ndarray,
                    budget_s: float) -> PlanningProblem:
    """``problem`` on the samples ``idx`` alone, with a budget of ``budget_s``."""
    orientations = (None if problem.orientations_xyzw is None
                    else problem.orientations_xyzw[idx])
    # A run-up's or run-out's samples stay untracked on the coarse grid too.
    tracked = None if problem.tracked is None else problem.tracked_mask[idx]
    return dataclasses.replace(problem, t_s=problem.t_s[idx],
                               positions_world_m=problem.positions_world_m[idx],
                               orientations_xyzw=orientations, tracked=tracked,
                               max_solve_time_s=budget_s, inserted=_sliced(problem.inserted, idx))


def _no_plan(problem: PlanningProblem, status: Status, why: Diagnostic,
             budget: Budget) -> PlanResult:
    """A result without a trajectory: the problem was not even attempted."""
    return PlanResult(False, status, why.message, 0, budget.build_s, budget.spent_s(), 0.0,
                      "not_run", problem.t_s, diagnostics=(why,),
                      joint_names=problem.robot.arm_joints)


def _trajectory(problem: PlanningProblem, tr: Transcription, w: np.ndarray
                ) -> tuple[Trajectory, np.ndarray]:
    """The motion of the NLP point ``w`` with its end-effector poses and metrics (their
    clearance not yet measured: see :func:`_result`), and the end-effector rotations
    (N+1, 3, 3) in the world."""
    n = tr.n
    X, U = tr.unpack(w)
    q, qd, base = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
    after = U[0] if problem.cyclic else np.zeros(tr.nu)
    qdd = np.vstack([U[:, :n], after[:n]])
    cmd = np.vstack([U[:, n:], after[n:]])
    p_ee, R_ee = ee_poses_world(problem.robot, q, base)
    metrics = compute_metrics(problem, q, qd, qdd, base, p_ee, R_ee)
    return Trajectory(problem.t_s, q, qd, qdd, base, cmd, p_ee, matrix_to_quat_xyzw(R_ee),
                      metrics), R_ee


@dataclass(frozen=True)
class _Dense:
    """A trajectory with its dense metrics in place, what its user is advised of, and the
    trajectory it was made from (its solve's result's)."""

    source: Trajectory
    trajectory: Trajectory
    advised: tuple[Diagnostic, ...]
    metrics: DenseMetrics


def _with_dense_metrics(problem: PlanningProblem, traj: Trajectory) -> _Dense:
    """The returned plan's metrics from a dense evaluation of its exact motion (once a plan:
    at 2400 samples it costs ~0.4 s): clearance and tracking between the samples; and what
    the plan should tell its user (near singularities, beyond the tolerance between)."""
    d = dense_metrics(problem, traj.q_rad, traj.qdot_rad_s, traj.qddot_rad_s2,
                      traj.base_pose_world, traj.base_cmd)
    metrics = dataclasses.replace(traj.metrics,
                                  position_error_between_max_m=d.position_error_between_max_m,
                                  orientation_error_between_max_deg=(
                                      d.orientation_error_between_max_deg),
                                  clearance_min_m=d.clearance_min_m,
                                  clearance_pair=d.clearance_pair, clearance_t_s=d.clearance_t_s)
    advised = plan_advisories(problem, traj.q_rad, d, traj.base_cmd)
    return _Dense(traj, dataclasses.replace(traj, metrics=metrics), tuple(advised), d)


def _constrained_clearance(problem: PlanningProblem, traj: Trajectory, dense: bool
                           ) -> tuple[Trajectory, tuple[Diagnostic, ...], _Dense | None]:
    """``traj`` with the clearance at the instants the NLP constrains (samples and
    midpoints) in its metrics, where it falls short there, and, when ``dense``, the
    trajectory's dense metrics: those instants are among the dense ones, so one evaluation
    gives both (a separate report at 2 instants an interval cost 2.5 ms a warm answer)."""
    if dense:
        d = _with_dense_metrics(problem, traj)
        m = d.metrics
        low, pair, t, short = (m.constrained_clearance_min_m, m.constrained_clearance_pair,
                               m.constrained_clearance_t_s, m.clearance_shortfalls)
    else:
        d = None
        c = clearance_report(problem, traj.q_rad, traj.qdot_rad_s, traj.qddot_rad_s2,
                             traj.base_pose_world, traj.base_cmd, steps=2)
        low, pair, t, short = c.min_m, c.pair, c.t_s, c.shortfalls
    metrics = dataclasses.replace(traj.metrics, clearance_min_m=low, clearance_pair=pair,
                                  clearance_t_s=t)
    return dataclasses.replace(traj, metrics=metrics), short, d


def _result(problem: PlanningProblem, tr: Transcription, w: np.ndarray, status: Status,
            ipopt_status: str, iterations: int, start: _Start, dense: bool = False
            ) -> tuple[PlanResult, _Dense | None]:
    """The result of one solve: its trajectory, re-checked, and why it fails if it does;
    with ``dense`` (a plan that may be returned), its dense metrics when it passes the other
    checks (else the clearance is measured at the constrained instants alone)."""
    traj, R_ee = _trajectory(problem, tr, w)
    problems = check_plan(problem, traj.q_rad, traj.qdot_rad_s, traj.qddot_rad_s2,
                          traj.base_pose_world, traj.base_cmd, traj.ee_position_world_m, R_ee)
    solved = status in (Status.SOLVED, Status.SOLVED_ACCEPTABLE)
    traj, short, d = _constrained_clearance(problem, traj, dense and solved and not problems)
    problems += short
    success = solved and not problems
    m = traj.metrics
    if success:
        message = (f"planned {problem.n_intervals + 1} samples in {iterations} iterations; "
                   f"max position error {m.position_error_norm_max_m * 1e3:.3f} mm, "
                   f"max orientation error {m.orientation_error_max_deg:.3f} deg")
    else:
        why = _FAILURE_WHY.get(status, "the plan fails its checks")
        if status is Status.TIME_LIMIT:
            why = f"time budget of {problem.max_solve_time_s:g} s spent"
        problems += failure_hints(problem, start.ik_error_m)
        problems += binding_limits(problem, traj.qdot_rad_s, traj.qddot_rad_s2, traj.base_cmd)
        problems += binding_clearance(problem, traj.q_rad, traj.qdot_rad_s, traj.qddot_rad_s2,
                                      traj.base_pose_world, traj.base_cmd)
        detail = "; ".join(d.message for d in problems[:4])
        message = f"{why} (Ipopt: {ipopt_status})" + (f": {detail}" if detail else "")
        if solved:
            status = Status.NUMERICAL_ERROR
    return PlanResult(success, status, message, iterations, 0.0, 0.0, start.guess_time_s,
                      ipopt_status, problem.t_s, trajectory=traj, diagnostics=tuple(problems),
                      joint_names=problem.robot.arm_joints), (
        None if d is None else dataclasses.replace(d, source=traj))


_DEFAULT = Planner()


def plan(problem: PlanningProblem, warm_start: WarmStart | PlanResult | None = None,
         progress: Progress | None = None) -> PlanResult:
    """Plan ``problem`` with this process' shared :class:`Planner` (and its NLP cache)."""
    return _DEFAULT.plan(problem, warm_start, progress)
