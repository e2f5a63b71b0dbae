"""The seed's planner, reimplemented faithfully: Bernstein polynomials, penalties, SciPy SLSQP.

Decision variables
    Each of the nine configuration variables q1..q6, x, y, phi is one Bernstein polynomial of
    degree 10 over the whole horizon, ``v(t) = sum_i c_i B_{i,10}((t - t0) / T)``: 11
    coefficients per variable, 9 x 11 = 99 coefficients in all (the seed's count). The base
    commands are not variables: they are derived afterwards, as the seed did.

Cost (sums over the N+1 samples, as the seed's code; derivatives in physical time, per second)
    1e-4 (sum ||qddot||^2 + w2 sum (xdot^2 + ydot^2))              smoothness and base motion
    + 200 sum r^2                                                  the relaxed equalities
    + 1e-3 sum softplus(A xi - b)                                  the relaxed joint limits
with w2 = 100 and the residuals r:
    position      [x, y, 0] + Rz(phi) p_base(q) - p_d                    3 per sample
    orientation   k(R) - k(R_d) and cos th(R) - cos th(R_d), k the axis part of the skew
                  part of R ((R - R^T) / 2 as a vector), cos th = (tr R - 1) / 2   4 per sample
    nonholonomic  xdot sin(phi) - ydot cos(phi)                          1 per sample
    terminal      cyclic: q, qdot, qddot, x, y, xdot, ydot, phi, phidot at t_f minus at t_0;
                  otherwise, with ``Boundary.REST``: qdot, xdot, ydot, phidot at t_0 and t_f
The joint limits are also linear inequality constraints on the sampled joint values.
``scipy.optimize.minimize(method="SLSQP", maxiter=600)`` from the zero vector, with the exact
gradient from CasADi (the seed used autograd).

Output: joints and base pose sampled at the time stamps; base command
``v = sign(xdot) sqrt(xdot^2 + ydot^2)``, ``omega = phidot`` at each stamp, which the seed's ROS
node published and held until the next stamp. ``qddot_rad_s2`` is the acceleration at each stamp.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from math import comb

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from evaluation.baselines.common import finish_result
from solver.problem import Boundary, OrientationMode, PlanningProblem
from solver.result import PlanResult, Status

DEGREE = 10
N_CONFIG = 9  # q1..q6, x, y, phi


@dataclass(frozen=True)
class SeedSettings:
    """The seed's constants (its code's values are the defaults)."""

    degree: int = DEGREE
    w_scale: float = 1e-4  # multiplies (sum qddot^2 + w2 sum base speed^2)
    w2: float = 100.0
    w_equality: float = 200.0
    w_limits: float = 1e-3
    maxiter: int = 600
    ftol: float = 1e-6  # SciPy's default


def bernstein_basis(s: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bernstein basis B_{i,n}(s) and its first two s-derivatives, each (len(s), n + 1)."""
    s = np.asarray(s, dtype=float)

    def basis(n: int) -> np.ndarray:
        if n < 0:
            return np.zeros((s.size, 0))
        i = np.arange(n + 1)
        return np.array([comb(n, k) for k in i]) * s[:, None] ** i * (1 - s[:, None]) ** (n - i)

    def pad(b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = np.zeros((s.size, 1))
        return np.hstack([z, b]), np.hstack([b, z])  # B_{i-1}, B_i for i = 0..n

    n = degree
    b0 = basis(n)
    lo, hi = pad(basis(n - 1))
    b1 = n * (lo - hi)  # n (B_{i-1,n-1} - B_{i,n-1})
    b2 = np.zeros((s.size, n + 1))
    if n >= 2:  # n (n - 1) (B_{i-2,n-2} - 2 B_{i-1,n-2} + B_{i,n-2})
        b2n = basis(n - 2)
        b2[:, 2:] += b2n
        b2[:, 1:-1] -= 2 * b2n
        b2[:, :-2] += b2n
        b2 *= n * (n - 1)
    return b0, b1, b2


def _vee_skew(R: ca.SX) -> ca.SX:
    return 0.5 * ca.vertcat(R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])


def _cos_angle(R: ca.SX) -> ca.SX:
    return 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)


