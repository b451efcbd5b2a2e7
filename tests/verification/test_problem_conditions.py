"""Conditions on regions (``poromech.conditions.problem``) against closed forms, by both methods:
a plane-strain bar under a traction, a column under gravity, a load-controlled plate on an
elastic block; and the problem definition's refusals."""

import numpy as np
import pytest

from poromech.conditions.problem import (Displacement, Gravity, ProblemBody, ProblemDefinition, RigidPlate, Symmetry,
                                         Traction, pressure)
from poromech.geometry.cloud import box_grid
from poromech.geometry.regions import Body, Plane
from poromech.materials import elastic
from poromech.peridynamics.setup import ProblemLoading, assemble
from poromech.peridynamics.solvers import QuasiStaticSolver
from poromech.stepping import CutOnFailure, integrate
from poromech.stepping.loop import Callback

E, NU, RHO, G = 1.0e7, 0.25, 2000.0, 9.81
M = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU))  # constrained (P-wave) modulus
W, H, DX = 0.5, 1.0, 0.025


def _block(density=RHO, name="block"):
    return ProblemBody(Body(box_grid([0, 0], [W, H], DX, thickness=1.0), name), elastic.law(young_modulus=E, poisson_ratio=NU), density)


def _solve_pd(definition, steps=1):
    setup = assemble(definition, 3 * DX)
    run = integrate(ProblemLoading(setup, QuasiStaticSolver(setup.problem, 1e-6, 50_000), 1.0, steps), CutOnFailure(2), [])
    return setup, run.state


def test_pd_traction_loads_a_bar_to_the_uniform_stress():
    """Rollers on the base and the left side (symmetry planes), a compressive traction on the top:
    uniaxial stress in plane strain, eps_yy = -sigma (1 - nu^2) / E, eps_xx = sigma nu (1 + nu) / E.
    Measured: both strains and sigma_yy within 0.04 %; the layer's forces add up to sigma W."""
    sigma = 1.0e4
    definition = ProblemDefinition([_block()], {"top": Plane((0, H), (0, 1), 0.5 * DX)},
                                   [Symmetry(1, 0.0), Symmetry(0, 0.0), Traction("top", (0, 1), {1: -sigma})])
    setup, state = _solve_pd(definition)
    load = setup.problem.body_force * setup.model.cloud.volumes[:, None]
    assert load.sum(axis=0)[1] == pytest.approx(-sigma * W, rel=1e-9)
    pos, u = setup.model.cloud.positions, state.u
    core = setup.real & (np.abs(pos[:, 0] - W / 2) < W / 4) & (pos[:, 1] > 0.2 * H) & (pos[:, 1] < 0.8 * H)
    eps_yy = np.polyfit(pos[core, 1], u[core, 1], 1)[0]
    eps_xx = np.polyfit(pos[core, 0], u[core, 0], 1)[0]
    assert eps_yy == pytest.approx(-sigma * (1 - NU**2) / E, rel=2e-3)
    assert eps_xx == pytest.approx(sigma * NU * (1 + NU) / E, rel=2e-3)
    assert np.mean(state.stress[core, 1]) == pytest.approx(-sigma, rel=2e-3)


def test_pd_pressure_is_the_traction_against_the_normal():
    p = pressure("top", (0, 2), 3.0e4)
    assert p.at(1.0, 2) == pytest.approx([0.0, -3.0e4])
    side = pressure("side", (-1, 0), "1e4 * t")
    assert side.at(0.5, 2) == pytest.approx([5.0e3, 0.0])


def test_pd_gravity_settles_a_column_as_the_closed_form():
    """An oedometric column (rollers on both sides and the base) under its weight:
    u_y = -rho g (H y - y^2 / 2) / M and sigma_yy = -rho g (H - y). Measured: the settlement
    profile within 0.95 % of the top settlement, sigma_yy within 0.34 % of rho g H inside."""
    definition = ProblemDefinition([_block()], {}, [Gravity((0, -G)), Symmetry(1, 0.0), Symmetry(0, 0.0), Symmetry(0, W, -1)])
    setup, state = _solve_pd(definition)
    y = setup.model.cloud.positions[setup.real, 1]
    u_ref = -RHO * G * (H * y - 0.5 * y**2) / M
    assert np.max(np.abs(state.u[setup.real, 1] - u_ref)) <= 0.015 * np.max(np.abs(u_ref))
    inside = (y > 0.1 * H) & (y < 0.9 * H)
    s_ref = -RHO * G * (H - y)
    assert np.max(np.abs(state.stress[setup.real, 1][inside] - s_ref[inside])) <= 0.005 * RHO * G * H


