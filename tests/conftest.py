"""Shared fixtures and the suite's layers: ``unit/`` (kernels, schemas, I/O, the CLI),
``verification/`` (solvers against closed forms and independent references, with observed
orders of convergence), ``examples/`` (built-in examples run small, pinned to their key
figures). Tests under ``examples/`` carry the ``example`` marker; runs longer than a few
seconds carry ``slow`` (``pytest -m "not slow"`` is the developer's quick check)."""

import os
from pathlib import Path

import numpy as np
import pytest


# `make test` runs the suite on two pytest workers (pytest-xdist, --dist loadgroup), each test
# pinned to one of them. The second runs the grain-scale tests (DEM, LS-DEM, GEM, images), the
# documentation build, the memory measurements of fresh interpreters, the studies, the PD
# compression example's tests, the command line, fracture and desiccation, the two longest
# active-air tests and the two DEM scripts of the examples (placed by hand with
# ``xdist_group("second")``: the DEM kernels are then compiled by one worker); the first runs the other
# continuum tests (PD, MPM, the laws). The grain-scale kernels are compiled by the second
# worker only; the PD compression's, which the studies run too, by both. On 2026-12-22, with
# the kernels cached, the suite took 525 s with one Numba thread a worker (pytest_configure)
# against 793 s with two.
SECOND_WORKER = ("unit/test_docs.py", "verification/test_memory_estimates.py", "verification/test_dem.py",
                 "verification/test_dem_fluid.py", "verification/test_lsdem.py", "verification/test_gem.py",
                 "verification/test_image_gem.py", "verification/test_contact_stress.py", "unit/test_study.py",
                 "examples/test_pd_compression.py", "unit/test_cli.py", "verification/test_fracture.py",
                 "verification/test_desiccation.py")


def pytest_configure(config):
    """Under ``make test`` the two workers share the machine's two cores, so each runs its
    Numba loops on one thread: with two threads each, four threads on two cores make every
    parallel loop wait for a descheduled one, and the centre-cracked plate's thousands of small
    ADR iterations took 117 s instead of 26 s alone (the suite 13 minutes instead of 9). The
    interpreters the tests start keep their threads. ``tests/unit/test_compiled_kernels.py``
    checks the parallel kernels on two threads against one."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        import numba

        numba.set_num_threads(1)


def pytest_collection_modifyitems(config, items):
    root = Path(__file__).parent
    examples = root / "examples"
    for item in items:
        path = Path(item.fspath)
        if examples in path.parents:
            item.add_marker(pytest.mark.example)
        if item.get_closest_marker("xdist_group") is not None:  # a test placed by hand
            continue
        second = any(path == root / name for name in SECOND_WORKER)
        item.add_marker(pytest.mark.xdist_group("second" if second else "first"))


def central_difference_tangent(update, params, strain, state, h):
    """d(stress)/d(strain) by central differences of the stress update (Mandel components)."""
    n_state = state.shape[0]
    num = np.zeros((6, 6))
    for j in range(6):
        plus, minus = strain.copy(), strain.copy()
        plus[j] += h
        minus[j] -= h
        s_plus, s_minus = np.zeros(6), np.zeros(6)
        update(params, plus, state, s_plus, np.zeros(n_state), np.zeros((6, 6)))
        update(params, minus, state, s_minus, np.zeros(n_state), np.zeros((6, 6)))
        num[:, j] = (s_plus - s_minus) / (2 * h)
    return num


def evaluate(update, params, strain, state):
    stress = np.zeros(6)
    state_new = np.zeros_like(state)
    tangent = np.zeros((6, 6))
    status = update(params, strain, state, stress, state_new, tangent)
    return status, stress, state_new, tangent


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
