"""A load-controlled rigid plate on a peridynamic body (poromech.peridynamics.plates): an
elastic block's settlement under a frictionless plate against the closed form, the same
equilibrium as displacement control, a load beyond the limit reported unconverged, and
Mandel's consolidation problem under a constant force against its closed form."""

import numpy as np
import pytest

from poromech.geometry.cloud import grid_from_counts
from poromech.geometry.families import build_families
from poromech.materials import drucker_prager_law, elastic_law
from poromech.materials.elastic import moduli_from_young
from poromech.peridynamics.model import CorrespondenceModel
from poromech.peridynamics.plates import ForceControl
from poromech.peridynamics.solvers import Problem, QuasiStaticSolver

E, NU = 50e6, 0.3
K, G = moduli_from_young(E, NU)
DX, NX, NY, LAYERS, THICKNESS = 0.005, 16, 24, 6, 0.01


def plated_block(law, rows=NY):
    """A plane-strain block between a smooth base and a frictionless plate on top (fictitious
    layers three horizons deep below and above); the top layers are the plate."""
    cloud = grid_from_counts([0.0, -LAYERS * DX], [DX, DX], [NX, rows + 2 * LAYERS], thickness=THICKNESS)
    x, y = cloud.positions.T
    height, width = rows * DX, NX * DX
    base, plate = y < 0, y > height
    model = CorrespondenceModel(cloud, build_families(cloud, 3.0 * DX), law, K + 4 * G / 3, 0.005, "constant")
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[base | plate, 1] = True
    constrained[np.flatnonzero(base)[np.argmin(np.abs(x[base] - width / 2))], 0] = True  # no rigid drift
    rate = np.zeros((cloud.size, 2))
    rate[plate, 1] = 1.0
    problem = Problem(model, constrained, np.zeros((cloud.size, 2)), rate, np.zeros((cloud.size, 2)))
    return problem, plate, width, height


def settle(rows):
    """The block of ``rows`` cells' height under 20 kPa through a frictionless plate: the control,
    its first result, the target force and the closed-form settlement F H / (E' W t) with
    E' = E / (1 - nu^2) (uniaxial plane-strain stress between smooth plates)."""
    problem, plate, width, height = plated_block(elastic_law(young_modulus=E, poisson_ratio=NU), rows)
    control = ForceControl(QuasiStaticSolver(problem, tolerance=1e-7), plate, axis=1, tolerance=1e-6)
    force = -20e3 * width * THICKNESS
    result = control.solve(np.zeros((problem.model.size, 2)), np.zeros((problem.model.size, 0)), force)
    return control, result, force, force * height / (E / (1 - NU**2) * width * THICKNESS), height


def test_frictionless_plate_under_load_control_settles_as_the_closed_form():
    control, result, force, expected, height = settle(NY)
    assert result.converged and control.reaction(result) == pytest.approx(force, rel=1e-6)
    assert control.iterations <= 3  # linear: one secant step after the probe
    # the body's strain is the closed form's; the plate settles by that plus an interface
    # compliance of the fictitious layers, about 1.4 horizons of extra height, which halves
    # when the block is twice as tall (first order in horizon / height): measured 17.2 and 8.6 %
    problem = control.solver.problem
    x, y = problem.model.cloud.positions.T
    bulk = (y > 0.3 * height) & (y < 0.7 * height) & (x > 0.2 * NX * DX) & (x < 0.8 * NX * DX)
    strain = np.mean(result.deformation_gradient[bulk, 1, 1]) - 1.0
    assert strain * height == pytest.approx(expected, rel=0.02)  # measured 1.3 %
    tall, _, _, tall_expected, _ = settle(2 * NY)
    excess, tall_excess = control.displacement / expected - 1.0, tall.displacement / tall_expected - 1.0
    assert 0.0 < tall_excess < excess < 0.25 and excess / tall_excess == pytest.approx(2.0, rel=0.1)
    # the same equilibrium as displacement control at that displacement
    state = np.zeros((problem.model.size, 0))
    direct = control.solver.solve(np.zeros((problem.model.size, 2)), state, control.displacement)
    assert control.reaction(direct) == pytest.approx(force, rel=1e-5)
    # a second, larger load step starts from the first and reuses the secant stiffness
    result = control.solve(result.u, state, 2 * force)
    assert result.converged and control.iterations <= 3
    assert control.displacement == pytest.approx(2 * (1 + excess) * expected, rel=1e-3)  # linear, to the solves' tolerance