def test_pd_load_controlled_plate_settles_an_elastic_block():
    """A smooth rigid plate on the block's top pushed by a force history (two steps to F):
    the plate's force follows the history and the block's strain is that of sigma = F / W in
    uniaxial plane strain. Measured: the force to 3e-6, the strain within 0.1 %."""
    force = -5.0e3
    plate = ProblemBody(Body(box_grid([0, H], [W, H + 3 * DX], DX, thickness=1.0), "plate"), rigid=True)
    definition = ProblemDefinition([_block(), plate], {}, [Symmetry(1, 0.0), Symmetry(0, 0.0),
                                                           RigidPlate("plate", 1, force=f"{force} * t", friction="smooth")])
    setup, state = _solve_pd(definition, steps=2)
    (cond, mask), = setup.plates
    assert setup.plate_force(state.force, cond, mask) == pytest.approx(force, rel=2e-4)
    pos = setup.model.cloud.positions
    core = setup.real & ~mask & (pos[:, 1] > 0.2 * H) & (pos[:, 1] < 0.8 * H)
    eps_yy = np.polyfit(pos[core, 1], state.u[core, 1], 1)[0]
    assert eps_yy == pytest.approx(force / W * (1 - NU**2) / E, rel=3e-3)


def test_mpm_load_controlled_plate_settles_an_elastic_block():
    """The same smooth plate by the explicit MPM: the force ramped to F over 0.2 s and held, the
    plate a rigid body under it and the ground's reaction, damped to rest. Its reaction comes
    to F and the block's strain (the slope of the points' settlement over their height) to
    that of sigma = F / W in uniaxial plane strain. Measured: the reaction to 2e-9 (0.1 % at
    0.6 s, still settling), the strain within 0.07 %; the plate moves with the ground's mass
    beneath it to its width."""
    from poromech.mpm.setup import assemble as assemble_mpm, plate_mass, problem_stepping
    from poromech.stepping import WholeSteps

    h, force = 0.05, -5.0e3
    body = ProblemBody(Body(box_grid([0, 0], [W, H], h / 2, thickness=1.0), "block"),
                       elastic.law(young_modulus=E, poisson_ratio=NU), RHO)
    plate = ProblemBody(Body(box_grid([0, H], [W, H + h], h / 2, thickness=1.0), "plate"), rigid=True)
    history = [[0.0, 0.0], [0.2, force], [1.0, force]]
    definition = ProblemDefinition([body, plate], {}, [Symmetry(1, 0.0), Symmetry(0, 0.0),
                                                       RigidPlate("plate", 1, force=history, friction="smooth")])
    assert plate_mass(definition, definition.of_type(RigidPlate)[0]) == pytest.approx(RHO * W * W)
    setup = assemble_mpm(definition, h, 2, damping=0.3)
    model = setup.model
    reports = []
    stepping = problem_stepping(setup, 0.5 * model.critical_time_step(), 1.0, 6)
    integrate(stepping, WholeSteps(), [_Reports(reports)])
    assert reports[-1].reaction[0, 1] == pytest.approx(force, rel=1e-4)
    s = model.solid
    y0, settlement = s.reference_position[:, 1], (s.position - s.reference_position)[:, 1]
    core = (y0 > 0.2 * H) & (y0 < 0.8 * H)
    eps_yy = np.polyfit(y0[core], settlement[core], 1)[0]
    assert eps_yy == pytest.approx(force / W * (1 - NU**2) / E, rel=3e-3)


class _Reports(Callback):
    """Collects each chunk's MPM step report."""

    def __init__(self, into):
        self.into = into

    def step(self, run):
        self.into.append(run.state.report)


def test_mpm_gravity_settles_a_column_as_the_closed_form():
    """The same column by the explicit MPM, damped to rest: the top settlement within 0.5 % of
    rho g H^2 / (2 M) (measured 0.07 %)."""
    from poromech.mpm.setup import assemble as assemble_mpm, problem_stepping
    from poromech.stepping import WholeSteps

    h = 0.05
    body = ProblemBody(Body(box_grid([0, 0], [W, H], h / 2, thickness=1.0), "column"),
                       elastic.law(young_modulus=E, poisson_ratio=NU), RHO)
    definition = ProblemDefinition([body], {"base": Plane((0, 0), (0, 1), 0.25 * h)},
                                   [Gravity((0, -G)), Displacement("base", {0: 0.0, 1: 0.0}), Symmetry(0, 0.0), Symmetry(0, W, -1)])
    setup = assemble_mpm(definition, h, 2, damping=0.3)
    model = setup.model
    dt = 0.5 * model.critical_time_step()
    integrate(problem_stepping(setup, dt, 0.5, 5), WholeSteps(), [])
    s = model.solid
    top = s.reference_position[:, 1] > H - 0.5 * h
    settlement = -float(np.mean((s.position - s.reference_position)[top, 1]))
    assert settlement == pytest.approx(RHO * G * H**2 / (2 * M), rel=5e-3)


