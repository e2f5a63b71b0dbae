"""Prototype bench: the old ZOH-acceleration model against the jerk model (MMPLAN_JERK_MODEL).

One cold solve per case from the first guess strategy, both models built the same way
(Transcription(..., block_derivatives=False), i.e. CasADi's own derivatives, expanded SX), no
second plans (margins, between samples). Usage:
  MMPLAN_JERK_MODEL=0|1 python bench.py CASE...   with CASE name:pos_mm:ori_deg
  add --planner to also run the production planner (old model only).
"""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

import solver.transcription as trm
from evaluation.controller import acceleration_sign_flip_run
from evaluation.report import seed_problem
from robots.frames import unicycle_steps
from solver.guess import guess_strategies, initial_guess
from solver.metrics import between_sample_errors, ee_poses_world, orientation_errors_deg
from solver.problem import Tracking
from solver.transcription import StructureKey, Transcription, elbow_enters_margin

trm.IPOPT_OPTIONS["ipopt.max_iter"] = 1000
trm.IPOPT_OPTIONS["ipopt.max_wall_time"] = 300.0
JERK = trm.JERK_MODEL
STEPS = 8
if os.environ.get("JB_PRINT") == "1":
    trm.IPOPT_OPTIONS["ipopt.print_level"] = 5
    trm.IPOPT_OPTIONS["ipopt.max_iter"] = 1


def _plain(o):
    return o.item() if hasattr(o, "item") else str(o)


def guess_in_layout(problem, tr, g):
    """The guess (old layout) in the transcription's layout: a at the nodes from the guess's
    held qddot (the node's interval; the last node the first's when cyclic), j from their
    differences."""
    n = tr.n
    if not JERK:
        return g.X, g.U
    h = np.diff(problem.t_s)
    qdd = g.U[:, :n]
    a = np.vstack([qdd, qdd[:1] if problem.cyclic else qdd[-1:]])
    j = np.diff(a, axis=0) / h[:, None]
    X = np.column_stack([g.X[:, :2 * n], a, g.X[:, 2 * n:]])
    U = np.column_stack([j, g.U[:, n:]])
    return X, U


def arm_dense(t, X, U, n, steps):
    """(q, qd, qdd) at steps instants per interval (+ the last sample), exact for the model."""
    h = np.diff(t)
    frac = np.arange(steps) / steps
    k = np.repeat(np.arange(h.size), steps)
    tau = (h[:, None] * frac[None, :]).ravel()[:, None]
    q, qd = X[k, :n], X[k, n:2 * n]
    if JERK:
        a, j = X[k, 2 * n:3 * n], U[k, :n]
        qs = q + qd * tau + a * tau ** 2 / 2 + j * tau ** 3 / 6
        qds = qd + a * tau + j * tau ** 2 / 2
    else:
        a = U[k, :n]
        qs = q + qd * tau + a * tau ** 2 / 2
        qds = qd + a * tau
    return k, tau.ravel(), qs, qds


def replay(t, X, U, n, pose):
    """Max |state - integrated state| over the nodes (arm part), exact integration per step."""
    k, tau, _, _ = arm_dense(t, X, U, n, 1)
    h = np.diff(t)
    q, qd = X[:-1, :n], X[:-1, n:2 * n]
    H = h[:, None]
    if JERK:
        a, j = X[:-1, 2 * n:3 * n], U[:, :n]
        nxt = np.hstack([q + qd * H + a * H ** 2 / 2 + j * H ** 3 / 6,
                         qd + a * H + j * H ** 2 / 2, a + j * H])
        arm = X[1:, :3 * n]
    else:
        a = U[:, :n]
        nxt = np.hstack([q + qd * H + a * H ** 2 / 2, qd + a * H])
        arm = X[1:, :2 * n]
    base = unicycle_steps(X[:-1, pose], U[:, n], U[:, n + 1], h)
    return float(np.max(np.abs(nxt - arm))), float(np.max(np.abs(base - X[1:, pose])))


