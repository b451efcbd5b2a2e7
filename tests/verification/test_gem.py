"""Granular element method, closed loop: DEM forces -> particle strains -> GEM forces."""

import numpy as np
import pytest

from poromech.granular.contact_stress import Contacts, effective_stress
from poromech.granular.dem import DEM2D, ContactLaw, polydisperse_packing, expand_radii
from poromech.granular.gem import GEMProblem, particle_strains, plane_elasticity, solve


@pytest.fixture(scope="module")
def loaded_packing():
    law = ContactLaw(2e4, 9e3, 0.6, 0.7)
    packing, target = polydisperse_packing((6, 35), (0.020, 0.007), 0.80, 0.0254, 1250.0, seed=1)
    sim = expand_radii(DEM2D, packing, target, law)
    height = packing.walls[3] - packing.walls[2]
    speed = 0.05 * height / (2000 * sim.dt)
    for _ in range(2000):
        sim.step(np.array([0.0, 0.0, 0.0, -speed]))
    sim.relax(1e-7, 400_000)
    contacts = sim.contacts()
    young = np.where(packing.radii > 0.005, 55e6, 21.5e6)  # seed 002's large and small rods
    elasticity = np.array([plane_elasticity(e, 0.45, "strain") for e in young])
    problem = GEMProblem(packing.positions.copy(), np.pi * packing.radii**2 * packing.length, elasticity, contacts, 0.6)
    return sim, contacts, problem


def with_forces(contacts, forces):
    return Contacts(contacts.particle_a, contacts.particle_b, contacts.centroid_a, contacts.centroid_b, contacts.point, forces)


def test_exact_strains_recover_the_dem_forces(loaded_packing):
    sim, contacts, problem = loaded_packing
    strains = particle_strains(problem, contacts.force)
    result = solve(problem, strains)
    error = np.linalg.norm(result.forces - contacts.force) / np.linalg.norm(contacts.force)
    assert error < 0.01
    true_stress = effective_stress(contacts, sim.volume, include_walls=True)
    gem_stress = effective_stress(with_forces(contacts, result.forces), sim.volume, include_walls=True)
    assert np.linalg.norm(gem_stress - true_stress) < 1e-3 * np.linalg.norm(true_stress)
    # the recovered forces respect the contact constraints by construction
    branch = contacts.centroid_b - contacts.centroid_a
    n_out = -branch / np.linalg.norm(branch, axis=1)[:, None]
    f_n = np.einsum("ci,ci->c", result.forces, n_out)
    f_t = np.abs(result.forces[:, 0] * -n_out[:, 1] + result.forces[:, 1] * n_out[:, 0])
    assert np.all(f_n >= -1e-12) and np.all(f_t <= 0.6 * f_n + 1e-12)


def test_noisy_strains_and_an_honest_uncertainty(loaded_packing):
    sim, contacts, problem = loaded_packing
    strains = particle_strains(problem, contacts.force)
    noise = 0.02 * np.abs(strains).max()
    rng = np.random.default_rng(5)
    result = solve(problem, strains + rng.normal(0.0, noise, strains.shape), strain_noise=noise, samples=12, seed=9)
    error = np.sqrt(np.mean((result.forces - contacts.force) ** 2))
    spread = np.sqrt(np.mean(result.force_std**2))
    assert 0.5 * spread < error < 2.0 * spread  # the bootstrap spread is the size of the actual error
    true_stress = effective_stress(contacts, sim.volume, include_walls=True)
    gem_stress = effective_stress(with_forces(contacts, result.forces), sim.volume, include_walls=True)
    # the aggregate (effective stress) is far better determined than single forces
    assert np.linalg.norm(gem_stress - true_stress) / np.linalg.norm(true_stress) < 0.5 * error / np.sqrt(np.mean(contacts.force**2))


def test_bad_strain_shape(loaded_packing):
    _, _, problem = loaded_packing
    with pytest.raises(ValueError, match="strains must have shape"):
        solve(problem, np.zeros((3, 3)))


def test_gem_scenario_closed_loop_and_files_round_trip(tmp_path):
    import json

    from poromech.cli import main
    from poromech.io.results import read_csv

    loop = tmp_path / "loop"
    assert main(["run", "gem-closed-loop", "--out", str(loop), "--quiet", "--set", "strain_noise=0.0"]) == 0
    summary = json.loads((loop / "summary.json").read_text())
    assert summary["force_relative_error"] < 0.01
    assert summary["effective_stress_relative_error"] < 1e-3
    # the same inputs through [files] give the same forces
    length = 0.0254
    scenario = tmp_path / "files.toml"
    scenario.write_text(
        'kind = "gem"\nfriction = 0.6\nregularization = %r\n[files]\nparticles = "loop/particles.csv"\n'
        'contacts = "loop/contacts.csv"\nstrains = "loop/strains.csv"\nlength = %r\n' % (summary["regularization"], length)
    )
    files = tmp_path / "files"
    assert main(["run", str(scenario), "--out", str(files), "--quiet"]) == 0
    a, b = read_csv(loop / "gem_forces.csv"), read_csv(files / "gem_forces.csv")
    assert np.allclose(a["fx_N"], b["fx_N"], atol=1e-9 * np.abs(a["fx_N"]).max())


def test_gem_scenario_needs_one_source(capsys):
    from poromech.cli import main

    assert main(["check", "gem-closed-loop", "--set", "files={particles='p.csv', contacts='c.csv', strains='s.csv', length=0.02}"]) == 2
    assert "files.particles" in capsys.readouterr().err
