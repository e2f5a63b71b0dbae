"""The base's command stream: the plan's (v, omega) steps as ramps a base driver follows.

The plan holds its unicycle command (v m/s, omega rad/s) row k from ``t_k`` to ``t_k+1``
(exact arcs, ``robots/frames.py``). A base driver (the MiR's diff-drive controller) latches the
newest command at its control ticks and ramps towards it at its acceleration limits a (MiR:
2.0 m/s^2, 2.5 rad/s^2): a step du reached that way lags by du^2 / (2 a), and successive steps
in one direction add up (the seed's triangle, with the NLP's 1 mm bound on each step: 14.2 mm).
This module turns the plan's commands into a stream on the driver's tick grid that such a
driver follows without accumulating lag. Plain numpy, no CasADi.

Driver model (the one ``evaluation/controller.py`` replays)
    At tick ``t_j = t_0 + j dt`` (dt = 1 / rate, 50 Hz; t_0 the plan's first time stamp, the
    stream's own clock) the driver latches c_j and moves its speed from c_j-1 to c_j at a, then
    holds. An increment ``D_j = c_j - c_j-1`` with ``|D_j| <= a dt`` is reached within its tick,
    and the distance covered from then on is that of a step of D_j at ``t_j + |D_j| / (2 a)``:
    each increment acts as a step half its ramp time after its tick.

The stream (which and why)
    Each plan step du_k at t_k becomes a ramp at the limit: a rise of density a over a window of
    |du_k| / a (the shortest ramp the driver can make, so the deviation during it is the least,
    du^2 / (8 a): 0.25 mm for the NLP's largest step, 0.063 m/s) centred on ``t_k - s_k``. The
    rise is spread onto the ticks with linear (cloud-in-cell) weights: tick j gets the rise
    weighted by the hat of half-width dt around t_j. Linear weights keep the first moment,
    sum_j D_j t_j = du_k (t_k - s_k), so the shift
    ``s_k = sum_j D_kj |D_j| / (2 a du_k)`` (D_kj: step k's share of tick j) cancels the driver's
    own half-ramp delays exactly: the effective step times of the increments average to t_k,
    and after every ramp the driver has covered the plan's distance (and turned the plan's
    heading). Lags do not accumulate; during a ramp the deviation stays under du^2 / (8 a) plus
    the tick grid's share. The shifts are a fixed point (a step's shift depends on its
    neighbours' increments at shared ticks), found by iterating the formula: 5 to 20 sweeps on
    plans of 100 to 5000 samples.

    Increments: ramps of width |du_k| / a centred on the samples do not overlap when the plan
    keeps its acceleration limit over the shorter interval beside each step
    (|du_k| <= a min(h_k-1, h_k), the NLP's bound: on an even grid the mean step's), so the rise
    density is at most a and every |D_j| <= a dt: the stream asks for no more than the driver's
    acceleration. :func:`command_stream` reports the largest ratio it asks for.

    The shifts are the one part of the stream that depends on how the driver moves between
    ticks. A driver that steps to each command its per-update limiter lets through and holds it
    (no continuous ramp) takes every increment at its tick: ``continuous_ramp=False`` leaves
    the shifts out for it. Each stream suits its own driver only (on the seed triangle: 0.36 mm
    on its own driver, 2.6 mm on the other one); a driver whose ticks run a phase p behind the
    stream's clock runs the base p late (4.7 mm on the triangle for 10 ms).

    Rejected: (1) the NLP's bound on each step alone (the lags still add up); (2) sampling a
    ramped profile at the ticks (the driver's half-ramp delay per tick adds up again);
    (3) matching the driver's distance to a ramped profile in every single tick (exact at the
    ticks, but for ramps steeper than a / 2 the commands alternate with a growing amplitude).

Encoding
    Entries at the ticks where the command changes, the first at t_0; hold in between (the
    sender re-publishes the command in force at the rate, which it must anyway for the
    driver's command timeout). The stream ends when the last step's ramp (to the plan's command
    after its last sample) is complete, at most a ramp and two ticks after the last sample.
    A ramp share that would fall before t_0 goes to the first tick: a step within about a
    tick and half its ramp of the first sample cannot be anticipated, and keeps part of its
    lag (at most about |du| (dt + |du| / (2 a))); steps that close to t_0 arise only on dense
    grids, and are small there (|du| <= a h).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

BASE_COMMAND_RATE_HZ = 50.0  # the MiR diff-drive controller's update rate
_MAX_SWEEPS = 200
_SHIFT_TOL_S = 1e-11  # a shift this far off moves a 0.1 m/s step's distance by 1e-12 m
_CHANGE_EPS = 1e-12  # an increment below this (m/s or rad/s) is not a new entry


@dataclass(frozen=True)
class BaseCommandStream:
    """Base commands on a driver's tick grid (entries where they change; hold in between).

    ``t_s`` (M,): tick instants on the plan's clock (``t_s[0]`` the plan's first time stamp);
    ``v_m_s`` and ``omega_rad_s`` (M,): the unicycle command from that tick on (base frame);
    ``rate_hz``: the tick rate; ``*_accel_*``: the driver limits the ramps were shaped for.
    """

    t_s: np.ndarray
    v_m_s: np.ndarray
    omega_rad_s: np.ndarray
    rate_hz: float
    v_accel_m_s2: float
    omega_accel_rad_s2: float

    def accelerations_max(self) -> tuple[float, float]:
        """The largest (m/s^2, rad/s^2) change between successive entries divided by one tick:
        what a driver latching each entry at one tick is asked for."""
        if self.t_s.size < 2:
            return 0.0, 0.0
        return (float(np.abs(np.diff(self.v_m_s)).max() * self.rate_hz),
                float(np.abs(np.diff(self.omega_rad_s)).max() * self.rate_hz))

    def acceleration_ratio_max(self) -> float:
        """The largest of those accelerations as a fraction of the limits (<= 1: followable)."""
        av, aw = self.accelerations_max()
        return max(av / self.v_accel_m_s2, aw / self.omega_accel_rad_s2)


def command_stream(t_s: np.ndarray, base_cmd: np.ndarray, v_accel_m_s2: float,
                   omega_accel_rad_s2: float, rate_hz: float = BASE_COMMAND_RATE_HZ,
                   continuous_ramp: bool = True) -> BaseCommandStream:
    """The stream of a plan's held base commands for a driver ramping at the given limits.

    ``t_s`` (N+1,) the plan's time stamps (s), ``base_cmd`` (N+1, 2) its (v, omega) rows, row k
    held from t_k to t_k+1 and the last row the command after the last sample. Module docstring
    for the construction. ``continuous_ramp``: the driver's speed moves at its limit from each
    latched command (the model above); False for a driver that steps to each command its
    limiter lets through at the tick and holds it (a per-update speed limiter, no continuous
    ramp): its increments act at the ticks themselves, so no shift is needed.
    """
    t = np.asarray(t_s, dtype=float)
    cmd = np.asarray(base_cmd, dtype=float)
    dt = 1.0 / float(rate_hz)
    t_rel = t - t[0]
    delay = 1.0 if continuous_ramp else 0.0
    ticks_v = _ramped_ticks(t_rel, cmd[:, 0], float(v_accel_m_s2), dt, delay)
    ticks_w = _ramped_ticks(t_rel, cmd[:, 1], float(omega_accel_rad_s2), dt, delay)
    n = max(ticks_v.size, ticks_w.size, int(math.floor(t_rel[-1] / dt + 1e-9)) + 1)
    inc_v, inc_w = _padded(ticks_v, n), _padded(ticks_w, n)
    keep = np.flatnonzero((np.abs(inc_v) > _CHANGE_EPS) | (np.abs(inc_w) > _CHANGE_EPS))
    keep = np.union1d([0], keep)
    v = cmd[0, 0] + np.cumsum(inc_v)
    w = cmd[0, 1] + np.cumsum(inc_w)
    return BaseCommandStream(t_s=t[0] + keep * dt, v_m_s=v[keep], omega_rad_s=w[keep],
                             rate_hz=float(rate_hz), v_accel_m_s2=float(v_accel_m_s2),
                             omega_accel_rad_s2=float(omega_accel_rad_s2))


def _padded(increments: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n)
    out[:increments.size] = increments
    return out


def _ramped_ticks(t_rel_s: np.ndarray, u: np.ndarray, accel: float, dt: float,
                  delay: float = 1.0) -> np.ndarray:
    """Increments D_j per tick (j = 0, 1, ...) of one channel: the plan's steps at t_1..t_N
    as shifted limit ramps spread onto the ticks (module docstring); ``delay`` scales the
    driver's half-ramp delays the shifts cancel (0: none)."""
    du = np.diff(u)
    steps = np.flatnonzero(du != 0.0)
    if steps.size == 0:
        return np.zeros(1)
    du, t_k = du[steps], t_rel_s[steps + 1]
    # The NLP bounds each step to what the limit ramps within the intervals beside it; the
    # cap keeps a solver's rounding on a tiny limit from asking for longer ramps (and arrays).
    h = np.diff(t_rel_s)
    beside_s = np.maximum(h[steps], h[np.minimum(steps + 1, h.size - 1)])
    half_s = np.minimum(np.abs(du) / (2.0 * accel), 0.5 * beside_s + dt)
    width = int(math.ceil(2.0 * half_s.max() / dt)) + 5  # ramp, hats and a shift <= dt
    first = np.floor((t_k - half_s - dt) / dt).astype(int) - 1
    cols = first[:, None] + np.arange(width)[None, :]  # (K, W) tick indices of each step
    n_ticks = int(cols.max()) + 1
    tick_s = cols * dt
    at = np.clip(cols, 0, None)  # shares before tick 0 go to tick 0
    shift, damping, change = np.zeros(du.size), 1.0, math.inf
    for _ in range(_MAX_SWEEPS):
        share = _shares(du, t_k, half_s, shift, tick_s, accel, dt)
        total = _totals(share, at, n_ticks)
        lag_s = np.sum(share * np.abs(total[at]), axis=1) / (2.0 * accel)
        target = delay * lag_s / du
        new_change = float(np.abs(target - shift).max())
        if new_change < _SHIFT_TOL_S:
            break
        if new_change >= change:  # not contracting: halve the step (never needed on plans)
            damping *= 0.5
        shift, change = shift + damping * (target - shift), new_change
    return _capped(_totals(_shares(du, t_k, half_s, shift, tick_s, accel, dt), at, n_ticks),
                   accel * dt)


