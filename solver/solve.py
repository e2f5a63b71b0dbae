"""The solve: reachability pre-check, cached NLP, initial guess or warm start, Ipopt, result.

``plan(problem)`` is the entry point; a :class:`Planner` holds the per-process cache of built
NLPs (one per :class:`StructureKey` and way of starting), so repeated request shapes skip the
build. Long trajectories are planned coarse-to-fine (``Planner._refine``): first on every few
samples, then on all of them from that plan. When every initial guess fails, two last resorts
follow: coarse-to-fine from every other sample for a shorter path, and for a cyclic one the
open path's plan closed into a loop (``Planner._close_open_plan``).
"""

from __future__ import annotations

import dataclasses
import time
from collections import OrderedDict

import casadi as ca
import numpy as np

from robots.frames import laps, matrix_to_quat_xyzw
from robots.kinematics import kinematics_for
from robots.spec import get_robot
from solver.guess import (
    LAST_RESORT_FACTORS,
    LAST_RESORT_MAX_COARSE_STEP_S,
    LAST_RESORT_MIN_INTERVALS,
    coarse_indices,
    from_coarse_plan,
    guess_strategies,
    initial_guess,
)
from solver.metrics import check_plan, compute_metrics, ee_poses_world
from solver.problem import Boundary, PlanningProblem
from solver.result import Diagnostic, PlanResult, Status, WarmStart, status_from_ipopt
from solver.transcription import StructureKey, Transcription


class _Budget(ca.Callback):
    """Ipopt iteration callback that stops the solve before its wall-time or iteration budget.

    Ipopt's own limits are fixed when the solver is built; budgets differ per request, so the
    built solver carries this callback and each request sets its deadline. It stops when the
    next iteration, as long as the last one, would end past the deadline.
    """

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self._nx, self._ng, self._np = nx, ng, np_
        self.deadline = float("inf")
        self.max_iterations = 10**9
        self.iterations = 0
        self.last = 0.0
        self.step_s = 0.0
        self.reason = ""
        self.construct("budget", {})

    def arm(self, budget_s: float, max_iterations: int) -> None:
        now = time.perf_counter()
        self.deadline = now + budget_s
        self.max_iterations = max_iterations
        self.iterations = 0
        self.last = now
        self.step_s = 0.0
        self.reason = ""

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self._nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self._ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg: list) -> list:
        now = time.perf_counter()
        self.step_s = now - self.last
        self.last = now
        self.iterations += 1
        if now + self.step_s > self.deadline:
            self.reason = "time"
            return [1]
        if self.iterations >= self.max_iterations:
            self.reason = "iterations"
            return [1]
        return [0]


_ALTERNATIVE_MAX_ITERATIONS = 250
# The first guess gets more, but not all of max_iterations: a solve still going after 400
# iterations does better giving way to the next guess. Capped (third session, 200 robustness
# cases), 9 cases took another path, each faster (case 131 16 s instead of 34 s, 061 10 s
# instead of 20 s), the same 189 of 190 solved, 445 s in all instead of 485 s.
_FIRST_GUESS_MAX_ITERATIONS = 400


# A coarse plan gets at most this share of the budget left (the refinement needs the rest).
_COARSE_BUDGET_SHARE = 0.5
# Below this much budget left, a coarse plan cut short by its share seeds the full solve
# rather than giving way to the cold strategies.
_COLD_FALLBACK_MIN_S = 10.0


class _Built:
    def __init__(self, key: StructureKey, start: str) -> None:
        self.tr = Transcription(key, start=start, callback_factory=_Budget)
        assert isinstance(self.tr.callback, _Budget)
        self.budget: _Budget = self.tr.callback
        self.build_time_s = self.tr.build_time_s