def test_a_load_beyond_the_limit_is_reported_unconverged():
    """Perfectly plastic von Mises (Drucker-Prager with no friction): the plate cannot carry
    twice the limit load, and the solve says so instead of returning a wrong equilibrium."""
    cohesion = 20e3
    law = drucker_prager_law(young_modulus=E, poisson_ratio=NU, friction_angle=0.0, cohesion=cohesion)
    problem, plate, width, _ = plated_block(law)
    solver = QuasiStaticSolver(problem, tolerance=1e-5, max_iterations=4000)
    control = ForceControl(solver, plate, axis=1, tolerance=1e-4, max_iterations=6)
    state = np.repeat(law.initial_state[None, :], problem.model.size, axis=0)
    limit = 2.0 * cohesion * width * THICKNESS  # Tresca's 2 c (Mohr-Coulomb match in plane strain)
    below = control.solve(np.zeros((problem.model.size, 2)), state, -0.5 * limit)
    assert below.converged
    beyond = control.solve(below.u, state, -2.0 * limit)
    assert not beyond.converged


def test_load_control_drives_the_quasi_static_loading_with_step_cuts():
    """ForceControl stands in for the quasi-static solver in the stepping loop: four load steps
    to 20 kPa end where one step does, with the plate's displacement growing linearly."""
    from poromech.peridynamics.loading import QuasiStaticLoading
    from poromech.stepping import CutOnFailure, integrate

    control, _, force, _, _ = settle(NY)
    problem = control.solver.problem
    steps = QuasiStaticLoading(problem, control, np.zeros((problem.model.size, 0)), force, 4)
    run = integrate(steps, CutOnFailure(3))
    assert run.state.stop == 4 and run.state.load == pytest.approx(force)
    plate_u = np.mean(run.state.u[control.plate, 1])
    one_step, _, _, _, _ = settle(NY)
    assert plate_u == pytest.approx(one_step.displacement, rel=1e-3)


@pytest.mark.slow
def test_mandel_problem_under_a_load_controlled_plate_shows_the_mandel_cryer_effect():
    """Mandel's problem (plane strain, 40 cm wide, smooth impermeable plates under a constant
    force, free drained sides; water): the load-controlled plate holds its force every step, the
    undrained pressure is p0 = F B (1 + nu_u) / (3 a), the centre's pressure rises above p0
    before it decays (Mandel-Cryer), and the profiles follow the closed form."""
    from poromech.peridynamics.column import plate_block
    from poromech.peridynamics.plates import CoupledForceControl
    from poromech.peridynamics.poroelastic import PoroelasticSolver
    from poromech.reference.mandel import Mandel
    from test_pd_coupled import centre_line

    half_width, conductivity, storage, thickness = 0.2, 1e-9, 0.4 / 2.2e9, 0.01
    law = elastic_law(young_modulus=10e6, poisson_ratio=0.3)
    bulk, shear = moduli_from_young(10e6, 0.3)
    block = plate_block(half_width=half_width, height=0.03, spacing=0.005, law=law, strain=1e-3,
                        conductivity=conductivity, storage=storage, thickness=thickness)
    solver = PoroelasticSolver(block.problem, block.flow, np.zeros((block.problem.model.size, 0)))
    control = CoupledForceControl(solver, block.plate, axis=1)
    load = 1000.0  # [N/m] on the full width, compression
    closed = Mandel(bulk, shear, 1.0, 1.0 / storage, conductivity, half_width, load)
    force = -load * thickness
    positions = block.flow.model.cloud.positions
    inside = block.flow_inside
    line = centre_line(positions, inside, axis=0)
    centre = line[np.argmin(np.abs(positions[line, 0]))]
    step = control.step(np.zeros((block.problem.model.size, 2)), np.zeros(block.flow.model.size), 0.0, force)
    assert control.reaction(step) == pytest.approx(force, rel=1e-6)
    assert np.mean(step.p[inside]) == pytest.approx(closed.initial_pressure, rel=1e-5)  # measured 2e-8
    t_c = half_width**2 / closed.consolidation_coefficient
    u, p, t, dt = step.u, step.p, 0.0, 1e-4 * t_c
    peak = 0.0
    errors = {}
    for factor in (0.01, 0.05, 0.1, 0.3):
        while t < factor * t_c * (1 - 1e-12):
            size = min(dt, factor * t_c - t)
            step = control.step(u, p, size, force)
            u, p, t, dt = step.u, step.p, t + size, min(1.05 * dt, 0.002 * t_c)
            peak = max(peak, p[centre])
        assert control.reaction(step) == pytest.approx(force, rel=1e-6)
        exact = closed.pore_pressure(positions[inside, 0], t)
        errors[factor] = np.linalg.norm(p[inside] - exact) / np.linalg.norm(exact)
    # Mandel-Cryer: the centre peaks at 1.073 p0 near T = 0.06 (the closed form's peak 1.073 p0)
    closed_peak = max(closed.pore_pressure([positions[centre, 0]], T * t_c)[0] for T in np.linspace(0.02, 0.1, 41))
    assert peak == pytest.approx(closed_peak, rel=0.01) and closed_peak / closed.initial_pressure > 1.05
    # measured 1.22 / 0.51 / 0.36 / 0.23 % at T = 0.01 / 0.05 / 0.1 / 0.3 (7.5 / 1.6 / 1.0 / 0.65 % at 1 cm)
    assert max(errors.values()) < 0.02, errors