def test_problem_definition_refuses_what_it_cannot_mean():
    block = _block()
    with pytest.raises(ValueError, match="region 'top', which is not defined"):
        ProblemDefinition([block], {}, [Traction("top", (0, 1), {1: -1.0})])
    with pytest.raises(ValueError, match="not a rigid body"):
        ProblemDefinition([block], {}, [RigidPlate("block", 1, displacement=-0.01)])
    with pytest.raises(ValueError, match="exactly one"):
        RigidPlate("plate", 1)
    with pytest.raises(ValueError, match="needs a deformable body"):
        ProblemDefinition([ProblemBody(block.body, rigid=True)], {}, [])
    with pytest.raises(ValueError, match="axis 2 is outside a 2-D problem"):
        ProblemDefinition([block], {"all": Plane((0, 0), (0, 1), 1.0)}, [Displacement("all", {2: 0.0})])
    with pytest.raises(ValueError, match="must lie on its side"):
        assemble(ProblemDefinition([block], {}, [Symmetry(0, 0.25)]), 3 * DX)


def test_geostatic_state_starts_in_equilibrium_by_both_methods():
    """A Drucker-Prager column (rollers at the sides, fixed base) under its weight with the K0
    stress of an elastic oedometer, nu / (1 - nu): the initial state is the equilibrium, so a
    step barely moves it, and inside the column the stress stays sigma_v = -rho g (H - y),
    sigma_h = K0 sigma_v. Measured: PD moves 1.8e-3 of the settlement that switching gravity on
    gives (the surface layers), its stresses within 0.16 % and 0.05 % of rho g H; MPM holds it to
    round-off. A K0 beyond the yield surface is refused with its depth."""
    from poromech.conditions.problem import Geostatic
    from poromech.materials import drucker_prager
    from poromech.mpm.setup import assemble as assemble_mpm, problem_stepping
    from poromech.stepping import WholeSteps

    k0 = NU / (1 - NU)
    law = drucker_prager.law(young_modulus=E, poisson_ratio=NU, friction_angle=30.0, cohesion=5e3)
    body = ProblemBody(Body(box_grid([0, 0], [W, H], DX, thickness=1.0), "column"), law, RHO)
    geo = Geostatic((0.0, -G), H, k0)
    definition = ProblemDefinition([body], {}, [geo, Symmetry(1, 0.0), Symmetry(0, 0.0), Symmetry(0, W, -1)])
    setup, state = _solve_pd(definition)
    switched_on = RHO * G * H**2 / (2 * M)  # the top settlement were the column to start unstressed
    assert np.max(np.abs(state.u[setup.real])) < 5e-3 * switched_on
    y = setup.model.cloud.positions[setup.real, 1]
    inside = (y > 0.1 * H) & (y < 0.9 * H)
    sigma_v = -RHO * G * (H - y)
    assert np.max(np.abs(state.stress[setup.real, 1] - sigma_v)[inside]) < 3e-3 * RHO * G * H
    assert np.max(np.abs(state.stress[setup.real, 0] - k0 * sigma_v)[inside]) < 1e-3 * RHO * G * H

    h = 0.05
    grains = ProblemBody(Body(box_grid([0, 0], [W, H], h / 2, thickness=1.0), "column"), law, RHO)
    mpm = assemble_mpm(ProblemDefinition([grains], {"base": Plane((0, 0), (0, 1), 0.25 * h)},
                                         [geo, Displacement("base", {0: 0.0, 1: 0.0}), Symmetry(0, 0.0), Symmetry(0, W, -1)]),
                       h, 2, damping=0.3)
    integrate(problem_stepping(mpm, 0.5 * mpm.model.critical_time_step(), 0.2, 2), WholeSteps(), [])
    s = mpm.model.solid
    assert np.max(np.abs(s.position - s.reference_position)[:, 1]) < 1e-6 * switched_on
    with pytest.raises(ValueError, match="beyond the yield surface"):
        assemble(ProblemDefinition([body], {}, [Geostatic((0.0, -G), H, 0.05), Symmetry(1, 0.0)]), 3 * DX)


