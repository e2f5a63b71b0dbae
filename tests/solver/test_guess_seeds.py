"""The initial guess's IK seeds: of those that reach every target clear of the robot's body,
the one with the fewest samples near a wrist or elbow singularity (solver/guess.py)."""

from __future__ import annotations

import numpy as np

import solver.guess as guess
from solver.guess import (
    _JOINT_JUMP_RAD,
    _pose_rank,
    _PoseRank,
    _singular_samples,
    initial_guess,
)
from solver.problem import SINGULARITY_MARGIN, FixedStart, PlanningProblem
from solver.trajectories import SEED_TRAJECTORIES

# wrist_2 ~ -0.3: reaches the seed ellipse's targets clear of the body with the wrist under
# the margin at most samples (the first reaching seed of the UR's list before this change)
SINGULAR_SEED = (1.5, -1.6, 0.3, 0.3, -0.3, 0.0)


def _ellipse() -> PlanningProblem:
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    return PlanningProblem(t, p, o, cyclic=True)


def _rank(missed: bool = False, jump: bool = False, clear: bool = True, tenths: int = 0,
          shortfall_m: float = 0.0) -> _PoseRank:
    return _PoseRank(missed, jump, clear, tenths, shortfall_m)


def test_a_reaching_seed_beats_a_missing_one_and_a_clear_one_a_colliding_one() -> None:
    missing = _rank(missed=True, clear=False, tenths=10, shortfall_m=0.05)
    colliding = _rank(clear=False, shortfall_m=0.02)
    clear = _rank(tenths=9, shortfall_m=0.004)
    assert colliding.better_than(missing) and not missing.better_than(colliding)
    assert clear.better_than(colliding) and not colliding.better_than(clear)
    closer = _rank(missed=True, clear=False, tenths=10, shortfall_m=0.01)
    assert closer.better_than(missing) and not missing.better_than(closer)


def test_a_seed_jumping_from_the_fixed_start_joints_loses_to_a_continuous_one() -> None:
    jumping = _rank(jump=True)
    continuous = _rank(clear=False, tenths=8, shortfall_m=0.02)
    assert continuous.better_than(jumping) and not jumping.better_than(continuous)
    assert not jumping.usable and not jumping.final


def test_of_clear_seeds_fewer_singular_tenths_win_before_a_smaller_shortfall() -> None:
    singular = _rank(tenths=8)
    healthy = _rank(shortfall_m=0.004)
    assert healthy.better_than(singular) and not singular.better_than(healthy)
    assert healthy.final and singular.usable and not singular.final
    one = _rank(tenths=1)
    assert healthy.better_than(one) and one.better_than(singular)
    # the same tenths: the shortfall decides, an earlier seed kept on a tie
    assert _rank(shortfall_m=0.001).better_than(healthy)
    assert not _rank(shortfall_m=0.004).better_than(healthy)


def test_a_few_singular_samples_are_not_a_tenth_of_the_path() -> None:
    problem = _ellipse()
    q = np.tile([0.0, -1.0, 1.0, 0.0, 1.0, 0.0], (problem.n_intervals + 1, 1))
    err = np.zeros(q.shape[0])
    q[:9, 4] = 0.5 * SINGULARITY_MARGIN  # 9 of 100 samples
    Z = np.column_stack([np.zeros((q.shape[0], 3)), q])
    assert _pose_rank(problem, Z, err).singular_tenths == 0
    Z[9, 3 + 4] = 0.5 * SINGULARITY_MARGIN  # 10 of 100
    assert _pose_rank(problem, Z, err).singular_tenths == 1


def test_the_singular_samples_count_the_wrist_and_the_elbow() -> None:
    q = np.tile([0.0, -1.0, 1.0, 0.0, 1.0, 0.0], (4, 1))
    q[1, 4] = 0.5 * SINGULARITY_MARGIN  # wrist
    q[2, 2] = np.pi - 0.5 * SINGULARITY_MARGIN  # elbow, sin q3 small near pi too
    assert _singular_samples(q) == 2


def test_the_seed_ellipse_is_guessed_with_wrist_and_elbow_off_their_singularities() -> None:
    X = initial_guess(_ellipse()).X
    assert np.min(np.abs(np.sin(X[:, 4]))) >= SINGULARITY_MARGIN
    assert np.min(np.abs(np.sin(X[:, 2]))) >= SINGULARITY_MARGIN


def test_a_first_reaching_seed_near_a_singularity_gives_way_to_a_clear_wrist_seed(
        monkeypatch) -> None:
    problem = _ellipse()
    monkeypatch.setattr(guess, "_ik_seeds", lambda _: [SINGULAR_SEED])
    X = initial_guess(problem).X
    assert _singular_samples(X[:, :6]) == 0
    monkeypatch.setattr(guess, "_clear_wrist_seeds", lambda _: ())
    singular = initial_guess(problem).X
    assert _singular_samples(singular[:, :6]) > 20  # alone: the wrist near its singularity


def test_a_fixed_start_posture_is_left_without_a_jump_though_a_healthier_seed_reaches() -> None:
    # The start's own branch misses the ellipse's targets while the bent wrist reaches them
    # all; from sample 0, held at the start, that guess stepped 1.2-3.1 rad in 0.2 s and its
    # follow plan ended infeasible (a review's case). A continuous seed ranks first.
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    start = FixedStart(base_pose_world=(1.014, -0.174, 6.266),
                       q_rad=(0.869, -1.519, 1.069, 0.451, 0.851, 0.0))
    X = initial_guess(PlanningProblem(t, p, o, cyclic=True, start=start)).X
    assert np.max(np.abs(X[1, :6] - X[0, :6])) <= _JOINT_JUMP_RAD