def run_case(name, pos_mm, ori_deg):
    problem = seed_problem(name, tracking=Tracking(position_tolerance_m=pos_mm * 1e-3,
                                                   orientation_tolerance_deg=ori_deg))
    key = StructureKey.of(problem)
    t0 = time.perf_counter()
    tr = Transcription(key, problem.robot, "cold", block_derivatives=False)
    build_s = time.perf_counter() - t0
    n = tr.n
    strategy = guess_strategies(problem)[0]
    g = initial_guess(problem, strategy)
    Xg, Ug = guess_in_layout(problem, tr, g)
    par = tr.parameters(problem, g.X[:, :n])
    x0 = tr.pack(Xg, Ug)
    outs = []
    q_side = None
    for attempt in ("first", "margins"):
        lbx, ubx, lbg, ubg = tr.bounds(problem, g.winding, q_side)
        t1 = time.perf_counter()
        sol = tr.solver(x0=np.clip(x0, lbx, ubx), p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        wall_s = time.perf_counter() - t1
        out, q = measure(problem, tr, sol, wall_s, build_s, strategy, pos_mm, ori_deg, name)
        out["attempt"] = attempt
        print(json.dumps(out, default=_plain), flush=True)
        outs.append(out)
        X0, _ = tr.unpack(np.clip(x0, lbx, ubx))
        if attempt == "margins" or not elbow_enters_margin(X0[:, :n], q):
            break
        q_side = X0[:, :n]
    return outs


def measure(problem, tr, sol, wall_s, build_s, strategy, pos_mm, ori_deg, name):
    n = tr.n
    st = tr.solver.stats()
    w = np.asarray(sol["x"]).ravel()
    X, U = tr.unpack(w)
    pose = tr.pose_slice
    t = problem.t_s
    h = np.diff(t)
    q, qd, base = X[:, :n], X[:, n:2 * n], X[:, pose]
    # node tracking
    p_ee, R_ee = ee_poses_world(problem.robot, q, base)
    e_pos = np.linalg.norm(p_ee - problem.positions_world_m, axis=1)
    e_ori = orientation_errors_deg(problem.target_rotations(), R_ee, problem.orientation)
    # dense tracking between samples
    k, tau, qs, qds = arm_dense(t, X, U, n, STEPS)
    poses = unicycle_steps(base[k], U[k, n], U[k, n + 1], tau)
    states = np.vstack([np.hstack([qs, qds, poses]), np.hstack([q[-1], qd[-1], base[-1]])])
    t_d = np.append(t[k] + tau, t[-1])
    pos_b, ori_b, _, _ = between_sample_errors(problem, t_d, states)
    # accelerations
    if JERK:
        a_nodes = X[:, 2 * n:3 * n]  # (N+1, n); piecewise linear between them
        j = U[:, :n]
        smooth = float(np.sum(h * (np.sum(a_nodes[:-1] ** 2, 1)
                                   + np.sum(a_nodes[:-1] * j, 1) * h
                                   + np.sum(j ** 2, 1) * h ** 2 / 3)))
        acc_rows = a_nodes
        qdd_max = float(np.max(np.abs(a_nodes)))
    else:
        acc_rows = np.vstack([U[:, :n], U[:1, :n]])  # held values, as the answer's rows
        smooth = float(np.sum(np.sum(U[:, :n] ** 2, 1) * h))
        qdd_max = float(np.max(np.abs(U[:, :n])))
    da = np.diff(acc_rows, axis=0)  # successive differences of the accelerations (N, n)
    da_rows = np.vstack([da, da[:1]])  # the function drops its last row
    # the jerk of the old model is a train of impulses da; of the new, da / h held
    flips_a = acceleration_sign_flip_run(acc_rows)  # floor 0.1 rad/s^2 (the report's)
    flips_da = acceleration_sign_flip_run(da_rows, 0.1)  # da floor 0.1 rad/s^2 a step
    flips_da0 = acceleration_sign_flip_run(da_rows, 1e-3)
    rep_arm, rep_base = replay(t, X, U, n, pose)
    jac = tr.solver.get_function("nlp_jac_g")
    hes = tr.solver.get_function("nlp_hess_l")
    nnz_j = int(jac.sparsity_out(1).nnz())
    nnz_h = int(hes.sparsity_out(0).nnz())
    ok = bool(st["success"]) and e_pos.max() <= pos_mm * 1e-3 + 1e-8 \
        and e_ori.max() <= ori_deg * (1 + 1e-6)
    out = dict(model="jerk" if JERK else "old", case=f"{name}:{pos_mm}mm:{ori_deg}deg",
               strategy=strategy.value, ipopt=st["return_status"], success=ok,
               iterations=int(st["iter_count"]), ipopt_wall_s=round(wall_s, 2),
               t_wall_total=round(float(st.get("t_wall_total", np.nan)), 2),
               build_s=round(build_s, 2), objective=float(sol["f"]),
               node_pos_max_mm=round(1e3 * float(e_pos.max()), 4),
               node_ori_max_deg=round(float(e_ori.max()), 4),
               between_pos_max_mm=round(1e3 * pos_b, 3), between_ori_max_deg=round(ori_b, 3),
               flip_run_a=flips_a, flip_run_da=flips_da, flip_run_da_nofloor=flips_da0,
               qdd_max=round(qdd_max, 3), smoothness=round(smooth, 4),
               qd_max_nodes=round(float(np.max(np.abs(qd))), 3),
               qd_max_dense=round(float(np.max(np.abs(qds))), 3),
               replay_arm=rep_arm, replay_base=rep_base,
               n_w=tr.n_w, n_g=tr.n_g, nnz_jac_g=nnz_j, nnz_hess_l=nnz_h)
    out["sin_q3_min"] = round(float(np.min(np.abs(np.sin(qs[:, 2])))), 3)
    out["sin_q5_min"] = round(float(np.min(np.abs(np.sin(qs[:, 4])))), 3)
    if os.environ.get("JB_SAVE"):  # the plan's arrays, for a closer look
        np.savez(os.path.join(os.environ["JB_SAVE"],
                              f"out_{out['model']}_{name}_{pos_mm}_{ori_deg}.npz"), X=X, U=U, t=t)
    return out, q


def run_planner(name, pos_mm, ori_deg):
    from solver.solve import plan
    problem = seed_problem(name, tracking=Tracking(position_tolerance_m=pos_mm * 1e-3,
                                                   orientation_tolerance_deg=ori_deg))
    r = plan(problem)
    tj = r.trajectory
    out = dict(model="old-planner", case=f"{name}:{pos_mm}mm:{ori_deg}deg",
               success=r.success, iterations=r.iterations,
               attempts=[(a.strategy.value, a.status.value, a.iterations) for a in r.attempts],
               flip_run_a=acceleration_sign_flip_run(tj.qddot_rad_s2),
               qdd_max=round(float(np.max(np.abs(tj.qddot_rad_s2))), 3),
               smoothness=round(tj.metrics.smoothness, 4),
               between_pos_max_mm=round(1e3 * tj.metrics.position_error_between_max_m, 3),
               between_ori_max_deg=round(tj.metrics.orientation_error_between_max_deg, 3),
               solve_time_s=round(r.solve_time_s, 2))
    print(json.dumps(out, default=_plain), flush=True)


if __name__ == "__main__":
    planner = "--planner" in sys.argv
    for arg in [a for a in sys.argv[1:] if not a.startswith("--")]:
        nm, pm, od = arg.split(":")
        if planner:
            run_planner(nm, float(pm), float(od))
        else:
            run_case(nm, float(pm), float(od))
