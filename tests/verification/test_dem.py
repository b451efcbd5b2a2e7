"""2-D DEM: contact mechanics against closed forms, static equilibrium of a packing, and the
oedometer scenario."""

import json

import numpy as np
import pytest

from poromech.cli import main
from poromech.granular.contact_stress import effective_stress
from poromech.granular.dem import DEM2D, ContactLaw, DiscPacking, polydisperse_packing, expand_radii
from poromech.io.results import read_csv


def two_discs(gap_velocity, friction=0.0, damping=0.0, spin=0.0):
    packing = DiscPacking(np.array([[0.0, 0.0], [0.021, 0.0]]), np.array([0.01, 0.01]), np.array([-1.0, 1.0, -1.0, 1.0]),
                          0.0254, 1250.0, velocities=np.array([[gap_velocity / 2, 0.0], [-gap_velocity / 2, 0.0]]),
                          spins=np.array([spin, spin]))
    return DEM2D(packing, ContactLaw(2e4, 9e3, friction, damping), time_step_fraction=0.01)


def test_elastic_normal_collision():
    """Head-on collision without damping: the largest overlap is v0 sqrt(m_eff / k_n) and the
    discs leave with their approach speed (restitution 1)."""
    v0 = 0.5
    sim = two_discs(v0)
    m = sim.mass[0]
    overlaps = []
    for _ in range(20_000):
        sim.step()
        x = sim.p.positions
        overlaps.append(0.02 - (x[1, 0] - x[0, 0]))
        if x[1, 0] - x[0, 0] > 0.0215:
            break
    assert max(overlaps) == pytest.approx(v0 * np.sqrt(0.5 * m / 2e4), rel=2e-3)
    rel = sim.p.velocities[1, 0] - sim.p.velocities[0, 0]
    assert rel == pytest.approx(v0, rel=2e-3)
    assert np.allclose(sim.mass @ sim.p.velocities, 0.0, atol=1e-15)  # momentum


def test_coulomb_limit_on_a_sliding_contact():
    """Two pressed discs spinning the same way slide on each other: once the tangential spring
    has loaded up, |f_t| = mu f_n exactly."""
    sim = two_discs(0.0, friction=0.6)
    for _ in range(300):
        sim.p.velocities[:] = 0.0
        sim.p.positions[:, :] = [[0.0, 0.0], [0.0199, 0.0]]  # 0.1 mm overlap
        sim.p.spins[:] = 50.0
        sim.step()
    x = sim.p.positions
    branch = x[1] - x[0]
    normal = branch / np.linalg.norm(branch)
    overlap = 0.02 - np.linalg.norm(branch)
    f = sim.contact_force[0]
    f_n = -f @ normal
    f_t = abs(f @ np.array([-normal[1], normal[0]]))
    assert f_n == pytest.approx(2e4 * overlap, rel=1e-9)
    assert f_t == pytest.approx(0.6 * f_n, rel=1e-9)


def test_static_packing_contact_stress_equals_wall_stress():
    law = ContactLaw(2e4, 9e3, 0.6, 0.7)
    packing, target = polydisperse_packing((6, 35), (0.020, 0.007), 0.80, 0.0254, 1250.0, seed=3)
    sim = expand_radii(DEM2D, packing, target, law)
    sim.relax(1e-7, 400_000)
    contacts = sim.contacts()
    sigma = effective_stress(contacts, sim.volume, include_walls=True)
    wall = sim.wall_stress()
    assert np.allclose(np.diag(sigma), wall, rtol=1e-3)
    assert wall[1] < 0  # compressive
    # the full tensor equals the boundary virial (1/V) sum_walls f (x) x_c (force and moment balance)
    on_wall = contacts.particle_b < 0
    virial = np.einsum("ci,cj->ij", contacts.force[on_wall], contacts.point[on_wall]) / sim.volume
    assert np.allclose(sigma, 0.5 * (virial + virial.T), atol=1e-3 * abs(wall).max())


