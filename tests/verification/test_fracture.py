"""Bond damage of correspondence peridynamics: the critical stretch against the fracture energy
(closed forms, and the energy of the bonds that cross a plane of a real lattice), the bond
bookkeeping (partners, crossings, both ends, detachment), an intact body left unchanged, the
load step that is cut getting its bonds back, momentum and monotone damage in explicit
dynamics, the fast overstretch check against the stretches, the centre-cracked plate against
linear elastic fracture mechanics, and flow through a crack against the cubic law."""

import numpy as np
import pytest

from poromech.geometry.cloud import box_grid
from poromech.geometry.families import build_families
from poromech.materials import elastic_law
from poromech.materials.elastic import moduli_from_young
from poromech.peridynamics.bond_associated import correspondence_model
from poromech.peridynamics.fracture_specimens import center_cracked_plate, load_until_the_crack_runs
from poromech.peridynamics.damage import (
    BondDamage, CrackFlow, FractureSolver, bonds_crossing, critical_stretch, reverse_bonds,
)
from poromech.peridynamics.flow import FlowSolver
from poromech.peridynamics.model import CorrespondenceModel
from poromech.peridynamics.solvers import ExplicitSolver, Problem, QuasiStaticSolver

E, NU, GC = 10e9, 0.25, 100.0
K, G = moduli_from_young(E, NU)


def elastic_body(dim, cells, dx=1e-3, horizon_factor=3.0, influence="constant", formulation="point"):
    cloud = box_grid([0.0] * dim, [cells * dx] * dim, dx, thickness=1.0 if dim == 2 else None)
    law = elastic_law(young_modulus=E, poisson_ratio=NU)
    return correspondence_model(cloud, build_families(cloud, horizon_factor * dx), law, K + 4 * G / 3, formulation,
                                influence=influence)


def test_critical_stretch_has_the_closed_forms_of_a_constant_influence_function():
    delta = 3e-3
    assert critical_stretch(GC, K, G, delta, 3) == pytest.approx(np.sqrt(GC / (15 / 8 * K * delta)), rel=1e-10)
    plane_strain_bulk = K + G / 3  # lambda + mu
    assert critical_stretch(GC, K, G, delta, 2) == pytest.approx(
        np.sqrt(GC / (16 / (5 * np.pi) * plane_strain_bulk * delta)), rel=1e-10)
    # the bond-associated shares omega / m_0 (R_3 / R_2 and R_2 / R_1)
    assert critical_stretch(GC, K, G, delta, 3, formulation="bond-associated") == pytest.approx(
        np.sqrt(GC / (27 / 16 * K * delta)), rel=1e-10)
    assert critical_stretch(GC, K, G, delta, 2, formulation="bond-associated") == pytest.approx(
        np.sqrt(GC / (8 / (3 * np.pi) * plane_strain_bulk * delta)), rel=1e-10)
    with pytest.raises(ValueError, match="fracture energy"):
        critical_stretch(-1.0, K, G, delta, 2)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("influence, formulation", [("constant", "point"), ("inverse", "point"), ("gaussian", "point"),
                                                    ("constant", "bond-associated")])
def test_the_bonds_crossing_a_plane_of_a_lattice_hold_the_fracture_energy_at_the_critical_stretch(dim, influence,
                                                                                                   formulation):
    """The relation's integral against a sum over a real lattice's bonds: each pair that crosses
    a patch of an interior plane, at the critical stretch, holds the isotropic stretch's energy
    shared by omega |xi|^2 / m_i from each end (a bond-associated model: omega beta V_j / m_0,
    its energy's weights). At three spacings per horizon the lattice's sum lies within 4.5 % of
    the integral (measured -4.4 % to +2.6 %; the patch's edges off the lattice's crossing
    points, so that it holds whole periods of them)."""
    dx = 1e-3
    cells = 24 if dim == 2 else 14
    model = elastic_body(dim, cells, dx, influence=influence, formulation=formulation)
    fam, cloud = model.families, model.cloud
    s_c = critical_stretch(GC, K, G, 3 * dx, dim, influence, formulation)
    energy = (2 * (K + G / 3) if dim == 2 else 4.5 * K) * s_c ** 2  # of the isotropic stretch [J/m^3]
    centre = cells * dx / 2
    shift = 0.137 * dx  # the patch's edges off the lattice's crossing points: whole periods of it, no ties
    if dim == 2:
        crack, area = ([centre - 4 * dx + shift, centre], [[8 * dx, 0.0]]), 8 * dx * cloud.thickness
    else:
        crack, area = ([centre - 3 * dx + shift, centre - 3 * dx + shift, centre], [[6 * dx, 0, 0], [0, 6 * dx, 0]]), 36 * dx * dx
    crossing = bonds_crossing(cloud.positions, fam.offsets, fam.neighbors, *crack)
    owners = fam.owners()
    if formulation == "bond-associated":
        split = model.weights / np.bincount(owners, model.weights, minlength=model.size)[owners]
    else:
        split = model.weights * fam.lengths ** 2 / np.trace(model.shape_tensor, axis1=1, axis2=2)[owners]
    share = energy * split * cloud.volumes[owners]  # each end's [J]
    lattice = share[crossing].sum()  # a pair is listed from both ends: each end its own share
    assert lattice / (GC * area) == pytest.approx(1.0, abs=0.10)


