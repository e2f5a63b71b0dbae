"""Why a plan cannot be made, and where: unreachable targets, binding limits, hints.

Each function returns :class:`~solver.result.Diagnostic` objects that name the time stamps and
the worst value against its limit, for the service to pass on as they are.
"""

from __future__ import annotations

import numpy as np

from solver.corners import Corners, sharp_corners, tool_accel_bound_m_s2
from solver.metrics import DenseMetrics, shoulder_distances_m
from solver.problem import (
    SHOULDER_MARGIN_M,
    SINGULARITY_MARGIN,
    BetweenSamples,
    PlanningProblem,
    TrackingMode,
)
from solver.result import Diagnostic
from solver.transcription import (
    BETWEEN_SAMPLES_TOLERANCE_FACTOR,
    command_step_bounds,
    ramp_lever_m,
)


def unreachable_targets(problem: PlanningProblem) -> Diagnostic | None:
    """Targets out of reach for every base pose (the base only moves in the floor plane).

    The test is on height alone: the end effector's height does not depend on the base pose,
    so a target above or below the arm's height range (within the position tolerance) is
    unreachable wherever the base goes.
    """
    kin = problem.robot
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


def binding_limits(problem: PlanningProblem, qd: np.ndarray, qdd: np.ndarray,
                    cmd: np.ndarray) -> list[Diagnostic]:
    """Limits the failed solve's last iterate presses against (within 1 %), with when."""
    lim = problem.limits
    assert lim is not None
    t = problem.t_s
    names = problem.robot.arm_joints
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
    step = command_step_bounds(problem)
    du, at, _ = command_steps(problem, cmd)
    pressed = ramp_bound_steps(problem, cmd, 0.99)
    for c, what in enumerate(("base speed", "base turn rate")):
        if pressed[:, c].any():
            ts = t[at[pressed[:, c]]]
            out.append(Diagnostic(
                "binding_limit", f"{what} steps at the bound limits.base_ramp_error_m sets on "
                f"them ({step[c]:.3g}) at t = {ts[0]:.3f} .. {ts[-1]:.3f} s ({ts.size} samples)",
                [float(x) for x in ts[:50]], float(du[pressed[:, c], c].max()),
                float(step[c])))
    return out


