"""The base command stream (``solver.base_commands``): a driver that latches it at 50 Hz and
ramps at its acceleration limits covers the plan's distance and heading, within the driver's
limits, on even, uneven and dense sample grids."""

from __future__ import annotations

import numpy as np
import pytest

from solver.base_commands import BASE_COMMAND_RATE_HZ, command_stream

DT_S = 1.0 / BASE_COMMAND_RATE_HZ
A_V, A_W = 2.0, 2.5
STEP_MAX_M_S = 0.063  # the NLP's step bound for 1 mm per step at 2 m/s^2


def _ramped_driver_distance(t_cmd_s: np.ndarray, cmd: np.ndarray, accel: float,
                            t_end_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(tick instants, distance covered by then) of a driver latching the newest entry at each
    tick from t_cmd_s[0] and ramping to it at ``accel``, closed form per tick (one channel)."""
    ticks = t_cmd_s[0] + np.arange(int(np.floor((t_end_s - t_cmd_s[0]) / DT_S + 1e-9)) + 1) * DT_S
    latched = cmd[np.searchsorted(t_cmd_s, ticks + 1e-9, side="right") - 1]
    speed, covered, out = float(cmd[0]), 0.0, []
    for target in latched:
        out.append(covered)
        ramp_s = min(abs(target - speed) / accel, DT_S)
        reached = speed + np.sign(target - speed) * accel * ramp_s
        covered += 0.5 * (speed + reached) * ramp_s + reached * (DT_S - ramp_s)
        speed = reached
    return ticks, np.array(out)


def _plan_distance(t_s: np.ndarray, u: np.ndarray, at_s: np.ndarray) -> np.ndarray:
    """Distance of the plan's held commands (row k from t_k to t_k+1) at ``at_s``."""
    return np.interp(at_s, t_s, np.concatenate([[0.0], np.cumsum(u[:-1] * np.diff(t_s))]))


def _random_commands(t_s: np.ndarray, seed: int, monotone: bool = False) -> np.ndarray:
    """(v, omega) rows stepping by at most the NLP's bound and the acceleration limits."""
    rng = np.random.default_rng(seed)
    h = np.diff(t_s).min()
    lo = 0.0 if monotone else -1.0
    v = 0.1 + np.cumsum(rng.uniform(lo, 1.0, t_s.size) * min(STEP_MAX_M_S, A_V * h))
    w = np.cumsum(rng.uniform(-1.0, 1.0, t_s.size) * min(0.06, A_W * h))
    return np.column_stack([v, w])


def _errors(t_s: np.ndarray, cmd: np.ndarray) -> dict[str, np.ndarray]:
    """Per channel: the stream-driven ramped driver's distance minus the plan's, at its ticks,
    until 0.2 s after the last sample (the command after it held: the last ramp is over)."""
    stream = command_stream(t_s, cmd, A_V, A_W)
    t_ext = np.append(t_s, t_s[-1] + 0.2)
    out = {}
    for name, sent, accel, col in (("v", stream.v_m_s, A_V, 0), ("w", stream.omega_rad_s, A_W, 1)):
        ticks, covered = _ramped_driver_distance(stream.t_s, sent, accel, t_ext[-1])
        out[name] = covered - _plan_distance(t_ext, np.append(cmd[:, col], cmd[-1, col]), ticks)
        out[name + "_ticks"] = ticks
    return out


@pytest.mark.parametrize("h_s", [0.2, 20.0 / 99.0, 0.21])
def test_after_each_ramp_the_ramped_driver_has_covered_the_plans_distance(h_s: float) -> None:
    t = np.round(np.arange(0.0, 20.0 + 1e-9, h_s), 9)
    cmd = _random_commands(t, seed=1, monotone=True)  # lags in one direction would add up
    e = _errors(t, cmd)
    # mid-interval: every ramp (at most |dv| / a + 3 ticks long) is over
    mid = t[:-1] + 0.5 * np.diff(t)
    for ch in ("v", "w"):
        at_mid = np.interp(mid, e[ch + "_ticks"], e[ch])
        assert np.abs(at_mid).max() < 1e-9
    # during a ramp: under dv^2 / (8 a) (0.25 mm) plus the tick grid's share
    assert np.abs(e["v"]).max() < 0.5e-3


def test_the_plans_own_commands_ramped_would_lag_by_millimetres() -> None:
    # the failure the stream removes: the same steps sent as they are
    t = np.round(np.arange(0.0, 20.0 + 1e-9, 0.2), 9)
    cmd = _random_commands(t, seed=1, monotone=True)
    ticks, covered = _ramped_driver_distance(t, cmd[:, 0], A_V, t[-1])
    assert np.abs(covered - _plan_distance(t, cmd[:, 0], ticks)).max() > 5e-3


@pytest.mark.parametrize("n_samples", [481, 2400])
def test_dense_plans_are_covered_too(n_samples: int) -> None:
    # several plan steps share a tick: each step's shift counts its neighbours' increments
    t = np.linspace(0.0, 20.0, n_samples)
    cmd = _random_commands(t, seed=2)
    cmd[t < 0.1] = cmd[np.searchsorted(t, 0.1)]  # no step the stream would have to anticipate
    e = _errors(t, cmd)
    assert np.abs(e["v"]).max() < 0.5e-3
    assert np.abs(e["w"]).max() < 0.5e-3
    assert abs(e["v"][-1]) < 1e-9 and abs(e["w"][-1]) < 1e-9


@pytest.mark.parametrize("t_s", [np.round(np.arange(0.0, 20.0 + 1e-9, 20.0 / 99.0), 9),
                                 np.linspace(0.0, 20.0, 2400)])
def test_the_stream_asks_no_more_than_the_drivers_acceleration(t_s: np.ndarray) -> None:
    stream = command_stream(t_s, _random_commands(t_s, seed=3), A_V, A_W)
    assert stream.acceleration_ratio_max() <= 1.0 + 1e-9
    av, aw = stream.accelerations_max()
    assert av <= A_V * (1 + 1e-9) and aw <= A_W * (1 + 1e-9)


def test_entries_sit_on_the_tick_grid_from_the_first_time_stamp() -> None:
    t = 3.7 + np.round(np.arange(0.0, 10.0 + 1e-9, 20.0 / 99.0), 9)
    cmd = _random_commands(t, seed=4)
    stream = command_stream(t, cmd, A_V, A_W)
    ticks = (stream.t_s - t[0]) / DT_S
    assert stream.t_s[0] == t[0]
    assert np.abs(ticks - np.round(ticks)).max() < 1e-9
    assert np.all(np.diff(stream.t_s) > 0.5 * DT_S)
    assert (stream.v_m_s[0], stream.omega_rad_s[0]) == pytest.approx(tuple(cmd[0]))
    # it ends on the command after the last sample, within a ramp and a few ticks
    assert (stream.v_m_s[-1], stream.omega_rad_s[-1]) == pytest.approx(tuple(cmd[-1]), abs=1e-12)
    assert stream.t_s[-1] <= t[-1] + STEP_MAX_M_S / A_V + 3 * DT_S


def test_constant_commands_are_one_entry() -> None:
    t = np.linspace(0.0, 5.0, 26)
    stream = command_stream(t, np.tile([0.3, -0.1], (t.size, 1)), A_V, A_W)
    assert stream.t_s.tolist() == [0.0]
    assert (stream.v_m_s.tolist(), stream.omega_rad_s.tolist()) == ([0.3], [-0.1])
    assert stream.accelerations_max() == (0.0, 0.0)


def test_a_single_step_is_a_limit_ramp_centred_before_its_sample() -> None:
    # 0.1 m/s at t = 1 s: 0.05 s at 2 m/s^2, centred on 1 s less the driver's half-ramp delays
    t = np.array([0.0, 1.0, 2.0])
    cmd = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.0]])
    stream = command_stream(t, cmd, A_V, A_W)
    inc = np.diff(stream.v_m_s)
    assert inc.sum() == pytest.approx(0.1) and np.all(inc > 0)
    assert np.abs(inc).max() <= A_V * DT_S + 1e-12
    delays = stream.t_s[1:] + np.abs(inc) / (2 * A_V)  # each increment's effective step time
    assert np.sum(inc * delays) / inc.sum() == pytest.approx(1.0, abs=1e-12)
    assert stream.t_s[1] >= 1.0 - 0.025 - 2 * DT_S and stream.t_s[-1] <= 1.0 + 0.025 + DT_S