def test_partners_and_crossing_bonds():
    model = elastic_body(2, 12)
    fam, pos = model.families, model.cloud.positions
    reverse = reverse_bonds(fam.offsets, fam.neighbors)
    owners = fam.owners()
    assert np.array_equal(reverse[reverse], np.arange(fam.size))
    assert np.array_equal(owners[reverse], fam.neighbors) and np.array_equal(fam.neighbors[reverse], owners)
    crossing = bonds_crossing(pos, fam.offsets, fam.neighbors, [0.003, 0.006], [[0.004, 0.0]])
    assert crossing.any() and np.array_equal(crossing, crossing[reverse])
    yi, yj = pos[owners, 1], pos[fam.neighbors, 1]
    assert np.all(((yi - 0.006) * (yj - 0.006))[crossing] < 0)  # every one straddles the line ...
    xi, xj = pos[owners, 0], pos[fam.neighbors, 0]
    level = yj != yi
    hit = np.full(fam.size, np.nan)
    hit[level] = xi[level] + (0.006 - yi[level]) / (yj[level] - yi[level]) * (xj[level] - xi[level])
    tie = 1e-12
    assert np.all((hit[crossing] >= 0.003 - tie) & (hit[crossing] <= 0.007 + tie))  # ... within the segment
    straddling = ((yi - 0.006) * (yj - 0.006) < 0) & (hit >= 0.003 - tie) & (hit <= 0.007 + tie)
    assert np.all(crossing[straddling])  # its ends included, at both ends alike
    assert np.any(straddling & (np.abs(hit - 0.003) < tie)) and np.any(straddling & (np.abs(hit - 0.007) < tie))
    with pytest.raises(ValueError, match="edge vector"):
        bonds_crossing(pos, fam.offsets, fam.neighbors, [0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]])


def test_a_broken_bond_leaves_both_ends_and_the_damage_counts_its_volume():
    model = elastic_body(2, 10)
    damage = BondDamage(model, 1e-3)
    fam = model.families
    bond = fam.offsets[45] + 3
    i, j = 45, fam.neighbors[bond]
    assert damage.break_bonds(np.array([bond])) == 1
    back = reverse_bonds(fam.offsets, fam.neighbors)[bond]
    assert model.weights[bond] == 0.0 and model.weights[back] == 0.0 and damage.broken_pairs == 1
    phi = damage.damage()
    share = fam.volume_fraction * model.cloud.volumes[fam.neighbors]
    assert phi[i] == pytest.approx(share[bond] / share[fam.offsets[i]:fam.offsets[i + 1]].sum(), rel=1e-12)
    assert phi[j] > 0 and np.count_nonzero(phi) == 2
    # the shape tensor no longer holds the bond
    xi = fam.bonds[bond]
    intact = elastic_body(2, 10).shape_tensor[i]
    assert np.allclose(intact - model.shape_tensor[i], model.families.volume_fraction[bond]
                       * model.cloud.volumes[j] * np.outer(xi, xi), rtol=1e-12, atol=0)


def test_a_point_whose_family_is_cut_to_a_line_is_detached_and_the_force_stays_finite():
    model = elastic_body(2, 10)
    damage = BondDamage(model, 1e-3)
    fam, pos = model.families, model.cloud.positions
    point = 44
    bonds = np.arange(fam.offsets[point], fam.offsets[point + 1])
    off_the_line = bonds[np.abs(fam.bonds[bonds, 1]) > 1e-9]  # keep only the bonds along x
    damage.break_bonds(off_the_line)
    assert model.detached[point] and np.count_nonzero(model.detached) == 1
    assert np.all(model.weights[bonds] == 0.0) and damage.damage()[point] == 1.0
    u = np.random.default_rng(0).standard_normal((model.size, 2)) * 1e-6
    ev = model.evaluate(u, np.zeros((model.size, len(model.law.state_names))))
    assert np.all(np.isfinite(ev.force)) and np.all(ev.stress[point] == 0.0) and np.all(ev.force[point] == 0.0)
    assert not model.detached[np.argmin(np.hypot(*(pos - pos[point] - [1e-3, 0]).T))]


