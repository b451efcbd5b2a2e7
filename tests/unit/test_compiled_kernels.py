"""The point loops compiled per law (poromech.materials.compiled): each law gets its own
kernel under a name that carries a fingerprint of its source, a fresh dispatcher of the same
law loads it from the disk cache instead of compiling it again (a closure over the law would
compile in every process), and a template run unbound or bound to an unknown name fails. The
parallel point loops give on two threads what they give on one (the suite's workers run on one
thread each)."""

import numpy as np
import pytest

from poromech.materials import compiled, drucker_prager, elastic
from poromech.materials.batch import _batch, batch_update


def _run(kernel, law):
    n, k = 3, len(law.state_names)
    strain = np.zeros((n, 6))
    strain[:, 0] = 1e-3
    stress, status = np.zeros((n, 6)), np.ones(n, np.int64)
    kernel(law.params, strain, np.tile(law.initial_state, (n, 1)), stress, np.zeros((n, k)), np.zeros((n, 6, 6)), status)
    return stress, status


def test_each_law_has_its_own_cached_kernel():
    linear = elastic.law(young_modulus=10e6, poisson_ratio=0.25)
    plastic = drucker_prager.law(young_modulus=10e6, poisson_ratio=0.25, friction_angle=30.0, dilatancy_angle=0.0, cohesion=1e3)
    first = batch_update(linear.update)
    assert batch_update(linear.update) is first
    assert first.py_func.__qualname__ != batch_update(plastic.update).py_func.__qualname__
    stress, status = _run(first, linear)
    bulk, shear = linear.bulk_modulus, linear.shear_modulus
    assert np.all(status == 0) and stress[:, 0] == pytest.approx((bulk + 4 * shear / 3) * 1e-3)
    # a new dispatcher of the same law, as a new process would make: loaded, not compiled
    fresh = compiled._compile.__wrapped__(_batch, (("parallel", True), ("error_model", "python")),
                                          (("law_update", linear.update),))
    assert fresh is not first
    again, _ = _run(fresh, linear)
    assert sum(fresh.stats.cache_hits.values()) == 1 and not fresh.stats.cache_misses
    assert np.array_equal(again, stress)


def test_unbound_and_unknown_placeholders_are_refused():
    with pytest.raises(NotImplementedError, match="law_update is bound per law"):
        compiled.law_update(None, None, None, None, None, None)
    with pytest.raises(ValueError, match="no placeholder 'update'"):
        compiled.law_kernel(_batch, update=elastic.update)


def _scaled_elastic(factor):
    """A law of a factory: a closure over ``factor``, the same source for every factor."""
    from numba import njit

    @njit
    def update(params, strain, state_old, stress, state_new, tangent):
        for k in range(6):
            stress[k] = factor * strain[k]
        return 0

    return update


def test_laws_of_one_factory_are_not_confused():
    """Two closures of one factory share their source and name: each gets its own kernel,
    compiled for the process and not cached (a cached one would serve both)."""
    law = elastic.law(young_modulus=10e6, poisson_ratio=0.25)
    one, two = batch_update(_scaled_elastic(1.0)), batch_update(_scaled_elastic(2.0))
    assert one is not two
    stress_one, _ = _run(one, law)
    stress_two, _ = _run(two, law)
    assert stress_one[:, 0] == pytest.approx(1e-3) and stress_two[:, 0] == pytest.approx(2e-3)


@pytest.mark.parametrize("formulation", ["point", "bond-associated"])
def test_the_parallel_peridynamic_loops_give_on_two_threads_what_they_give_on_one(formulation):
    """The force evaluation (F, stress, penalty or the pairs' pass and gather, force) and the
    overstretch check of a damaged 3-D body, bit for bit: each point's (or pair's) loop writes
    only its own entries."""
    import numba

    from poromech.geometry.cloud import box_grid
    from poromech.geometry.families import build_families
    from poromech.materials import elastic_law
    from poromech.peridynamics.bond_associated import correspondence_model
    from poromech.peridynamics.damage import BondDamage

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one thread is all this machine's Numba may launch")
    cloud = box_grid([0.0] * 3, [10e-3] * 3, 1e-3)
    families, law = build_families(cloud, 3e-3), elastic_law(young_modulus=10e9, poisson_ratio=0.25)
    model = correspondence_model(cloud, families, law, 1.2e10, formulation, stabilization=0.1)
    damage = BondDamage(model, 1e-3)
    damage.break_bonds(np.random.default_rng(0).random(model.families.size) < 0.05)
    u = np.random.default_rng(1).normal(0.0, 2e-6, (cloud.size, 3))
    state = model.material_state(np.zeros((cloud.size, 0)))
    before = numba.get_num_threads()
    results = []
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            ev = model.evaluate(u, state)
            results.append((ev.force.copy(), ev.stress.copy(), ev.deformation_gradient.copy(), damage.overstretched(u).copy()))
    finally:
        numba.set_num_threads(before)
    assert results[0][3].size > 0
    for one, two in zip(*results):
        assert np.array_equal(one, two)