def test_oedometer_scenario(tmp_path):
    out = tmp_path / "oed"
    assert main(["run", "dem-oedometer", "--out", str(out), "--quiet", "--set", "loading.steps=2000"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["contact_wall_relative_difference"] < 1e-3
    assert summary["constrained_modulus_Pa"] > 0
    rows = read_csv(out / "oedometer.csv")
    assert rows["axial_strain"][-1] == pytest.approx(0.10, rel=1e-6)
    assert np.all(np.diff(rows["wall_stress_yy_Pa"][5:-1]) > 0)  # loading
    # the exported contact list feeds `poromech stress`
    assert main(["stress", str(out / "contacts_final.csv"), "--volume", "1e-4", "--out", str(tmp_path / "s")]) == 0


def test_3d_head_on_collision_and_momentum():
    from poromech.granular.dem import DEM3D

    law = ContactLaw(1e5, 5e4, 0.0, 0.0)
    x = np.array([[0.0, 0.0, 0.0], [0.0105, 0.0, 0.0]])
    sim = DEM3D(x, np.array([0.005, 0.005]), np.array([-1, 1, -1, 1, -1, 1.0]), 2650.0, law, time_step_fraction=0.01)
    v0 = 0.2
    sim.v[:] = [[v0 / 2, 0, 0], [-v0 / 2, 0, 0]]
    sim._evaluate()
    largest = 0.0
    for _ in range(50_000):
        sim.step()
        largest = max(largest, 0.01 - (sim.x[1, 0] - sim.x[0, 0]))
        if sim.x[1, 0] - sim.x[0, 0] > 0.0106:
            break
    assert largest == pytest.approx(v0 * np.sqrt(0.5 * sim.mass[0] / 1e5), rel=2e-3)
    assert sim.v[1, 0] - sim.v[0, 0] == pytest.approx(v0, rel=2e-3)
    assert np.allclose(sim.mass @ sim.v, 0.0, atol=1e-15)


def test_3d_packing_contact_stress_equals_wall_stress():
    from poromech.granular.dem import DEM3D, lattice_sphere_packing

    x, r, walls = lattice_sphere_packing(6, 0.005, 0.04, 0.05, seed=0)
    x = x + np.random.default_rng(1).normal(0.0, 5e-5, x.shape)
    sim = DEM3D(x, r, walls, 2650.0, ContactLaw(1e5, 5e4, 0.6, 0.7))
    sim.relax(1e-7, 200_000)
    sigma = effective_stress(sim.contacts(), sim.volume, include_walls=True)
    assert np.allclose(np.diag(sigma), sim.wall_stress(), rtol=1e-3)
    assert np.all(sim.wall_stress() < 0)


@pytest.mark.slow
def test_dem_fluid_consolidation_obeys_terzaghi_partition(tmp_path):
    """Seed 002 Fig. 4 with water: from the first output on, the contact-force stress plus the
    pore pressure carries the applied stress (within 2 %); the pore pressure decays, and a
    Terzaghi fit finds c_v within 10 % of k E_oed / mu for the packing's drained modulus (5 % on
    the example's larger packing, ``docs/dem_fluid.md``)."""
    out = tmp_path / "cons"
    args = ["run", "dem-consolidation", "--out", str(out), "--quiet"]
    for item in ("packing.small_count=100", "packing.large_count=10", "load.steps=12000", "fluid.permeability=3e-10"):
        args += ["--set", item]
    assert main(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["max_partition_error"] < 0.02
    rows = read_csv(out / "consolidation.csv")
    p = rows["pore_pressure_bottom_Pa"]
    assert p.max() > 0.5 * 2e4 and p[-1] < 0.3 * p.max()
    assert rows["contact_stress_yy_Pa"][-1] > 0.8 * 2e4
    ratio = summary["consolidation_coefficient_m2_per_s"] / summary["predicted_consolidation_coefficient_m2_per_s"]
    assert 0.9 < ratio < 1.1
    for name in ("stress_partition", "fit_pore_pressure", "fit_settlement", "force_share"):
        assert (out / "figures" / f"{name}.png").exists()


@pytest.mark.parametrize("count, radius", [(300, 0.004), (40, 0.5)])
def test_cell_list_pairs_are_the_brute_force_pairs(count, radius):
    """The 2-D and 3-D cell lists find exactly the overlapping (or within-skin) pairs a
    brute-force search finds, sorted by key, also when there are more pairs than the first
    buffer holds (40 discs all overlapping: 780 pairs)."""
    from poromech.granular.dem import _find_pairs, _find_pairs_3d

    rng = np.random.default_rng(0)
    r = radius * rng.uniform(0.5, 1.5, count)
    x = rng.random((count, 2)) * [0.1, 0.2]
    cell = 2 * r.max()
    pi, pj, keys = _find_pairs(x, r, cell, -cell, -cell, int(0.1 / cell) + 3, int(0.2 / cell) + 3)
    brute = [(i, j) for i in range(count) for j in range(i + 1, count) if np.sum((x[i] - x[j]) ** 2) < (r[i] + r[j]) ** 2]
    assert list(zip(pi.tolist(), pj.tolist())) == brute and np.all(np.diff(keys) > 0)
    x3, skin = rng.random((count, 3)) * 0.1, 0.001
    cell3 = 2 * r.max() + skin
    dims = np.full(3, int(0.1 / cell3) + 3, dtype=np.int64)
    pi, pj, _ = _find_pairs_3d(x3, r, cell3, np.full(3, -cell3), dims, skin)
    brute = [(i, j) for i in range(count) for j in range(i + 1, count)
             if np.sum((x3[i] - x3[j]) ** 2) < (r[i] + r[j] + skin) ** 2]
    assert list(zip(pi.tolist(), pj.tolist())) == brute