def _two_layer_reference(y, layers):
    """The oedometric column of ``layers`` [(top of the layer [m], rho, M), ...] from the base up
    under its weight: sigma(y) = -g int_y^H rho, u(y) = int_0^y sigma / M, by quadrature."""
    fine = np.linspace(0.0, H, 200_001)
    rho = np.select([fine <= top for top, _, _ in layers], [r for _, r, _ in layers])
    modulus = np.select([fine <= top for top, _, _ in layers], [m for _, _, m in layers])
    weight_above = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(fine))])
    sigma = -G * (weight_above[-1] - weight_above)
    strain = sigma / modulus
    u = np.concatenate([[0.0], np.cumsum(0.5 * (strain[1:] + strain[:-1]) * np.diff(fine))])
    return np.interp(y, fine, u), np.interp(y, fine, sigma)


def _layered_column(spacing):
    """A stiff heavy base layer (4 E, 1.5 rho) under a soft one, two bodies of their own laws."""
    stiff = elastic.law(young_modulus=4 * E, poisson_ratio=NU)
    soft = elastic.law(young_modulus=E, poisson_ratio=NU)
    base = ProblemBody(Body(box_grid([0, 0], [W, H / 2], spacing, thickness=1.0), "base"), stiff, 1.5 * RHO)
    cover = ProblemBody(Body(box_grid([0, H / 2], [W, H], spacing, thickness=1.0), "cover"), soft, RHO)
    return [base, cover], [(H / 2, 1.5 * RHO, 4 * M), (H, RHO, M)]


def test_pd_two_materials_settle_a_layered_column_converging_with_the_horizon():
    """The oedometric column of two materials under its weight (each point follows its own law,
    one composite law): against the piecewise closed form by quadrature. The nonlocal
    deformation gradient smears the strain's jump over a horizon at the interface, so the
    settlement above it errs by O(delta). Measured (horizon 3 spacings): the top settlement
    4.2, 1.8 and 0.81 % off at spacings 5, 2.5 and 1.25 cm (order 1.2 and 1.1); the stress
    oscillates within two horizons of the interface (19 % next to it on the finest cloud) and
    lies within 0.48 % of the base stress beyond them."""
    errors = []
    for spacing in (0.05, 0.025, 0.0125):
        bodies, layers = _layered_column(spacing)
        definition = ProblemDefinition(bodies, {}, [Gravity((0, -G)), Symmetry(1, 0.0), Symmetry(0, 0.0), Symmetry(0, W, -1)])
        setup = assemble(definition, 3 * spacing)
        state = integrate(ProblemLoading(setup, QuasiStaticSolver(setup.problem, 1e-6, 50_000), 1.0, 1), CutOnFailure(2),
                          []).state
        y = setup.model.cloud.positions[setup.real, 1]
        u_ref, s_ref = _two_layer_reference(y, layers)
        top = y > H - spacing
        errors.append(abs(np.mean(state.u[setup.real, 1][top] - u_ref[top])) / np.max(np.abs(u_ref)))
    inside = (y > 0.1 * H) & (y < 0.9 * H) & (np.abs(y - H / 2) > 6 * spacing)  # two horizons off the interface
    assert np.max(np.abs(state.stress[setup.real, 1][inside] - s_ref[inside])) <= 6e-3 * abs(s_ref.min())
    assert errors[-1] < 0.01
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 0.9), f"errors {errors}, orders {orders}"


def test_mpm_two_materials_settle_a_layered_column_as_the_closed_form():
    """The layered column by the explicit MPM, damped to rest (its points carry their own
    laws and densities): the top settlement within 0.5 % of the closed form (measured 0.15 %)."""
    from poromech.mpm.setup import assemble as assemble_mpm, problem_stepping
    from poromech.stepping import WholeSteps

    h = 0.05
    bodies, layers = _layered_column(h / 2)
    definition = ProblemDefinition(bodies, {"base": Plane((0, 0), (0, 1), 0.25 * h)},
                                   [Gravity((0, -G)), Displacement("base", {0: 0.0, 1: 0.0}), Symmetry(0, 0.0), Symmetry(0, W, -1)])
    setup = assemble_mpm(definition, h, 2, damping=0.3)
    model = setup.model
    integrate(problem_stepping(setup, 0.5 * model.critical_time_step(), 1.0, 6), WholeSteps(), [])
    s = model.solid
    top = s.reference_position[:, 1] > H - 0.5 * h
    settlement = -float(np.mean((s.position - s.reference_position)[top, 1]))
    assert settlement == pytest.approx(-_two_layer_reference(np.array([H]), layers)[0][0], rel=5e-3)