def tension_bar(cells=20):
    model = elastic_body(2, cells)
    pos = model.cloud.positions
    length = cells * 1e-3
    ends = (pos[:, 0] < 3e-3) | (pos[:, 0] > length - 3e-3)
    constrained = np.zeros((model.size, 2), dtype=bool)
    constrained[ends, 0] = True
    constrained[np.argmin(np.hypot(*pos.T)), 1] = True
    rate = np.zeros((model.size, 2))
    rate[pos[:, 0] > length - 3e-3, 0] = 1.0
    return model, Problem(model, constrained, np.zeros_like(rate), rate, np.zeros_like(rate))


def test_with_every_bond_intact_the_fracture_solver_gives_the_plain_solvers_result_bit_for_bit():
    model, prob = tension_bar()
    state = np.zeros((model.size, len(model.law.state_names)))
    plain = QuasiStaticSolver(prob, 1e-6).solve(np.zeros((model.size, 2)), state, 1e-6)
    weights = model.weights.copy()
    fracture = FractureSolver(QuasiStaticSolver(prob, 1e-6), BondDamage(model, 1.0))
    damaged = fracture.solve(np.zeros((model.size, 2)), state, 1e-6)
    assert np.array_equal(plain.u, damaged.u) and np.array_equal(plain.force, damaged.force)
    assert np.array_equal(model.weights, weights) and fracture.passes == 0


def test_a_step_that_is_cut_gets_its_broken_bonds_back_and_a_checkpoint_restores_them():
    model, prob = tension_bar()
    state = np.zeros((model.size, len(model.law.state_names)))
    damage = BondDamage(model, 1e-3)
    fracture = FractureSolver(QuasiStaticSolver(prob, 1e-6), damage, max_passes=0)
    result = fracture.solve(np.zeros((model.size, 2)), state, 5e-5)  # 2.5e-3 strain: bonds break
    assert not result.converged and damage.broken_pairs == 0 and np.all(model.weights > 0)
    fracture.max_passes = 500
    result = fracture.solve(np.zeros((model.size, 2)), state, 5e-5)
    assert result.converged and damage.broken_pairs > 0
    saved = fracture.checkpoint_arrays()
    other_model, other_prob = tension_bar()
    other = FractureSolver(QuasiStaticSolver(other_prob, 1e-6), BondDamage(other_model, 1e-3))
    other.restore_arrays(saved)
    assert np.array_equal(other_model.weights, model.weights)
    assert np.array_equal(other_model.detached, model.detached)


def test_explicit_dynamics_with_damage_conserves_momentum_and_damage_never_decreases():
    """A free bar whose halves fly apart: the bonds across its middle break, the total momentum
    stays zero to round-off (a pair breaks from both ends at once) and each point's damage only
    grows; the halves separate."""
    model = elastic_body(2, 20)
    pos = model.cloud.positions
    prob = Problem(model, np.zeros((model.size, 2), dtype=bool), np.zeros((model.size, 2)),
                   np.zeros((model.size, 2)), np.zeros((model.size, 2)))
    density = 2000.0
    damage = BondDamage(model, 1e-3)
    solver = ExplicitSolver(prob, density, damage=damage)
    v = np.zeros((model.size, 2))
    v[:, 0] = np.where(pos[:, 0] > 0.01, 5.0, -5.0)  # 5 m/s apart: strains of about 1e-3 per microsecond
    history = []
    state = np.zeros((model.size, len(model.law.state_names)))
    u, v, _, _ = solver.run(np.zeros((model.size, 2)), v, state, 0.0, 400,
                            callback=lambda step, t, u, v, ev: history.append(damage.damage().copy()))
    momentum = density * np.sum(model.cloud.volumes[:, None] * v, axis=0)
    scale = density * np.sum(model.cloud.volumes) * 5.0
    assert np.all(np.abs(momentum) < 1e-12 * scale)
    assert all(np.all(b >= a) for a, b in zip(history, history[1:]))
    assert damage.broken_pairs > 0
    left, right = pos[:, 0] < 0.005, pos[:, 0] > 0.015
    assert np.mean(v[right, 0]) - np.mean(v[left, 0]) > 1.0  # the halves still fly apart


