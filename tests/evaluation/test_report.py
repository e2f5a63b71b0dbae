"""The report runs in --quick mode (with the MuJoCo replay) and its JSON carries every key
the issues list; its pictures' geometry is checked against the UR5e's and MiR100's numbers."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from evaluation import report

KEYS = ("solve_time_s", "iterations", "max_position_error_m", "rmse_position_m",
        "max_orientation_error_deg", "smoothness", "min_manipulability",
        "max_lateral_velocity_mps", "joint_limit_violation_rad")


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    assert report.main(["--out", str(out), "--quick", "--physics"]) == 0
    return out


def test_quick_report_json_has_every_key(quick_report: Path) -> None:
    data = json.loads((quick_report / "report.json").read_text())
    assert set(data["trajectories"]) == {"ellipse", "infinity", "triangle"}
    for name, entry in data["trajectories"].items():
        for method in ("mmplan", "thesis_slsqp", "ik_per_waypoint"):
            rec = entry[method]
            for key in KEYS:
                assert key in rec, (name, method, key)
            for key in ("mean_m", "max_m", "rmse_m"):
                assert key in rec["executed"], (name, method, key)
        mm = entry["mmplan"]
        assert mm["success"] is True
        for key in ("mean_m", "max_m", "rmse_m"):
            vals = mm["executed"][key]
            assert len(vals) == 3 and all(isinstance(v, float) and v >= 0 for v in vals)
        for key in KEYS:
            assert isinstance(mm[key], int | float), (name, key)
        assert entry["thesis_slsqp"]["skipped"] == "--quick"
        assert entry["speedup"]["vs_seed_code"] > 1.0
    assert len(data["weight_sweep"]) >= 3 and len(data["cyclicity"]) >= 3
    assert data["machine"]["cores"] >= 1


def test_quick_report_numbers_make_sense(quick_report: Path) -> None:
    data = json.loads((quick_report / "report.json").read_text())
    ell = data["trajectories"]["ellipse"]["mmplan"]
    # planned within the 0.1 mm tolerance; executed far below the seed's Gazebo numbers
    assert ell["max_position_error_m"] <= 1.01e-4
    assert all(e < s / 10 for e, s in zip(ell["executed"]["mean_m"],
                                          report.SEED_SIM["ellipse"]["mean_m"], strict=True))
    sweep = data["weight_sweep"]
    assert sweep[-1]["base_path_length_m"] < sweep[0]["base_path_length_m"]
    for row in data["cyclicity"]:
        assert row["mmplan"]["q_rad"] < 1e-5 and row["mmplan"]["qdot_rad_s"] < 1e-5


def test_quick_report_writes_markdown_and_plots(quick_report: Path) -> None:
    md = (quick_report / "report.md").read_text()
    for name in ("ellipse", "infinity", "triangle"):
        assert f"## {name}" in md
        for prefix in ("path", "joints", "qddot", "error"):
            png = quick_report / f"{prefix}_{name}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert f"({png.name})" in md
    assert (quick_report / "sweep_w2.png").exists()
    assert "Weight sweep" in md and "Cyclicity" in md
    assert "## Execution fidelity of mmplan's plans" in md
    for joint in ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"):
        assert f"| {joint} | " in md  # the torque table, one row per UR joint


def test_report_is_written_when_the_planner_returns_no_trajectory(monkeypatch,
                                                                  tmp_path: Path) -> None:
    from solver.problem import PlanningProblem
    from solver.result import PlanResult, Status

    def infeasible(problem: PlanningProblem) -> PlanResult:  # stands in for solver.solve.plan
        return PlanResult(success=False, status=Status.INFEASIBLE, message="stub: no plan",
                          iterations=3, build_time_s=0.0, solve_time_s=0.01, guess_time_s=0.0,
                          ipopt_status="Infeasible_Problem_Detected", t_s=problem.t_s)

    monkeypatch.setattr(report, "run_mmplan", infeasible)
    assert report.main(["--out", str(tmp_path), "--quick", "--physics"]) == 0
    data = json.loads((tmp_path / "report.json").read_text())
    for entry in data["trajectories"].values():
        assert entry["mmplan"]["status"] == "infeasible"
        assert entry["mmplan"]["message"] == "stub: no plan"
        assert entry["mmplan"]["fidelity"] == {"skipped": "no trajectory (infeasible)"}
        assert "skipped" in entry["ik_per_waypoint"]
    assert data["weight_sweep_claim"]["holds"] is None
    md = (tmp_path / "report.md").read_text()
    assert "| status | infeasible |" in md and "cannot be judged" in md
    assert not list(tmp_path.glob("path_*.png"))  # nothing to draw


def test_main_needs_an_output_directory() -> None:
    with pytest.raises(SystemExit):
        report.main([])


def test_cli_report_passes_its_options_to_the_report(monkeypatch, tmp_path: Path) -> None:
    from app import cli
    from evaluation import report

    seen: list[list[str]] = []
    monkeypatch.setattr(report, "main", lambda argv: seen.append(argv) or 0)
    assert cli.main(["report", "--out", str(tmp_path), "--quick"]) == 0
    assert seen == [["--out", str(tmp_path), "--quick"]]


FIDELITY_KEYS = ("between_samples_max_m", "between_samples_vs_chords_max_m", "ramped_base_max_m",
                 "ramped_base_lag_max_m", "wrist_abs_sin_q5_min", "elbow_abs_sin_q3_min",
                 "shoulder_distance_min_m", "det_j_min")


def test_quick_report_has_fidelity_columns_per_seed_path(quick_report: Path) -> None:
    data = json.loads((quick_report / "report.json").read_text())
    assert data["settings"]["physics"] is True
    for name, entry in data["trajectories"].items():
        fid = entry["mmplan"]["fidelity"]
        for key in FIDELITY_KEYS:
            assert isinstance(fid[key], float) and fid[key] >= 0.0, (name, key)
        # the dense grid holds the samples, where the plan is within its 0.1 mm; between them
        # the error can only be as large or larger
        assert fid["between_samples_max_m"] >= entry["mmplan"]["max_position_error_m"] - 1e-6
        assert 0.0 <= fid["wrist_abs_sin_q5_min"] <= 1.0
        phys = fid["physics"]
        assert len(phys["torque_to_rating"]) == 6
        assert phys["torque_to_rating_max"] == pytest.approx(max(phys["torque_to_rating"]))
        for peak, rating, share in zip(phys["torque_max_nm"], phys["torque_ratings_nm"],
                                       phys["torque_to_rating"], strict=True):
            assert share == pytest.approx(peak / rating)
        assert 0.0 < phys["torque_to_rating_max"] < 1.0, name  # the seed paths are gentle
        assert phys["max_position_error_m"] < 0.1, name
    # the smooth ellipse stays within a millimetre between samples, in physics too (the
    # triangle's corners fall between samples: centimetres there, a finding, not a bound)
    ellipse = data["trajectories"]["ellipse"]["mmplan"]["fidelity"]
    assert ellipse["between_samples_max_m"] < 1e-3
    assert ellipse["physics"]["max_position_error_m"] < 1e-3
    assert any("between its samples" in line for line in data["findings"])


def test_quick_mode_leaves_physics_out_unless_asked(monkeypatch, tmp_path: Path) -> None:
    seen: list[tuple[bool, bool | None]] = []
    monkeypatch.setattr(report, "build_report",
                        lambda out, quick, physics: seen.append((quick, physics)))
    report.main(["--out", str(tmp_path), "--quick"])
    report.main(["--out", str(tmp_path), "--quick", "--physics"])
    report.main(["--out", str(tmp_path), "--no-physics"])
    assert seen == [(True, None), (True, True), (False, False)]


def test_fidelity_table_shows_dashes_for_a_plan_without_trajectory() -> None:
    failed = {"mmplan": {"fidelity": {"skipped": "no trajectory (infeasible)"}}}
    planned = {"mmplan": {"fidelity": {
        "between_samples_max_m": 2e-4,
        "physics": {"torque_max_nm": [1.0, 30.0, 2.0, 0.5, 0.2, 0.1],
                    "torque_ratings_nm": [150.0, 150.0, 150.0, 28.0, 28.0, 28.0],
                    "torque_to_rating": [1 / 150, 0.2, 2 / 150, 0.5 / 28, 0.2 / 28, 0.1 / 28],
                    "torque_to_rating_max": 0.2}}}}
    md = report.fidelity_markdown({"trajectories": {"ellipse": failed, "infinity": planned},
                                   "settings": {"physics": True}})
    between = next(line for line in md if line.startswith("| max ‖e‖ between samples"))
    assert between.endswith("| — | 0.200 |")
    assert "| shoulder_lift | 150 | — | 30.00 (20.0 %) |" in md


# ---- the pictures' geometry ---------------------------------------------------------------
UR5E_D1_M, UR5E_A2_M, UR5E_A3_M = 0.1625, 0.425, 0.3922  # UR5e DH parameters


def test_stick_figure_has_the_ur5e_dimensions_on_its_mount() -> None:
    names, origins, edges = report.link_origins_world("ur5e_mir100", np.zeros(6),
                                                      np.zeros(3))
    at = dict(zip(names, origins, strict=True))
    mount = at["base_link"]  # the links' origins are the UR's DH frames
    assert at["upper_arm_link"] == pytest.approx(mount + [0.0, 0.0, UR5E_D1_M], abs=1e-9)
    # all joints at zero: the arm stretched level, the wrist a2 + a3 from the shoulder
    reach = at["wrist_1_link"] - at["upper_arm_link"]
    assert math.hypot(reach[0], reach[1]) == pytest.approx(UR5E_A2_M + UR5E_A3_M, abs=1e-6)
    assert reach[2] == pytest.approx(0.0, abs=1e-6)
    assert len(edges) == len(names) - 1  # a chain from base_footprint to tool0
    assert names[0] == "base_footprint" and names[-1] == "tool0"


def test_stick_figure_turns_and_moves_with_the_base() -> None:
    q = np.array([0.3, -1.2, 1.0, -0.5, 1.2, 0.1])
    _, at_origin, _ = report.link_origins_world("ur5e_mir100", q, np.zeros(3))
    _, moved, _ = report.link_origins_world("ur5e_mir100", q, np.array([1.0, 2.0, math.pi / 2]))
    turned = at_origin @ np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert moved == pytest.approx(turned + [1.0, 2.0, 0.0], abs=1e-9)


def test_base_box_bottom_is_the_mir100_footprint_on_the_floor() -> None:
    edges = report.base_box_edges_world("ur5e_mir100", np.array([0.5, -0.5, math.pi / 2]))
    assert edges.shape == (24, 2, 3)  # the MiR100's body and the top module under the arm
    floor = edges[np.all(np.abs(edges[:, :, 2]) < 1e-9, axis=1)].reshape(-1, 3)
    assert len(floor) == 8  # four edges of one rectangle
    # turned by 90 degrees: the 0.89 m length lies along world y, the 0.58 m width along x
    assert np.ptp(floor[:, 0]) == pytest.approx(0.58)
    assert np.ptp(floor[:, 1]) == pytest.approx(0.89)


def test_robot_drawn_at_evenly_spread_instants_but_not_twice_at_the_lap_end() -> None:
    assert report.robot_instants(101) == [0, 25, 50, 75]
    assert report.robot_instants(3, count=4) == [0, 1, 2]


def test_equal_3d_gives_one_metre_the_same_length_on_every_axis() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ax = plt.figure().add_subplot(projection="3d")
    report._equal_3d(ax, np.array([[-1.0, 0.2, 0.5], [1.0, 0.6, 1.8]]), pad_m=0.0)
    ranges = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
    assert ranges == pytest.approx([2.0, 0.4, 1.8])  # z from the floor
    aspect = np.asarray(ax.get_box_aspect())
    assert aspect / ranges == pytest.approx(np.full(3, aspect[0] / ranges[0]))
    plt.close("all")
