"""Shared fixtures of the bench tests (tiny workloads, a scratch results folder)."""

from __future__ import annotations

import pytest

from bench.workloads import WorkloadSpec, generate

TINY_SEED = 7


@pytest.fixture(scope="session")
def tiny_reachable():
    return generate(WorkloadSpec("reachable", "op3", 4, TINY_SEED))


@pytest.fixture(scope="session")
def tiny_unreachable():
    return generate(WorkloadSpec("unreachable", "op3", 2, TINY_SEED))