def test_a_driver_that_steps_at_its_ticks_is_covered_by_the_unshifted_stream() -> None:
    # a per-update limiter that holds each latched command (no continuous ramp): the stream
    # for it leaves out the half-ramp shifts, and the continuous-ramp stream would lead it
    t = np.round(np.arange(0.0, 20.0 + 1e-9, 20.0 / 99.0), 9)
    cmd = _random_commands(t, seed=5, monotone=True)
    mid = t[:-1] + 0.5 * np.diff(t)
    lead_m = {}
    for continuous in (False, True):
        stream = command_stream(t, cmd, A_V, A_W, continuous_ramp=continuous)
        ticks = stream.t_s[0] + np.arange(int(np.floor(t[-1] / DT_S + 1e-9)) + 1) * DT_S
        held = stream.v_m_s[np.searchsorted(stream.t_s, ticks + 1e-9, side="right") - 1]
        covered = np.concatenate([[0.0], np.cumsum(held[:-1] * DT_S)])
        error = covered - _plan_distance(t, cmd[:, 0], ticks)
        lead_m[continuous] = np.abs(np.interp(mid, ticks, error)).max()
    assert lead_m[False] < 1e-9
    assert lead_m[True] > 1e-3


def test_capping_spreads_an_excess_to_the_neighbouring_ticks_keeping_sum_and_moment() -> None:
    from solver.base_commands import _capped

    d = np.array([0.0, 0.01, 0.02, 0.035, 0.02, 0.0, -0.01, 0.0, 0.0])
    out = _capped(d, 0.02)
    assert np.abs(out).max() <= 0.02 * (1 + 1e-9)
    j = np.arange(out.size)
    assert out.sum() == pytest.approx(d.sum(), abs=1e-15)
    assert (out * j).sum() == pytest.approx((d * np.arange(d.size)).sum(), abs=1e-12)
    assert _capped(d, 0.05) is d  # nothing over: untouched


def test_a_stream_on_an_uneven_grid_asks_no_more_than_the_limit() -> None:
    # Steps at the NLP's bound over the shorter interval beside each (samples inserted
    # between others): the shifted ramps meet in ticks, which the cap evens out.
    t = np.array([0.0, 0.2, 0.4, 0.4667, 0.5333, 0.6, 0.8, 1.0, 1.0667, 1.1333, 1.2, 1.4])
    h = np.diff(t)
    side = np.minimum(h[:-1], h[1:])
    steps = 2.0 * side * np.where(np.arange(side.size) % 3 == 2, -1.0, 1.0)
    v = np.concatenate([[0.0], np.cumsum(steps)])
    cmd = np.column_stack([np.append(v, v[-1]), np.zeros(t.size)])
    stream = command_stream(t, cmd, 2.0, 2.5)
    assert stream.acceleration_ratio_max() <= 1.0 + 1e-9
