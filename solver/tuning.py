"""The planner's tuning in one place: iteration caps, budget shares and coarse grids.

Each figure was measured on the robustness set (``bench/ROBUSTNESS.md``); the comments say
what it was chosen over. Plain frozen dataclasses, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CoarseGrid:
    """A coarser grid to plan first: about every m-th sample for the largest m in ``factors``
    whose coarse step stays within ``max_step_s``, for paths of ``min_intervals`` or more."""

    min_intervals: int
    max_step_s: float
    factors: tuple[int, ...]


@dataclass(frozen=True)
class Repair:
    """Refining a coarse plan by planning again only where it falls short: the samples whose
    rows the resampled plan breaks on the full grid, ``pad_samples`` either side, each stretch
    rounded up to a multiple of ``round_to`` samples (so that stretches of similar length
    share one built NLP); the full refinement instead once the stretches would cover more than
    ``max_share`` of the samples."""

    pad_samples: int
    round_to: int
    max_share: float


@dataclass(frozen=True)
class Tuning:
    """How the planner spends a request's budget across its strategies."""

    # The first guess gets more, but not all of max_iterations: a solve still going after 400
    # iterations does better giving way to the next guess. Capped (third session, 200
    # robustness cases), 9 cases took another path, each faster (case 131 16 s instead of 34 s,
    # 061 10 s instead of 20 s), the same 189 of 190 solved, 445 s in all instead of 485 s.
    first_guess_max_iterations: int = 400
    # Alternatives get a bounded effort: where they help they converge quickly.
    alternative_max_iterations: int = 250
    # tracking.between_samples auto: planning again, with samples inserted where a plan
    # strays between samples (solver/subdivide.py), from that plan: a bounded effort, the
    # first plan is in hand.
    between_samples_max_iterations: int = 300
    # ... round after round (a round's plan may stray still, less), each interval split in
    # at most this many parts a round. On the 30 robustness plans that strayed (with 150
    # iterations, 2 rounds of up to 6 parts: 13 then within twice the tolerance; 3 of 3: 13;
    # 300 iterations, 3 rounds of 4: 17, and 4 more within 2.1).
    between_samples_rounds: int = 3
    between_samples_max_parts: int = 4
    # ... and never more samples than this many times the request's (its NLP builds are not
    # charged to the budget, and the service sizes its timeouts on the request): the 30
    # straying robustness plans took at most 3.0x (070-low_spline, 53 -> 160).
    between_samples_max_growth: float = 4.0
    between_samples_max_samples: int = 20000  # the service's own limit on a request
    # ... and at most this share of the budget left (the first plan is in hand), not tried
    # below this many seconds of it (its NLP build alone takes ~1.7 s at 12000 samples).
    between_samples_budget_share: float = 0.5
    between_samples_min_s: float = 1.0
    # tracking.knots auto (Planner._calm): a plan chatters where one joint's held
    # acceleration (above the floor, rad/s^2) flips sign this many times running; free
    # knots then go at the midpoints of those intervals and this many either side, and the
    # plan is refined onto them from itself with a bounded effort (the first plan is in
    # hand). The seed triangle at 0.1 mm: a run of 33 (1 with 74 knots); of 186 robustness
    # plans at 1 mm, 4 had runs of 3 or more (9, 6, 6, 3), the rest at most 2. Not 4: the
    # triangle at 1 mm has runs of 4 at its corners, and with 11 knots there its samples
    # inserted after came closer to the wrist (refused): 4.4 mm between samples, not 1.6.
    knots_min_flip_run: int = 5
    knots_floor_rad_s2: float = 0.1
    knots_pad_intervals: int = 3
    knots_max_iterations: int = 300
    knots_budget_share: float = 0.5
    # A plan of the ramps resort (its base command steps free of limits.base_ramp_error_m's
    # bound) refined onto free knots beside its steps with the bound held
    # (Planner._spread_steps): each interval within this many of a step du split into
    # ceil(du / bound) parts, at most this many, up to this many times the request's
    # samples. Robustness case 052 (0.59 s samples, steps up to 13x the bound): 325 knots,
    # 101 iterations, 54.3 mm between samples against the free steps' 128.6 mm (on every
    # interval: 1080 knots, 118 iterations, 54.6 mm; on the two beside each step alone its
    # solve was infeasible).
    ramps_pad_intervals: int = 3
    ramps_max_parts: int = 16
    ramps_max_growth: float = 16.0
    ramps_max_iterations: int = 300
    # The second plan holding the elbow off its singularity (solver.solve._hold_margins):
    # the seed triangle's takes 39 iterations; a bounded effort, the first plan is in hand.
    margins_max_iterations: int = 250
    margins_budget_share: float = 0.5
    # A coarse plan gets at most this share of the budget left (the refinement needs the rest).
    coarse_budget_share: float = 0.5
    # Below this much budget left, a coarse plan cut short by its share seeds the full solve
    # rather than giving way to the cold strategies (their IK guess alone takes ~1 s at 2000
    # samples and cannot be cut short).
    cold_fallback_min_s: float = 10.0
    # An initial guess that falls this far short of the required clearance (m) is tried after
    # the clear ones.
    guess_collision_m: float = 0.005
    # What building a result after the last iteration costs, per sample (s): its metrics and
    # checks (measured ~0.25 s at 2400 samples); each solve stops that much before the budget.
    result_s_per_sample: float = 1e-4
    # The cold strategies stop once this share of the budget is spent.
    cold_stop_share: float = 0.9
    # Coarse-to-fine for long paths: at 1600 samples 11 fine iterations instead of 97. Below
    # 300 intervals it was mixed (the triangle at 250 samples took twice as long). A coarse
    # step of up to 0.85 s rather than 0.25 s (twelfth session): more paths get a coarse level
    # and the long ones two (12000 samples at 0.05 s: 751, 3001, then all), the robustness set
    # the same 185 / 190 in 577 s of plan time instead of 614 (49 cases on another path,
    # median 0.84x their time; base paths and errors between samples within -17..+23 % and
    # -10..+7 %), the 12000-sample job 18.7 -> 17.2 s with a 12 % lower cost.
    refine: CoarseGrid = CoarseGrid(min_intervals=300, max_step_s=0.85, factors=(4, 3, 2))
    # Where the resampled coarse plan breaks few rows of the full grid (the 12000-sample job:
    # 97 tracking rows of 252k, 1.3e-5 at worst, all near one base reversal), only those
    # stretches are planned again, the rest kept (solver.solve._repair).
    repair: Repair = Repair(pad_samples=20, round_to=32, max_share=0.25)
    # The last resort for shorter paths whose guesses all fail (robustness case 088): every
    # other sample first. It lands in another local optimum than the direct plan (a weaker
    # posture pull towards the coarse plan); smoothness and base path are within 20 %.
    last_resort: CoarseGrid = CoarseGrid(min_intervals=40, max_step_s=0.5, factors=(2,))


TUNING = Tuning()
