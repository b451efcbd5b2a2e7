"""A composite law gives each point its own material's response, exactly as that law alone."""

import numpy as np
import pytest

from poromech.materials import drucker_prager_law, elastic_law
from poromech.materials.batch import batch_update
from poromech.materials.composite import composite


def _run(law, strain, state):
    n = len(strain)
    stress, state_new, tangent, status = np.zeros((n, 6)), state.copy(), np.zeros((n, 6, 6)), np.zeros(n, np.int64)
    batch_update(law.update)(law.params, np.ascontiguousarray(strain), state, stress, state_new, tangent, status)
    return stress, state_new, tangent, status


def test_each_point_follows_its_own_law():
    soft = elastic_law(young_modulus=10e6, poisson_ratio=0.3)
    plastic = drucker_prager_law(young_modulus=50e6, poisson_ratio=0.25, friction_angle=30.0, cohesion=20e3)
    stiff = elastic_law(young_modulus=1e9, poisson_ratio=0.2)
    laws = [soft, plastic, stiff]
    mixed = composite(laws)
    rng = np.random.default_rng(3)
    material = np.array([0, 1, 2, 1, 0, 2, 1])
    strain = 4e-3 * rng.standard_normal((material.size, 6))  # large enough that Drucker-Prager flows
    stress, state, tangent, status = _run(mixed, strain, mixed.initial_states(material))
    assert np.array_equal(mixed.material_of(state), material)
    for k, law in enumerate(laws):
        rows = material == k
        alone = _run(law, strain[rows], np.tile(law.initial_state, (rows.sum(), 1)))
        assert np.array_equal(stress[rows], alone[0])
        assert np.array_equal(tangent[rows], alone[2])
        assert np.array_equal(status[rows], alone[3])
    assert np.any(status[material == 1] > 0), "the test should drive Drucker-Prager into flow"
    plastic_alone = _run(plastic, strain[material == 1], np.tile(plastic.initial_state, (3, 1)))[1]
    report = mixed.report(state, "plastic_shear_strain")
    assert np.array_equal(report[material == 1], plastic.report(plastic_alone, "plastic_shear_strain"))
    assert np.all(report[material != 1] == 0.0)
    m, g = mixed.point_moduli(state)
    assert np.array_equal(m, np.array([laws[k].p_wave_modulus for k in material]))
    assert np.array_equal(g, np.array([laws[k].shear_modulus for k in material]))
    assert mixed.p_wave_modulus == stiff.p_wave_modulus  # the stiffest, for stable steps


def test_refuses_what_it_cannot_carry():
    soft = elastic_law(young_modulus=10e6, poisson_ratio=0.3)
    with pytest.raises(ValueError, match="two or more"):
        composite([soft])
    bifurcating = drucker_prager_law(young_modulus=50e6, poisson_ratio=0.25, friction_angle=30.0, cohesion=20e3,
                                     softening="linear", softening_modulus=-1e6, softening_on_localization=True)
    with pytest.raises(ValueError, match="bifurcation"):
        composite([soft, bifurcating])
    with pytest.raises(ValueError, match=r"material indices must lie in \[0, 2\)"):
        composite([soft, soft]).initial_states(np.array([0, 2]))
