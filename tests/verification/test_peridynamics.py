"""Correspondence peridynamics: patch test, momentum, elastic blocks against closed forms,
zero-energy-mode control, confining pressure."""

import numpy as np
import pytest

from poromech.geometry.cloud import box_grid, box_mask, grid_from_counts
from poromech.geometry.families import build_families
from poromech.materials.elastic import moduli_from_young
from poromech.peridynamics.model import CorrespondenceModel
from poromech.peridynamics.solvers import Problem, QuasiStaticSolver
from poromech.materials import elastic_law

E, NU = 50e6, 0.3
K, G = moduli_from_young(E, NU)
P_WAVE = K + 4 * G / 3
LAW = elastic_law(young_modulus=E, poisson_ratio=NU)


def model_for(cloud, horizon_factor=3.0, stabilization=0.005, influence="constant"):
    fam = build_families(cloud, horizon_factor * cloud.spacing)
    return CorrespondenceModel(cloud, fam, LAW, P_WAVE, stabilization, influence)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("influence", ["constant", "inverse", "gaussian"])
def test_patch_test_affine_deformation(dim, influence, rng):
    dx = 0.01
    extent = 0.2 if dim == 2 else 0.14
    cloud = box_grid([0.0] * dim, [extent] * dim, dx, thickness=0.01 if dim == 2 else None)
    model = model_for(cloud, influence=influence)
    grad = rng.normal(0.0, 1e-3, (dim, dim))
    u = cloud.positions @ grad.T + rng.normal(0, 1e-3, dim)  # affine plus a rigid translation
    ev = model.evaluate(u, np.zeros((cloud.size, 0)))
    # F is exact at every point (the shape tensor uses the same truncated family)
    assert np.max(np.abs(ev.deformation_gradient - (np.eye(dim) + grad))) < 1e-13
    # and the force vanishes wherever a point and all its neighbours have complete families
    interior = box_mask(cloud.positions, [6.01 * dx] * dim, [extent - 6.01 * dx] * dim)
    assert interior.sum() > 0
    assert np.max(np.abs(ev.force[interior])) < 1e-9 * np.max(np.abs(ev.force))


@pytest.mark.parametrize("dim", [2, 3])
def test_linear_momentum_is_conserved(dim, rng):
    cloud = box_grid([0.0] * dim, [0.1] * dim, 0.01, thickness=0.01 if dim == 2 else None)
    model = model_for(cloud, stabilization=0.1)
    u = rng.normal(0.0, 1e-4, (cloud.size, dim))
    ev = model.evaluate(u, np.zeros((cloud.size, 0)))
    total = (ev.force * cloud.volumes[:, None]).sum(axis=0)
    assert np.max(np.abs(total)) < 1e-12 * np.sum(np.abs(ev.force) * cloud.volumes[:, None])


def test_horizon_must_exceed_spacing():
    cloud = box_grid([0.0, 0.0], [0.1, 0.1], 0.01, thickness=0.01)
    with pytest.raises(ValueError, match="must exceed the grid spacing"):
        build_families(cloud, 0.008)


def block_with_layers(nx=20, ny=40, dx=0.005, layers=6, lateral_layers=0):
    """A plane-strain block with fictitious layers above and below (and beside, if asked)."""
    cloud = grid_from_counts([-lateral_layers * dx, -layers * dx], [dx, dx], [nx + 2 * lateral_layers, ny + 2 * layers], thickness=0.01)
    x, y = cloud.positions.T
    height = ny * dx
    width = nx * dx
    return cloud, width, height, y < 0, y > height, (x < 0) | (x > width)


def solve_elastic(cloud, constrained, rate, load, body=None):
    model = model_for(cloud)
    body = np.zeros((cloud.size, 2)) if body is None else body
    prob = Problem(model, constrained, np.zeros((cloud.size, 2)), rate, body)
    res = QuasiStaticSolver(prob, tolerance=1e-7).solve(np.zeros((cloud.size, 2)), np.zeros((cloud.size, 0)), load)
    assert res.converged
    return prob, res


