"""Peridynamic Darcy flow operators and the storage equation against Terzaghi."""

import numpy as np
import pytest

from poromech.reference.terzaghi import Terzaghi
from poromech.geometry.cloud import box_grid, box_mask, grid_from_counts
from poromech.geometry.families import build_families
from poromech.materials.elastic import moduli_from_young
from poromech.peridynamics.flow import FlowSolver, divergence_operator, gradient_operator, mirror_ghosts
from poromech.peridynamics.model import CorrespondenceModel
from poromech.materials import elastic_law

K, G = moduli_from_young(50e6, 0.3)
LAW = elastic_law(young_modulus=50e6, poisson_ratio=0.3)


def model_for(cloud, factor=3.0):
    return CorrespondenceModel(cloud, build_families(cloud, factor * cloud.spacing), LAW, K + 4 * G / 3, 0.005)


@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_exact_for_linear_fields(dim, rng):
    cloud = box_grid([0.0] * dim, [0.12] * dim, 0.01, thickness=0.01 if dim == 2 else None)
    model = model_for(cloud)
    slope = rng.normal(size=dim)
    p = cloud.positions @ slope + 3.0
    grad = (gradient_operator(model) @ p).reshape(cloud.size, dim)
    assert np.allclose(grad, slope, atol=1e-10 * np.abs(slope).max())  # every point, as for F


@pytest.mark.parametrize("dim", [2, 3])
def test_divergence_of_constant_flux_vanishes_inside_and_mass_is_conserved(dim, rng):
    extent = 0.2 if dim == 2 else 0.14
    cloud = box_grid([0.0] * dim, [extent] * dim, 0.01, thickness=0.01 if dim == 2 else None)
    model = model_for(cloud)
    div = divergence_operator(model)
    q = np.tile(rng.normal(size=dim), cloud.size)
    interior = box_mask(cloud.positions, [6.01 * 0.01] * dim, [extent - 6.01 * 0.01] * dim)
    value = div @ q
    assert np.max(np.abs(value[interior])) < 1e-9 * np.max(np.abs(value))
    random_q = rng.normal(size=cloud.size * dim)
    total = cloud.volumes @ (div @ random_q)
    assert abs(total) < 1e-12 * (cloud.volumes @ np.abs(div @ random_q))


@pytest.mark.parametrize("dim", [2, 3])
def test_laplacian_assembly_is_the_blend_of_its_two_operators(dim, rng):
    """The fixed-pattern assembly of L(c) against the blend written out with sparse products,
    -(1 - f) div diag(c) grad + f B(c), for a random conductivity; and L(c) of a constant c
    applied to a linear field vanishes inside (no flux divergence)."""
    import scipy.sparse as sp

    from poromech.peridynamics.flow import ConductivityLaplacian, bond_operator

    extent = 0.2 if dim == 2 else 0.14  # an interior two horizons from the faces (L reaches that far)
    cloud = box_grid([0.0] * dim, [extent] * dim, 0.01, thickness=0.01 if dim == 2 else None)
    model = model_for(cloud)
    grad, div = gradient_operator(model), divergence_operator(model)
    c = rng.uniform(0.5, 2.0, size=cloud.size)
    for f in (0.0, 0.3, 1.0):
        written_out = -(1.0 - f) * (div @ sp.diags(np.repeat(c, dim)) @ grad) + f * bond_operator(model, c)
        assembled = ConductivityLaplacian(model, f, grad, div)(c)
        assert abs(assembled - written_out).max() < 1e-13 * abs(written_out).max()
    value = ConductivityLaplacian(model, 0.3)(np.ones(cloud.size)) @ (cloud.positions @ rng.normal(size=dim))
    interior = box_mask(cloud.positions, [6.01 * 0.01] * dim, [extent - 6.01 * 0.01] * dim)
    assert interior.any() and np.max(np.abs(value[interior])) < 1e-9 * np.max(np.abs(value))


