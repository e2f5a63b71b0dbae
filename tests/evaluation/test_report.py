"""The report runs in --quick mode and its JSON carries every key the issue lists."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from evaluation import report

KEYS = ("solve_time_s", "iterations", "max_position_error_m", "rmse_position_m",
        "max_orientation_error_deg", "smoothness", "min_manipulability",
        "max_lateral_velocity_mps", "joint_limit_violation_rad")


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    assert report.main(["--out", str(out), "--quick"]) == 0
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
        for prefix in ("path", "qddot", "error"):
            png = quick_report / f"{prefix}_{name}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert f"({png.name})" in md
    assert (quick_report / "sweep_w2.png").exists()
    assert "Weight sweep" in md and "Cyclicity" in md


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