def test_uniaxial_plane_strain_compression_matches_elasticity():
    cloud, width, height, bottom, top, _ = block_with_layers()
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[bottom | top, 1] = True  # smooth platens
    pin = np.nonzero(bottom)[0][np.argmin(np.abs(cloud.positions[bottom, 0] - width / 2))]
    constrained[pin, 0] = True
    rate = np.zeros((cloud.size, 2))
    rate[top, 1] = -1.0
    prob, res = solve_elastic(cloud, constrained, rate, load=2e-4)
    bulk = box_mask(cloud.positions, [0.2 * width, 0.3 * height], [0.8 * width, 0.7 * height])
    eps_yy = np.mean(res.deformation_gradient[bulk, 1, 1]) - 1
    eps_xx = np.mean(res.deformation_gradient[bulk, 0, 0]) - 1
    e_plane = E / (1 - NU**2)
    sigma_yy = np.mean(res.stress[bulk, 1])
    assert sigma_yy == pytest.approx(e_plane * eps_yy, rel=0.02)
    assert -eps_xx / eps_yy == pytest.approx(NU / (1 - NU), rel=0.02)
    force = prob.reaction(res.force, top)[1]
    assert force == pytest.approx(e_plane * eps_yy * width * 0.01, rel=0.02)


def test_confined_compression_matches_constrained_modulus():
    cloud, width, height, bottom, top, side = block_with_layers(lateral_layers=6)
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[bottom | top, 1] = True
    constrained[side, 0] = True  # frictionless rigid walls
    constrained[bottom | top, 0] |= side[bottom | top]
    rate = np.zeros((cloud.size, 2))
    rate[top, 1] = -1.0
    prob, res = solve_elastic(cloud, constrained, rate, load=2e-4)
    bulk = box_mask(cloud.positions, [0.2 * width, 0.3 * height], [0.8 * width, 0.7 * height])
    eps_yy = np.mean(res.deformation_gradient[bulk, 1, 1]) - 1
    modulus = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU))
    assert np.mean(res.stress[bulk, 1]) == pytest.approx(modulus * eps_yy, rel=0.02)
    # the wall layers are material too (held only in x), so the platen pushes on the full width
    force = prob.reaction(res.force, top)[1]
    assert force == pytest.approx(modulus * eps_yy * (width + 12 * 0.005) * 0.01, rel=0.02)


def test_confining_pressure_gives_the_intended_boundary_stress():
    """Lateral confinement as the peridynamic force of the uniform stress: after axial
    loading the lateral stress inside stays at minus the confining pressure."""
    cloud, width, height, bottom, top, _ = block_with_layers()
    model = model_for(cloud)
    pressure = 1e5
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[bottom | top, 1] = True
    pin = np.nonzero(bottom)[0][np.argmin(np.abs(cloud.positions[bottom, 0] - width / 2))]
    constrained[pin, 0] = True
    body = model.force_of_uniform_stress(np.array([-pressure, 0, 0, 0, 0, 0]))
    body = -body
    body[constrained] = 0.0
    rate = np.zeros((cloud.size, 2))
    rate[top, 1] = -1.0
    prob, res = solve_elastic(cloud, constrained, rate, load=2e-4, body=body)
    bulk = box_mask(cloud.positions, [0.2 * width, 0.3 * height], [0.8 * width, 0.7 * height])
    assert np.mean(res.stress[bulk, 0]) == pytest.approx(-pressure, rel=0.02)


def checkerboard(cloud):
    """The hourglass pattern (-1)^(i + j) of a regular grid: its discrete gradient vanishes."""
    idx = np.rint(cloud.positions / cloud.spacing - 0.5).astype(int)
    return np.where(idx.sum(axis=1) % 2 == 0, 1.0, -1.0)


