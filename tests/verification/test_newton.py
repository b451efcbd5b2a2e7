"""Newton-Krylov for quasi-static peridynamics: the analytic consistent tangent of the
correspondence force against central differences (elastic and plastic, 2-D and 3-D,
stabilisation and a pore shift on), Newton against adaptive dynamic relaxation on elastic and
plastic steps, Newton's quadratic rate near the solution, the hand-over of an unfinished step
to ADR, the coarse seed example's load curve against the pinned ADR result, and Newton inside
the fixed-stress split and under a rigid plate."""

import gzip
from pathlib import Path

import numpy as np
import pytest

from poromech.geometry.cloud import box_grid, grid_from_counts
from poromech.geometry.families import build_families
from poromech.materials import drucker_prager_law, elastic_law
from poromech.materials.elastic import moduli_from_young
from poromech.peridynamics.model import CorrespondenceModel
from poromech.peridynamics.newton import NewtonSolver
from poromech.peridynamics.solvers import Problem, QuasiStaticSolver

E, NU = 50e6, 0.3
K, G = moduli_from_young(E, NU)
P_WAVE = K + 4 * G / 3
TANGENT_TOL = 1e-6  # largest entry error relative to the largest entry of the differenced force
REFERENCE = Path(__file__).parents[1] / "examples" / "reference_csv" / "pd-compression-coarse" / "load_curve.csv.gz"


def plastic_law():
    """Non-associated Drucker-Prager (dilatancy below friction: a non-symmetric tangent)."""
    return drucker_prager_law(young_modulus=E, poisson_ratio=NU, friction_angle=30.0, cohesion=20e3, dilatancy_angle=5.0)


def tangent_error(model, u, state, shift, rng, step=1e-6):
    """Largest error of K v against the central difference of the force along v, relative to
    the difference's largest entry."""
    ev = model.evaluate(u, state, shift)
    tangent = model.tangent(ev)
    v = rng.standard_normal(u.shape)
    v *= step / np.max(np.abs(v))
    kv = tangent.apply(v / step)
    plus = model.evaluate(u + v, state, shift).force.copy()
    minus = model.evaluate(u - v, state, shift).force.copy()
    numeric = (plus - minus) / (2 * step)
    return float(np.max(np.abs(numeric - kv)) / np.max(np.abs(numeric)))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("plastic", [False, True], ids=["elastic", "plastic"])
def test_tangent_matches_central_differences(dim, plastic, rng):
    cloud = box_grid([0.0] * dim, [0.1 if dim == 2 else 0.06] * dim, 0.01, thickness=0.01 if dim == 2 else None)
    law = plastic_law() if plastic else elastic_law(young_modulus=E, poisson_ratio=NU)
    model = CorrespondenceModel(cloud, build_families(cloud, 0.03), law, P_WAVE, stabilization=0.1)
    # a finite shear and compression (about 1 %: far past yield for the plastic law) with noise
    grad = np.zeros((dim, dim))
    grad[0, 1], grad[1, 1] = 0.01, -0.005
    u = cloud.positions @ grad.T + rng.normal(0.0, 2e-5, (cloud.size, dim))
    state = np.tile(law.initial_state, (cloud.size, 1))
    ev = model.evaluate(u, state, np.full(cloud.size, 30e3))
    if plastic:
        assert np.mean(ev.status > 0) > 0.9, "the check must cross the yield surface"
    # the plastic force curves strongly: its central difference's truncation error is 3e-6 at a
    # step of 1e-6 m and falls as the step squared (3e-8 at 1e-7, 6e-10 at 1e-8)
    step = 1e-8 if plastic else 1e-6
    assert tangent_error(model, u, state, np.full(cloud.size, 30e3), rng, step) < TANGENT_TOL


def test_tangent_of_the_coarse_seed_specimen_on_cam_clay(rng):
    """The seed's unsaturated Cam-Clay, half of its points on the yield surface, after ADR steps,
    with the suction's pore shift and the platen layers."""
    spec, scn = coarse_specimen()
    prob = spec.problem
    increment = scn.loading.final_axial_strain * spec.height / scn.loading.steps
    adr = QuasiStaticSolver(prob, 1e-4)
    u, state = np.zeros((spec.model.size, 2)), spec.state0.copy()
    for step in range(1, 11):
        res = adr.solve(u, state, step * increment)
        u = res.u
        if step < 10:  # the tangent at step 10's solution, from the state committed before it
            state = res.state
    ev = spec.model.evaluate(u, state, prob.pore_shift)
    assert 0.2 < np.mean(ev.status > 0) < 0.9
    assert tangent_error(spec.model, u, state, prob.pore_shift, rng, step=1e-7) < TANGENT_TOL