def terzaghi_column(dx, horizon_factor=3.0, height=0.2, width=0.04, steps=400, bond_fraction=0.3):
    """A column drained at the top, with no flux through the base and the sides: mirror ghost
    layers two horizons thick (anti-mirror at the drained face, so p = 0 there)."""
    ny, nx = int(round(height / dx)), int(round(width / dx))
    layers = int(np.ceil(2 * horizon_factor))
    cloud = grid_from_counts([-layers * dx, -layers * dx], [dx, dx], [nx + 2 * layers, ny + 2 * layers], thickness=0.01)
    model = model_for(cloud, horizon_factor)
    x, y = cloud.positions.T
    inside = (x > 0) & (x < width) & (y > 0) & (y < height)
    ghosts, partners, signs = mirror_ghosts(cloud.positions, inside, [(0, 0.0, 1), (0, width, 1), (1, 0.0, 1), (1, height, -1)], dx)
    c_v, storage = 1e-6, 1e-7  # c_v = (k / mu) / S
    solver = FlowSolver(model, np.full(cloud.size, c_v * storage), np.full(cloud.size, storage), np.zeros(cloud.size, dtype=bool),
                        0.0, ghosts, partners, signs, bond_fraction)
    exact = Terzaghi(height, c_v, 1e7, 1e4)
    dt = exact.time_from_factor(1.0) / steps
    p = solver.complete(np.where(inside, 1e4, 0.0))
    depth = height - y[inside]
    errors = {}
    balance = []
    volumes = cloud.volumes
    for k in range(1, steps + 1):
        p_old = p
        p = solver.step(p, dt)
        stored = np.sum(storage * volumes[inside] * (p[inside] - p_old[inside]))
        expelled = dt * solver.outflow_across(p, inside)  # bond by bond across the column's faces
        assembled = dt * np.sum(volumes[inside] * (solver.laplacian[inside] @ p))
        balance.append((stored, expelled, assembled))
        tv = float(exact.time_factor(k * dt))
        for target in (0.05, 0.1, 0.2, 0.5, 1.0):
            if abs(tv - target) < 0.5 / steps:
                ref = exact.pore_pressure(depth, k * dt)
                errors[target] = float(np.linalg.norm(p[inside] - ref) / np.linalg.norm(ref))
    return errors, np.array(balance)


def test_terzaghi_column_accuracy_refinement_and_mass_balance():
    coarse, _ = terzaghi_column(0.01)
    fine, balance = terzaghi_column(0.005)
    for tv, err in fine.items():
        assert err < 0.02, (tv, err)
    assert all(fine[tv] < 0.6 * coarse[tv] for tv in coarse)  # converging at fixed delta / dx
    stored, expelled, assembled = balance.T
    # the interior bonds exchange fluid pairwise, so the assembled balance is the flow across the
    # faces bond by bond, and every step: change of water stored + water expelled = 0
    assert np.allclose(assembled, expelled, rtol=1e-9, atol=1e-12 * np.abs(expelled).max())
    assert np.allclose(stored + expelled, 0.0, atol=1e-9 * np.abs(stored).max())
    assert np.all(expelled > 0)


def test_pure_correspondence_flow_keeps_an_undecaying_mode():
    """Without the bond-based share, the correspondence operator's zero-energy mode keeps part of
    the initial jump alive: the late-time error is an order of magnitude worse."""
    blended, _ = terzaghi_column(0.01, steps=200)
    pure, _ = terzaghi_column(0.01, steps=200, bond_fraction=0.0)
    assert pure[1.0] > 10 * blended[1.0]