@pytest.mark.parametrize("stabilization", [0.0, 0.005])
def test_hourglass_mode_has_a_restoring_force_only_when_stabilised(stabilization):
    cloud = box_grid([0.0, 0.0], [0.2, 0.2], 0.01, thickness=0.01)
    model = model_for(cloud, stabilization=stabilization)
    pattern = checkerboard(cloud)
    u = np.zeros((cloud.size, 2))
    u[:, 0] = 1e-5 * pattern
    ev = model.evaluate(u, np.zeros((cloud.size, 0)))
    interior = box_mask(cloud.positions, [0.061, 0.061], [0.139, 0.139])
    assert np.max(np.abs(ev.deformation_gradient[interior] - np.eye(2))) < 1e-12  # invisible to F
    work = np.sum(ev.force[interior] * u[interior])
    if stabilization == 0.0:
        assert np.max(np.abs(ev.force[interior])) < 1e-9 * np.max(np.abs(ev.force))  # a zero-energy mode
    else:
        assert work < 0  # the penalty pushes the pattern back


def stiffness_matrix(model, free):
    """Linearised -d(force density)/du on the free DOFs by central differences (exact for
    linear elasticity)."""
    n, d = model.size, model.dim
    dofs = np.nonzero(free.ravel())[0]
    mat = np.zeros((dofs.size, dofs.size))
    h = 1e-7
    state = np.zeros((n, 0))
    for col, dof in enumerate(dofs):
        u = np.zeros(n * d)
        u[dof] = h
        plus = model.evaluate(u.reshape(n, d), state).force.ravel()[dofs].copy()
        u[dof] = -h
        minus = model.evaluate(u.reshape(n, d), state).force.ravel()[dofs].copy()
        mat[:, col] = -(plus - minus) / (2 * h)
    return 0.5 * (mat + mat.T)


def softest_to_stiffest(dx, horizon_factor, stabilization):
    """Smallest over largest eigenvalue of a clamped square patch (14 cm) of elastic material."""
    n = int(round(0.14 / dx))
    cloud = grid_from_counts([0.0, 0.0], [dx, dx], [n, n], thickness=0.01)
    model = model_for(cloud, horizon_factor=horizon_factor, stabilization=stabilization)
    m = int(np.ceil(horizon_factor))
    inner = box_mask(cloud.positions, [m * dx] * 2, [(n - m) * dx] * 2)
    eig = np.linalg.eigvalsh(stiffness_matrix(model, np.repeat(inner[:, None], 2, axis=1)))
    return eig[0] / eig[-1]


def test_stabilisation_lifts_zero_energy_modes_with_one_coefficient():
    """Without stabilisation the softest modes are spurious and go to zero energy under
    refinement; with G_s = 0.05 the softest mode keeps about a fifth of the stiffest one for
    every spacing and horizon tried (the normalisation by the weighted volume at work)."""
    coarse = softest_to_stiffest(0.01, 3.0, 0.0)
    fine = softest_to_stiffest(0.0075, 3.0, 0.0)
    assert coarse < 3e-3 and fine < 0.5 * coarse
    ratios = [softest_to_stiffest(dx, hf, 0.05) for dx, hf in ((0.01, 3.0), (0.0075, 3.0), (0.01, 2.0), (0.01, 4.0))]
    assert min(ratios) > 0.15 and max(ratios) < 0.3
    # the lift is proportional to the coefficient
    assert softest_to_stiffest(0.01, 3.0, 0.005) == pytest.approx(0.1 * ratios[0], rel=0.35)


@pytest.mark.parametrize("factor, stable", [(0.9, True), (1.5, False)])
def test_stable_time_step_and_divergence_guard(factor, stable, rng):
    """Velocity Verlet is stable up to dt = 2 / sqrt(lambda_max / rho): at 0.9 of the estimate the
    motion stays bounded; at 1.5 it blows up and the divergence guard stops the run, naming where."""
    from poromech.errors import SolverError
    from poromech.peridynamics.solvers import ExplicitSolver

    cloud = box_grid([0.0, 0.0], [0.1, 0.1], 0.01, thickness=0.01)
    model = model_for(cloud)
    clamp = ~box_mask(cloud.positions, [0.031, 0.031], [0.069, 0.069])
    zeros = np.zeros((cloud.size, 2))
    prob = Problem(model, np.repeat(clamp[:, None], 2, axis=1), zeros, zeros, zeros)
    solver = ExplicitSolver(prob, density=2000.0, safety=factor)
    v0 = rng.normal(0.0, 1e-3, (cloud.size, 2))
    v0[clamp] = 0.0
    peak = []
    if stable:
        solver.run(zeros.copy(), v0, np.zeros((cloud.size, 0)), 0.0, 3000, callback=lambda s, t, u, v, ev: peak.append(np.max(np.abs(u))))
        assert max(peak) < 10 * max(peak[:300])
    else:
        with pytest.raises(SolverError, match="NaN or infinite"):
            solver.run(zeros.copy(), v0, np.zeros((cloud.size, 0)), 0.0, 20000)