def _reachability(problem: PlanningProblem) -> Diagnostic | None:
    """Targets out of reach for every base pose (the base only moves in the floor plane).

    The test is on height alone: the end effector's height does not depend on the base pose,
    so a target above or below the arm's height range (within the position tolerance) is
    unreachable wherever the base goes.
    """
    kin = kinematics_for(problem.robot)
    z_lo, z_hi = kin.height_range_m()
    margin = problem.tracking.position_tolerance_m + 1e-4
    z = problem.positions_world_m[:, 2]
    excess = np.maximum(z - (z_hi + margin), (z_lo - margin) - z)
    bad = excess > 0
    if not np.any(bad):
        return None
    t = problem.t_s[bad]
    where = f"t = {t[0]:.3f} s" if t.size == 1 else f"t = {t[0]:.3f} .. {t[-1]:.3f} s"
    return Diagnostic(
        "unreachable",
        f"target out of reach for every base pose at {where} ({t.size} samples): up to "
        f"{excess.max():.3f} m beyond the heights the end effector can reach "
        f"({z_lo:.3f} .. {z_hi:.3f} m)",
        [float(x) for x in t[:50]], float(excess.max()), float(z_hi))


def _binding_limits(problem: PlanningProblem, qd: np.ndarray, qdd: np.ndarray,
                    cmd: np.ndarray) -> list[Diagnostic]:
    """Limits the failed solve's last iterate presses against (within 1 %), with when."""
    lim = problem.limits
    assert lim is not None
    t = problem.t_s
    names = get_robot(problem.robot).arm_joints
    out: list[Diagnostic] = []

    def check(kind: str, what: str, values: np.ndarray, cap: float, tt: np.ndarray) -> None:
        at = np.abs(values) >= 0.99 * cap
        if np.any(at):
            ts = tt[at]
            out.append(Diagnostic(kind, f"{what} at its limit ({cap:g}) at t = {ts[0]:.3f} .. "
                                  f"{ts[-1]:.3f} s ({ts.size} samples)",
                                  [float(x) for x in ts[:50]], float(np.max(np.abs(values))),
                                  float(cap)))

    for j, name in enumerate(names):
        check("binding_limit", f"{name} speed", qd[:, j], lim.qdot_max_rad_s[j], t)
        check("binding_limit", f"{name} acceleration", qdd[:-1, j], lim.qddot_max_rad_s2[j],
              t[:-1])
    fwd = cmd[:-1, 0]
    check("binding_limit", "base forward speed", np.maximum(fwd, 0.0), lim.v_forward_max_m_s,
          t[:-1])
    check("binding_limit", "base backward speed", np.minimum(fwd, 0.0), lim.v_backward_max_m_s,
          t[:-1])
    check("binding_limit", "base turn rate", cmd[:-1, 1], lim.omega_max_rad_s, t[:-1])
    return out


