"""The initial guess: a base path beside the reference and a batched whole-body IK along it.

Strategy (the NLP has local minima, so the guess decides which one Ipopt finds):
1. Base heading. The base may only drive along its heading, so the heading follows the
   reference's floor-plane velocity, smoothed over ~0.5 s: through corners up to 120 degrees
   it turns (forwards, the short way round), at a cusp where the path doubles back it
   reverses instead, so a back-and-forth path like the seed's ellipse keeps a constant heading
   while a loop or a polygon winds it. Where the reference stands still in the floor plane the
   heading holds; a path that never moves there uses its principal direction. With the tool's
   whole rotation fixed the heading stays near the tool's yaw instead, so a loop makes it
   reverse (the base changes sides of the path, twice a lap round a circle): each reversal is
   a turn of about pi at ``_REVERSAL_TURN_RAD_S``, the base swinging round the tool, not a
   step, and the IK's seeds turn the wrist with it (``_seed_along``).
   That is the ``follow`` strategy; ``line`` (constant heading along the principal direction)
   and ``park`` (base standing still) are the others, tried in an order that suits the path
   and in turn when a solve fails (see ``guess_strategies``); a tool_axis request last tries
   ``follow`` with its IK held to the full quaternions (``follow_tool_yaw``).
2. Side. The nominal arm configuration reaches out to the base's left with the tool pointing
   away from the base, so of the two headings (theta, theta + pi) we keep the one that puts the
   arm on the side the tool points to; for a nearly vertical or free tool the one whose base
   stays out of the obstacles (the free side of a lane, beside a table rather than under it),
   then the one with the shorter base path (inside a loop rather than round it), then the one
   that drives forwards. A path above a table tries ``line`` first: along the table's edge.
3. Base position: the target minus the nominal end-effector offset in the base frame, the
   lateral reach shrinking with the target's height above or below the shoulder, but with
   collision avoidance never so short that the tool would hang beside the base's body.
4. A fixed start pose is blended into that path over the time the turn and the drive need
   (a cyclic plan, which ends where it starts, blends back into it before the end); fixed
   start joints seed the IK first (their elbow and wrist branch is the one to keep). Where
   the start stands on the other side of the path than the tool decides, ``follow`` guesses
   both sides and keeps the better.
5. Whole-body IK for all samples at once (damped Gauss-Newton over base x, y, phi and the
   joints, vectorised across samples with one mapped CasADi call per iteration, evaluated
   in place on numpy buffers): positions
   first, orientation ramped in, priors fading, each sample pulled towards its neighbours so
   one arm branch holds along the path; with obstacles every step pushes the base poses out of
   them (the arm makes up the rest). Seeds: the spec's nominal posture, then its other IK
   seeds (UR: wrist_2 near 0 for the top of the reach) and two tool-down postures while
   targets are missed or, with collision avoidance, while
   the arm falls more than ``tuning.guess_collision_m`` short of the clearance (into the top
   module, into itself); where the first seed that reaches every target clear of the body
   has its wrist or elbow near a singularity at a tenth of the samples or more, the spec's
   clear-wrist seeds too, one kept if it has fewer (``_PoseRank``: the NLP's singularity term
   is local and keeps a plan on its guess's side of a singular posture).
6. Velocities and commands by finite differences, clipped to the limits.
Long trajectories (300 intervals and more) are not guessed this way but planned on a coarser
grid first (``solver.coarse``). A shorter path whose guesses all fail gets the same treatment
as a last resort.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from robots.frames import laps, rotate_xy
from robots.geometry import robot_geometry
from robots.model import RobotModel
from solver.clearance import clearance_model, measured_key, worst_shortfall_m
from solver.metrics import Batched
from solver.problem import (
    SINGULARITY_MARGIN,
    Obstacle,
    ObstacleShape,
    OrientationMode,
    PlanningProblem,
)
from solver.result import Strategy
from solver.tuning import TUNING

_HEADING_SMOOTHING_S = 0.5
_JOINT_JUMP_RAD = 0.5  # a joint moving this much between neighbouring IK samples: a flip
_IK_GOOD_M = 2e-3  # a seed whose IK misses no target by more than this is kept
_PARK_RADIUS_M = 0.25
_ORIENTATION_RAMP_ITERS = 8
_BASE_PUSH_SLACK_M = 0.03  # a pushed-out base keeps this much beyond the clearance
_ROT_WEIGHT_M = 0.3  # a unit of rotation residual weighs like 0.3 m of position
# A tool axis whose floor-plane part averages more than this (17 deg off vertical) points away
# from the side the arm works on; a nearly vertical one leaves the side to the obstacles.
_TOOL_SIDE_MIN = 0.3
# One base path is clearer than its mirror if its body reaches this much less (m per sample,
# on average) into the obstacles.
_SIDE_PENETRATION_M = 1e-3
# A fixed start this far (m) to one side of the path's first point decides the side.
_START_SIDE_MIN_M = 0.05
# Tool-down postures of a UR arm (every robot in robots/spec.py carries one), the wrist over
# the tool and the upper arm raised: low targets beside the MiR from these keep the arm out of
# the top module where the nominal posture's upper arm points into it (lane cases 015, 023:
# 0.9-3.3 mm short of the margin against 47-106 mm). Tried, with collision avoidance on, when
# the robot's own seeds miss or collide.
_TOOL_DOWN_SEEDS_RAD = ((np.pi / 2, -1.0, 2.0, -2.5, -np.pi / 2, 0.0),
                        (np.pi / 2, -0.6, 1.6, -2.6, -np.pi / 2, 0.0))
# A heading step over this between neighbouring samples is a reversal (the fixed tool's yaw
# puts the base on the path's other side); the guess spreads it into a turn at this rate
# (rad/s), near the planner's own (issue 15's circle: about 0.2 rad/s over 25-30 s).
_REVERSAL_STEP_RAD = np.pi / 2
_REVERSAL_TURN_RAD_S = 0.2
# A seed's last joint is turned along the path (``_seed_along``) where the target's turn about
# the tool axis spans more than this (rad) relative to the base.
_WRIST_SPAN_RAD = np.pi / 2
_SEED_TIE_M = 1e-4  # a later seed must beat the best one by this much (m) to replace it
_LATERAL_MIN_M = 0.15  # the nominal tool position's least distance out from the shoulder (m)
_WRIST_REACH_M = 0.1  # wrist and flange round tool0 (UR5e d5, d6 ~ 0.1 m)


@dataclass
class Guess:
    X: np.ndarray  # (N+1, 2n+3): q, qdot, x, y, phi
    U: np.ndarray  # (N, n+2): qddot, v, omega
    winding: int  # laps of the heading over a cyclic plan
    ik_error_m: np.ndarray  # (N+1,) position error of the IK seed per sample


def _smooth(values: np.ndarray, t: np.ndarray, sigma_s: float, cyclic: bool) -> np.ndarray:
    """Gaussian smoothing of rows of ``values`` over time (window capped for long paths)."""
    if cyclic and values.shape[0] > 2:
        # The last sample repeats the first: smooth the open loop with wrap-around.
        loop = _smooth_rows(values[:-1], t[:-1], sigma_s, wrap=True)
        return np.vstack([loop, loop[:1]])
    return _smooth_rows(values, t, sigma_s, wrap=False)


def _smooth_rows(values: np.ndarray, t: np.ndarray, sigma_s: float, wrap: bool) -> np.ndarray:
    n = values.shape[0]
    dt = float(np.median(np.diff(t)))
    half = int(min(max(np.ceil(3 * sigma_s / max(dt, 1e-9)), 1), 200, n - 1))
    out = np.zeros_like(values)
    total = np.zeros(n)
    idx = np.arange(n)
    for j in range(-half, half + 1):
        wgt = np.exp(-0.5 * (j * dt / sigma_s) ** 2)
        src = (idx + j) % n if wrap else np.clip(idx + j, 0, n - 1)
        out += wgt * values[src]
        total += wgt
    return out / total[:, None]


def _tangents(xy: np.ndarray, t: np.ndarray, cyclic: bool) -> np.ndarray:
    if cyclic and xy.shape[0] > 3:
        # The last sample repeats the first: differentiate over the open loop.
        loop, tl = xy[:-1], t[:-1]
        period = t[-1] - t[0]
        nxt = np.roll(loop, -1, axis=0)
        prv = np.roll(loop, 1, axis=0)
        dt = np.roll(tl, -1) - np.roll(tl, 1)
        dt[0] += period
        dt[-1] += period
        d = (nxt - prv) / dt[:, None]
        return np.vstack([d, d[:1]])
    return np.gradient(xy, t, axis=0)


def _headings(problem: PlanningProblem, forward_side: np.ndarray | None,
              offset_base: np.ndarray, start_first: bool = False) -> np.ndarray:
    """Heading per sample (rad, continuous), following the floor-plane tangent modulo pi.

    Of the two headings on that line, the one that puts the arm (on the base's left) on the
    side the tool points to, unless the tool is nearly vertical and only one side keeps the
    base out of the obstacles (a table under the path); for a vertical or free tool, the one
    with the shorter base path (the base inside a loop rather than round it), and on a tie the
    one driving forwards. ``start_first``: a fixed start's side outranks the tool's.
    """
    p, t = problem.positions_world_m, problem.t_s
    xy = p[:, :2]
    d = _tangents(xy, t, problem.cyclic)
    tool_yaw = _tool_yaw(problem)
    theta = _drive_headings(_smooth(d, t, _HEADING_SMOOTHING_S, problem.cyclic),
                            _principal_angle(xy), tool_yaw)
    if tool_yaw is not None:
        theta = _eased_reversals(theta, t, problem.cyclic)
    left = np.column_stack([-np.sin(theta), np.cos(theta)])
    fwd = np.column_stack([np.cos(theta), np.sin(theta)])
    side_vote = float(np.sum(left * forward_side)) if forward_side is not None else 0.0
    start_vote = _start_side_vote(problem, float(theta[0]))
    clear_vote = 0.0 if _tool_decides(forward_side) else (
        _penetration_m(problem, theta + np.pi, xy - rotate_xy(theta + np.pi, offset_base))
        - _penetration_m(problem, theta, xy - rotate_xy(theta, offset_base)))
    if abs(clear_vote) > _SIDE_PENETRATION_M * len(t):
        vote = clear_vote  # the side where the base stays out of the obstacles
    elif start_first and abs(start_vote) > _START_SIDE_MIN_M:
        vote = start_vote  # the fixed start's side even against the tool's (see initial_guess)
    elif _tool_decides(forward_side) and abs(side_vote) > 1e-3 * len(t):
        vote = side_vote  # the side the tool points from (a wall, a tilted nozzle)
    elif abs(start_vote) > _START_SIDE_MIN_M:
        vote = start_vote  # the side a fixed start stands on: the base need not cross over
    elif abs(side_vote) > 1e-3 * len(t):
        vote = side_vote  # a nearly vertical tool's slight lean
    else:
        lengths = [float(np.sum(np.linalg.norm(np.diff(xy - rotate_xy(th, offset_base), axis=0),
                                               axis=1))) for th in (theta, theta + np.pi)]
        drive_vote = float(np.sum(fwd * d))
        vote = lengths[1] - lengths[0] if abs(lengths[1] - lengths[0]) > 0.05 else drive_vote
    if vote < 0:
        theta = theta + np.pi
    return theta


def _eased_reversals(theta: np.ndarray, t: np.ndarray, cyclic: bool,
                     rate_rad_s: float = _REVERSAL_TURN_RAD_S) -> np.ndarray:
    """Headings (rad, continuous) with each reversal of ``theta`` in one sample (a step over
    ``_REVERSAL_STEP_RAD``, where a fixed tool's yaw makes the base change sides of the path)
    spread into a turn at about ``rate_rad_s`` centred on it; each step's size is kept, so the
    laps the headings wind stay the same.

    With the base placed at the target minus the arm's offset turned by the heading, the turn
    swings the base round the tool on the arm's reach: the arm's posture in the base frame
    holds and only the wrist turns with the base, where a step put the base across the path
    at once and the IK onto another arm branch (issue 15: shoulder_pan 2 rad in one sample).
    A cyclic path's turns wrap round its ends.
    """
    steps = np.diff(theta)
    jumps = np.flatnonzero(np.abs(steps) > _REVERSAL_STEP_RAD)
    if jumps.size == 0:
        return theta
    period = float(t[-1] - t[0])
    t_jump = 0.5 * (t[jumps] + t[jumps + 1])
    # Each turn within half the time to its neighbouring reversals (a cyclic path's first
    # and last are neighbours across the wrap) and half the path; an open path's turns end
    # inside it (a reversal next to an end stays nearly a step, but its size is kept).
    if cyclic:
        gaps = np.diff(np.concatenate([[t_jump[-1] - period], t_jump, [t_jump[0] + period]]))
    else:
        gaps = np.diff(np.concatenate([[2.0 * t[0] - t_jump[0]], t_jump,
                                       [2.0 * t[-1] - t_jump[-1]]]))
        gaps[0], gaps[-1] = 2.0 * gaps[0], 2.0 * gaps[-1]
    out = theta - np.concatenate([[0.0], np.cumsum(np.where(
        np.abs(steps) > _REVERSAL_STEP_RAD, steps, 0.0))])
    for j, k in enumerate(jumps):
        width = min(abs(steps[k]) / rate_rad_s, 0.5 * gaps[j], 0.5 * gaps[j + 1],
                    0.5 * period)
        shifts = (-period, 0.0, period) if cyclic else (0.0,)
        ramp = sum(_smooth_step((t - t_jump[j] - s) / width) for s in shifts)
        out += steps[k] * (ramp - (1.0 if cyclic else 0.0))
    return out + (theta[0] - out[0] if not cyclic else 0.0)


def _smooth_step(x: np.ndarray) -> np.ndarray:
    """0 below x = -1/2, 1 above x = 1/2, a half cosine between (continuous slope)."""
    return 0.5 - 0.5 * np.cos(np.pi * (np.clip(x, -0.5, 0.5) + 0.5))


def _start_side_vote(problem: PlanningProblem, heading_rad: float) -> float:
    """How far (m) a fixed start base stands to the right of the path's first point, looking
    along ``heading_rad``: > 0 votes for that heading (the arm on the base's left puts the
    base on the path's right), < 0 for the opposite one; 0 without a fixed start pose."""
    start = problem.start
    if start is None or start.base_pose_world is None:
        return 0.0
    d = np.asarray(start.base_pose_world[:2], dtype=float) - problem.positions_world_m[0, :2]
    return float(d[0] * np.sin(heading_rad) - d[1] * np.cos(heading_rad))


def _tool_yaw(problem: PlanningProblem) -> np.ndarray | None:
    """Unwrapped yaw (rad) of the target's most horizontal tool axis, in ``full`` mode only.

    With the whole tool rotation fixed, the base heading must wind with the tool's yaw, or
    the wrist would have to make up the difference beyond its joint range.
    """
    if problem.orientation is not OrientationMode.FULL:
        return None
    R = problem.target_rotations()
    axis = int(np.argmin(np.abs(R[0, 2, :])))
    return np.unwrap(np.arctan2(R[:, 1, axis], R[:, 0, axis]))


def _drive_headings(vel: np.ndarray, fallback_rad: float,
                    tool_yaw: np.ndarray | None = None) -> np.ndarray:
    """Headings (rad, continuous) of a base driving along the smoothed velocities ``vel``.

    At every direction change the base either turns (driving on the same way) or reverses
    (driving on the other way), whichever rotates it less, turning up to 120 degrees: a
    back-and-forth path keeps its heading, a loop or a polygon winds it. With ``tool_yaw``
    (a fixed tool rotation) it instead picks the one that keeps the heading nearest to the
    tool's yaw plus their initial offset. Where the path stands still in the floor plane the
    heading holds (or turns with a fixed tool, as at a printing corner where the tool turns in
    place); a path that never moves gets ``fallback_rad``.
    """
    speed = np.linalg.norm(vel, axis=1)
    moving = speed > 1e-3 * (float(np.max(speed)) + 1e-12)
    if not np.any(moving):
        return np.full(vel.shape[0], fallback_rad)
    angles = np.arctan2(vel[:, 1], vel[:, 0])
    first = int(np.argmax(moving))
    heading = np.empty(vel.shape[0])
    h, sign = float(angles[first]), 1.0
    offset = None if tool_yaw is None else h - float(tool_yaw[first])
    for k in range(vel.shape[0]):
        if moving[k]:
            target = angles[k] + (0.0 if sign > 0 else np.pi)
            turn = (target - h + np.pi) % (2 * np.pi) - np.pi
            flipped = (turn + 2 * np.pi) % (2 * np.pi) - np.pi  # reversing instead
            if offset is not None and tool_yaw is not None:
                want = float(tool_yaw[k]) + offset
                reverse = abs(h + flipped - want) < abs(h + turn - want)
            else:
                reverse = abs(turn) > 2 * np.pi / 3
            if reverse:
                sign = -sign
                turn = flipped
            h += turn
        elif offset is not None and tool_yaw is not None:
            h = float(tool_yaw[k]) + offset  # standing still: turn with the tool
        heading[k] = h
    return heading


def _ik_residual(kin: RobotModel, mode: OrientationMode) -> ca.Function:
    """The whole-body pose error of one sample and its Jacobian, z = (x, y, phi, q):
    (z, p_ref, R_ref column-major) -> (residual, d residual / dz)."""
    n = kin.model.nq
    z = ca.SX.sym("z", 3 + n)
    p_ref = ca.SX.sym("p_ref", 3)
    R_vec = ca.SX.sym("R_ref", 9)
    R_ref = ca.reshape(R_vec, 3, 3)
    p_base, R_base = kin.fk_base(z[3:])
    c, s = ca.cos(z[2]), ca.sin(z[2])
    Rz = ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
    p = ca.vertcat(z[0], z[1], 0) + Rz @ p_base
    R = Rz @ R_base
    res = [p - p_ref]
    if mode is OrientationMode.FULL:
        res.append(_ROT_WEIGHT_M * ca.vec(R - R_ref))  # zero only at the target rotation
    elif mode is OrientationMode.TOOL_AXIS:
        res.append(_ROT_WEIGHT_M * (R[:, 2] - R_ref[:, 2]))
    r = ca.vertcat(*res)
    return ca.Function(f"ik_res_{mode.value}", [z, p_ref, R_vec], [r, ca.jacobian(r, z)])


@lru_cache(maxsize=16)  # per robot and mode, and a chunk for the path's IK or one sample's
def _ik_function(kin: RobotModel, mode: OrientationMode, chunk: int) -> Batched:
    """``_ik_residual`` at many samples at once, in machine code once the process's compiler
    has it: a guess's IK evaluates it some hundred times (101 samples: 0.20 -> 0.10 ms a call,
    the seed ellipse's guess 38 -> 27 ms; the same values to 1e-13). One per process, like the
    metrics' and the clearance's, so not reentrant: one planning thread at a time (a service
    worker plans one request at a time); one sample costs ~12 us a call against 3 us with a
    buffer of its own (the sequential repair IK)."""
    return Batched(_ik_residual(kin, mode), chunk=chunk)


class _IKEvaluator:
    """Evaluates an ``_ik_function`` on numpy arrays at fixed targets."""

    def __init__(self, kin: RobotModel, mode: OrientationMode, p_ref: np.ndarray,
                 R_cols: np.ndarray) -> None:
        self._p = np.array(p_ref, dtype=float)  # (n_samples, 3)
        self._R = np.array(R_cols, dtype=float)  # (n_samples, 9), column-major
        # Chunks of at most 128 samples; a shorter path (or one sample) maps its own size
        # rather than a padded 128 (2 samples: 5 -> 48 us a call).
        self._f = _ik_function(kin, mode, min(128, len(self._p)))

    def set_targets(self, p_ref: np.ndarray, R_cols: np.ndarray) -> None:
        """New target positions (n_samples, 3) and column-major rotations (n_samples, 9)."""
        self._p[...] = p_ref
        self._R[...] = R_cols

    def __call__(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residuals (n_samples, nr) and Jacobians (n_samples, nr, m) at the poses ``Z``."""
        r, J = self._f(np.atleast_2d(Z), self._p, self._R)
        return r, J  # Batched's fresh arrays: the caller may scale them in place


def _nominal_offset_base(kin: RobotModel, z_world: np.ndarray,
                         lateral_min_m: float = _LATERAL_MIN_M) -> np.ndarray:
    """Where the end effector sits in the base frame (x, y) for targets at heights z: beside
    the shoulder, out on the base's left by at least ``lateral_min_m`` (m)."""
    shoulder = kin.shoulder_base()
    comfortable = 0.5 * kin.reach_bound_m()
    dz = z_world - shoulder[2]
    lateral = np.sqrt(np.maximum(comfortable ** 2 - dz ** 2, lateral_min_m ** 2))
    return np.column_stack([np.full_like(z_world, shoulder[0]), shoulder[1] + lateral])


def _offset_base(problem: PlanningProblem) -> np.ndarray:
    """``_nominal_offset_base`` of the problem's targets; with collision avoidance the tool
    stays out beyond the base's body spheres on the arm's side, by the clearance and the
    wrist's reach (``_WRIST_REACH_M``): a low target is then reached from beside the body,
    not by an arm folded down along the top module (lane cases 015, 023: the upper arm 18-39 mm
    inside the top module's margin at a lateral 0.15 m)."""
    kin = problem.robot
    lateral_min = _LATERAL_MIN_M
    if problem.collision.enabled:
        centres, radii, _ = _body_circles(problem)
        side_m = float(np.max(centres[:, 1] + radii))
        lateral_min = max(lateral_min, side_m - float(kin.shoulder_base()[1])
                          + problem.collision.clearance_m + _WRIST_REACH_M)
    return _nominal_offset_base(kin, problem.positions_world_m[:, 2], lateral_min)


def _batched_ik(problem: PlanningProblem, Z: np.ndarray, fixed: np.ndarray, iterations: int,
                deadline: float = float("inf")) -> tuple[np.ndarray, np.ndarray]:
    """Damped Gauss-Newton on z = (x, y, phi, q) for every sample at once.

    Returns the poses (N+1, 3+n) and each sample's remaining position error (m; 0 at an
    untracked sample, whose target, the path's first or last, only draws the tool near it).
    """
    lim = problem.limits
    assert lim is not None and problem.orientation is not None
    N = problem.n_intervals
    n = Z.shape[1] - 3
    p = problem.positions_world_m
    R_ref = problem.target_rotations()
    prior = Z.copy()
    ik = _IKEvaluator(problem.robot, problem.orientation, p,
                      np.stack([Rk.ravel(order="F") for Rk in R_ref]))
    lam_base = np.array([0.3, 0.3, 0.3])
    lam_q = np.full(n, 0.02)
    lam_smooth = 0.2
    q_lo = np.asarray(lim.q_min_rad) + 1e-3
    q_hi = np.asarray(lim.q_max_rad) - 1e-3
    m = 3 + n
    reg = np.concatenate([lam_base, lam_q]) ** 2
    pos_err = np.full(N + 1, np.inf)
    tracked = problem.tracked_mask
    project = problem.collision.enabled and bool(problem.environment.obstacles)
    for it in range(iterations):
        if time.perf_counter() > deadline:
            break  # out of time: the solve will report the budget
        r, J = ik(Z)  # (N+1, nr), (N+1, nr, m)
        pos_err = np.where(tracked, np.linalg.norm(r[:, :3], axis=1), 0.0)
        # Continuation: reach the positions first, then bring the orientation in; straight
        # from the nominal posture the least squares stalls in local minima near the
        # workspace boundary (the seed's 1.8 m high targets).
        ramp = min(1.0, it / _ORIENTATION_RAMP_ITERS)
        r[:, 3:] *= ramp
        J[:, 3:, :] *= ramp
        if np.max(pos_err) < 2e-4 and it > 2:
            break
        # Neighbour average (cyclic wrap) keeps one arm branch along the path.
        if problem.cyclic:
            # Across the wrap the heading differs by the laps it winds over the path.
            lap = np.zeros(m)
            lap[2] = 2 * np.pi * np.round((Z[-1, 2] - Z[0, 2]) / (2 * np.pi))
            nb = 0.5 * (np.roll(Z, 1, axis=0) + np.roll(Z, -1, axis=0))
            nb[0] = 0.5 * (Z[1] + Z[-2] - lap)
            nb[-1] = nb[0] + lap
        else:
            nb = 0.5 * (np.vstack([Z[:1], Z[:-1]]) + np.vstack([Z[1:], Z[-1:]]))
        JT = J.transpose(0, 2, 1)
        # The priors fade (Levenberg-Marquardt style) so that the task wins in the end.
        fade = max(0.6 ** it, 1e-3)
        H = (JT @ J + fade * (np.diag(reg)[None] + lam_smooth ** 2 * np.eye(m)[None])
             + 1e-6 * np.eye(m))
        grad = (JT @ r[:, :, None])[:, :, 0] + fade * (reg * (Z - prior)
                                                       + lam_smooth ** 2 * (Z - nb))
        dz = -np.linalg.solve(H, grad[:, :, None])[:, :, 0]
        # Trust region: at most 0.5 rad per joint and 0.3 m per base step.
        scale = np.maximum(np.max(np.abs(dz[:, 3:]), axis=1) / 0.5,
                           np.max(np.abs(dz[:, :2]), axis=1) / 0.3)
        dz /= np.maximum(scale, 1.0)[:, None]
        dz[fixed] = 0.0
        Z += dz
        Z[:, 3:] = np.clip(Z[:, 3:], q_lo, q_hi)
        if project:
            # Keep the base out of the obstacles as it drifts towards a target above one (a
            # table): pushed out at every step, the arm makes up the difference; pushed only
            # once at the end, the arm could no longer reach (002-table_top: 27 mm short).
            Z[:, :2] += np.where(fixed[:, :2], 0.0, _base_pushes(problem, Z[:, :3]))
        # Let the prior follow, so that the base can drift where the arm alone cannot reach.
        prior[:, :3] = 0.8 * prior[:, :3] + 0.2 * Z[:, :3]
    return Z, pos_err


def _principal_angle(xy: np.ndarray) -> float:
    """Direction (rad, modulo pi) along which the floor-plane path spreads the most."""
    centred = xy - xy.mean(axis=0)
    _, evecs = np.linalg.eigh(centred.T @ centred)
    return float(np.arctan2(evecs[1, -1], evecs[0, -1]))


def guess_strategies(problem: PlanningProblem) -> list[Strategy]:
    """The base-path strategies to try, most promising first.

    ``follow``: heading along the path tangent (modulo pi); ``line``: constant heading along
    the path's principal direction, driving back and forth; ``park``: base standing still;
    ``follow_tool_yaw`` (tool_axis only): ``follow`` with the IK held to the full quaternions.
    A small path parks first, a path above an obstacle (a table) drives along it first. With
    a fixed tool orientation (``full``), a heading that winds
    round a loop while the tool's yaw does not would have to unwind the wrist by 2 pi, beyond
    the joint limits: such paths try the non-winding strategies first.
    """
    xy = problem.positions_world_m[:, :2]
    radius = float(np.max(np.linalg.norm(xy - xy.mean(axis=0), axis=1)))
    # tool_axis leaves the turn about the tool axis free, and an IK that may turn it can
    # wander between wrist branches along the path; the request's own quaternions give one
    # consistent turn (robustness case 061 solves only from it): the last resort.
    S = Strategy
    last = [S.FOLLOW_TOOL_YAW] if problem.orientation is OrientationMode.TOOL_AXIS else []
    if radius <= _PARK_RADIUS_M:
        return [S.PARK, S.FOLLOW, S.LINE, *last]
    if _over_obstacle(problem):
        # A path above a table: a base that follows the path would drive round (or into) the
        # table; one that drives along it beside the table reaches over it.
        return [S.LINE, S.PARK, S.FOLLOW, *last]
    if problem.cyclic and problem.orientation is OrientationMode.FULL:
        R = problem.target_rotations()
        axis = int(np.argmin(np.abs(R[0, 2, :])))  # the tool axis closest to horizontal
        yaw = np.unwrap(np.arctan2(R[:, 1, axis], R[:, 0, axis]))
        heading = _headings(problem, R[:, :2, 2], _offset_base(problem))
        if laps(heading) != laps(yaw):
            return [S.LINE, S.PARK, S.FOLLOW]
    return [S.FOLLOW, S.LINE, S.PARK, *last]


def _over_obstacle(problem: PlanningProblem) -> bool:
    """Whether some target lies straight above (or below) an obstacle's footprint, with
    collision avoidance on: a table under the path."""
    if not (problem.collision.enabled and problem.environment.obstacles):
        return False
    xy = problem.positions_world_m[:, :2]
    zero = np.zeros(len(xy))
    return any(bool(np.any(np.linalg.norm(_footprint_push(
        o, xy, np.full(len(xy), o.center_m[2]), zero), axis=1) > 0.0))
        for o in problem.environment.obstacles)


def _sequential_ik(problem: PlanningProblem, Z: np.ndarray, fixed: np.ndarray,
                   deadline: float, iterations: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton sample after sample, each started from the previous sample's solution.

    Slower than the batched IK (a Python loop), so only a repair: continuity along the path
    comes first, the base staying near the batched solution.
    """
    lim = problem.limits
    assert lim is not None and problem.orientation is not None
    p = problem.positions_world_m
    R_ref = problem.target_rotations()
    ik = _IKEvaluator(problem.robot, problem.orientation, p[:1],
                      R_ref[0].ravel(order="F")[None, :])
    m = Z.shape[1]
    q_lo = np.asarray(lim.q_min_rad) + 1e-3
    q_hi = np.asarray(lim.q_max_rad) - 1e-3
    reg = np.concatenate([[0.05, 0.05, 0.05], np.full(m - 3, 1e-3)])
    out = Z.copy()
    err = np.zeros(Z.shape[0])
    for k in range(Z.shape[0]):
        if time.perf_counter() > deadline:
            return Z, np.full(Z.shape[0], np.inf)
        z = out[k].copy() if k == 0 else np.concatenate([out[k, :3], out[k - 1, 3:]])
        anchor = z.copy()
        Rk = R_ref[k].ravel(order="F")
        ik.set_targets(p[k], Rk)
        for _ in range(iterations):
            r1, J1 = ik(z)
            r, J = r1[0], J1[0]
            H = J.T @ J + np.diag(reg)
            dz = -np.linalg.solve(H, J.T @ r + reg * (z - anchor))
            dz[fixed[k]] = 0.0
            z += dz / max(1.0, float(np.max(np.abs(dz[3:]))) / 0.5)
            z[3:] = np.clip(z[3:], q_lo, q_hi)
        r1, _ = ik(z)
        err[k] = float(np.linalg.norm(r1[0, :3]))
        out[k] = z
    return out, np.where(problem.tracked_mask, err, 0.0)  # as _batched_ik's


def initial_guess(problem: PlanningProblem, strategy: Strategy = Strategy.FOLLOW,
                  iterations: int = 25,
                  deadline: float = float("inf")) -> Guess:
    """A guess of every state and control of ``problem`` (see the module docstring).

    ``deadline`` (``time.perf_counter()`` seconds) cuts the IK short when the budget is spent.
    """
    strategy = Strategy(strategy)
    if strategy is Strategy.FOLLOW_TOOL_YAW:
        # The same problem with its full orientations held (a copy: the checks of a cyclic
        # full-mode problem, a closed yaw, need not hold for a tool_axis request).
        held = copy.copy(problem)
        held.orientation = OrientationMode.FULL
        return initial_guess(held, Strategy.FOLLOW, iterations, deadline)
    phi, base_xy = _base_path(problem, strategy)  # 1-3
    Z, pos_err = _poses_from(problem, phi, base_xy, iterations, deadline)  # 4, 5
    if strategy is Strategy.FOLLOW and time.perf_counter() < deadline:
        # A fixed start on the side the tool points to (the arm reaching back, tool towards
        # the base) against the side the tool decides: the base either stays on the start's
        # side with the arm's branch (104-wall_raster: turns 18 deg, clear by 28 mm where the
        # tool's side turns 162 deg with the arm 114 mm into the top module) or crosses the
        # path (000-helix: only there does the IK reach t = 0). Both are guessed, the better
        # kept (ranked as the IK seeds are).
        phi_s, xy_s = _base_path(problem, strategy, start_first=True)
        if not np.allclose(phi_s, phi):
            Zs, err_s = _poses_from(problem, phi_s, xy_s, iterations, deadline)
            if _pose_rank(problem, Zs, err_s).better_than(_pose_rank(problem, Z, pos_err)):
                Z, pos_err = Zs, err_s
    if problem.cyclic:
        # Close the loop exactly, keeping the laps the heading winds over the path.
        laps = np.round((Z[-1, 2] - Z[0, 2]) / (2 * np.pi))
        Z[-1] = Z[0]
        Z[-1, 2] = Z[0, 2] + 2 * np.pi * laps
    return _with_rates(problem, Z, pos_err)  # 6


def _poses_from(problem: PlanningProblem, phi: np.ndarray, base_xy: np.ndarray,
                iterations: int, deadline: float) -> tuple[np.ndarray, np.ndarray]:
    """Steps 4-5: a base path (headings (N+1,) rad, positions (N+1, 2) m) from the fixed
    start, then the whole-body IK: poses (N+1, 3 + n) and position errors (N+1,) m."""
    phi, base_xy = _blend_fixed_start(problem, phi, base_xy)
    if problem.cyclic:
        base_xy[-1] = base_xy[0]
    return _whole_body_ik(problem, phi, base_xy, iterations, deadline)


@dataclass(frozen=True)
class _PoseRank:
    """How good IK poses are as a guess; ``a.better_than(b)`` orders them.

    Poses that reach every target (within ``_IK_GOOD_M``) come first; of those, the ones that
    leave a fixed start's joints without a jump (a seed of another arm branch reaches the
    later samples on its own branch, but sample 0 is held on the start's); then the ones
    clear of the required clearance to within ``tuning.guess_collision_m`` (the NLP makes up
    the rest); of those, the ones with fewer tenths of their samples near a wrist or elbow
    singularity (the NLP's singularity term is local: it keeps a plan on its guess's side of
    a singular posture, so a guess through one leaves the plan there: the seed ellipse's first
    reaching seed put the wrist at |sin q5| < 0.05 on every sample, a clear-wrist seed
    reaches it with the wrist at 0.75); then the smaller shortfall (m), an earlier seed kept
    on a tie. Tenths, not samples: another arm branch is worth its risk (a different NLP from
    the one the robustness suite measured) only for a clear difference. Poses that miss are
    ranked by their largest miss (m)."""

    missed: bool
    start_jump: bool  # a joint steps more than _JOINT_JUMP_RAD from a fixed start's joints
    clear: bool
    singular_tenths: int  # tenths of the samples with |sin q5| or |sin q3| under the margin
    shortfall_m: float  # the clearance shortfall if every target is reached, else the miss

    def better_than(self, other: _PoseRank) -> bool:
        if self.missed != other.missed:
            return not self.missed
        if self.missed:
            return self.shortfall_m < other.shortfall_m - _SEED_TIE_M
        if self.start_jump != other.start_jump:
            return not self.start_jump
        if self.clear != other.clear:
            return self.clear
        if self.clear and self.singular_tenths != other.singular_tenths:
            return self.singular_tenths < other.singular_tenths
        return self.shortfall_m < other.shortfall_m - _SEED_TIE_M

    @property
    def usable(self) -> bool:
        """Every target reached, from a fixed start without a jump, clear of the body."""
        return not self.missed and not self.start_jump and self.clear

    @property
    def final(self) -> bool:
        """Usable with under a tenth of its samples near a singularity: no other is tried."""
        return self.usable and self.singular_tenths == 0


def _pose_rank(problem: PlanningProblem, Z: np.ndarray, pos_err: np.ndarray) -> _PoseRank:
    """The rank of IK poses Z (N+1, 3 + n) = (x, y, phi, q) with position errors (N+1,) m."""
    miss = float(np.max(pos_err))
    if miss >= _IK_GOOD_M:
        return _PoseRank(True, False, False, 10, miss)
    start = problem.start
    jump = bool(start is not None and start.q_rad is not None
                and np.max(np.abs(Z[1, 3:] - Z[0, 3:])) > _JOINT_JUMP_RAD)
    shortfall = _arm_shortfall_m(problem, Z)
    tenths = int(10 * _singular_samples(Z[:, 3:]) / Z.shape[0])
    return _PoseRank(False, jump, shortfall <= TUNING.guess_collision_m, tenths, shortfall)


def _singular_samples(q_rad: np.ndarray) -> int:
    """How many of the postures q (K, n) rad have |sin q5| or |sin q3| under the singularity
    margin (UR arms: the wrist and the elbow; every robot in robots/spec.py is one)."""
    near = np.minimum(np.abs(np.sin(q_rad[:, 4])), np.abs(np.sin(q_rad[:, 2])))
    return int(np.sum(near < SINGULARITY_MARGIN))


def _base_path(problem: PlanningProblem, strategy: Strategy, start_first: bool = False
               ) -> tuple[np.ndarray, np.ndarray]:
    """Steps 1-3: headings (N+1,) and base positions (N+1, 2) of a strategy's base path;
    ``start_first``: a fixed start's side outranks the tool's (``follow`` only)."""
    N = problem.n_intervals
    p = problem.positions_world_m
    tool_dir = None
    if problem.orientation is not OrientationMode.FREE:
        tool_dir = problem.target_rotations()[:, :2, 2]  # floor-plane part of the tool z axis
    xy = p[:, :2]
    offset = _offset_base(problem)
    if strategy is Strategy.PARK:
        if tool_dir is not None and np.linalg.norm(tool_dir.mean(axis=0)) > 1e-3:
            u = tool_dir.mean(axis=0)
            phi0 = float(np.arctan2(u[1], u[0]) - np.pi / 2)
        else:
            phi0 = _principal_angle(xy)

        def parked(heading: float) -> tuple[np.ndarray, np.ndarray]:
            phi = np.full(N + 1, heading)
            centre_offset = rotate_xy(phi[:1], offset.mean(axis=0, keepdims=True))[0]
            return phi, np.tile(xy.mean(axis=0) - centre_offset, (N + 1, 1))
        return _on_free_side(problem, tool_dir, parked(phi0), parked(phi0 + np.pi))
    if strategy is Strategy.LINE:
        theta = _principal_angle(xy)
        left = np.array([-np.sin(theta), np.cos(theta)])
        if tool_dir is not None and float(np.sum(tool_dir @ left)) < 0:
            theta += np.pi

        def line(heading: float) -> tuple[np.ndarray, np.ndarray]:
            phi = np.full(N + 1, heading)
            b = xy - rotate_xy(phi, offset)
            direction = np.array([np.cos(heading), np.sin(heading)])
            centre = b.mean(axis=0)
            return phi, centre + np.outer((b - centre) @ direction, direction)
        return _on_free_side(problem, tool_dir, line(theta), line(theta + np.pi))
    if strategy is Strategy.FOLLOW:
        phi = _headings(problem, tool_dir, offset, start_first)
        return phi, xy - rotate_xy(phi, offset)
    raise ValueError(f"unknown guess strategy {strategy!r}")


def _tool_decides(tool_dir: np.ndarray | None) -> bool:
    """Whether the tool axis' floor-plane parts (N+1, 2) lean far enough from vertical, on
    average, to decide on which side of the path the arm works (the tool points away from it)."""
    return tool_dir is not None and float(np.mean(np.linalg.norm(tool_dir, axis=1))) \
        > _TOOL_SIDE_MIN


def _penetration_m(problem: PlanningProblem, phi: np.ndarray, base_xy: np.ndarray) -> float:
    """How far (m) a base path's body circles reach into the obstacles, summed over samples
    (0 without obstacles or with collision avoidance off)."""
    if not (problem.collision.enabled and problem.environment.obstacles):
        return 0.0
    pushes = _base_pushes(problem, np.column_stack([base_xy, phi]))
    return float(np.sum(np.linalg.norm(pushes, axis=1)))


def _on_free_side(problem: PlanningProblem, tool_dir: np.ndarray | None,
                  preferred: tuple[np.ndarray, np.ndarray], mirrored: tuple[np.ndarray, np.ndarray]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Of a base path (headings, positions) and its mirror across the reference (heading
    + pi), the one whose base stays out of the obstacles, unless the tool decides the side
    (``_tool_decides``) or both are about as clear: then ``preferred``."""
    if _tool_decides(tool_dir):
        return preferred
    n = preferred[0].size
    gain = _penetration_m(problem, *preferred) - _penetration_m(problem, *mirrored)
    return mirrored if gain > _SIDE_PENETRATION_M * n else preferred


def _blend_fixed_start(problem: PlanningProblem, phi: np.ndarray, base_xy: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Step 4: a fixed start base pose (x, y, phi in the world; m, rad) blended into the base
    path (headings (N+1,) rad, positions (N+1, 2) m) over the first seconds; a cyclic plan
    ends where it starts, so there the path is blended back into the start pose over the
    last seconds too (without, the guess jumps back in its last interval: 052-floor_polygon
    0.57 m and 79 deg in 0.59 s)."""
    start = problem.start
    if start is None or start.base_pose_world is None:
        return phi, base_xy
    t = problem.t_s
    sx, sy, sphi = (float(v) for v in start.base_pose_world)
    # Whole turns only: a half turn would put the arm on the other side of the base.
    phi = phi + 2 * np.pi * np.round((sphi - phi[0]) / (2 * np.pi))
    w_in = _blend_weights(problem, t - t[0], sphi - phi[0], (sx, sy) - base_xy[0])
    phi_out, xy_out = phi + w_in * (sphi - phi), base_xy + w_in[:, None] * ((sx, sy) - base_xy)
    if problem.cyclic:
        sphi_end = sphi + 2 * np.pi * np.round((phi[-1] - sphi) / (2 * np.pi))
        w_end = _blend_weights(problem, t[-1] - t, sphi_end - phi[-1], (sx, sy) - base_xy[-1])
        phi_out += w_end * (sphi_end - phi)
        xy_out += w_end[:, None] * ((sx, sy) - base_xy)
    return phi_out, xy_out


def _blend_weights(problem: PlanningProblem, dt_s: np.ndarray, dphi_rad: float,
                   dxy_m: np.ndarray) -> np.ndarray:
    """Weights (N+1,) of the fixed start pose against the base path at times ``dt_s`` (s)
    from the start (or before the end): 1 there, falling smoothly to 0 over the time the turn
    ``dphi_rad`` and the drive ``dxy_m`` need at half the limits (at least 1 s, at most half
    the plan)."""
    lim = problem.limits
    assert lim is not None
    t_blend = max(1.0, 2.0 * abs(dphi_rad) / max(lim.omega_max_rad_s, 1e-3),
                  2.0 * float(np.hypot(*dxy_m)) / max(lim.v_forward_max_m_s, 1e-3))
    t_blend = min(t_blend, 0.5 * (problem.t_s[-1] - problem.t_s[0]))
    s = np.clip(dt_s / t_blend, 0.0, 1.0)
    return 0.5 + 0.5 * np.cos(np.pi * s)


def _ik_seeds(problem: PlanningProblem) -> list[tuple[float, ...]]:
    """Arm postures to start the IK from, most promising first."""
    spec = problem.robot.spec
    seeds: list[tuple[float, ...]] = [spec.q_nominal_rad, *spec.ik_seeds_rad]
    if problem.collision.enabled:
        seeds += _TOOL_DOWN_SEEDS_RAD
    # The same postures turned about the first joint, for targets behind or beside the base
    # (a fixed start facing away from the path): tried only when the others miss.
    for turn in (np.pi / 2, -np.pi / 2, np.pi):
        for base_seed in (spec.q_nominal_rad, *spec.ik_seeds_rad):
            q1 = (base_seed[0] + turn + np.pi) % (2 * np.pi) - np.pi
            seeds.append((float(q1), *base_seed[1:]))
    start = problem.start
    if start is not None and start.q_rad is not None:
        # The plan must leave from these joints: their branch (elbow, wrist) is the best seed.
        seeds.insert(0, tuple(start.q_rad))
    return seeds


def _whole_body_ik(problem: PlanningProblem, phi: np.ndarray, base_xy: np.ndarray,
                   iterations: int, deadline: float) -> tuple[np.ndarray, np.ndarray]:
    """Step 5: batched whole-body IK from the nominal posture and, if it misses, from other
    seeds; a branch flip repaired sample by sample, a base in an obstacle pushed clear.
    Returns Z (N+1, 3 + n) = (x, y, phi, q) and the position error per sample (m)."""
    N, n = problem.n_intervals, problem.robot.n_joints
    start = problem.start
    Z0 = np.zeros((N + 1, 3 + n))
    Z0[:, :2] = base_xy
    Z0[:, 2] = phi
    fixed = np.zeros((N + 1, 3 + n), dtype=bool)
    if start is not None and start.base_pose_world is not None:
        Z0[0, :3] = start.base_pose_world
        fixed[0, :3] = True
    if start is not None and start.q_rad is not None:
        fixed[0, 3:] = True
    best: tuple[_PoseRank, np.ndarray, np.ndarray] | None = None
    for seed in _ik_seeds(problem):
        best = _tried(problem, Z0, fixed, seed, best, iterations, deadline)
        if best[0].usable or time.perf_counter() > deadline:
            break
    assert best is not None
    if best[0].usable and not best[0].final:
        # The first usable guess has its wrist or elbow near a singularity, where the NLP's
        # singularity term would keep it: seeds that keep the wrist clear, if one does better.
        for seed in _clear_wrist_seeds(problem):
            if time.perf_counter() > deadline:
                break
            best = _tried(problem, Z0, fixed, seed, best, iterations, deadline)
    _, Z, pos_err = best
    if fixed[0, 0] and not fixed[0, 3] and pos_err[0] > _IK_GOOD_M \
            and time.perf_counter() < deadline:
        q0 = _start_posture(problem, Z[0, :3])
        if q0 is not None:
            Z, pos_err = _from_start_posture(problem, Z, pos_err, fixed, q0, deadline)
    if np.max(np.abs(np.diff(Z[:, 3:], axis=0))) > _JOINT_JUMP_RAD and \
            time.perf_counter() < deadline:
        # A branch flip between neighbours (a wrist turning over near a singular posture):
        # re-solve sample by sample, each from its predecessor, which keeps the branch.
        Zc, err_c = _sequential_ik(problem, Z, fixed, deadline)
        if (np.max(np.abs(np.diff(Zc[:, 3:], axis=0))) < np.max(np.abs(np.diff(Z[:, 3:], axis=0)))
                and np.max(err_c) < max(2 * float(np.max(pos_err)), _IK_GOOD_M)):
            Z, pos_err = Zc, err_c
    if _base_in_obstacles(problem, Z[:, :3]) and time.perf_counter() < deadline:
        # Repair: a base inside an obstacle (the IK drew it under a table) is pushed out and
        # held there while the arm reaches again.
        Zr = Z.copy()
        Zr[:, :3] = _pushed_clear(problem, Z[:, :3])
        held = fixed.copy()
        held[:, :3] = True
        Z, pos_err = _batched_ik(problem, Zr, held, iterations, deadline)
    return Z, pos_err


def _tried(problem: PlanningProblem, Z0: np.ndarray, fixed: np.ndarray,
           seed: tuple[float, ...], best: tuple[_PoseRank, np.ndarray, np.ndarray] | None,
           iterations: int, deadline: float) -> tuple[_PoseRank, np.ndarray, np.ndarray]:
    """``best`` (rank, poses Z (N+1, 3 + n), position errors (N+1,) m), or the batched IK's
    poses from the arm posture ``seed`` (rad) where they rank better (see ``_PoseRank``)."""
    Zs = Z0.copy()
    Zs[:, 3:] = _seed_along(problem, Z0[:, 2], seed)
    start = problem.start
    if start is not None and start.q_rad is not None:
        Zs[0, 3:] = start.q_rad
    Zs, err = _batched_ik(problem, Zs, fixed, iterations, deadline)
    key = _pose_rank(problem, Zs, err)
    return (key, Zs, err) if best is None or key.better_than(best[0]) else best


def _clear_wrist_seeds(problem: PlanningProblem) -> tuple[tuple[float, ...], ...]:
    """The robot's seeds for a guess whose wrist or elbow is near a singularity (rad)."""
    return problem.robot.spec.clear_wrist_seeds_rad


def _seed_along(problem: PlanningProblem, phi: np.ndarray, seed: tuple[float, ...]
                ) -> np.ndarray:
    """Arm seeds (N+1, n) rad: ``seed`` at every sample, with its last joint turned per sample
    to the target rotation's turn about the tool axis (``full`` mode, a last joint turning the
    tool about its own axis) where the base headings ``phi`` (rad) and that turn along them
    both span more than ``_WRIST_SPAN_RAD``: a base that turns under a fixed tool (issue 15's
    circle, pi per reversal) needs the wrist up to pi from a constant seed, where the batched
    IK lands on either side of a branch. Otherwise ``seed`` everywhere, as before (a tool
    turning over a base that does not: measured neither way, left alone)."""
    n = len(seed)
    out = np.tile(np.asarray(seed, dtype=float), (phi.size, 1))
    if problem.orientation is not OrientationMode.FULL or float(np.ptp(phi)) <= _WRIST_SPAN_RAD:
        return out  # only where the base turns under the tool (a tool turning alone: as before)
    kin = problem.robot
    R0 = kin.ee_base(out[0]).rotation
    turned = out[0].copy()
    turned[-1] += 0.1
    M = R0.T @ kin.ee_base(turned).rotation  # what the last joint does to the tool
    sign = float(np.sign(M[1, 0]))
    if abs(M[2, 2]) < 1.0 - 1e-6 or sign == 0.0:
        return out  # the last joint does not turn the tool about its own z axis
    Rz = np.zeros((phi.size, 3, 3))
    Rz[:, 0, 0] = Rz[:, 1, 1] = np.cos(phi)
    Rz[:, 1, 0] = np.sin(phi)
    Rz[:, 0, 1] = -Rz[:, 1, 0]
    Rz[:, 2, 2] = 1.0
    # The tool's rotation from the seed's to the target's, in the tool frame, per sample.
    M = R0.T[None] @ Rz.transpose(0, 2, 1) @ problem.target_rotations()
    turn = np.unwrap(np.arctan2(M[:, 1, 0] - M[:, 0, 1], M[:, 0, 0] + M[:, 1, 1]))
    if float(np.ptp(turn)) <= _WRIST_SPAN_RAD:
        return out
    q_last = seed[-1] + sign * turn
    lo, hi = problem.limits.q_min_rad[n - 1], problem.limits.q_max_rad[n - 1]
    if np.min(q_last) < lo or np.max(q_last) > hi:
        # Whole turns (the same tool rotation) to the middle of the joint's range; within it
        # the first sample stays within pi of the seed (a fixed start's joints).
        q_last -= 2 * np.pi * np.round((float(np.mean(q_last)) - 0.5 * (lo + hi))
                                       / (2 * np.pi))
    out[:, -1] = q_last
    return out


def _arm_shortfall_m(problem: PlanningProblem, Z: np.ndarray) -> float:
    """How far (m) the poses Z (N+1, 3 + n) = (x, y, phi, q) fall short of the required
    clearance at worst (the planner's spheres, at the samples); 0 with collision off."""
    if not problem.collision.enabled:
        return 0.0
    model = clearance_model(problem.robot, measured_key(problem))
    n = Z.shape[1] - 3
    states = np.column_stack([Z[:, 3:], np.zeros((Z.shape[0], n)), Z[:, :3]])
    return worst_shortfall_m(model, problem, states)


def _start_posture(problem: PlanningProblem, base_pose_world: np.ndarray,
                   iterations: int = 100) -> np.ndarray | None:
    """Arm joints (rad) reaching the first target from a fixed start base pose (the base
    held), by Levenberg-Marquardt from every seed, the solution clearest of the robot kept;
    None if no seed reaches it. The path-wide IKs anchor each step to their seed, and from a
    start folded close to its target (000-helix, 0.32 m away) they stall 5-18 cm short."""
    lim = problem.limits
    assert lim is not None and problem.orientation is not None
    ik = _IKEvaluator(problem.robot, problem.orientation, problem.positions_world_m[:1],
                      problem.target_rotations()[0].ravel(order="F")[None, :])
    q_lo = np.asarray(lim.q_min_rad) + 1e-3
    q_hi = np.asarray(lim.q_max_rad) - 1e-3
    found: list[tuple[float, np.ndarray]] = []
    for seed in _ik_seeds(problem):
        q = np.clip(np.asarray(seed, dtype=float), q_lo, q_hi)
        lam = 1e-2
        for _ in range(iterations):
            r1, J1 = ik(np.concatenate([base_pose_world, q])[None, :])
            r, J = r1[0], J1[0][:, 3:]
            dq = -np.linalg.solve(J.T @ J + lam * np.eye(q.size), J.T @ r)
            q_new = np.clip(q + dq, q_lo, q_hi)
            r_new, _ = ik(np.concatenate([base_pose_world, q_new])[None, :])
            if float(r_new[0] @ r_new[0]) < float(r @ r):
                q, lam = q_new, max(lam / 3.0, 1e-6)
            else:
                lam *= 4.0
        r1, _ = ik(np.concatenate([base_pose_world, q])[None, :])
        if float(np.linalg.norm(r1[0, :3])) < _IK_GOOD_M:
            Zs = np.tile(np.concatenate([base_pose_world, q]), (2, 1))
            found.append((_arm_shortfall_m(_first_two(problem), Zs), q))
    return min(found, key=lambda f: f[0])[1] if found else None


def _first_two(problem: PlanningProblem) -> PlanningProblem:
    """The problem's first target twice: a clearance check of one posture."""
    return dataclasses.replace(problem, t_s=problem.t_s[:2],
                               positions_world_m=problem.positions_world_m[[0, 0]],
                               orientations_xyzw=None if problem.orientations_xyzw is None
                               else problem.orientations_xyzw[[0, 0]], cyclic=False,
                               tracked=None, start=None, inserted=None)


def _from_start_posture(problem: PlanningProblem, Z: np.ndarray, pos_err: np.ndarray,
                        fixed: np.ndarray, q0_rad: np.ndarray, deadline: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The guess from a start posture ``q0_rad`` that reaches the first target where the
    batched guess does not: that posture at the start, then sample after sample from it;
    kept if it misses by less than the batched guess."""
    Zc = Z.copy()
    Zc[0, 3:] = q0_rad
    held = fixed.copy()
    held[0, 3:] = True
    Zc, err = _sequential_ik(problem, Zc, held, deadline)
    if float(np.max(err)) < float(np.max(pos_err)):
        return Zc, err
    return Z, pos_err


def _with_rates(problem: PlanningProblem, Z: np.ndarray, pos_err: np.ndarray) -> Guess:
    """Step 6: joint rates and accelerations, base commands, from the IK's poses."""
    lim = problem.limits
    assert lim is not None
    t = problem.t_s
    N = problem.n_intervals
    q = Z[:, 3:]
    base = Z[:, :3]
    h = np.diff(t)
    if problem.cyclic and N >= 2:
        period = t[-1] - t[0]
        loop = q[:-1]
        dt2 = np.roll(t[:-1], -1) - np.roll(t[:-1], 1)
        dt2[0] += period
        dt2[-1] += period
        qd_loop = (np.roll(loop, -1, axis=0) - np.roll(loop, 1, axis=0)) / dt2[:, None]
        qd = np.vstack([qd_loop, qd_loop[:1]])
    else:
        qd = np.gradient(q, t, axis=0) if N >= 2 else np.zeros_like(q)
    if not problem.cyclic and problem.boundary.value == "rest":
        qd[0] = qd[-1] = 0.0
    vmax = np.asarray(lim.qdot_max_rad_s)
    qd = np.clip(qd, -vmax, vmax)
    qdd = np.diff(qd, axis=0) / h[:, None]
    amax = np.asarray(lim.qddot_max_rad_s2)
    qdd = np.clip(qdd, -amax, amax)
    dxy = np.diff(base[:, :2], axis=0)
    phim = 0.5 * (base[:-1, 2] + base[1:, 2])
    v = (dxy[:, 0] * np.cos(phim) + dxy[:, 1] * np.sin(phim)) / h
    om = np.diff(base[:, 2]) / h
    v = np.clip(v, -lim.v_backward_max_m_s, lim.v_forward_max_m_s)
    om = np.clip(om, -lim.omega_max_rad_s, lim.omega_max_rad_s)
    if not problem.cyclic and problem.boundary.value == "rest":
        v[[0, -1]] = 0.0
        om[[0, -1]] = 0.0
    X = np.column_stack([q, qd, base])
    U = np.column_stack([qdd, v, om])
    winding = int(np.round((base[-1, 2] - base[0, 2]) / (2 * np.pi))) if problem.cyclic else 0
    return Guess(X=X, U=U, winding=winding, ik_error_m=pos_err)


def _body_circles(problem: PlanningProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The base's collision spheres: centres (K, 3) in the base frame and radii (K,)."""
    g = robot_geometry(problem.robot.spec)
    centres = np.array([s.center_m for s in g.body_spheres], dtype=float).reshape(-1, 3)
    radii = np.array([s.radius_m for s in g.body_spheres], dtype=float)
    return centres, radii, radii + problem.collision.clearance_m + _BASE_PUSH_SLACK_M


def _footprint_push(o: Obstacle, xy: np.ndarray, z: np.ndarray, need: np.ndarray
                    ) -> np.ndarray:
    """(K, 2) moves that take floor-plane circles (centres xy (K, 2) at heights z, radii need)
    out of an obstacle's footprint at their heights; zero where clear or above or below it."""
    d = xy - np.asarray(o.center_m[:2], dtype=float)
    shape = ObstacleShape(o.shape)
    if shape is ObstacleShape.BOX:
        half_z = 0.5 * o.size_m[2]  # type: ignore[index]
        c, s = np.cos(o.yaw_rad), np.sin(o.yaw_rad)
        local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
        half = 0.5 * np.asarray(o.size_m[:2], dtype=float)  # type: ignore[index]
        inside = np.all(np.abs(local) <= half, axis=1)
        nearest = np.clip(local, -half, half)
        # Inside: out through the nearest side; outside: away from the nearest point.
        gap = half - np.abs(local)
        axis = np.argmin(gap, axis=1)
        normal = np.where(inside[:, None], 0.0, local - nearest)
        normal[inside, axis[inside]] = np.sign(local[inside, axis[inside]]) + (
            local[inside, axis[inside]] == 0)
        depth = np.where(inside, gap[np.arange(len(gap)), axis],
                         -np.linalg.norm(local - nearest, axis=1))
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        normal = np.column_stack([c * normal[:, 0] - s * normal[:, 1],
                                  s * normal[:, 0] + c * normal[:, 1]])
        radius_xy = np.zeros(len(xy))
    else:
        half_z = 0.5 * o.height_m if shape is ObstacleShape.CYLINDER else o.radius_m  # type: ignore[operator]
        r = float(o.radius_m)  # type: ignore[arg-type]
        if shape is ObstacleShape.SPHERE:
            dz = np.abs(z - o.center_m[2])
            radius_xy = np.sqrt(np.maximum(r * r - dz * dz, 0.0))
        else:
            radius_xy = np.full(len(xy), r)
        dist = np.linalg.norm(d, axis=1)
        normal = d / np.maximum(dist, 1e-12)[:, None]
        normal[dist < 1e-12] = (1.0, 0.0)
        depth = radius_xy - dist
    vertical_overlap = np.abs(z - o.center_m[2]) < half_z + need
    push = np.where(vertical_overlap, np.maximum(depth + need, 0.0), 0.0)
    return normal * push[:, None]


def _base_pushes(problem: PlanningProblem, base: np.ndarray) -> np.ndarray:
    """(N+1, 2) the largest move of each base pose out of every obstacle's footprint."""
    centres, _, need = _body_circles(problem)
    n, k = base.shape[0], len(centres)
    # every body circle of every pose at once, (n * k) rows: pose-major
    xy = np.repeat(base[:, :2], k, axis=0) + rotate_xy(np.repeat(base[:, 2], k),
                                                       np.tile(centres[:, :2], (n, 1)))
    z, rad = np.tile(centres[:, 2], n), np.tile(need, n)
    out = np.zeros((n, 2))
    size = np.zeros(n)
    rows = np.arange(n)
    for o in problem.environment.obstacles:
        move = _footprint_push(o, xy, z, rad).reshape(n, k, 2)
        norm = np.linalg.norm(move, axis=2)
        worst = np.argmax(norm, axis=1)
        bigger = norm[rows, worst] > size
        out[bigger] = move[rows, worst][bigger]
        size[bigger] = norm[rows, worst][bigger]
    return out


def _base_in_obstacles(problem: PlanningProblem, base: np.ndarray) -> bool:
    if not (problem.collision.enabled and problem.environment.obstacles):
        return False
    return bool(np.any(np.linalg.norm(_base_pushes(problem, base), axis=1) > 1e-3))


def _pushed_clear(problem: PlanningProblem, base: np.ndarray, rounds: int = 8) -> np.ndarray:
    """The base poses moved (in the floor plane, heading kept) until clear of every obstacle."""
    out = base.copy()
    for _ in range(rounds):
        move = _base_pushes(problem, out)
        if np.max(np.linalg.norm(move, axis=1)) <= 1e-3:
            break
        out[:, :2] += move
    return out