class ThesisSLSQP:
    """The seed's NLP for one problem: CasADi cost and gradient, sampling matrices, limits."""

    def __init__(self, problem: PlanningProblem, settings: SeedSettings | None = None) -> None:
        self.problem = problem
        self.settings = st = settings or SeedSettings()
        t = problem.t_s
        T = float(t[-1] - t[0])
        b0, b1, b2 = bernstein_basis((t - t[0]) / T, st.degree)
        self.B0, self.B1, self.B2 = b0, b1 / T, b2 / T**2  # physical-time derivatives
        self.n_coef = st.degree + 1
        self.n_var = N_CONFIG * self.n_coef
        kin = problem.robot
        lim = problem.limits
        assert lim is not None
        self.q_min = np.asarray(lim.q_min_rad, dtype=float)
        self.q_max = np.asarray(lim.q_max_rad, dtype=float)

        xi = ca.SX.sym("xi", self.n_var)
        C = ca.reshape(xi, self.n_coef, N_CONFIG)  # column j: the coefficients of variable j
        V, Vd, Vdd = ca.mtimes(ca.DM(self.B0), C), ca.mtimes(ca.DM(self.B1), C), \
            ca.mtimes(ca.DM(self.B2), C)
        p_des = problem.positions_world_m
        R_des = problem.target_rotations()
        use_rot = problem.orientation is not OrientationMode.FREE
        smooth = ca.sumsqr(Vdd[:, :6])
        base_speed = ca.sumsqr(Vd[:, 6:8])
        residuals: list[ca.SX] = []
        for k in range(t.size):
            q = V[k, :6].T
            x, y, phi = V[k, 6], V[k, 7], V[k, 8]
            p_b, R_b = kin.fk_base(q)
            c, s = ca.cos(phi), ca.sin(phi)
            Rz = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
            p_w = ca.vertcat(x, y, 0) + ca.mtimes(Rz, p_b)
            residuals.append(p_w - p_des[k])
            if use_rot:
                R_w = ca.mtimes(Rz, R_b)
                Rd = R_des[k]
                kd = 0.5 * np.array([Rd[2, 1] - Rd[1, 2], Rd[0, 2] - Rd[2, 0],
                                     Rd[1, 0] - Rd[0, 1]])
                residuals.append(_vee_skew(R_w) - kd)
                residuals.append(_cos_angle(R_w) - 0.5 * (np.trace(Rd) - 1.0))
            residuals.append(Vd[k, 6] * ca.sin(phi) - Vd[k, 7] * ca.cos(phi))
        if problem.cyclic:
            for M in (V, Vd):
                residuals.append((M[-1, :] - M[0, :]).T)
            residuals.append((Vdd[-1, :6] - Vdd[0, :6]).T)
        elif problem.boundary is Boundary.REST:
            residuals.append(Vd[0, :].T)
            residuals.append(Vd[-1, :].T)
        r = ca.vertcat(*residuals)
        Q = V[:, :6]
        viol = ca.vertcat(ca.vec(Q - ca.repmat(ca.DM(self.q_max).T, t.size, 1)),
                          ca.vec(ca.repmat(ca.DM(self.q_min).T, t.size, 1) - Q))
        softplus = ca.sum1(ca.log1p(ca.exp(viol)))
        cost = (st.w_scale * (smooth + st.w2 * base_speed) + st.w_equality * ca.sumsqr(r)
                + st.w_limits * softplus)
        self.cost_fn = ca.Function("seed_cost", [xi], [cost, ca.gradient(cost, xi)])
        self.residual_fn = ca.Function("seed_residuals", [xi], [r])
        # Linear joint-limit constraints on the samples: q_min <= B0 c_j <= q_max.
        rows = []
        for j in range(6):
            A = np.zeros((t.size, self.n_var))
            A[:, j * self.n_coef:(j + 1) * self.n_coef] = self.B0
            rows.append(A)
        A = np.vstack(rows)
        self.A_ineq = np.vstack([-A, A])  # constraint: b_ineq + A_ineq xi >= 0
        self.b_ineq = np.concatenate([np.repeat(self.q_max, t.size),
                                      -np.repeat(self.q_min, t.size)])

    def sample(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        C = np.asarray(xi, dtype=float).reshape(N_CONFIG, self.n_coef).T
        return self.B0 @ C, self.B1 @ C, self.B2 @ C


def solve_thesis_slsqp(problem: PlanningProblem, settings: SeedSettings | None = None,
                       progress: bool = True, label: str = "") -> PlanResult:
    """Plan ``problem`` with the seed's method; progress on stderr every 50 iterations."""
    t_build = time.perf_counter()
    nlp = ThesisSLSQP(problem, settings)
    st = nlp.settings
    build_time = time.perf_counter() - t_build
    calls = {"n": 0}

    def fun(xi: np.ndarray) -> tuple[float, np.ndarray]:
        f, g = nlp.cost_fn(xi)
        calls["n"] += 1
        return float(f), np.asarray(g).ravel()

    iteration = {"k": 0}
    t0 = time.perf_counter()

    def callback(xi: np.ndarray) -> None:
        iteration["k"] += 1
        if progress and iteration["k"] % 50 == 0:
            f = float(nlp.cost_fn(xi)[0])
            print(f"  thesis_slsqp {label}: iteration {iteration['k']}, cost {f:.5g}, "
                  f"{time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)

    constraint = {"type": "ineq", "fun": lambda xi: nlp.b_ineq + nlp.A_ineq @ xi,
                  "jac": lambda xi: nlp.A_ineq}
    res = minimize(fun, np.zeros(nlp.n_var), jac=True, method="SLSQP",
                   constraints=[constraint], callback=callback,
                   options={"maxiter": st.maxiter, "ftol": st.ftol})
    solve_time = time.perf_counter() - t0
    V, Vd, Vdd = nlp.sample(res.x)
    q, qdot, qddot = V[:, :6], Vd[:, :6], Vdd[:, :6]
    base_pose = V[:, 6:9].copy()
    xd, yd, phid = Vd[:, 6], Vd[:, 7], Vd[:, 8]
    v = np.sign(xd) * np.hypot(xd, yd)
    base_cmd = np.column_stack([v, phid])
    if res.success:
        status = Status.SOLVED
    elif res.status == 9:
        status = Status.MAX_ITERATIONS
    else:
        status = Status.NUMERICAL_ERROR
    if progress:
        print(f"  thesis_slsqp {label}: {res.message} after {res.nit} iterations, "
              f"{solve_time:.1f} s", file=sys.stderr, flush=True)
    return finish_result(
        problem, success=bool(res.success), status=status, message=str(res.message),
        iterations=int(res.nit), build_time_s=build_time, solve_time_s=solve_time,
        solver_status=f"SLSQP:{res.status}", q=q, qdot=qdot, qddot=qddot,
        base_pose=base_pose, base_cmd=base_cmd, objective=float(res.fun))
