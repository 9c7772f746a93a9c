"""Shared fixtures of the bench tests (tiny workloads, a scratch results folder)."""

from __future__ import annotations

import pytest

from bench.workloads import WorkloadSpec, generate
from reference_impl import load_robot
from robots import get_robot_spec

TINY_SEED = 7


@pytest.fixture(scope="session")
def tiny_reachable():
    return generate(WorkloadSpec("reachable", "op3", 4, TINY_SEED))


@pytest.fixture(scope="session")
def tiny_unreachable():
    return generate(WorkloadSpec("unreachable", "op3", 2, TINY_SEED))


# -- the reference robots, a fresh copy per test module (solvers move a robot's state) ---------
@pytest.fixture(scope="module")
def op3_robot():
    """The OP3 legs loaded by the reference (reference_impl.load_robot)."""
    return load_robot(get_robot_spec("op3").urdf)


@pytest.fixture(scope="module")
def lecture_robots():
    """{"op3", "textbook_biped"}: the lecture's two robots, loaded by the reference."""
    return {name: load_robot(get_robot_spec(name).urdf) for name in ("op3", "textbook_biped")}