def compressed_block(law, nx=12, ny=20, dx=0.01):
    """A plane-strain block between rough platens (fictitious layers two horizons thick)."""
    layers = 6
    cloud = grid_from_counts([0.0, -layers * dx], [dx, dx], [nx, ny + 2 * layers], thickness=0.01)
    y = cloud.positions[:, 1]
    height = ny * dx
    bottom, top = y < 0, y > height
    model = CorrespondenceModel(cloud, build_families(cloud, 3 * dx), law, P_WAVE, stabilization=0.05)
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[bottom | top] = True
    rate = np.zeros((cloud.size, 2))
    rate[top, 1] = -1.0
    prob = Problem(model, constrained, np.zeros((cloud.size, 2)), rate, np.zeros((cloud.size, 2)))
    return prob, np.tile(law.initial_state, (cloud.size, 1)), height


@pytest.mark.parametrize("plastic", [False, True], ids=["elastic", "plastic"])
def test_newton_and_adr_reach_the_same_equilibrium(plastic):
    law = plastic_law() if plastic else elastic_law(young_modulus=E, poisson_ratio=NU)
    prob, state, height = compressed_block(law)
    tol = 1e-8
    newton, adr = NewtonSolver(prob, tol), QuasiStaticSolver(prob, tol, 200_000)
    u_newton = u_adr = np.zeros((prob.model.size, 2))
    for step in (1, 2):  # two steps of 0.5 % axial strain, the second from the first's committed state
        load = step * 0.005 * height
        res_n = newton.solve(u_newton, state, load)
        res_a = adr.solve(u_adr, state, load)
        assert res_n.converged and res_a.converged
        if plastic:
            assert np.mean(law.report(res_n.state, "plastic_shear_strain") > 0) > 0.1
        difference = np.max(np.abs(res_n.u - res_a.u)) / np.max(np.abs(res_a.u))
        # both to 1e-8 of the reactions: measured 5e-9 (elastic) and 1e-8 (plastic) of the largest displacement
        assert difference < 1e-6, f"step {step}: displacements differ by {difference:.2e} of the largest"
        state = res_n.state
        u_newton, u_adr = res_n.u, res_a.u
    assert res_n.iterations < 15


def test_the_bond_preconditioner_is_positive_definite_and_newton_reaches_the_same_equilibrium_with_it():
    from poromech.peridynamics.newton import bond_preconditioner

    prob, state, height = compressed_block(elastic_law(young_modulus=E, poisson_ratio=NU))
    matrix = bond_preconditioner(prob)
    assert abs(matrix - matrix.T).max() < 1e-12 * abs(matrix).max()
    assert np.linalg.eigvalsh(matrix.toarray())[0] > 0
    plain, multigrid = NewtonSolver(prob, 1e-8), NewtonSolver(prob, 1e-8, preconditioning="bond-amg")
    u = [s.solve(np.zeros((prob.model.size, 2)), state, 0.005 * height).u for s in (plain, multigrid)]
    assert np.max(np.abs(u[1] - u[0])) < 1e-6 * np.max(np.abs(u[0]))
    assert multigrid.linear_iterations < plain.linear_iterations


def test_a_step_newton_does_not_finish_goes_to_its_fallback_from_its_last_iterate():
    law = plastic_law()
    prob, state, height = compressed_block(law)
    adr = QuasiStaticSolver(prob, 1e-6, 200_000)
    newton = NewtonSolver(prob, 1e-6, max_iterations=1, fallback=adr)
    res = newton.solve(np.zeros((prob.model.size, 2)), state, 0.01 * height)
    assert res.converged and newton.fallback_steps == 1
    assert adr.fictitious_density > 0  # set from the first solve's state, before Newton yielded it
    alone = QuasiStaticSolver(prob, 1e-6, 200_000).solve(np.zeros((prob.model.size, 2)), state, 0.01 * height)
    assert np.max(np.abs(res.u - alone.u)) < 1e-4 * np.max(np.abs(alone.u))
    assert newton.checkpoint_arrays() == {"fictitious_density": adr.fictitious_density}


