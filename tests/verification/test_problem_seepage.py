"""The pore water of a problem (``poromech.conditions.flow``) by coupled peridynamics against
closed forms: Terzaghi's consolidation under a traction with a drained top, a steady inflow
through a slab, and a held pore pressure; and the refusals of what the coupled solver cannot
carry."""

import numpy as np
import pytest

from poromech.conditions.flow import Drained, Flux, PorePressure, Seepage
from poromech.conditions.problem import Gravity, ProblemBody, ProblemDefinition, Symmetry, Traction
from poromech.geometry.cloud import box_grid
from poromech.geometry.regions import Body, Plane
from poromech.materials import drucker_prager, elastic
from poromech.peridynamics.poroelastic import CoupledStep
from poromech.peridynamics.seepage import CoupledProblemStepping, assemble_seepage
from poromech.peridynamics.setup import assemble
from poromech.porous_media.consolidation import saturated_consolidation
from poromech.reference.terzaghi import Terzaghi
from poromech.stepping import WholeSteps, integrate
from poromech.stepping.loop import Callback

E, NU, W, H = 1.0e7, 0.25, 0.4, 1.0
M = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU))
SEEPAGE = Seepage(permeability=1.0e-12, storage=1.0e-10, fluid_viscosity=1.0e-6)  # k / mu = 1e-6 m^2/(Pa s)


class _Every(Callback):
    """Calls ``record(state)`` at every stop."""

    def __init__(self, record):
        self.record = record

    def step(self, run):
        self.record(run.state)


def _column(spacing, conditions, law=None, regions=None):
    body = ProblemBody(Body(box_grid([0, 0], [W, H], spacing, thickness=1.0), "column"),
                       law or elastic.law(young_modulus=E, poisson_ratio=NU), 0.0)
    sides = [Symmetry(1, 0.0), Symmetry(0, 0.0), Symmetry(0, W, -1)]
    return ProblemDefinition([body], regions or {}, sides + conditions, seepage=SEEPAGE)


def _consolidate(spacing, steps=50):
    """The column under a traction sigma on its drained top, to T_v = 1: the final settlement's
    error relative to sigma H / M and the worst base pressure error from T_v = 0.1 on,
    relative to p0."""
    sigma = 1.0e4
    definition = _column(spacing, [Traction("top", (0, 1), {1: -sigma}), Drained(1, H)],
                         regions={"top": Plane((0, H), (0, 1), 0.5 * spacing)})
    setup = assemble(definition, 3 * spacing)
    coupled = assemble_seepage(setup, SEEPAGE)
    cv, p0 = saturated_consolidation(SEEPAGE.conductivity, SEEPAGE.storage, 1.0, M, sigma)
    reference = Terzaghi(H, cv, M, sigma)
    y = setup.model.cloud.positions[: setup.size, 1]
    top, base = y > H - spacing, y < spacing
    errors = []

    def record(state):
        settlement = -np.mean(state.u[: setup.size][top, 1])
        p_base = np.mean(coupled.pressure(state.p)[base])
        errors.append((cv * state.t / H**2,
                       abs(settlement - float(np.squeeze(reference.settlement(state.t)))) / (sigma * H / M),
                       abs(p_base - float(np.squeeze(reference.pore_pressure(H - np.mean(y[base]), state.t)))) / p0))

    integrate(CoupledProblemStepping(coupled, H * H / cv, steps), WholeSteps(), [_Every(record)])
    errors = np.array(errors)
    return errors[-1, 1], np.max(errors[errors[:, 0] >= 0.1, 2])


def test_a_traction_on_a_drained_top_consolidates_the_column_as_terzaghi():
    """Rollers at the sides and the base, a traction on the top, which drains (anti-mirror
    ghosts beyond it); 50 backward-Euler steps to T_v = 1. Measured: the final settlement
    3.0 and 1.7 % off sigma H / M at spacings 5 and 2.5 cm (first order: the top's drained and
    loaded layer); the base pressure within 1.2 % of p0 from T_v = 0.1 on (the time steps'
    lag: 0.75 % with 100 steps; the first step's settlement is 2.9 % off)."""
    coarse, fine = _consolidate(0.05), _consolidate(0.025)
    assert fine[0] < 0.02 and fine[1] < 0.015
    assert coarse[0] / fine[0] > 1.5


