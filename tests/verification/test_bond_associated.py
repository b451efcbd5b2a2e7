"""Bond-associated correspondence peridynamics: patch test, an energy behind the force, no
zero-energy mode without a penalty, the clamped patch's softest mode against the continuum's,
elastic blocks against closed forms, the scenario key. Its critical stretch is tested with the
point-wise one's in test_fracture.py."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from poromech.geometry.cloud import box_grid, box_mask, grid_from_counts
from poromech.geometry.families import build_families
from poromech.materials import elastic_law
from poromech.materials.elastic import moduli_from_young
from poromech.peridynamics.bond_associated import BondAssociatedModel
from poromech.peridynamics.model import CorrespondenceModel
from poromech.peridynamics.solvers import Problem, QuasiStaticSolver

E, NU = 50e6, 0.3
K, G = moduli_from_young(E, NU)
P_WAVE = K + 4 * G / 3
LAW = elastic_law(young_modulus=E, poisson_ratio=NU)


def bond_model(cloud, horizon_factor=3.0, influence="constant"):
    return BondAssociatedModel(cloud, build_families(cloud, horizon_factor * cloud.spacing), LAW, P_WAVE, influence)


def no_state(model):
    return model.material_state(np.zeros((model.size, 0)))


@pytest.mark.parametrize("dim, influence", [(2, "constant"), (2, "gaussian"), (3, "constant"), (3, "inverse")])
def test_affine_deformation_gives_every_bond_the_uniform_stress_and_no_force_inside(dim, influence, rng):
    dx = 0.01
    extent, factor = (0.2, 3.0) if dim == 2 else (0.15, 2.0)
    cloud = box_grid([0.0] * dim, [extent] * dim, dx, thickness=0.01 if dim == 2 else None)
    model = bond_model(cloud, factor, influence)
    point = CorrespondenceModel(model.cloud, model.families, LAW, P_WAVE, 0.0, influence)
    grad = rng.normal(0.0, 1e-3, (dim, dim))
    u = cloud.positions @ grad.T + rng.normal(0, 1e-3, dim)
    ev = model.evaluate(u, no_state(model))
    reference = point.evaluate(u, np.zeros((cloud.size, 0)))
    assert np.max(np.abs(ev.deformation_gradient - (np.eye(dim) + grad))) < 1e-13
    # every bond's F_b is F, so each point's energy mean is the law's stress at F, surface or not
    assert np.max(np.abs(ev.stress - reference.stress)) < 1e-9 * np.max(np.abs(reference.stress))
    # a point's force depends on its neighbours' neighbours' shares: it vanishes 3 horizons in
    core = box_mask(cloud.positions, [3.01 * factor * dx] * dim, [extent - 3.01 * factor * dx] * dim)
    assert core.sum() > 0
    assert np.max(np.abs(ev.force[core])) < 1e-9 * np.max(np.abs(ev.force))


def test_the_force_is_the_variation_of_an_energy_and_conserves_momentum(rng):
    """A symmetric stiffness (w . K v = v . K w) is what a force from a stored energy has; the
    pairwise assembly keeps the total force zero."""
    cloud = box_grid([0.0, 0.0], [0.12, 0.12], 0.01, thickness=0.01)
    model = bond_model(cloud)
    state = no_state(model)
    volumes = cloud.volumes[:, None]

    def stiffness_times(v):  # -d(force)/du . v, exact for a linear law by central differences
        plus = model.evaluate(v, state).force.copy()  # the force is a buffer the next call reuses
        return -(plus - model.evaluate(-v, state).force) * volumes / 2

    v, w = rng.normal(0, 1e-6, (2, cloud.size, 2))
    kv, kw = stiffness_times(v), stiffness_times(w)
    assert np.sum(w * kv) == pytest.approx(np.sum(v * kw), rel=1e-9)
    assert np.sum(v * kv) > 0
    force = model.evaluate(rng.normal(0, 1e-4, (cloud.size, 2)), state).force * volumes
    assert np.max(np.abs(force.sum(axis=0))) < 1e-12 * np.abs(force).sum()


def test_the_hourglass_pattern_stores_energy_without_any_penalty():
    """The pattern (-1)^(i + j) is invisible to every point's F, so the point-wise model without
    a penalty exerts no force against it; the bonds it stretches resist it here."""
    cloud = box_grid([0.0, 0.0], [0.2, 0.2], 0.01, thickness=0.01)
    model = bond_model(cloud)
    idx = np.rint(cloud.positions / cloud.spacing - 0.5).astype(int)
    u = np.zeros((cloud.size, 2))
    u[:, 0] = 1e-5 * np.where(idx.sum(axis=1) % 2 == 0, 1.0, -1.0)
    ev = model.evaluate(u, no_state(model))
    interior = box_mask(cloud.positions, [0.061, 0.061], [0.139, 0.139])
    assert np.max(np.abs(ev.deformation_gradient[interior] - np.eye(2))) < 1e-12
    assert np.sum(ev.force[interior] * u[interior]) < 0
    # and about as hard as the stretch of a bond of the lattice would be: |f| ~ M |u| / dx^2
    assert np.mean(np.abs(ev.force[interior, 0])) > 0.1 * P_WAVE * 1e-5 / 0.01 ** 2


def stiffness_matrix(model, free):
    n, d = model.size, model.dim
    dofs = np.nonzero(free.ravel())[0]
    state = no_state(model) if isinstance(model, BondAssociatedModel) else np.zeros((n, 0))
    mat = np.zeros((dofs.size, dofs.size))
    for col, dof in enumerate(dofs):
        u = np.zeros(n * d)
        u[dof] = 1e-7
        plus = model.evaluate(u.reshape(n, d), state).force.ravel()[dofs].copy()
        u[dof] = -1e-7
        minus = model.evaluate(u.reshape(n, d), state).force.ravel()[dofs]
        mat[:, col] = -(plus - minus) / 2e-7
    return 0.5 * (mat + mat.T)


def continuum_lowest_eigenvalue(side, cells=60):
    """The lowest eigenvalue [Pa/m^2] of -div sigma(u) on a clamped square (plane strain,
    central differences on ``cells`` intervals a side; converged to 0.05 % at 40)."""
    lam, mu = K - 2 * G / 3, G
    h = side / cells
    m = cells - 1
    eye = sp.identity(m)
    second = sp.diags([1.0, -2.0, 1.0], [-1, 0, 1], (m, m)) / h ** 2
    first = sp.diags([-1.0, 1.0], [-1, 1], (m, m)) / (2 * h)
    dxx, dyy, dxy = sp.kron(eye, second), sp.kron(second, eye), sp.kron(first, eye) @ sp.kron(eye, first)
    operator = sp.bmat([[(lam + 2 * mu) * dxx + mu * dyy, (lam + mu) * dxy],
                        [(lam + mu) * dxy, mu * dxx + (lam + 2 * mu) * dyy]]).tocsc()
    return float(spla.eigsh(-operator, k=1, sigma=0, which="LM")[0][0])


def softest_eigenvalue(dx, horizon_factor, bond_associated, stabilization=0.0):
    """The clamped 14 cm patch's softest eigenvalue of -d(force density)/du [Pa/m^2] and the
    width of its free part (the clamp is the outer ceil(horizon_factor) layers)."""
    n = int(round(0.14 / dx))
    cloud = grid_from_counts([0.0, 0.0], [dx, dx], [n, n], thickness=0.01)
    families = build_families(cloud, horizon_factor * dx)
    model = (BondAssociatedModel(cloud, families, LAW, P_WAVE) if bond_associated
             else CorrespondenceModel(cloud, families, LAW, P_WAVE, stabilization))
    m = int(np.ceil(horizon_factor))
    free = box_mask(cloud.positions, [m * dx] * 2, [(n - m) * dx] * 2)
    eig = np.linalg.eigvalsh(stiffness_matrix(model, np.repeat(free[:, None], 2, axis=1)))
    return eig[0], (n - 2 * m + 1) * dx  # the free points' span plus a spacing: clamped to clamped


def test_the_clamped_patch_has_no_spurious_soft_mode_without_a_penalty():
    """The softest mode of a clamped patch against the continuum's lowest eigenvalue: the
    bond-associated model, with no penalty at all, keeps 0.68-0.70 of it at a fixed horizon of
    3 cm as the spacing goes from 1 cm to 0.75 cm (the nonlocal body is softer than the local one
    at a horizon a third of the patch); the point-wise model with the penalty G_s = 0.05 keeps
    0.29, a penalty mode."""
    ratios = []
    for dx, factor in ((0.01, 3.0), (0.0075, 4.0)):
        softest, side = softest_eigenvalue(dx, factor, bond_associated=True)
        ratios.append(softest / continuum_lowest_eigenvalue(side))
    assert min(ratios) > 0.55 and max(ratios) < 1.0
    assert ratios[1] == pytest.approx(ratios[0], rel=0.1)
    softest, side = softest_eigenvalue(0.01, 3.0, bond_associated=False, stabilization=0.05)
    assert softest / continuum_lowest_eigenvalue(side) < 0.5 * min(ratios)


def block(nx=20, ny=40, dx=0.005, layers=6, lateral_layers=0):
    cloud = grid_from_counts([-lateral_layers * dx, -layers * dx], [dx, dx], [nx + 2 * lateral_layers, ny + 2 * layers],
                             thickness=0.01)
    x, y = cloud.positions.T
    return cloud, nx * dx, ny * dx, y < 0, y > ny * dx, (x < 0) | (x > nx * dx)


@pytest.mark.parametrize("confined", [False, True])
def test_compressed_blocks_match_elasticity_by_dynamic_relaxation(confined):
    """Plane-strain compression between smooth platens, free or between frictionless walls:
    the middle's stress and strains against the closed forms within 2 %."""
    cloud, width, height, bottom, top, side = block(lateral_layers=6 if confined else 0)
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[bottom | top, 1] = True
    if confined:
        constrained[side, 0] = True
    else:
        constrained[np.nonzero(bottom)[0][np.argmin(np.abs(cloud.positions[bottom, 0] - width / 2))], 0] = True
    rate = np.zeros((cloud.size, 2))
    rate[top, 1] = -1.0
    model = bond_model(cloud)
    zeros = np.zeros((cloud.size, 2))
    res = QuasiStaticSolver(Problem(model, constrained, zeros, rate, zeros), tolerance=1e-7).solve(zeros, no_state(model), 2e-4)
    assert res.converged
    bulk = box_mask(cloud.positions, [0.2 * width, 0.3 * height], [0.8 * width, 0.7 * height])
    eps_yy = np.mean(res.deformation_gradient[bulk, 1, 1]) - 1
    eps_xx = np.mean(res.deformation_gradient[bulk, 0, 0]) - 1
    modulus = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU)) if confined else E / (1 - NU ** 2)
    assert np.mean(res.stress[bulk, 1]) == pytest.approx(modulus * eps_yy, rel=0.02)
    if confined:
        assert abs(eps_xx) < 1e-3 * abs(eps_yy)
    else:
        assert -eps_xx / eps_yy == pytest.approx(NU / (1 - NU), rel=0.02)


