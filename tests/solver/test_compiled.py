"""Compiled stage functions: the same plans as the virtual machine, picked up when ready, and
a missing compiler or a broken library costs speed, never a plan."""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from solver import PlanningProblem
from solver.compiled import Compilation, CompilerSettings, StageCompiler
from solver.problem import Collision
from solver.solve import Planner
from solver.trajectories import SEED_TRAJECTORIES


@pytest.fixture(scope="module")
def ellipse() -> PlanningProblem:
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    return PlanningProblem(t, p, o, cyclic=True)


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("cc")


def _compiler(mode: Compilation, cache_dir: Path, **kw) -> StageCompiler:
    return StageCompiler(CompilerSettings(mode=mode, cache_dir=cache_dir, **kw))


def _built(planner: Planner):
    return next(iter(planner._cache.values()))


def test_compiled_plan_equals_the_virtual_machines(ellipse, cache_dir):
    compiled = Planner(compiler=_compiler(Compilation.SYNC, cache_dir))
    plain = Planner(compiler=_compiler(Compilation.OFF, cache_dir))
    a, b = compiled.plan(ellipse), plain.plan(ellipse)
    assert _built(compiled).tr.compiled and not _built(plain).tr.compiled
    assert a.success and b.success
    assert a.iterations == b.iterations
    np.testing.assert_allclose(a.trajectory.q_rad, b.trajectory.q_rad, atol=1e-8)
    np.testing.assert_allclose(a.trajectory.base_cmd, b.trajectory.base_cmd, atol=1e-8)


def test_a_second_process_finds_the_libraries_in_the_cache(ellipse, cache_dir):
    compiler = _compiler(Compilation.SYNC, cache_dir)
    Planner(compiler=compiler).plan(ellipse)  # the first test compiled this structure
    assert compiler.compiled_count == 0


def test_background_compilation_is_picked_up_by_a_later_plan(ellipse, tmp_path):
    compiler = _compiler(Compilation.BACKGROUND, tmp_path)
    planner = Planner(compiler=compiler)
    problem = replace(ellipse, collision=Collision(enabled=False))
    first = planner.plan(problem)
    assert not _built(planner).tr.compiled  # planned at once, in the virtual machine
    compiler.wait()
    assert compiler.ready(_built(planner).tr.stage_keys)
    second = planner.plan(problem)
    assert _built(planner).tr.compiled
    assert first.success and second.success and first.iterations == second.iterations


def test_without_a_compiler_plans_stay_uncompiled_and_say_why(ellipse, tmp_path, caplog):
    compiler = _compiler(Compilation.SYNC, tmp_path, cc=str(tmp_path / "no-such-cc"))
    planner = Planner(compiler=compiler)
    with caplog.at_level(logging.WARNING, logger="solver.compiled"):
        result = planner.plan(replace(ellipse, collision=Collision(enabled=False)))
    assert result.success
    assert not compiler.enabled and not _built(planner).tr.compiled
    assert any("uncompiled" in r.getMessage() for r in caplog.records)


def test_a_broken_library_is_compiled_again(ellipse, tmp_path):
    problem = replace(ellipse, collision=Collision(enabled=False))
    first = Planner(compiler=_compiler(Compilation.SYNC, tmp_path / "a"))
    first.plan(problem)
    keys = _built(first).tr.stage_keys
    broken = tmp_path / "b"  # another directory: a loaded library must not be overwritten
    broken.mkdir()
    for name, key in keys:
        (broken / f"{name}_{key}.so").write_bytes(b"not a library")
    again = Planner(compiler=_compiler(Compilation.SYNC, broken))
    assert again.plan(problem).success
    assert _built(again).tr.compiled and again.compiler.compiled_count == len(keys)


def test_the_environment_chooses_the_mode(monkeypatch):
    monkeypatch.setenv("MMPLAN_COMPILE", "sync")
    assert CompilerSettings.from_env().mode is Compilation.SYNC
    monkeypatch.setenv("MMPLAN_COMPILE", "bogus")
    assert CompilerSettings.from_env().mode is Compilation.OFF


def test_an_unwritable_cache_leaves_plans_uncompiled_and_warns_once(ellipse, tmp_path, caplog):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    compiler = _compiler(Compilation.BACKGROUND, blocker / "cache")
    planner = Planner(compiler=compiler)
    with caplog.at_level(logging.WARNING, logger="solver.compiled"):
        assert planner.plan(replace(ellipse, collision=Collision(enabled=False))).success
    assert not compiler.enabled and not _built(planner).tr.compiled
    assert sum("uncompiled" in r.getMessage() for r in caplog.records) == 1