def test_a_drained_roller_base_consolidates_the_column_as_terzaghi():
    """The column drained at its base, where it also rests on rollers (a symmetry plane that
    drains), loaded on its impermeable top: Terzaghi's own set-up (drained and fixed face at
    y = 0). Measured at 2.5 cm, 50 steps to T_v = 1: the pressure next to the top within 1.2 %
    of p0 from T_v = 0.1 on, the final settlement 1.5 % off sigma H / M. (Before the drained
    plane was taken as an anti-mirror where it is a symmetry plane too, the flow's mirror hid
    it and the column never drained.)"""
    spacing, sigma = 0.025, 1.0e4
    definition = _column(spacing, [Traction("top", (0, 1), {1: -sigma}), Drained(1, 0.0)],
                         regions={"top": Plane((0, H), (0, 1), 0.5 * spacing)})
    setup = assemble(definition, 3 * spacing)
    coupled = assemble_seepage(setup, SEEPAGE)
    cv, p0 = saturated_consolidation(SEEPAGE.conductivity, SEEPAGE.storage, 1.0, M, sigma)
    reference = Terzaghi(H, cv, M, sigma)
    y = setup.model.cloud.positions[: setup.size, 1]
    top = y > H - spacing
    errors = []

    def record(state):
        p_top = np.mean(coupled.pressure(state.p)[top])
        settlement = -np.mean(state.u[: setup.size][top, 1])
        errors.append((cv * state.t / H**2,
                       abs(p_top - float(np.squeeze(reference.pore_pressure(np.mean(y[top]), state.t)))) / p0,
                       abs(settlement - float(np.squeeze(reference.settlement(state.t)))) / (sigma * H / M)))

    integrate(CoupledProblemStepping(coupled, H * H / cv, 50), WholeSteps(), [_Every(record)])
    errors = np.array(errors)
    assert np.max(errors[errors[:, 0] >= 0.1, 1]) < 0.015 and errors[-1, 2] < 0.02


def test_a_steady_inflow_through_a_slab_drains_as_darcy():
    """An inflow q through the base layer, the top drained at p = 0: at steady state the
    pressure falls linearly, p = q (H - y) mu / k. Measured within 0.15 % of q H mu / k away
    from the base's source layer."""
    spacing, q = 0.025, 1.0e-6
    definition = _column(spacing, [Flux("base", q), Drained(1, H)], regions={"base": Plane((0, 0), (0, 1), 0.5 * spacing)})
    setup = assemble(definition, 3 * spacing)
    coupled = assemble_seepage(setup, SEEPAGE)
    cv = SEEPAGE.conductivity / (SEEPAGE.storage + 1.0 / M)
    final = []
    integrate(CoupledProblemStepping(coupled, 5 * H * H / cv, 20), WholeSteps(), [_Every(final.append)])
    y = setup.model.cloud.positions[: setup.size, 1]
    p = coupled.pressure(final[-1].p)
    scale = q * H / SEEPAGE.conductivity
    away = y > 3 * spacing
    assert np.max(np.abs(p[away] - q * (H - y[away]) / SEEPAGE.conductivity)) < 5e-3 * scale


