"""The planner package's import-time settings."""

from __future__ import annotations

import os
import subprocess
import sys


def _blas_threads_after_import(env: dict[str, str]) -> str:
    code = "import os, solver; print(os.environ['OPENBLAS_NUM_THREADS'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True)
    return out.stdout.strip()


def test_importing_the_planner_makes_blas_single_threaded_unless_the_caller_chose() -> None:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    assert _blas_threads_after_import(env) == "1"
    assert _blas_threads_after_import({**env, "OPENBLAS_NUM_THREADS": "2"}) == "2"