def test_the_centre_cracked_plate_starts_to_run_near_the_stress_of_fracture_mechanics_and_its_quarter_agrees():
    """The coarse plate (delta = a / 2, 30 points across the width), loaded until its crack
    starts to run: the largest stress of the load curve against K_Ic = sqrt(E' G_c), the
    crack growing from both tips along its own line, the damage never decreasing, the notch
    symmetric (a bond crossing at the crack's end is cut at both ends alike). Solved again as a
    quarter behind the mirror planes x = 0 and y = 0 (its ghosts' bonds break with their mirror
    images), as ``benchmarks/fracture.py`` solves the finer plates: the same load curve, step
    by step, and the crack running at the same separation. Half the benchmark's load steps
    keep it short."""
    plate = center_cracked_plate(30)
    model = plate.problem.model
    pos, fam = model.cloud.positions, model.families
    notch = ~plate.damage.intact
    middle = 0.5 * (pos[fam.owners(), 0] + pos[fam.neighbors, 0])
    round_off = fam.horizon * 1e-9  # a bond across x = 0 is on neither side but for round-off
    assert np.count_nonzero(notch & (middle > round_off)) == np.count_nonzero(notch & (middle < -round_off)) > 0
    run = load_until_the_crack_runs(plate, QuasiStaticSolver(plate.problem, 1e-6), 1.2e-4, 24)
    assert run.running_separation is not None
    ratio = run.peak_stress / plate.critical_stress
    assert 0.5 < ratio < 1.1
    assert all(np.all(b >= a - 1e-15) for a, b in zip(run.damage, run.damage[1:]))
    grown = (run.damage[-1] - run.damage[0]) > 0.05
    assert pos[grown, 0].max() > plate.half_length and pos[grown, 0].min() < -plate.half_length
    assert np.max(np.abs(pos[grown, 1])) <= fam.horizon

    quarter = center_cracked_plate(30, quarter=True)
    quarter_run = load_until_the_crack_runs(quarter, QuasiStaticSolver(quarter.problem, 1e-6), 1.2e-4, 24)
    assert quarter_run.running_separation == run.running_separation
    assert len(quarter_run.stresses) == len(run.stresses) > 10
    assert np.allclose(quarter_run.stresses, run.stresses, rtol=0, atol=1e-3 * plate.critical_stress)


def test_bisecting_the_step_where_the_crack_runs_pins_its_separation_within_that_step():
    """With refinements the step where the crack runs is halved from the last equilibrium:
    the separation found lies within the step the plain loading found, the load curve keeps
    every equilibrium reached (separations increasing), and its largest stress is at least
    the plain loading's."""
    runs = []
    for refinements in (0, 3):
        plate = center_cracked_plate(30, quarter=True)
        runs.append(load_until_the_crack_runs(plate, QuasiStaticSolver(plate.problem, 1e-6), 1.2e-4, 24,
                                              refinements=refinements))
    plain, bisected = runs
    step = 1.2e-4 / 24
    assert plain.running_separation - step < bisected.running_separation <= plain.running_separation
    assert np.all(np.diff(bisected.separations) > 0)
    assert bisected.peak_stress >= plain.peak_stress - 1e-9 * plain.peak_stress


def test_the_overstretch_check_finds_exactly_the_bonds_beyond_their_critical_stretch():
    """The pass over one bond of each pair against the stretches of every bond; a protected
    point's bonds are never found, and the broken ones are not found again."""
    model = elastic_body(2, 12)
    damage = BondDamage(model, 2e-3)
    u = np.random.default_rng(3).normal(0.0, 2e-6, (model.size, 2))
    over = damage.overstretched(u)
    expected = np.nonzero(damage.stretch_ratios(u) > 1.0)[0]
    assert over.size > 0
    assert np.array_equal(np.sort(np.concatenate([over, damage.reverse[over]])), np.sort(expected))
    protected = np.arange(20)
    damage.protect(protected)
    owners = model.families.owners()
    kept = damage.overstretched(u)
    assert not np.any(np.isin(owners[kept], protected) | np.isin(model.families.neighbors[kept], protected))
    damage.break_bonds(kept)
    assert damage.overstretched(u).size == 0


