"""The implicit DEM-fluid coupling (``poromech.granular.dem_fluid``): the exact geometry it rests
on, the fluid's forces against Terzaghi's partition, undrained loading against Skempton's B, an
incompressible fluid, and results that do not depend on the fluid step."""

import copy
import math

import numpy as np
import pytest

from poromech.errors import SolverError
from poromech.granular.dem_fluid import disc_area_below, disc_chords, drained_constrained_modulus
from poromech.scenarios.dem_consolidation import FluidSpec, consolidating_column
from poromech.scenarios.dem_oedometer import ContactSpec, PackingSpec

SMALL = PackingSpec(large_count=6, small_count=60, aspect=3.0, seed=2)


@pytest.fixture(scope="module")
def prepared():
    """The small saturated column, packed and relaxed once for the module."""
    return consolidating_column(SMALL, ContactSpec(), FluidSpec(), 2e4, 0.1, None, 0.0)


@pytest.fixture
def column(prepared):
    """A fresh copy of the prepared column with the given fluid: (packing, sim, fluid, servo)."""
    def make(bulk_modulus, permeability, update_every=5):
        _, sim, fluid, servo = copy.deepcopy(prepared)
        fluid.fluid_bulk_modulus, fluid.permeability, servo.update_every = bulk_modulus, permeability, update_every
        return sim.p, sim, fluid, servo
    return make


def test_chords_are_the_height_derivative_of_the_area_below():
    """A disc's chord on a line is minus the derivative of its area below the line with respect
    to its height (what the volume balance linearises), and the area below is exact at the ends."""
    centres, radii = np.array([0.0, 0.3, -0.2]), np.array([0.5, 0.2, 0.4])
    lines = np.array([-0.45, -0.1, 0.05, 0.35, 0.6])
    h = 1e-7
    derivative = (disc_area_below(lines, centres + h, radii) - disc_area_below(lines, centres - h, radii)) / (2 * h)
    assert np.allclose(-derivative, disc_chords(lines, centres, radii), rtol=1e-6, atol=1e-9)
    assert np.allclose(disc_area_below(np.array([10.0]), centres, radii)[:, 0], np.pi * radii**2)
    assert np.allclose(disc_area_below(np.array([-10.0]), centres, radii), 0.0)


def test_fluid_forces_add_up_to_the_bottom_pressure_and_the_mean_pressure(column):
    """For any pressure profile the fluid's forces on the discs sum to the bottom pressure times
    the box's cross-section (exactly: the profile's drops telescope), and their moment over the
    volume is the profile's mean pressure (to the discs' sizes against the cells), which is what
    makes sigma'(contacts) + p equal the applied stress."""
    packing, sim, fluid, _ = column(2.2e9, 1.5e-10)
    area = (packing.walls[1] - packing.walls[0]) * packing.length
    height = packing.walls[3] - packing.walls[2]
    ys = 0.5 * (fluid.faces(packing.walls)[:-1] + fluid.faces(packing.walls)[1:]) - packing.walls[2]
    for profile in (np.cos(0.5 * np.pi * ys / height), 1.0 - (ys / height) ** 2, np.ones_like(ys)):
        fluid.pressure = 1e4 * profile
        forces = fluid.particle_forces(sim)[:, 1]
        assert forces.sum() == pytest.approx(fluid.pressure[0] * area, rel=1e-10)
        moment = np.sum((packing.positions[:, 1] - packing.walls[2]) * forces) / (area * height)
        assert moment == pytest.approx(fluid.mean_pressure(sim), rel=0.03)


def test_undrained_pore_pressure_is_skempton_b_times_the_applied_stress(column):
    """Water, loaded faster than it drains (k = 1e-16 m^2): the pore pressure at the bottom is B
    times the stress added to the packing's own, B = 1 / (1 + n E_oed / K_f) = 1 - 2e-5 with the
    packing's drained secant constrained modulus (a dry copy loaded by the same servo), within
    2 %. (With softer fluids the skeleton takes a share at a fraction of the stress, where its
    secant modulus is another: ``benchmarks/dem_fluid.py``.)"""
    bulk_modulus = 2.2e9
    packing, sim, fluid, servo = column(bulk_modulus, 1e-16)
    area = (packing.walls[1] - packing.walls[0]) * packing.length
    before = sim.wall_force[3] / area  # the packing's own stress, carried by the skeleton
    drained = drained_constrained_modulus(servo, 1000, ContactSpec().damping)
    skempton = 1.0 / (1.0 + (1.0 - packing.solid_fraction) * drained / bulk_modulus)
    servo.advance(3000)
    applied = sim.wall_force[3] / area
    assert applied == pytest.approx(2e4, rel=0.01)
    assert fluid.pressure[0] / (applied - before) == pytest.approx(skempton, rel=0.02)


def test_incompressible_fluid_is_stable_and_carries_the_load(column):
    """K_f = inf (S = 0): the implicit step is a pressure projection; the run stays bounded and the
    undrained bottom pressure carries the applied stress."""
    packing, sim, fluid, servo = column(math.inf, 1e-16)
    area = (packing.walls[1] - packing.walls[0]) * packing.length
    before = sim.wall_force[3] / area
    servo.advance(2000)
    applied = sim.wall_force[3] / area
    assert np.all(np.isfinite(fluid.pressure))
    assert fluid.pressure[0] / (applied - before) == pytest.approx(1.0, rel=0.02)
    assert sim.kinetic_energy() < 1e-3


def test_results_do_not_depend_on_the_fluid_step(column):
    """The same consolidation with 1 and 10 DEM steps per fluid step: the bottom pore pressure and
    the settlement agree within 1 % of the applied stress and of the settlement."""
    runs = {}
    for steps in (1, 10):
        packing, sim, fluid, servo = column(2.2e9, 3e-10, update_every=steps)
        top = packing.walls[3]
        history = []
        for _ in range(10):
            servo.advance(600)
            history.append((fluid.pressure[0], top - packing.walls[3]))
        runs[steps] = np.array(history)
    assert np.max(np.abs(runs[1][:, 0] - runs[10][:, 0])) < 0.01 * 2e4
    assert np.max(np.abs(runs[1][:, 1] - runs[10][:, 1])) < 0.01 * runs[1][-1, 1]


def test_a_diverging_fluid_step_stops_saying_where_and_when(column):
    """A non-finite pressure stops the run as a solver's stop naming the DEM step, the time and
    the cells, instead of pushing NaN forces into the packing."""
    _, sim, fluid, servo = column(2.2e9, 1.5e-10)
    fluid.pressure[3] = np.nan
    with pytest.raises(SolverError, match=r"DEM step 0 \(t = 0 s\).*fluid cell\(s\) \[.*3.*\] of 12"):
        servo.advance(1)
    assert np.all(np.isfinite(sim.external_force))