class Planner:
    """Plans problems, caching one built NLP per structure (robot, sample count, modes)."""

    def __init__(self, cache_size: int = 16) -> None:
        self._cache: OrderedDict[tuple[StructureKey, str], _Built] = OrderedDict()
        self.cache_size = cache_size

    def _get(self, key: StructureKey, start: str) -> tuple[_Built, float]:
        """The built NLP of ``key`` whose solves begin ``start`` (cold, warm or refine)."""
        ck = (key, start)
        built = self._cache.get(ck)
        if built is not None:
            self._cache.move_to_end(ck)
            return built, 0.0
        built = _Built(key, start)
        self._cache[ck] = built
        while len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return built, built.build_time_s

    def plan(
        self, problem: PlanningProblem, warm_start: WarmStart | PlanResult | None = None
    ) -> PlanResult:
        """Plan ``problem``; never raises for a plan that cannot be made (see ``status``)."""
        spec = get_robot(problem.robot)
        t_start = time.perf_counter()
        unreachable = _reachability(problem)
        if unreachable is not None:
            return PlanResult(
                False,
                Status.UNREACHABLE,
                unreachable.message,
                0,
                0.0,
                time.perf_counter() - t_start,
                0.0,
                "not_run",
                problem.t_s,
                diagnostics=[unreachable],
                joint_names=spec.arm_joints,
            )
        key = StructureKey.of(problem)
        if isinstance(warm_start, PlanResult):
            warm_start = warm_start.warm_start
        if warm_start is not None and warm_start.key != key:
            warm_start = None  # a plan of another structure cannot seed this one
        build_time = 0.0
        warm_note = ""
        if warm_start is not None:
            built, build_time = self._get(key, "warm")
            tr = built.tr
            X_ws, _ = tr.unpack(warm_start.x)
            winding = laps(X_ws[:, -1])
            warm = self._attempt(problem, built, build_time, t_start, 0.0, warm_start.x,
                                 warm_start.lam_x, warm_start.lam_g, winding,
                                 warm_start.q_posture, None)
            if warm.success or warm.status is Status.TIME_LIMIT:
                warm.message += " [warm-started from the given plan]"
                warm.warm_started = True
                return warm
            # A warm start from a plan too different to help: plan cold.
            warm_note = f" [the warm start ended {warm.status.value}: planned cold]"
        idx = coarse_indices(problem)
        refined, build_time, used = self._refine(problem, key, t_start, build_time, idx)
        if refined is not None:
            refined.message += warm_note
            return refined

        built, cold_build = self._get(key, "cold")
        build_time += cold_build
        tr = built.tr
        # Cold: try the guess strategies in turn until one solves or the budget is spent.
        tried: list[tuple[str, PlanResult]] = []
        for strategy in guess_strategies(problem):
            spent = time.perf_counter() - t_start - build_time
            if tried and spent > 0.9 * problem.max_solve_time_s:
                break
            t0 = time.perf_counter()
            guess = initial_guess(problem, strategy,
                                  deadline=t_start + build_time + problem.max_solve_time_s)
            guess_time = time.perf_counter() - t0
            zeros_x, zeros_g = np.zeros(tr.n_w), np.zeros(tr.n_g)
            # Alternatives get a bounded effort: where they help they converge quickly.
            cap = _ALTERNATIVE_MAX_ITERATIONS if tried else _FIRST_GUESS_MAX_ITERATIONS
            max_it = min(problem.max_iterations, cap)
            result = self._attempt(problem, built, build_time, t_start, guess_time,
                                   tr.pack(guess.X, guess.U), zeros_x, zeros_g,
                                   guess.winding, guess.X[:, : tr.n], guess.ik_error_m,
                                   max_it)
            tried.append((strategy, result))
            # max_iterations bounds each solve: one that spends it gives way to the next
            # guess, while the time budget bounds them all.
            if result.success or result.status is Status.TIME_LIMIT:
                break
        final = next((r for _, r in tried if r.success), tried[0][1])
        if len(tried) > 1:
            others = ", ".join(f"{name}: {r.status.value}" for name, r in tried)
            final.message += f" [initial guesses tried: {others}]"
            final.iterations = sum(r.iterations for _, r in tried)
            final.guess_time_s = sum(r.guess_time_s for _, r in tried)
        if used:
            final.message += f" [after a coarse-to-fine attempt that failed in {used} iterations]"
            final.iterations += used
        # Last resorts, in turn, while the guesses' plan fails and time is left.
        for resort in ("coarse", "open"):
            spent = time.perf_counter() - t_start - build_time
            if (final.success or final.status is Status.TIME_LIMIT
                    or spent >= 0.9 * problem.max_solve_time_s):
                break
            last: PlanResult | None = None
            if resort == "coarse" and idx is None:
                last_idx = coarse_indices(problem, LAST_RESORT_MIN_INTERVALS,
                                          LAST_RESORT_MAX_COARSE_STEP_S, LAST_RESORT_FACTORS)
                last, build_time, _ = self._refine(problem, key, t_start, build_time, last_idx)
            elif resort == "open" and problem.cyclic:
                last, build_time = self._close_open_plan(problem, key, t_start, build_time)
            if last is not None and last.success:
                last.message += f" [after the initial guesses failed: {final.status.value}]"
                last.iterations += final.iterations
                final = last
        final.message += warm_note
        final.solve_time_s = time.perf_counter() - t_start - build_time
        return final

    def _close_open_plan(self, problem: PlanningProblem, key: StructureKey, t_start: float,
                         build_time: float) -> tuple[PlanResult | None, float]:
        """Last resort for a cyclic plan: plan the path open, then close that plan's loop.

        Without the wrap (free boundary velocities) a path can solve where every cyclic guess
        fails (robustness case 132: a fixed start 0.8 m from a wall ellipse); its plan, start
        and end apart, then seeds the cyclic solve. Returns (plan or None, build time).
        """
        left = problem.max_solve_time_s - (time.perf_counter() - t_start - build_time)
        open_problem = dataclasses.replace(problem, cyclic=False, boundary=Boundary.FREE,
                                           max_solve_time_s=max(_COARSE_BUDGET_SHARE * left,
                                                                1e-3))
        ro = self.plan(open_problem)
        build_time += ro.build_time_s
        if not ro.success:
            return None, build_time
        assert ro.q_rad is not None and ro.qdot_rad_s is not None
        assert ro.base_pose_world is not None and ro.qddot_rad_s2 is not None
        assert ro.base_cmd is not None
        X = np.hstack([ro.q_rad, ro.qdot_rad_s, ro.base_pose_world])
        U = np.hstack([ro.qddot_rad_s2[:-1], ro.base_cmd[:-1]])
        # The laps the open plan's heading winds over the path: the loop closes on those.
        winding = laps(X[:, -1])
        built, cold_build = self._get(key, "cold")
        build_time += cold_build
        tr = built.tr
        result = self._attempt(problem, built, build_time, t_start, ro.solve_time_s,
                               tr.pack(X, U), np.zeros(tr.n_w), np.zeros(tr.n_g), winding,
                               ro.q_rad, None)
        result.message += f" [closed from an open plan, {ro.iterations} iterations]"
        result.iterations += ro.iterations
        return result, build_time

    def _refine(self, problem: PlanningProblem, key: StructureKey, t_start: float,
                build_time: float, idx: np.ndarray | None
                ) -> tuple[PlanResult | None, float, int]:
        """Plan a long trajectory coarse-to-fine: (plan or None, build time, iterations used).

        The plan is None when coarse-to-fine does not apply or fails.

        The coarse problem (the samples ``idx``, see ``guess.coarse_indices``) is planned with
        ``plan`` itself and half the budget left, so a very long trajectory descends several
        levels; its plan, resampled exactly onto the full grid, starts the full solve with a
        small barrier. A coarse plan that fails, or a refinement that fails other than by the
        time budget, leaves the cold strategies the rest of the budget (but see below for a
        coarse plan out of time).
        """
        if idx is None:
            return None, build_time, 0
        # Even with the budget spent the coarse levels run (each stops at once), so requests
        # of one structure take one path through the levels.
        left = problem.max_solve_time_s - (time.perf_counter() - t_start - build_time)
        orientations = (None if problem.orientations_xyzw is None
                        else problem.orientations_xyzw[idx])
        coarse = dataclasses.replace(problem, t_s=problem.t_s[idx],
                                     positions_world_m=problem.positions_world_m[idx],
                                     orientations_xyzw=orientations,
                                     max_solve_time_s=max(_COARSE_BUDGET_SHARE * left, 1e-3))
        rc = self.plan(coarse)
        build_time += rc.build_time_s
        # A coarse plan that failed (a coarser step can make a path harder) leaves the rest of
        # the budget to the cold strategies, unless it ran out of time and what is left is too
        # short for them (their IK guess alone takes ~1 s at 2000 samples and cannot be cut
        # short): then its last iterate seeds the full solve, which stops in time and says so.
        # max_iterations bounds each Ipopt solve, as for the cold strategies.
        left = problem.max_solve_time_s - (time.perf_counter() - t_start - build_time)
        out_of_time = rc.status is Status.TIME_LIMIT and left < _COLD_FALLBACK_MIN_S
        if not (rc.success or (out_of_time and rc.q_rad is not None)):
            return None, build_time, rc.iterations
        assert rc.q_rad is not None and rc.qdot_rad_s is not None
        assert rc.base_pose_world is not None and rc.qddot_rad_s2 is not None
        assert rc.base_cmd is not None
        base = rc.base_pose_world
        winding = laps(base[:, 2]) if problem.cyclic else 0
        t0 = time.perf_counter()
        guess = from_coarse_plan(problem, idx, rc.q_rad, rc.qdot_rad_s, base,
                                 rc.qddot_rad_s2, rc.base_cmd, winding)
        guess_time = rc.solve_time_s + time.perf_counter() - t0
        built, fine_build = self._get(key, "refine")
        build_time += fine_build
        tr = built.tr
        zeros_x, zeros_g = np.zeros(tr.n_w), np.zeros(tr.n_g)
        result = self._attempt(problem, built, build_time, t_start, guess_time,
                               tr.pack(guess.X, guess.U), zeros_x, zeros_g, guess.winding,
                               guess.X[:, : tr.n], guess.ik_error_m)
        if not (result.success or result.status is Status.TIME_LIMIT):
            return None, build_time, result.iterations + rc.iterations
        result.message += (f" [refined from a plan of {idx.size} samples, "
                           f"{rc.iterations} iterations]")
        result.iterations += rc.iterations
        return result, build_time, result.iterations

    def _attempt(self, problem: PlanningProblem, built: _Built, build_time: float,
                 t_start: float, guess_time: float, x0: np.ndarray, lam_x0: np.ndarray,
                 lam_g0: np.ndarray, winding: int, q_posture: np.ndarray,
                 ik_err: np.ndarray | None, max_iterations: int | None = None) -> PlanResult:
        """One Ipopt solve from ``x0`` within what is left of the problem's time budget."""
        tr = built.tr
        key = tr.key
        lbx, ubx, lbg, ubg = tr.bounds(problem, winding)
        x0 = np.clip(x0, lbx, ubx)
        # The budget bounds the plan time, which leaves out one-time NLP builds: a request
        # gets the same plan whether or not its structure was built before.
        budget = max(problem.max_solve_time_s - (time.perf_counter() - t_start - build_time),
                     1e-3)
        built.budget.arm(budget, max_iterations or problem.max_iterations)
        sol = tr.solver(x0=x0, p=tr.parameters(problem, q_posture), lbx=lbx, ubx=ubx,
                        lbg=lbg, ubg=ubg, lam_x0=lam_x0, lam_g0=lam_g0)
        stats = tr.solver.stats()
        ipopt_status = str(stats.get("return_status", "unknown"))
        status = status_from_ipopt(ipopt_status)
        if ipopt_status == "User_Requested_Stop":
            status = Status.TIME_LIMIT if built.budget.reason == "time" else Status.MAX_ITERATIONS
        iterations = int(stats.get("iter_count", built.budget.iterations))
        w = np.asarray(sol["x"]).ravel()
        result = self._result(problem, tr, w, status, ipopt_status, iterations, build_time,
                              guess_time, t_start, ik_err)
        result.objective = float(sol["f"])
        result.warm_start = WarmStart(key, w, np.asarray(sol["lam_x"]).ravel(),
                                      np.asarray(sol["lam_g"]).ravel(), q_posture)
        # Plan time without the one-time build: initial guess + solve + result.
        result.solve_time_s = time.perf_counter() - t_start - build_time
        return result

    def _result(
        self,
        problem: PlanningProblem,
        tr: Transcription,
        w: np.ndarray,
        status: Status,
        ipopt_status: str,
        iterations: int,
        build_time: float,
        guess_time: float,
        t_start: float,
        ik_err: np.ndarray | None,
    ) -> PlanResult:
        spec = get_robot(problem.robot)
        n = tr.n
        X, U = tr.unpack(w)
        q, qd, base = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
        after = U[0] if problem.cyclic else np.zeros(tr.nu)
        qdd = np.vstack([U[:, :n], after[:n]])
        cmd = np.vstack([U[:, n:], after[n:]])
        p_ee, R_ee = ee_poses_world(problem.robot, q, base)
        metrics = compute_metrics(problem, q, qd, qdd, base, p_ee, R_ee)
        problems = check_plan(problem, q, qd, qdd, base, cmd, p_ee, R_ee)
        solved = status in (Status.SOLVED, Status.SOLVED_ACCEPTABLE)
        success = solved and not problems
        if success:
            message = (
                f"planned {problem.n_intervals + 1} samples in {iterations} iterations; "
                f"max position error {metrics.position_error_norm_max_m * 1e3:.3f} mm, "
                f"max orientation error {metrics.orientation_error_max_deg:.3f} deg"
            )
        else:
            why = {
                Status.INFEASIBLE: "no plan satisfies the limits and tolerances",
                Status.MAX_ITERATIONS: "iteration budget spent",
                Status.TIME_LIMIT: f"time budget of {problem.max_solve_time_s:g} s spent",
                Status.NUMERICAL_ERROR: "the solver failed numerically",
            }.get(status, "the plan fails its checks")
            problems += self._explain(problem, ik_err)
            problems += _binding_limits(problem, qd, qdd, cmd)
            detail = "; ".join(d.message for d in problems[:4])
            message = f"{why} (Ipopt: {ipopt_status})" + (f": {detail}" if detail else "")
            if solved:
                status = Status.NUMERICAL_ERROR
        return PlanResult(
            success=success,
            status=status,
            message=message,
            iterations=iterations,
            build_time_s=build_time,
            solve_time_s=time.perf_counter() - t_start,
            guess_time_s=guess_time,
            ipopt_status=ipopt_status,
            t_s=problem.t_s,
            q_rad=q,
            qdot_rad_s=qd,
            qddot_rad_s2=qdd,
            base_pose_world=base,
            base_cmd=cmd,
            ee_position_world_m=p_ee,
            ee_orientation_xyzw=matrix_to_quat_xyzw(R_ee),
            metrics=metrics,
            diagnostics=problems,
            joint_names=spec.arm_joints,
        )

    @staticmethod
    def _explain(problem: PlanningProblem, ik_err: np.ndarray | None) -> list[Diagnostic]:
        """Hints at why a solve failed: reference speeds beyond the robot, IK misses."""
        out: list[Diagnostic] = []
        t = problem.t_s
        p = problem.positions_world_m
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
        lim = problem.limits
        assert lim is not None
        # A generous bound on the tool speed the base and arm can reach together.
        kin = kinematics_for(problem.robot)
        arm_speed = kin.reach_bound_m() * float(np.max(lim.qdot_max_rad_s)) * 2.0
        v_cap = max(lim.v_forward_max_m_s, lim.v_backward_max_m_s) + arm_speed
        bad = speed > 0.5 * v_cap
        if np.any(bad):
            k = int(np.argmax(speed))
            out.append(
                Diagnostic(
                    "reference_speed",
                    f"the reference moves at up to {speed[k]:.2f} m/s between "
                    f"t = {t[k]:.3f} s and {t[k + 1]:.3f} s, beyond what the joint and base speed "
                    "limits allow",
                    [float(x) for x in t[:-1][bad][:50]],
                    float(speed[k]),
                    float(v_cap),
                )
            )
        if t.size >= 3:
            # Tool accelerations far above what base and arm deliver together (base 2 m/s^2,
            # UR joints pi rad/s^2 at under a metre): the reference has a burst or a jump.
            h = np.diff(t)
            vel = np.diff(p, axis=0) / h[:, None]
            acc = np.linalg.norm(np.diff(vel, axis=0), axis=1) / (0.5 * (h[:-1] + h[1:]))
            a_cap = (lim.v_accel_max_m_s2 + kin.reach_bound_m()
                     * float(np.max(lim.qddot_max_rad_s2)) * 2.0)
            bad = acc > a_cap
            if np.any(bad):
                k = int(np.argmax(acc))
                out.append(Diagnostic(
                    "reference_acceleration",
                    f"the reference accelerates at up to {acc[k]:.1f} m/s^2 at t = "
                    f"{t[k + 1]:.3f} s (a burst or jump between samples), more than the joint "
                    "and base acceleration limits allow",
                    [float(x) for x in t[1:-1][bad][:50]], float(acc[k]), float(a_cap)))
        if ik_err is not None and not np.all(np.isfinite(ik_err)):
            out.append(Diagnostic(
                "time_limit", "the time budget ran out while the initial guess was built",
                [], None, None))
        elif ik_err is not None:
            miss = ik_err > 0.02
            if np.any(miss):
                ts = t[miss]
                out.append(
                    Diagnostic(
                        "hard_to_reach",
                        f"the initial guess (whole-body IK or a coarser plan) missed the "
                        f"target by up to {ik_err.max():.3f} m at t = {ts[0]:.3f} .. "
                        f"{ts[-1]:.3f} s",
                        [float(x) for x in ts[:50]],
                        float(ik_err.max()),
                        0.02,
                    )
                )
        return out


_DEFAULT = Planner()


def plan(problem: PlanningProblem, warm_start: WarmStart | PlanResult | None = None) -> PlanResult:
    """Plan ``problem`` with this process' shared :class:`Planner` (and its NLP cache)."""
    return _DEFAULT.plan(problem, warm_start)