def test_newton_converges_quadratically_on_a_plastic_step():
    law = plastic_law()
    prob, state, height = compressed_block(law)
    newton = NewtonSolver(prob, 1e-11, krylov_tolerance=1e-3)
    res = newton.solve(np.zeros((prob.model.size, 2)), state, 0.01 * height)
    assert res.converged
    history = np.array(newton.residual_history)  # relative residual after each iteration
    assert np.mean(law.report(res.state, "plastic_shear_strain") > 0) > 0.2
    # the order log(r_k+1 / r_k) / log(r_k / r_k-1) over the iterations above round-off
    above = history[history > 1e-12]
    orders = np.log(above[2:] / above[1:-1]) / np.log(above[1:-1] / above[:-2])
    assert orders.size >= 3, f"too few iterations to measure a rate: {history}"
    # measured: 2.03, 1.96, 1.96 in the last three iterations (residuals 6e-2 ... 3e-11)
    assert np.all(orders[-3:] > 1.8), f"residual ratios {above[1:] / above[:-1]}, orders {orders}"


def coarse_specimen():
    from poromech.scenarios import loader
    from poromech.scenarios import pd_compression as pc

    scn = loader.load("pd-compression-coarse").model
    return pc.build_specimen(scn), scn


def test_coarse_seed_example_by_newton_matches_the_pinned_adr_curve(tmp_path):
    """pd-compression-coarse by Newton against the ADR curve the example tests pin: within 0.5 %
    at every step (measured: 2.6e-4 at most, at the first step, where ADR stops near its
    tolerance)."""
    from poromech.scenarios import loader
    from poromech.scenarios.run import run_scenario

    scn = loader.load("pd-compression-coarse", ["numerics.solver=newton", "output.frame_every=1000",
                                                "output.snapshot_strains=[0.075]"])
    run_scenario(scn, tmp_path / "out", quiet=True)
    newton = np.genfromtxt(tmp_path / "out" / "load_curve.csv", delimiter=",", names=True)
    with gzip.open(REFERENCE, "rt") as fh:
        adr = np.genfromtxt(fh, delimiter=",", names=True)
    assert np.array_equal(newton["step"], adr["step"])
    stress_n, stress_a = newton["axial_stress_Pa"], adr["axial_stress_Pa"]
    relative = np.abs(stress_n[1:] - stress_a[1:]) / np.abs(stress_a[1:])
    assert np.max(relative) < 5e-3, f"largest difference {np.max(relative):.2e} at step {np.argmax(relative) + 1}"


def test_the_fixed_stress_split_runs_its_mechanics_on_newton_as_on_adr():
    """One coupled load step of pd-coupled-compression (drained sides, fast loading): the split's
    mechanics by Newton give ADR's pressure and displacement, both solved to 1e-8 (measured: 3e-8
    of the largest of each, five split iterations by either)."""
    from poromech.scenarios import loader
    from poromech.scenarios import pd_compression as pc

    scn = loader.load("pd-coupled-compression", ["coupling.drained_faces=['left', 'right']",
                                                 "loading.platen_velocity=0.15"]).model.model_copy(update={"sweep": None})
    spec = pc.build_specimen(scn)
    n, load = spec.model.size, 0.002 * spec.height
    results = {}
    for name, solver in (("adr", QuasiStaticSolver(spec.problem, 1e-8, 200_000)), ("newton", NewtonSolver(spec.problem, 1e-8))):
        splitter = pc.flow_split(scn, spec)
        result, (p, _, iterations) = splitter.solve(solver, spec.problem, np.zeros((n, 2)), spec.state0, load, "test",
                                                    splitter.flow.at_suction(0.0), np.zeros(n), load / 0.15)
        assert result.converged
        results[name] = (result.u, p)
    (u_a, p_a), (u_n, p_n) = results["adr"], results["newton"]
    assert np.max(np.abs(u_n - u_a)) < 1e-5 * np.max(np.abs(u_a))
    assert np.max(np.abs(p_n - p_a)) < 1e-4 * np.max(np.abs(p_a))


def test_the_strip_footing_by_newton_carries_what_it_carries_by_adr(tmp_path):
    """The PD strip footing (symmetry plane, secant-scaled penalty, rigid plate) at 12.5 cm:
    Newton's limit pressure is ADR's within 0.5 % (measured: 0.07 % lower)."""
    import json

    from poromech.cli import main

    pressures = {}
    for solver in ("adr", "newton"):
        out = tmp_path / solver
        assert main(["run", "strip-footing", "--out", str(out), "--quiet", "--set", "sweep.values=[0.125]",
                     "--set", 'method="pd"', "--set", f'numerics.solver="{solver}"']) == 0
        pressures[solver] = json.loads((out / "summary.json").read_text())["late_mean_footing_pressure_Pa"]
    assert pressures["newton"] == pytest.approx(pressures["adr"], rel=5e-3)