def _capped(increments: np.ndarray, cap: float) -> np.ndarray:
    """``increments`` with none above ``cap`` (a dt) by more than rounding: each excess
    handed half to the tick before and half to the one after, which keeps their sum and
    first moment (so the driver's distance after the ramps), until none is left; two ticks
    of padding after the last take what spills past it (at the first tick, whose shares
    before it are already its own, the backward half stays). Needed where the shifts push two
    ramps into one tick: the seed triangle with samples inserted beside its corners (an
    uneven grid) asked 2.14 m/s^2 of a 2.0 driver without it. Bounded: a run of ticks at the
    cap around a large excess may keep some (``BaseCommandStream.acceleration_ratio_max``
    reports it)."""
    if not np.any(np.abs(increments) > cap * (1.0 + 1e-12)):
        return increments
    d = np.concatenate([increments, np.zeros(2)])
    for _ in range(_MAX_SWEEPS * 10):
        excess = np.sign(d) * np.maximum(np.abs(d) - cap, 0.0)
        if not np.any(np.abs(excess) > cap * 1e-12):
            break
        d -= excess
        d[1:] += 0.5 * excess[:-1]
        d[:-1] += 0.5 * excess[1:]
        d[0] += 0.5 * excess[0]
        d[-1] += 0.5 * excess[-1]
    return np.trim_zeros(d, "b") if d[-2:].any() else d[:-2]