def test_prescribed_inflow_reaches_the_darcy_steady_state_and_leaves_through_the_drain():
    """Inflow q through the top of a column drained at the base (p = 0): at steady state
    p(y) = q mu y / k below the injection layer's horizon, and the drain carries q A out."""
    dx, height, width, horizon_factor = 0.01, 0.2, 0.04, 3.0
    layers = int(np.ceil(2 * horizon_factor))
    cloud = grid_from_counts([-layers * dx, -layers * dx], [dx, dx], [int(width / dx) + 2 * layers, int(height / dx) + 2 * layers],
                             thickness=0.01)
    model = model_for(cloud, horizon_factor)
    x, y = cloud.positions.T
    inside = (x > 0) & (x < width) & (y > 0) & (y < height)
    ghosts, partners, signs = mirror_ghosts(cloud.positions, inside, [(0, 0.0, 1), (0, width, 1), (1, 0.0, -1), (1, height, 1)], dx)
    conductivity = 1e-9  # k / mu [m^2/(Pa s)]
    solver = FlowSolver(model, np.full(cloud.size, conductivity), np.full(cloud.size, 1e-8), np.zeros(cloud.size, dtype=bool),
                        0.0, ghosts, partners, signs)
    q, area = 1e-6, width * 0.01
    solver.set_face_flux(inside & (y > height - dx), q, area)
    p = np.zeros(cloud.size)
    for _ in range(3):
        p = solver.step(p, 1e6)  # steps much longer than the diffusion time: the steady state
    exact = q / conductivity * y
    below = inside & (y < height - 2 * horizon_factor * dx)  # the source layer perturbs its horizon
    assert np.max(np.abs(p[below] - exact[below])) < 0.005 * q / conductivity * height
    assert np.max(np.abs(p[inside] - exact[inside])) < 0.15 * q / conductivity * height  # measured 10.5 %
    drained = solver.outflow_across(p, inside)
    assert drained == pytest.approx(q * area, rel=1e-6)


def test_path_mean_conductivity_makes_steady_nonlinear_flow_exact():
    """Each bond's path mean of c(p) turns its flux into the difference of the Kirchhoff
    potential Phi = int c dp, so a steady 1-D flow with c = c0 exp(p / P) (Phi linear in x, p
    far from linear) is an exact steady state of the bond-based operator at every point, the
    points next to the held planes included; the arithmetic pair mean leaves a residual."""
    from poromech.peridynamics.flow import path_mean

    c0, scale = 1e-9, 2e3  # [m^2/(Pa s)], [Pa]

    def conductivity(p):
        return c0 * np.exp(np.asarray(p) / scale)

    def kirchhoff(p):
        return c0 * scale * np.exp(np.asarray(p) / scale)

    a, b = np.linspace(-12e3, 0.0, 7), np.linspace(0.0, -3e3, 7)
    assert np.allclose(path_mean(conductivity, a, b) * (b - a), kirchhoff(b) - kirchhoff(a), rtol=1e-5)
    dx, length, width = 0.01, 0.2, 0.04
    layers = 6  # two horizons of 3 dx
    cloud = grid_from_counts([-layers * dx, -layers * dx], [dx, dx], [20 + 2 * layers, 4 + 2 * layers], thickness=0.01)
    model = model_for(cloud)
    x, y = cloud.positions.T
    inside = (x > 0) & (x < length) & (y > 0) & (y < width)
    p_left, p_right = -12e3, -1e3  # held on x = 0 and x = length
    ghosts, partners, signs = mirror_ghosts(cloud.positions, inside, [(0, 0.0, -1), (0, length, -1), (1, 0.0, 1), (1, width, 1)], dx)
    offsets = np.where(signs < 0, 2.0 * np.where(x[ghosts] < 0, p_left, p_right), 0.0)
    n = cloud.size
    flow = FlowSolver(model, np.ones(n), np.ones(n), np.zeros(n, bool), 0.0, ghosts, partners, signs, 1.0, offsets)
    phi = kirchhoff(p_left) + (kirchhoff(p_right) - kirchhoff(p_left)) * x / length  # linear: steady
    p = flow.complete(np.where(inside, scale * np.log(np.clip(phi, 1e-300, None) / (c0 * scale)), 0.0))
    free = flow._free
    per_point = flow.boundary_conductivity(conductivity(p), lambda s: conductivity(-s))
    path = flow.laplacian_of(per_point, flow.bond_conductivity(p, conductivity)) @ p
    arithmetic = flow.laplacian_of(per_point) @ p
    typical = np.max(np.abs(flow.laplacian_of(per_point) @ np.where(inside, 0.0, p)))  # the boundary's pull
    # measured 6.3e-2 and 2.3e-7 (the four-point quadrature of the exponential)
    assert np.max(np.abs(arithmetic[free])) > 1e-2 * typical
    assert np.max(np.abs(path[free])) < 1e-6 * typical
