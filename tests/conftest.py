"""Shared fixtures of the service tests: a real `mmplan serve` process on a loopback port,
started by :mod:`bench.service` (the repository's one server starter)."""

from __future__ import annotations

import os

import pytest

# The tests evaluate stage functions in CasADi's virtual machine unless they ask for a compiler
# (tests/solver/test_compiled.py): background compiles would compete for the CI's two cores and
# make plan times depend on what an earlier test left in the cache.
os.environ.setdefault("MMPLAN_COMPILE", "off")

from bench.service import start_service, stop_service


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    """A running service (one solver worker, two queue slots) for the tests of one module."""
    svc = start_service(tmp_path_factory.mktemp("service") / "server.log",
                        MMPLAN_QUEUE_SIZE="2")
    yield svc
    stop_service(svc)