def _totals(share: np.ndarray, at: np.ndarray, n_ticks: int) -> np.ndarray:
    """Per-tick sums of the steps' shares (K, W), each at its tick index ``at`` (K, W; >= 0).
    bincount: the same sums in the same order as ``np.add.at``, ~10x faster (it runs in
    every sweep)."""
    return np.bincount(at.ravel(), weights=share.ravel(), minlength=n_ticks)


def _hat_integral(x: np.ndarray) -> np.ndarray:
    """Integral from -inf to x of the unit hat max(0, 1 - |x|)."""
    xc = np.clip(x, -1.0, 1.0)
    a = np.abs(xc)
    # 0.5 (1 + xc)^2 for xc <= 0 and 1 - 0.5 (1 - xc)^2 above: one expression, 0.5 at 0
    return 0.5 + np.copysign(a - 0.5 * a * a, xc)


def _shares(du: np.ndarray, t_k: np.ndarray, half_s: np.ndarray, shift: np.ndarray,
            tick_s: np.ndarray, accel: float, dt: float) -> np.ndarray:
    """(K, W) each step's increments at its ticks: its ramp centred on t_k - shift, weighted by
    the hats of the ticks (the weights of a tick sum to one over time, and to t over ticks)."""
    centre = (t_k - shift)[:, None]
    hi = _hat_integral((centre + half_s[:, None] - tick_s) / dt)
    lo = _hat_integral((centre - half_s[:, None] - tick_s) / dt)
    return np.sign(du)[:, None] * accel * dt * (hi - lo)