def command_steps(problem: PlanningProblem, base_cmd: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The steps between successive held base commands ``base_cmd`` (N+1, 2: v m/s, omega
    rad/s; the row after the last sample a closed path's first command): (M, 2) their sizes,
    (M,) the sample each is at, (M,) the shorter interval (s) beside each. M = N - 1 on an
    open path; N on a closed one, whose last step (the last command to the first, at sample
    N) wraps round onto interval 0."""
    h = np.diff(problem.t_s)
    if problem.cyclic:
        return (np.abs(np.diff(base_cmd, axis=0)), np.arange(1, h.size + 1),
                np.minimum(h, np.roll(h, -1)))
    return (np.abs(np.diff(base_cmd[:-1], axis=0)), np.arange(1, h.size),
            np.minimum(h[:-1], h[1:]))


def ramp_bound_steps(problem: PlanningProblem, base_cmd: np.ndarray, fraction: float = 1.0
                     ) -> np.ndarray:
    """(M, 2) bool over :func:`command_steps`: the steps at ``fraction`` of the bound
    ``limits.base_ramp_error_m`` puts on them (:func:`command_step_bounds`) or beyond, where
    that bound is tighter than the acceleration limit over the shorter interval beside."""
    lim = problem.limits
    assert lim is not None
    du, _, h_side = command_steps(problem, base_cmd)
    step = command_step_bounds(problem)
    accel_cap = h_side[:, None] * np.array([lim.v_accel_max_m_s2, lim.omega_accel_max_rad_s2])
    return (step[None, :] < accel_cap) & (du >= fraction * step[None, :])


def failure_hints(problem: PlanningProblem, ik_err: np.ndarray | None) -> list[Diagnostic]:
    """Hints at why a solve failed: reference speeds beyond the robot, IK misses."""
    out: list[Diagnostic] = []
    t = problem.t_s
    p = problem.positions_world_m
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    lim = problem.limits
    assert lim is not None
    # A generous bound on the tool speed the base and arm can reach together.
    kin = problem.robot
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
        a_cap = tool_accel_bound_m_s2(problem, arm_factor=2.0)
        bad = acc > a_cap
        if np.any(bad):
            k = int(np.argmax(acc))
            out.append(Diagnostic(
                "reference_acceleration",
                f"the reference accelerates at up to {acc[k]:.1f} m/s^2 at t = "
                f"{t[k + 1]:.3f} s (a burst or jump between samples), more than the joint "
                "and base acceleration limits allow",
                [float(x) for x in t[1:-1][bad][:50]], float(acc[k]), float(a_cap)))
    corner = _corner_hint(problem)
    if corner is not None:
        out.append(corner)
    if ik_err is not None and not np.all(np.isfinite(ik_err)):
        out.append(Diagnostic(
            "time_limit", "the time budget ran out while the initial guess was built",
            [], None, None))
    elif ik_err is not None:
        # A run-up's or run-out's target is a placeholder: only tracked samples can be missed.
        ik_err = np.where(problem.tracked_mask, ik_err, 0.0)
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


def _corner_hint(problem: PlanningProblem) -> Diagnostic | None:
    """With tracking between samples on: the corners left to the samples (see
    :mod:`solver.corners`), every other midpoint held; a hint at why a solve failed."""
    tracking = problem.tracking
    if not (tracking.between_samples is BetweenSamples.ON
            and tracking.mode is TrackingMode.EXACT):
        return None
    c = sharp_corners(problem)
    if not c.samples.size:
        return None
    return _corner_diagnostic(problem, c, (
        "only the samples were held there, every other midpoint within twice the tolerance "
        "(tracking.between_samples 'auto' returns the samples' plan where that fails)"))


def _corner_diagnostic(problem: PlanningProblem, c: Corners, then: str) -> Diagnostic:
    """``reference_corner``: the corners ``c``, the acceleration the sharpest takes, and
    ``then`` (what the plan did there)."""
    k = int(np.argmax(c.need_m_s2))
    return Diagnostic(
        "reference_corner",
        f"between samples the reference turns too sharply to be followed at t = "
        f"{_stamps(c.t_s)} s ({c.samples.size} samples): rounding within "
        f"{problem.tracking.position_tolerance_m * 1e3:.1f} mm takes up to "
        f"{c.need_m_s2[k]:.1f} m/s^2 at the tool (t = {c.t_s[k]:.3f} s), against a rough "
        f"{c.cap_m_s2:.1f} m/s^2 from the limits; {then}",
        [float(x) for x in c.t_s[:50]], float(c.need_m_s2[k]), float(c.cap_m_s2))


def _stamps(t_s: np.ndarray) -> str:
    """The first five time stamps (s), and ' ...' if there are more."""
    return ", ".join(f"{x:.3f}" for x in t_s[:5]) + (" ..." if t_s.size > 5 else "")


def plan_advisories(problem: PlanningProblem, q_rad: np.ndarray, dense: DenseMetrics,
                    base_cmd: np.ndarray | None = None) -> list[Diagnostic]:
    """What a returned plan tells its user beyond its success: the samples where it passes
    near the wrist or elbow singularity (|sin q5|, |sin q3| below SINGULARITY_MARGIN; ``q_rad``
    (N+1, n) at the samples) or the shoulder's (the wrist within SHOULDER_MARGIN_M of joint
    1's axis in the arm's plane), where its base commands (``base_cmd`` (N+1, 2)) step beyond
    what ``limits.base_ramp_error_m`` allows, and the instants between samples where the
    tool strays beyond the tolerance (from the plan's dense evaluation, ``dense``)."""
    out = _singularity_advisories(problem.t_s, q_rad)
    out += _shoulder_advisories(problem, q_rad)
    if base_cmd is not None:
        out += _ramp_advisory(problem, base_cmd)
    tol = problem.tracking
    if tol.mode is TrackingMode.EXACT and dense.between_ratio_by_interval is not None:
        out += _corner_advisory(problem, dense.between_ratio_by_interval)
    if dense.beyond_tolerance_count:
        advice = ("; tracking.between_samples 'auto' or 'on' holds twice the tolerance there "
                  "where the limits allow" if tol.between_samples is BetweenSamples.OFF else "")
        out.append(Diagnostic(
            "beyond_tolerance_between_samples",
            f"between samples the tool strays up to "
            f"{dense.position_error_between_max_m * 1e3:.1f} mm / "
            f"{dense.orientation_error_between_max_deg:.2f} deg from the request's interpolant,"
            f" beyond {tol.position_tolerance_m * 1e3:.1f} mm / "
            f"{tol.orientation_tolerance_deg:g} deg, at {dense.beyond_tolerance_count} instants"
            f" of the dense evaluation, the first at t = {dense.beyond_tolerance_t_s[0]:.3f} s "
            f"and the last at {dense.beyond_tolerance_last_t_s:.3f} s{advice}",
            list(dense.beyond_tolerance_t_s), dense.position_error_between_max_m,
            tol.position_tolerance_m))
    return out


def _corner_advisory(problem: PlanningProblem, ratio_by_interval: np.ndarray
                     ) -> list[Diagnostic]:
    """The corners the tool cannot round beside which a plan strays beyond twice the
    tolerance between samples (``ratio_by_interval``: its error over the tolerance)."""
    c = sharp_corners(problem).strayed(ratio_by_interval, BETWEEN_SAMPLES_TOLERANCE_FACTOR)
    if not c.samples.size:
        return []
    return [_corner_diagnostic(problem, c, (
        "there the plan holds the samples, not twice the tolerance between them (sample the "
        "corners more finely or slow down there)"))]


def _ramp_advisory(problem: PlanningProblem, base_cmd: np.ndarray) -> list[Diagnostic]:
    """The samples where the base's command steps exceed the bound of
    ``limits.base_ramp_error_m`` (a plan made without it, Planner._last_resorts), and how far
    a driver ramping at its limits strays there on the answer's stream, whose ramps centre
    on the samples (solver/base_commands.py): dv^2 / (8 a) along the heading, and the tool
    up to the lever times dw^2 / (8 alpha) across."""
    lim = problem.limits
    assert lim is not None
    step = command_step_bounds(problem)
    du, at, _ = command_steps(problem, base_cmd)
    over = (du > step[None, :] * (1.0 + 1e-6)).any(axis=1)
    if not over.any():
        return []
    ts = problem.t_s[at[over]]
    stray_m = (du[:, 0] ** 2 / (8.0 * lim.v_accel_max_m_s2)
               + ramp_lever_m(problem) * du[:, 1] ** 2 / (8.0 * lim.omega_accel_max_rad_s2))
    return [Diagnostic(
        "base_ramp_error",
        f"the base's commands step by up to {du[:, 0].max():.3f} m/s and "
        f"{du[:, 1].max():.3f} rad/s at {ts.size} samples, the first at t = {ts[0]:.3f} s and "
        f"the last at {ts[-1]:.3f} s, beyond the {step[0]:.3f} m/s and {step[1]:.3f} rad/s a "
        f"step that limits.base_ramp_error_m ({lim.base_ramp_error_m * 1e3:g} mm) allows (a "
        f"driver ramping at {lim.v_accel_max_m_s2:g} m/s^2 lags a step dv by dv^2 / "
        f"{2 * lim.v_accel_max_m_s2:g}, at {lim.omega_accel_max_rad_s2:g} rad/s^2 likewise "
        "in heading): on the answer's 50 Hz stream, whose ramps centre on the samples, the "
        f"tool strays up to about {stray_m.max() * 1e3:.1f} mm from the plan there (samples "
        "closer in time, or a slower path there, let the base change its commands in smaller "
        "steps)",
        [float(x) for x in ts[:50]], float(stray_m.max()), float(lim.base_ramp_error_m))]


def _shoulder_advisories(problem: PlanningProblem, q_rad: np.ndarray) -> list[Diagnostic]:
    margin_m = np.abs(shoulder_distances_m(problem.robot, q_rad))
    near = margin_m < SHOULDER_MARGIN_M
    if not np.any(near):
        return []
    ts = problem.t_s[near]
    return [Diagnostic(
        "near_shoulder_singularity",
        f"the wrist passes near the shoulder's axis (down to {margin_m.min() * 1e3:.0f} mm "
        f"from it in the arm's plane, under {SHOULDER_MARGIN_M * 1e3:.0f} mm) at {ts.size} "
        f"samples, the first at t = {ts[0]:.3f} s and the last at {ts[-1]:.3f} s: there a "
        "small tool motion across the arm takes a fast shoulder_pan motion (the cost term "
        "weights.singularity keeps plans off that axis where the path allows; a base placed "
        "farther from the path keeps the wrist off it too)", [float(x) for x in ts[:50]],
        float(margin_m.min()), SHOULDER_MARGIN_M)]


def _singularity_advisories(t_s: np.ndarray, q_rad: np.ndarray) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for name, j in (("wrist", 4), ("elbow", 2)):
        margin = np.abs(np.sin(q_rad[:, j]))
        near = margin < SINGULARITY_MARGIN
        if np.any(near):
            ts = t_s[near]
            out.append(Diagnostic(
                f"near_{name}_singularity",
                f"the {name} passes near its singularity (|sin q{j + 1}| down to "
                f"{margin.min():.3f}, under {SINGULARITY_MARGIN}) at {ts.size} samples, the "
                f"first at t = {ts[0]:.3f} s and the last at {ts[-1]:.3f} s: there a small "
                "tool motion takes a fast joint motion (the cost term weights.singularity "
                "keeps plans away where the path allows; a larger weight may keep this one "
                "farther, at the cost of smoothness, but on the side of the singularity its "
                "initial guess took)", [float(x) for x in ts[:50]],
                float(margin.min()),
                SINGULARITY_MARGIN))
    return out