def test_a_state_per_point_is_refused_and_newton_is_not_offered():
    cloud = box_grid([0.0, 0.0], [0.05, 0.05], 0.01, thickness=0.01)
    model = bond_model(cloud)
    with pytest.raises(ValueError, match="per bond"):
        model.evaluate(np.zeros((cloud.size, 2)), np.zeros((cloud.size, 0)))
    ev = model.evaluate(np.zeros((cloud.size, 2)), no_state(model))
    with pytest.raises(NotImplementedError, match="dynamic relaxation"):
        model.tangent(ev)


def test_the_seed_specimen_runs_bond_associated_from_its_scenario_and_refuses_newton(tmp_path):
    """``numerics.formulation`` in a pd-compression file, wired through: the coarse seed
    specimen's first load steps (to 0.75 %) against the point-wise model's. On this coarse cloud
    (20 points across) the bond-associated specimen is 1.8-3.3 % stiffer before it yields: the
    bonds' own stretch resists the non-affine part of the deformation next to the rough platens,
    which the point-wise model leaves to its small penalty (G_s = 0.005). Both match the closed
    forms of smooth-platen blocks within 2 % (above); over the whole curve
    (benchmarks/bond_associated.py) the peaks agree within 0.1 % and the bands correlate at
    0.998. Newton is refused by name before any work."""
    import csv

    from poromech.cli import main
    from poromech.scenarios.loader import ScenarioError, load

    short = ["--set", "loading.steps=6", "--set", "loading.final_axial_strain=0.0075", "--set", "output.snapshot_strains=[]",
             "--set", "output.frame_every=6"]
    curves = {}
    for formulation in ("point", "bond-associated"):
        out = tmp_path / formulation
        assert main(["run", "pd-compression-coarse", "--out", str(out), "--quiet", *short,
                     "--set", f"numerics.formulation={formulation}"]) == 0
        with open(out / "load_curve.csv") as fh:
            curves[formulation] = np.array([float(row["axial_stress_Pa"]) for row in csv.DictReader(fh)])
    point, bond = curves["point"], curves["bond-associated"]
    assert point.size == bond.size == 7
    assert np.all(bond[1:] > point[1:]) and np.max(bond[1:] / point[1:] - 1) < 0.05
    with pytest.raises(ScenarioError, match="numerics.solver = 'adr'"):
        load("pd-compression-coarse", ["numerics.formulation=bond-associated", "numerics.solver=newton"])
