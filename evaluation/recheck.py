"""An independent re-check of a returned plan: Pinocchio FK, limits, command replay, cycles,
and the singularity margins and advisories the plan claims.

Deliberately shares no code with ``solver.metrics`` nor ``robots.frames``: it keeps its own
copies of the rotation about z, the quaternion conversion and the unicycle replay, and
recomputes everything from the returned arrays with Pinocchio and numpy, so a bug in the
planner's own checks or helpers cannot hide.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

from robots.spec import get_robot
from solver.problem import OrientationMode, PlanningProblem
from solver.result import PlanResult

_MODELS: dict[str, tuple[pin.Model, pin.Data, int]] = {}


def _model(robot: str) -> tuple[pin.Model, pin.Data, int]:
    if robot not in _MODELS:
        spec = get_robot(robot)
        model = pin.buildModelFromUrdf(str(spec.urdf_path))
        _MODELS[robot] = (model, model.createData(), model.getFrameId(spec.ee_frame))
    return _MODELS[robot]


def _quat_xyzw_to_matrix(quats: np.ndarray) -> np.ndarray:
    """(K, 3, 3) rotations of unit quaternions [x, y, z, w] (Pinocchio's own conversion)."""
    return np.stack([pin.Quaternion(float(w), float(x), float(y), float(z)).normalized()
                     .toRotationMatrix() for x, y, z, w in np.asarray(quats, dtype=float)])


def world_ee(robot: str, q: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    model, data, fid = _model(robot)
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[fid]
    c, s = math.cos(base[2]), math.sin(base[2])
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return np.array([base[0], base[1], 0.0]) + Rz @ M.translation, Rz @ M.rotation


def replay_base(pose0: np.ndarray, cmd: np.ndarray, t: np.ndarray, substeps: int = 1
                ) -> np.ndarray:
    """Integrate (v, omega) held per interval, as a real base executing the commands would.

    A held (v, omega) drives an exact circular arc: over a time dt the base moves by the chord
    v dt sinc(omega dt / 2) along the heading phi + omega dt / 2, and turns by omega dt. The
    replay chains the arcs open loop from ``pose0`` (``substeps`` arcs per interval; the result
    is the same for any count, up to rounding). A numerical scheme (midpoint Euler with 200
    substeps, as before) errs by up to ~1e-6 m on long intervals with fast turns, which is the
    re-check's own tolerance, so it flagged good plans with coarse sampling.
    """
    poses = [np.array(pose0, dtype=float)]
    for k in range(t.size - 1):
        x, y, phi = poses[-1]
        dt = (t[k + 1] - t[k]) / substeps
        v, om = cmd[k]
        half = 0.5 * om * dt
        chord = v * dt * (math.sin(half) / half if abs(half) > 1e-12 else 1.0 - half * half / 6)
        for _ in range(substeps):
            x += chord * math.cos(phi + half)
            y += chord * math.sin(phi + half)
            phi += om * dt
        poses.append(np.array([x, y, phi]))
    return np.stack(poses)


def _planned(problem: PlanningProblem, r: PlanResult) -> tuple[PlanningProblem, list[str]]:
    """The problem whose samples ``r``'s rows are: ``problem``, or ``problem`` on the times
    of the planned one ``r`` carries where it inserted samples (between samples, free
    knots), its targets recomputed here from ``problem`` (linear positions, slerp the shorter
    way) and its tracked flags taken from the plan once its own samples are seen to be
    ``problem``'s (times, marks, tracked or not); what is wrong with the plan's otherwise
    (its targets off these)."""
    planned = r.problem
    if planned is None or planned.t_s.size == problem.t_s.size:
        return problem, []
    t, tp = problem.t_s, planned.t_s
    idx = np.clip(np.searchsorted(tp, t - 1e-9), 0, tp.size - 1)
    if not np.allclose(tp[idx], t, rtol=0.0, atol=1e-9):
        return problem, ["the plan's times lack some of the request's samples"]
    out: list[str] = []
    own = np.zeros(tp.size, dtype=bool)
    own[idx] = True
    if planned.inserted_mask[idx].any() or not planned.inserted_mask[~own].all():
        out.append("the plan marks other samples as inserted than those it added")
    if not np.array_equal(planned.tracked_mask[idx], problem.tracked_mask):
        out.append("the plan follows other samples than the request")
    positions = np.column_stack([np.interp(tp, t, problem.positions_world_m[:, i])
                                 for i in range(3)])
    off = float(np.max(np.linalg.norm(planned.positions_world_m - positions, axis=1)))
    if off > 1e-9:
        out.append(f"the plan's targets lie {off:.3g} m off the request's chords")
    quats = None
    if problem.orientations_xyzw is not None:
        quats = _slerp_xyzw(t, np.asarray(problem.orientations_xyzw, dtype=float), tp)
        if planned.orientations_xyzw is None:
            return problem, ["the plan's problem has no target orientations"]
        theirs = np.asarray(planned.orientations_xyzw, dtype=float)
        theirs = theirs / np.linalg.norm(theirs, axis=1, keepdims=True)
        sign = np.where(np.sum(quats * theirs, axis=1) < 0.0, -1.0, 1.0)[:, None]
        # The angle from the chord between the quaternions: arccos of their dot cannot tell
        # 1e-6 deg from one rounding step below 1.
        chord = np.linalg.norm(quats - sign * theirs, axis=1)
        gap = float(np.degrees(4.0 * np.arcsin(np.clip(chord.max() / 2.0, 0.0, 1.0))))
        if gap > 1e-6:
            out.append(f"the plan's target orientations lie {gap:.3g} deg off the request's "
                       "slerps")
    ours = dataclasses.replace(problem, t_s=tp, positions_world_m=positions,
                               orientations_xyzw=quats, tracked=planned.tracked,
                               inserted=planned.inserted)
    return ours, out


def _slerp_xyzw(t_s: np.ndarray, quats_xyzw: np.ndarray, t_new_s: np.ndarray) -> np.ndarray:
    """Unit quaternions (K, 4, xyzw) at ``t_new_s``: between the samples' either side, the
    shorter way, at the fraction of the interval."""
    k = np.clip(np.searchsorted(t_s, t_new_s, side="right") - 1, 0, t_s.size - 2)
    u = np.clip((t_new_s - t_s[k]) / (t_s[k + 1] - t_s[k]), 0.0, 1.0)
    a = quats_xyzw[k] / np.linalg.norm(quats_xyzw[k], axis=1, keepdims=True)
    b = quats_xyzw[k + 1] / np.linalg.norm(quats_xyzw[k + 1], axis=1, keepdims=True)
    b = np.where(np.sum(a * b, axis=1, keepdims=True) < 0.0, -b, b)
    cos = np.clip(np.sum(a * b, axis=1), -1.0, 1.0)
    angle = np.arccos(cos)
    small = angle < 1e-9
    sin = np.where(small, 1.0, np.sin(angle))
    wa = np.where(small, 1.0 - u, np.sin((1.0 - u) * angle) / sin)
    wb = np.where(small, u, np.sin(u * angle) / sin)
    out = wa[:, None] * a + wb[:, None] * b
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def plan_violations(problem: PlanningProblem, r: PlanResult, pos_tol: float | None = None,
                    ori_tol_deg: float | None = None) -> list[str]:
    """Everything wrong with ``r`` as a plan for ``problem`` (the request's, or the planned
    one with its inserted samples); empty when it is valid."""
    problem, out = _planned(problem, r)
    lim = problem.limits
    assert lim is not None and r.q_rad is not None
    t = problem.t_s
    h = np.diff(t)
    q, qd, qdd, base, cmd = r.q_rad, r.qdot_rad_s, r.qddot_rad_s2, r.base_pose_world, r.base_cmd
    n = q.shape[1]
    assert q.shape == (t.size, n) and cmd.shape == (t.size, 2) and base.shape == (t.size, 3)
    pos_tol = problem.tracking.position_tolerance_m if pos_tol is None else pos_tol
    ori_tol = problem.tracking.orientation_tolerance_deg if ori_tol_deg is None else ori_tol_deg
    R_des = (_quat_xyzw_to_matrix(problem.orientations_xyzw)
             if problem.orientations_xyzw is not None else None)
    worst_p, worst_o, lever_m = 0.0, 0.0, 0.0
    tracked = problem.tracked_mask
    for k in range(t.size):
        p, R = world_ee(problem.robot.name, q[k], base[k])
        lever_m = max(lever_m, float(np.linalg.norm(p[:2] - base[k, :2])))
        if not tracked[k]:
            continue  # a run-up's or run-out's sample: nothing to follow there
        worst_p = max(worst_p, float(np.linalg.norm(p - problem.positions_world_m[k])))
        if R_des is not None and problem.orientation is OrientationMode.FULL:
            c = (np.trace(R_des[k].T @ R) - 1) / 2
            worst_o = max(worst_o, math.degrees(math.acos(min(1.0, max(-1.0, c)))))
        elif R_des is not None and problem.orientation is OrientationMode.TOOL_AXIS:
            c = float(R_des[k][:, 2] @ R[:, 2])
            worst_o = max(worst_o, math.degrees(math.acos(min(1.0, max(-1.0, c)))))
    if worst_p > pos_tol * (1 + 1e-4):
        out.append(f"position error {worst_p:.3e} m > {pos_tol}")
    if worst_o > ori_tol * (1 + 1e-4):
        out.append(f"orientation error {worst_o:.3f} deg > {ori_tol}")
    eps = 1e-6
    if np.any(q < np.array(lim.q_min_rad) - eps) or np.any(q > np.array(lim.q_max_rad) + eps):
        out.append("joint position limit")
    if np.any(np.abs(qd) > np.array(lim.qdot_max_rad_s) + eps):
        out.append("joint speed limit")
    if np.any(np.abs(qdd[:-1]) > np.array(lim.qddot_max_rad_s2) + eps):
        out.append("joint acceleration limit")
    if np.any(cmd[:-1, 0] > lim.v_forward_max_m_s + eps) or np.any(
            cmd[:-1, 0] < -lim.v_backward_max_m_s - eps):
        out.append("base speed limit")
    if np.any(np.abs(cmd[:-1, 1]) > lim.omega_max_rad_s + eps):
        out.append("base turn rate limit")
    if t.size > 2:
        # a step ramped at the limit must fit the shorter interval beside it (else the base
        # driver's ramps overlap and it lags)
        h_side = np.minimum(h[:-1], h[1:])
        acc = np.diff(cmd[:-1], axis=0) / h_side[:, None]
        if np.any(np.abs(acc[:, 0]) > lim.v_accel_max_m_s2 + 1e-5):
            out.append("base acceleration limit")
        if np.any(np.abs(acc[:, 1]) > lim.omega_accel_max_rad_s2 + 1e-5):
            out.append("base angular acceleration limit")
    # The arm: each interval is the double integrator of its held acceleration.
    q_next = q[:-1] + qd[:-1] * h[:, None] + 0.5 * qdd[:-1] * h[:, None] ** 2
    qd_next = qd[:-1] + qdd[:-1] * h[:, None]
    if np.max(np.abs(q_next - q[1:])) > 1e-6 or np.max(np.abs(qd_next - qd[1:])) > 1e-6:
        out.append("joint accelerations do not reproduce positions/velocities")
    replay = replay_base(base[0], cmd, t)
    drift = float(np.max(np.linalg.norm(replay[:, :2] - base[:, :2], axis=1)))
    if drift > 1e-6:
        out.append(f"base commands drift {drift:.2e} m from the poses")
    heading_drift = float(np.max(np.abs(replay[:, 2] - base[:, 2])))
    if heading_drift > 1e-6:
        out.append(f"base commands drift {heading_drift:.2e} rad from the headings")
    if problem.cyclic:
        dphi = (base[-1, 2] - base[0, 2] + math.pi) % (2 * math.pi) - math.pi
        res = max(np.max(np.abs(q[-1] - q[0])), np.max(np.abs(qd[-1] - qd[0])),
                  np.max(np.abs(base[-1, :2] - base[0, :2])), abs(dphi))
        if res > 1e-6:
            out.append(f"cyclic residual {res:.2e}")
        if np.max(np.abs(cmd[-1] - cmd[0])) > 0 or np.max(np.abs(qdd[-1] - qdd[0])) > 0:
            out.append("cyclic: command after the last sample is not the first command")
    elif problem.boundary.value == "rest" and (
            np.max(np.abs(qd[[0, -1]])) > 1e-9 or np.max(np.abs(cmd[[0, -2, -1]])) > 1e-9):
        out.append("not at rest at the boundaries")
    if problem.start is not None:
        if problem.start.base_pose_world is not None and np.max(
                np.abs(base[0] - np.array(problem.start.base_pose_world))) > 1e-9:
            out.append("fixed start base pose not held")
        if problem.start.q_rad is not None and np.max(
                np.abs(q[0] - np.array(problem.start.q_rad))) > 1e-9:
            out.append("fixed start joints not held")
    out.extend(singularity_claim_violations(t, q, r, problem.robot.name))
    out.extend(ramp_claim_violations(problem, r, lever_m))
    return out


def ramp_claim_violations(problem: PlanningProblem, r: PlanResult, lever_m: float
                          ) -> list[str]:
    """Steps between ``r``'s successive held base commands beyond what the request's
    ``limits.base_ramp_error_m`` e allows must be advised (a ``base_ramp_error`` diagnostic
    naming them): a driver ramping at a lags a step du by du^2 / (2 a), so v steps above
    sqrt(2 a e); a heading lag moves the tool by its distance from the base's origin L times
    the lag, so omega steps above sqrt(2 alpha e / L), L = ``lever_m`` the farthest the
    plan's tool gets from that origin in the floor plane at its samples (no more than the
    planner's lever, the arm's reach bound: a step flagged here is beyond the planner's
    bound too). A closed path's last
    command steps to its first at the last sample (the row after it is the first command)."""
    lim = problem.limits
    assert lim is not None and r.q_rad is not None
    e, t, cmd = float(lim.base_ramp_error_m), problem.t_s, r.base_cmd
    if not math.isfinite(e) or t.size < 3:
        return []
    caps = np.array([math.sqrt(2.0 * lim.v_accel_max_m_s2 * e),
                     math.sqrt(2.0 * lim.omega_accel_max_rad_s2 * e / max(lever_m, 1e-3))])
    if problem.cyclic:
        du, t_step = np.abs(np.diff(cmd, axis=0)), t[1:]
    else:
        du, t_step = np.abs(np.diff(cmd[:-1], axis=0)), t[1:-1]
    t_over = t_step[(du > caps * (1.0 + 1e-5)).any(axis=1)]
    if not t_over.size:
        return []
    advisory = next((d for d in r.diagnostics if d.kind == "base_ramp_error"), None)
    if advisory is None:
        return [f"base command steps beyond limits.base_ramp_error_m at {t_over.size} samples "
                f"(from t = {t_over[0]:.3f} s; up to {du[:, 0].max():.3f} m/s, "
                f"{du[:, 1].max():.3f} rad/s) and no base_ramp_error advisory"]
    named = np.asarray(advisory.t_s, dtype=float)
    listed = t_over if named.size < 50 else t_over[t_over <= named[-1] + 1e-9]
    missing = listed[~np.isclose(listed[:, None], named[None, :], atol=1e-9).any(axis=1)]
    if missing.size:
        return [f"base_ramp_error leaves out {missing.size} samples whose base command steps "
                f"exceed limits.base_ramp_error_m (the first at t = {missing[0]:.3f} s)"]
    return []


# The service's contract (README): a plan whose wrist (|sin q5|) or elbow (|sin q3|) comes
# closer than this to its singularity at a sample says so in a diagnostic. Kept here as its
# own number, not imported from the planner, so a changed planner constant shows up.
SINGULARITY_MARGIN = 0.15
_SINGULAR_JOINTS = (("wrist", 4), ("elbow", 2))  # UR: singular where sin q5 / sin q3 = 0
# UR arms: the shoulder is singular where the wrist_3 joint's origin lies on joint 1's axis
# within the arm's plane; the planner advises under 0.1 m (its own number, kept here apart).
SHOULDER_MARGIN_M = 0.10


def singularity_claim_violations(t_s: np.ndarray, q_rad: np.ndarray, r: PlanResult,
                                 robot: str | None = None) -> list[str]:
    """What is wrong with the singularity margins ``r`` claims, recomputed from its joints
    ``q_rad`` (N+1, n) at the samples ``t_s`` (s): the metrics' minima of |sin q5|, |sin q3|
    (and, given the ``robot``'s name, of the shoulder distance); a
    ``near_<wrist|elbow|shoulder>_singularity`` diagnostic wherever a sample is under its
    margin, naming that minimum and (the first of) those samples; none where no sample is."""
    claims = {d.kind: d for d in r.diagnostics}
    out: list[str] = []
    for name, j in _SINGULAR_JOINTS:
        out += _margin_claims(name, f"|sin q{j + 1}|", np.abs(np.sin(q_rad[:, j])),
                              getattr(r.metrics, f"{name}_singularity_margin_min"),
                              SINGULARITY_MARGIN, t_s, claims)
    if robot is not None:
        out += _margin_claims("shoulder", "shoulder distance", shoulder_distances_m(robot, q_rad),
                              r.metrics.shoulder_singularity_margin_min_m, SHOULDER_MARGIN_M,
                              t_s, claims)
    return out


def _margin_claims(name: str, what: str, margin: np.ndarray, claimed_min: float,
                   threshold: float, t_s: np.ndarray, claims: dict) -> list[str]:
    out: list[str] = []
    if abs(claimed_min - float(margin.min())) > 1e-9:
        out.append(f"{name} singularity margin claimed {claimed_min:.6f}, "
                   f"is {margin.min():.6f}")
    below_t_s = t_s[margin < threshold]
    advisory = claims.get(f"near_{name}_singularity")
    if advisory is None:
        if below_t_s.size:
            out.append(f"{name} under the singularity margin at {below_t_s.size} samples "
                       f"(from t = {below_t_s[0]:.3f} s) without an advisory")
        return out
    if not below_t_s.size:
        out.append(f"near_{name}_singularity advised, but every {what} >= {threshold}")
        return out
    listed = np.asarray(advisory.t_s, dtype=float)
    # The advisory may list only the first of many samples (the planner keeps 50).
    if (listed.size < min(below_t_s.size, 50) or listed.size > below_t_s.size
            or np.max(np.abs(listed - below_t_s[:listed.size])) > 1e-9):
        out.append(f"near_{name}_singularity names other times than the "
                   f"{below_t_s.size} samples under the margin")
    if advisory.value is None or abs(advisory.value - float(margin.min())) > 1e-9:
        out.append(f"near_{name}_singularity claims a minimum of {advisory.value}, "
                   f"is {margin.min():.6f}")
    return out


def shoulder_distances_m(robot: str, q_rad: np.ndarray) -> np.ndarray:
    """|Distance| (m) of the wrist_3 joint's origin from joint 1's axis along the arm plane's
    radial direction (joint 2's axis x joint 1's), from Pinocchio's joint Jacobians (their
    angular rows are the joint axes in the base frame), one posture at a time."""
    model, data, _ = _model(robot)
    out = np.empty(len(q_rad))
    for k, q in enumerate(np.asarray(q_rad, dtype=float)):
        pin.computeJointJacobians(model, data, q)
        J = pin.getJointJacobian(model, data, 6, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        radial = np.cross(J[3:, 1], J[3:, 0])
        out[k] = abs(radial @ (data.oMi[6].translation - data.oMi[1].translation)
                     ) / np.linalg.norm(radial)
    return out