def cracked_body(dim, cells, influence="constant", dx=1e-3):
    """A box cut through along its last axis's mid-plane, the upper part lifted by the opening."""
    upper = [c * dx for c in cells]
    cloud = box_grid([0.0] * dim, upper, dx, thickness=1.0 if dim == 2 else None)
    model = CorrespondenceModel(cloud, build_families(cloud, 3 * dx), elastic_law(young_modulus=E, poisson_ratio=NU),
                                K + 4 * G / 3, influence=influence)
    damage = BondDamage(model, 1.0)
    mid = upper[-1] / 2
    edges = [[upper[0] + 2 * dx, 0.0]] if dim == 2 else [[upper[0] + 2 * dx, 0, 0], [0, upper[1] + 2 * dx, 0]]
    damage.break_bonds(bonds_crossing(cloud.positions, model.families.offsets, model.families.neighbors,
                                      [-dx] * (dim - 1) + [mid], edges))
    return model, damage, upper, mid


OPENING, VISCOSITY = 2e-5, 1e-3


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("influence", ["constant", "inverse", "gaussian"])
def test_a_straight_crack_carries_the_cubic_law_flux_along_a_pressure_gradient(dim, influence):
    """A linear pressure along a crack of uniform opening a: the broken bonds that cross a
    section carry a^3 / (12 mu) times the gradient per unit width. The lattice's sum differs
    from the integral J by 1-11 % (the Gaussian influence function lowest), as for the fracture
    energy of the crossing bonds."""
    model, damage, upper, mid = cracked_body(dim, (24, 12) if dim == 2 else (16, 12, 12), influence)
    pos, volumes = model.cloud.positions, model.cloud.volumes
    u = np.zeros((model.size, dim))
    u[pos[:, -1] > mid, -1] = OPENING
    gradient = 1e4
    p = gradient * (upper[0] - pos[:, 0])
    owner, neighbour, coefficient = CrackFlow(damage, VISCOSITY).bond_coefficients(u)
    left = pos[:, 0] < upper[0] / 2
    crossing = left[owner] & ~left[neighbour]
    if dim == 3:  # per unit width, away from the side faces
        crossing &= np.abs(pos[owner, 1] - upper[1] / 2) < upper[1] / 2 - 3e-3
        width = upper[1] - 6e-3
    else:
        width = model.cloud.thickness
    flux = np.sum(volumes[owner[crossing]] * coefficient[crossing] * (p[owner[crossing]] - p[neighbour[crossing]])) / width
    assert flux / (OPENING ** 3 / (12 * VISCOSITY) * gradient) == pytest.approx(1.0, abs=0.12)


def test_a_crack_between_two_drained_faces_carries_its_cubic_law_flux_and_the_matrix_none_across():
    """Steady flow between two held faces along a crack through a nearly impermeable block: the
    crack carries a^3 / (12 mu) times the gradient along its faces (within 3 %; measured 1.4 %),
    what enters is what leaves, the matrix operator couples no point across the crack, and a
    closed crack carries nothing."""
    model, damage, upper, mid = cracked_body(2, (40, 16))
    pos = model.cloud.positions
    u = np.zeros((model.size, 2))
    u[pos[:, 1] > mid, 1] = OPENING
    cubic = OPENING ** 3 / (12 * VISCOSITY)
    left, right = pos[:, 0] < 6e-3, pos[:, 0] > upper[0] - 6e-3
    solver = FlowSolver(model, np.full(model.size, 1e-3 * cubic / upper[1]), np.full(model.size, 1e-9), left | right,
                        np.where(left, 1e3, 0.0))
    below, above = np.nonzero(pos[:, 1] < mid)[0], np.nonzero(pos[:, 1] > mid)[0]
    assert abs(solver.laplacian[below][:, above]).sum() == 0.0
    flow = CrackFlow(damage, VISCOSITY)
    solver.add_conductance(flow.laplacian(u))
    p = solver.complete(np.zeros(model.size))
    for _ in range(3):
        p = solver.step(p, 1e6)
    section = pos[:, 0] < upper[0] / 2
    along = (np.abs(pos[:, 1] - mid) < 1e-3) & (np.abs(pos[:, 0] - upper[0] / 2) < 8e-3)
    gradient = -np.polyfit(pos[along, 0], p[along], 1)[0]
    crack = flow.flow_across(u, p, section)
    assert crack / (cubic * gradient * model.cloud.thickness) == pytest.approx(1.0, abs=0.03)
    total = [flow.flow_across(u, p, region) + solver.outflow_across(p, region) for region in (left, section, ~right)]
    assert np.allclose(total, total[1], rtol=1e-9)
    assert flow.flow_across(np.zeros_like(u), p, section) == 0.0