def test_a_held_pore_pressure_and_a_drained_face_at_a_pressure_set_a_steady_profile():
    """The base layer, a horizon thick, held at 5 kPa, the top drained at 1 kPa: at steady
    state p falls linearly from the held layer's inner edge to the top. A held layer is a
    Dirichlet layer of points: its kink is smoothed over a horizon, which moves the effective
    boundary by about a spacing. Measured within 2.1 % of 5 kPa (a single held row: 5.4 %)."""
    spacing, held, top = 0.025, 5.0e3, 1.0e3
    definition = _column(spacing, [PorePressure("base", held), Drained(1, H, pressure=top)],
                         regions={"base": Plane((0, 0), (0, 1), 3.5 * spacing)})
    setup = assemble(definition, 3 * spacing)
    coupled = assemble_seepage(setup, SEEPAGE)
    cv = SEEPAGE.conductivity / (SEEPAGE.storage + 1.0 / M)
    final = []
    integrate(CoupledProblemStepping(coupled, 5 * H * H / cv, 20), WholeSteps(), [_Every(final.append)])
    y = setup.model.cloud.positions[: setup.size, 1]
    p = coupled.pressure(final[-1].p)
    layer = y < 3.5 * spacing
    edge = y[layer].max()
    assert np.allclose(p[layer], held)
    linear = top + (held - top) * (H - y[~layer]) / (H - edge)
    assert np.max(np.abs(p[~layer] - linear)) < 0.03 * held


def test_seepage_refuses_what_the_coupled_solver_cannot_carry():
    with pytest.raises(ValueError, match="give the problem its seepage"):
        body = ProblemBody(Body(box_grid([0, 0], [W, H], 0.05, thickness=1.0), "column"),
                           elastic.law(young_modulus=E, poisson_ratio=NU))
        ProblemDefinition([body], {}, [Drained(1, H)])
    plastic = drucker_prager.law(young_modulus=E, poisson_ratio=NU, friction_angle=30.0, cohesion=1e4)
    with pytest.raises(ValueError, match="linear elastic skeleton"):
        assemble_seepage(assemble(_column(0.05, [Drained(1, H)], law=plastic), 0.15), SEEPAGE)
    with pytest.raises(ValueError, match="without gravity"):
        assemble_seepage(assemble(_column(0.05, [Drained(1, H), Gravity((0, -9.81))]), 0.15), SEEPAGE)
    with pytest.raises(ValueError, match="permeability must be positive"):
        Seepage(permeability=-1.0, storage=1e-10)


def test_a_load_controlled_porous_plate_consolidates_the_column_as_terzaghi():
    """A smooth rigid plate on the column's top under a constant force F (from t = 0), its
    points porous (held at p = 0: the top drains through it): the plate's force is F in every
    step (its displacement solved exactly: the step is linear) and it settles as Terzaghi's
    column under sigma = F / W. Measured at 2.5 cm, 50 steps to T_v = 1: the force to 5e-15,
    the settlement within 1.3 % of sigma H / M over T_v >= 0.1. (Before the plate's mirror
    images across the symmetry planes followed its prescribed displacement in the linear
    solver, they stayed at zero and held the column: it settled a third as far.)"""
    from poromech.conditions.problem import RigidPlate

    spacing, force = 0.025, -4.0e3
    body = ProblemBody(Body(box_grid([0, 0], [W, H], spacing, thickness=1.0), "column"),
                       elastic.law(young_modulus=E, poisson_ratio=NU), 0.0)
    plate = ProblemBody(Body(box_grid([0, H], [W, H + 3 * spacing], spacing, thickness=1.0), "plate"), rigid=True)
    definition = ProblemDefinition([body, plate], {}, [Symmetry(1, 0.0), Symmetry(0, 0.0), Symmetry(0, W, -1),
                                                       RigidPlate("plate", 1, force=force, friction="smooth")], seepage=SEEPAGE)
    setup = assemble(definition, 3 * spacing)
    coupled = assemble_seepage(setup, SEEPAGE)
    (cond, mask), = setup.plates
    sigma = -force / W
    cv, _ = saturated_consolidation(SEEPAGE.conductivity, SEEPAGE.storage, 1.0, M, sigma)
    reference = Terzaghi(H, cv, M, sigma)
    records = []

    def record(state):
        step = CoupledStep(state.u, state.p, 0)
        settlement = -float(np.mean(state.u[mask, 1]))
        records.append((cv * state.t / H**2, float(coupled.solver.reaction(step, mask)[1]),
                        abs(settlement - float(np.squeeze(reference.settlement(state.t)))) / (sigma * H / M)))

    integrate(CoupledProblemStepping(coupled, H * H / cv, 50), WholeSteps(), [_Every(record)])
    records = np.array(records)
    assert np.allclose(records[:, 1], force, rtol=1e-8)
    assert np.max(records[records[:, 0] >= 0.1, 2]) < 0.02