def test_total_force_state_is_effective_plus_fluid(rng):
    """T = T_bar + B T_a + B psi_w T_suct: with a pore pressure the force is the effective one
    plus the force of the isotropic fluid stress (linear superposition, seed 000 Eq. 78)."""
    from poromech.peridynamics.model import pore_shift
    from poromech.porous_media.effective_stress import mean_pore_pressure

    cloud = box_grid([0.0, 0.0], [0.1, 0.1], 0.01, thickness=0.01)
    model = model_for(cloud)
    u = rng.normal(0.0, 1e-7, (cloud.size, 2))  # small, so J and F^-T stay ~1 to 1e-6
    state = np.zeros((cloud.size, 0))
    p_w, p_a, s_r, b = -30e3, 0.0, 0.3, 0.9
    shift = pore_shift(p_w, p_a, s_r, b)
    assert shift == pytest.approx(b * mean_pore_pressure(p_w, p_a, s_r))
    effective = model.evaluate(u, state).force.copy()
    total = model.evaluate(u, state, np.full(cloud.size, shift)).force.copy()
    fluid = model.force_of_uniform_stress(np.array([-shift, -shift, -shift, 0, 0, 0]))
    assert np.allclose(total - effective, fluid, rtol=1e-4, atol=1e-6 * np.max(np.abs(fluid)))


def test_symmetry_plane_reproduces_the_full_block():
    """Half a block with a mirror-symmetry plane gives the displacements of the full block."""
    dx = 0.005
    full, width, height, bottom, top, _ = block_with_layers(nx=20, ny=40, dx=dx)

    def solve_block(cloud, bottom, top, symmetry_at=None):
        model = model_for(cloud)
        constrained = np.zeros((cloud.size, 2), dtype=bool)
        constrained[bottom | top, 1] = True
        rate = np.zeros((cloud.size, 2))
        rate[top, 1] = -1.0
        prob = Problem(model, constrained, np.zeros((cloud.size, 2)), rate, np.zeros((cloud.size, 2)))
        if symmetry_at is None:
            pin = np.nonzero(bottom)[0][np.argmin(np.abs(cloud.positions[bottom, 0] - width / 2))]
            prob.constrained[pin, 0] = True
        else:
            prob.add_symmetry_plane(0, symmetry_at)
        res = QuasiStaticSolver(prob, tolerance=1e-8).solve(np.zeros((cloud.size, 2)), np.zeros((cloud.size, 0)), 2e-4)
        assert res.converged
        return res.u

    u_full = solve_block(full, bottom, top)
    # the half block: x < W/2 plus ghosts two horizons (6 dx) beyond the plane
    keep = full.positions[:, 0] < width / 2 + 6 * dx
    half = full.subset(keep)
    u_half = solve_block(half, bottom[keep], top[keep], symmetry_at=width / 2)
    real = half.positions[:, 0] < width / 2
    # the full block's solution is symmetric about x = W/2 up to the rigid pin; compare strains
    ux_full = u_full[keep][real, 0] - u_full[keep][real, 0].mean()
    ux_half = u_half[real, 0] - u_half[real, 0].mean()
    assert np.allclose(u_half[real, 1], u_full[keep][real, 1], atol=2e-3 * 2e-4)
    assert np.max(np.abs(ux_half - ux_full)) < 0.02 * np.max(np.abs(ux_full))
    thin = full.subset(full.positions[:, 0] < width / 2 + 4 * dx)
    prob = Problem(model_for(thin), np.zeros((thin.size, 2), dtype=bool), *(np.zeros((thin.size, 2)),) * 3)
    with pytest.raises(ValueError, match="needs two horizons"):
        prob.add_symmetry_plane(0, width / 2)