def test_an_unsaturated_column_consolidates_as_the_finite_volume_reference():
    """The unsaturated column of the `pd-unsaturated-consolidation` example (20 cm at 10 kPa
    suction, van Genuchten s_a = 10 kPa, n = 2, passive air) as a problem: a traction of
    200 kPa on its top, which drains at the initial suction, rollers elsewhere; Richards' flow
    and Bishop's chi = S_r, fixed-stress split, 20 equal steps to 0.4 t_c. Reference: the 1-D
    finite-volume solution of the same equations with the same step times (400 cells).
    Measured, relative to the undrained excess p0: the mean pressure error at most 0.56 %; the
    largest 1.25 % from the third step on (in the first, 11 % at the row next to the drained
    face, where the steep early gradient meets a horizon's smoothing); the settlement within
    1.25 % of the final one."""
    from poromech.porous_media.consolidation import unsaturated_consolidation
    from poromech.porous_media.retention import VanGenuchtenSoil
    from poromech.porous_media.storage import biot_storage
    from poromech.reference.finite_volume import unsaturated_consolidation_column

    height, width, spacing, s0, load = 0.2, 0.06, 0.005, 10.0e3, 200.0e3
    young, storage = 2.0e6, biot_storage(0.4, 2.2e9)
    modulus = young * 0.7 / (1.3 * 0.4)
    soil = VanGenuchtenSoil(10.0e3, 2.0, 0.5, 0.4, 1.0e-12, 1.0e-3, 0.0, storage)
    seepage = Seepage(1.0e-12, storage, 1.0e-3, soil=soil, initial_suction=s0)
    body = ProblemBody(Body(box_grid([0, 0], [width, height], spacing, thickness=1.0), "column"),
                       elastic.law(young_modulus=young, poisson_ratio=0.3))
    definition = ProblemDefinition(
        [body], {"top": Plane((0, height), (0, 1), 0.5 * spacing)},
        [Symmetry(1, 0.0), Symmetry(0, 0.0), Symmetry(0, width, -1), Traction("top", (0, 1), {1: -load}),
         Drained(1, height, pressure=-s0)], seepage=seepage)
    setup = assemble(definition, 3 * spacing)
    coupled = assemble_seepage(setup, seepage)
    cv, p0 = unsaturated_consolidation(soil, s0, storage, 1.0, modulus, load)
    steps, duration = 20, 0.4 * height**2 / cv
    states = []
    integrate(CoupledProblemStepping(coupled, duration, steps), WholeSteps(), [_Every(states.append)])
    times = np.linspace(duration / steps, duration, steps)
    cells = 400
    profiles, settlement = unsaturated_consolidation_column(soil, modulus, 1.0, height, cells, s0, load, times)
    y = setup.model.cloud.positions[: setup.size, 1]
    centres = (np.arange(cells) + 0.5) * height / cells
    top = y > height - spacing
    pressure_error = mean_error = settlement_error = 0.0
    for k, state in enumerate(states, start=1):  # the reference's first row is the undrained state
        p = coupled.pressure(state.p)
        reference = np.interp(height - y, centres, profiles[k])  # drained at the top here, at its base there
        mean_error = max(mean_error, np.mean(np.abs(p - reference)) / abs(p0))
        if k >= 3:  # the first steps' boundary layer at the drained face is a horizon wide
            pressure_error = max(pressure_error, np.max(np.abs(p - reference)) / abs(p0))
        settled = -np.mean(state.u[: setup.size][top, 1])
        settlement_error = max(settlement_error, abs(settled - settlement[k]) / settlement[-1])
    assert mean_error < 0.01 and pressure_error < 0.015 and settlement_error < 0.02
