"""Coupled peridynamic flow and deformation: the linearised force against the kernel, the
volumetric operator, fixed-stress against monolithic, mass balance, Terzaghi with refinement,
checkpoint and resume."""

import json

import numpy as np
import pytest

from poromech.cli import main
from poromech.io.results import read_csv
from poromech.peridynamics.poroelastic import PoroelasticSolver
from poromech.scenarios import loader
from poromech.verification import observed_order
from poromech.scenarios.pd_consolidation import build_column, reference


def column(*overrides):
    scn = loader.load("pd-consolidation", ["column.spacing=0.01", "column.width=0.04", *overrides]).model
    column = build_column(scn)
    problem, flow, inside, top, modulus = column.problem, column.flow, column.inside, column.top, column.modulus
    return scn, problem, flow, inside, top, modulus


def test_linearised_force_is_the_kernel_and_the_volumetric_operator_is_exact(rng):
    scn, problem, flow, inside, top, modulus = column()
    model = problem.model
    state = np.zeros((model.size, 0))
    solver = PoroelasticSolver(problem, flow, state)
    du = rng.normal(size=(model.size, 2)) * 1e-9
    shift = rng.normal(size=model.size)
    direct = model.evaluate(du, state, shift).force.ravel()
    linear = -solver.stiffness @ du.ravel() + solver.coupling @ shift
    assert np.max(np.abs(direct - linear)) < 1e-6 * np.max(np.abs(direct))
    slope = rng.normal(size=(2, 2)) * 1e-3
    u = model.cloud.positions @ slope.T
    assert np.allclose(solver.volumetric_strain(u), np.trace(slope), rtol=1e-9)


def test_fixed_stress_iteration_converges_to_the_monolithic_step():
    scn, problem, flow, inside, top, modulus = column()
    state = np.zeros((problem.model.size, 0))
    split = PoroelasticSolver(problem, flow, state, strategy="fixed-stress", drained_bulk_modulus=modulus, tolerance=1e-12)
    _march_beside_monolithic(scn, problem, flow, inside, modulus, split, split.max_iterations, state)


def _march_beside_monolithic(scn, problem, flow, inside, modulus, split, max_iterations, state=None):
    """Five steps of ``split`` beside the monolithic solver from the same undrained start: each
    needs more than one and fewer than ``max_iterations`` iterations, and the two end equal."""
    sol, p0, cv = reference(scn, modulus)
    mono = PoroelasticSolver(problem, flow, state)
    start = mono.equilibrium(np.where(inside, p0, 0.0), 1.0)
    u_m, p_m, u_s, p_s = start.u, start.p, start.u, start.p
    dt = 0.01 * scn.column.height**2 / cv
    for _ in range(5):
        m, s = mono.step(u_m, p_m, dt, 1.0), split.step(u_s, p_s, dt, 1.0)
        u_m, p_m, u_s, p_s = m.u, m.p, s.u, s.p
        assert 1 < s.iterations < max_iterations
    assert np.max(np.abs(p_s - p_m)) < 1e-8 * p0
    assert np.max(np.abs(u_s - u_m)) < 1e-8 * np.max(np.abs(u_m))


def test_the_specimens_aitken_fixed_stress_serves_the_column_too():
    """Both members of the fixed-stress family converge to the monolithic step on the column."""
    from poromech.peridynamics.coupling import AitkenFixedStress

    scn, problem, flow, inside, top, modulus = column()
    aitken = PoroelasticSolver(problem, flow, strategy="fixed-stress", drained_bulk_modulus=modulus,
                               iteration=AitkenFixedStress(1e-11, 200))
    _march_beside_monolithic(scn, problem, flow, inside, modulus, aitken, 200)


@pytest.mark.parametrize("drainage", ["base", "base-and-top"])
def test_water_stored_plus_expelled_balances_every_step(drainage):
    """Also with the top drained through the flow's own ghosts beyond it (a flow body larger
    than the skeleton's)."""
    scn, problem, flow, inside, top, modulus = column(f"column.drainage={drainage!r}")
    sol, p0, cv = reference(scn, modulus)
    solver = PoroelasticSolver(problem, flow, np.zeros((problem.model.size, 0)))
    region = np.zeros(flow.model.size, bool)
    region[: inside.size] = inside
    start = solver.equilibrium(np.where(region, p0, 0.0), 1.0)
    u, p = start.u, start.p
    vol = problem.model.cloud.volumes
    storage = scn.fluid.storage()
    dt = 0.002 * scn.column.height**2 / cv
    for _ in range(5):
        new = solver.step(u, p, dt, 1.0)
        stored = np.sum(vol[inside] * (storage * (new.p - p)[: inside.size][inside]
                                       + (solver.volumetric_strain(new.u) - solver.volumetric_strain(u))[inside]))
        expelled = dt * flow.outflow_across(new.p, region)
        assert expelled > 0 and stored < 0
        assert abs(stored + expelled) < 1e-9 * abs(stored)
        u, p = new.u, new.p


def centre_line(positions, mask, axis):
    """Indices of the points of ``mask`` on the middle grid line along ``axis``, in order."""
    across = positions[:, 1 - axis]
    lines = np.unique(across[mask])
    on = np.nonzero(mask & np.isclose(across, lines[len(lines) // 2]))[0]
    return on[np.argsort(positions[on, axis])]


@pytest.mark.parametrize("drainage", ["base", "base-and-top"])
def test_a_load_stepped_on_next_to_drained_faces_gives_the_undrained_pressure_without_oscillation(drainage):
    """The unloaded, drained column loaded within a first step of 1e-4 H^2/c_v (water's
    compressibility): the drained faces are anti-mirror ghosts of the flow (at the free top, of a
    flow body that reaches beyond it), so no point-to-point oscillation starts there. Measured
    max |second difference| 0.027 / 0.037 p0 and the middle 1.0005 / 0.9987 p0; holding the top
    row of points at p = 0 instead gave 3.4 p0 and 0.855 p0."""
    scn = loader.load("pd-consolidation", [f"column.drainage={drainage!r}"]).model
    col = build_column(scn)
    sol, p0, cv = reference(scn, col.modulus)
    solver = PoroelasticSolver(col.problem, col.flow, np.zeros((col.problem.model.size, 0)))
    first = solver.step(np.zeros((col.problem.model.size, 2)), np.zeros(col.flow.model.size), 1e-4 * sol.drainage_path**2 / cv, 1.0)
    line = centre_line(col.problem.model.cloud.positions, col.inside, axis=1)
    p = first.p[line] / p0
    assert np.max(np.abs(np.diff(p, 2))) < 0.06
    assert abs(p[len(p) // 2] - 1.0) < 0.01


def test_consolidation_loaded_in_its_first_step_follows_terzaghi(tmp_path):
    """``load.start = "step"``: within 1.5 % of Terzaghi at every output (measured 0.53 / 0.40 /
    0.27 / 0.52 / 1.02 %, as from the classical undrained start)."""
    summary = json.loads((run(tmp_path, "step", "load.start='step'") / "summary.json").read_text())
    assert max(summary[f"relative_l2_error_Tv={tv:g}"] for tv in (0.05, 0.1, 0.2, 0.5, 1.0)) < 0.015


def test_plate_compressed_block_with_drained_free_sides_follows_its_closed_form():
    """The displacement-controlled Mandel problem (plane strain, 40 cm wide, smooth plates, free
    drained sides; water): Terzaghi across the width from p0 = 2 alpha G eps / M / (S + alpha^2/M).
    A step of zero length gives p0 everywhere; after a first step of 1e-4 a^2/c the middle is at
    p0 within 1 % with no oscillation next to the faces (measured: largest rise toward a face
    0.031 p0, max |second difference| 0.055 p0; with the faces' points held at p = 0 instead,
    1.1 p0 and 1.8 p0); then within 1.5 % of the closed form (measured 0.53 / 0.25 / 1.08 % at
    T = 0.05 / 0.2 / 1)."""
    from poromech.materials import elastic_law
    from poromech.materials.elastic import moduli_from_young
    from poromech.peridynamics.column import plate_block
    from poromech.porous_media.consolidation import plate_compression_consolidation
    from poromech.reference.terzaghi import Terzaghi

    half_width, strain, conductivity, storage = 0.2, 1e-3, 1e-9, 0.4 / 2.2e9
    law = elastic_law(young_modulus=10e6, poisson_ratio=0.3)
    bulk, shear = moduli_from_young(10e6, 0.3)
    modulus = bulk + 4.0 * shear / 3.0
    block = plate_block(half_width=half_width, height=0.03, spacing=0.005, law=law, strain=strain,
                        conductivity=conductivity, storage=storage)
    solver = PoroelasticSolver(block.problem, block.flow, np.zeros((block.problem.model.size, 0)))
    c, p0 = plate_compression_consolidation(conductivity, storage, 1.0, shear, modulus, strain)
    # zero length: p0 everywhere (measured to 1.8e-6; with held faces, on a 20 cm block, -1.5 to 3.1 p0)
    undrained = solver.undrained_start(1.0).p[block.flow_inside]
    assert np.max(np.abs(undrained / p0 - 1.0)) < 1e-5
    closed_form = Terzaghi(2.0 * half_width, c, modulus, p0, drainage="two-sided")
    t_c = half_width**2 / c
    positions = block.flow.model.cloud.positions
    line = centre_line(positions, block.flow_inside, axis=0)
    u, p, t, dt = np.zeros((block.problem.model.size, 2)), np.zeros(block.flow.model.size), 0.0, 1e-4 * t_c
    for factor in (1e-4, 0.05, 0.2, 1.0):
        while t < factor * t_c * (1 - 1e-12):
            size = min(dt, factor * t_c - t)
            step = solver.step(u, p, size, 1.0)
            u, p, t, dt = step.u, step.p, t + size, min(1.05 * dt, 0.002 * t_c)
        if factor == 1e-4:
            profile = p[line] / p0
            toward_face = profile[len(profile) // 2:]
            assert abs(profile[len(profile) // 2] - 1.0) < 0.01
            assert np.max(np.diff(toward_face)) < 0.05 and np.max(np.abs(np.diff(profile, 2))) < 0.08
        else:
            inside = block.flow_inside
            exact = closed_form.pore_pressure(positions[inside, 0] + half_width, t)
            assert np.linalg.norm(p[inside] - exact) / np.linalg.norm(exact) < 0.015


def run(tmp_path, name, *overrides, status=0):
    out = tmp_path / name
    args = ["run", "pd-consolidation", "--out", str(out), "--quiet"]
    for item in overrides:
        args += ["--set", item]
    assert main(args) == status
    return out


def test_terzaghi_within_two_percent_and_converging_under_refinement(tmp_path):
    fine = json.loads((run(tmp_path, "fine") / "summary.json").read_text())
    coarse = json.loads((run(tmp_path, "coarse", "column.spacing=0.01", "column.width=0.04") / "summary.json").read_text())
    keys = [f"relative_l2_error_Tv={tv:g}" for tv in (0.05, 0.1, 0.2, 0.5, 1.0)]
    assert max(fine[k] for k in keys) < 0.02
    # at least first order from dx = 1 to 0.5 cm (measured 1.57 / 1.45 / 1.58 / 1.19 / 1.04)
    assert all(observed_order([0.01, 0.005], [coarse[k], fine[k]]) > 1.0 for k in keys)
    curve = read_csv(tmp_path / "fine" / "settlement.csv")
    later = curve["time_factor"] >= 0.05
    assert np.allclose(curve["settlement_m"][later], curve["settlement_reference_m"][later], rtol=0.03)
    assert (tmp_path / "fine" / "figures" / "consolidation.png").exists()


def crash_at_step(monkeypatch, step: int):
    """Make the coupled solver die (a SolverError, as a diverged run) at its ``step``-th call;
    returns the function that restores it."""
    from poromech.errors import SolverError

    original = PoroelasticSolver.step
    calls = {"n": 0}

    def dying_step(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == step:
            raise SolverError("simulated crash")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(PoroelasticSolver, "step", dying_step)
    return lambda: monkeypatch.setattr(PoroelasticSolver, "step", original)


FAST_COLUMN = ["column.spacing=0.01", "column.width=0.04", "time_factors=[0.05, 0.1, 0.2]"]


def interrupted_column(tmp_path, monkeypatch, name):
    """A column run killed between the checkpoint of T_v = 0.1 and T_v = 0.2 (about 140 steps)."""
    restore = crash_at_step(monkeypatch, 120)
    out = run(tmp_path, name, *FAST_COLUMN, status=3)
    restore()
    assert (out / "checkpoints" / "column.npz").exists()
    return out


def test_resume_after_a_crash_gives_the_same_isochrones(tmp_path, monkeypatch):
    reference_dir = run(tmp_path, "reference", *FAST_COLUMN)
    out = interrupted_column(tmp_path, monkeypatch, "interrupted")
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert (out / "isochrones.csv").read_text() == (reference_dir / "isochrones.csv").read_text()
    assert (out / "settlement.csv").read_text() == (reference_dir / "settlement.csv").read_text()
    # the frame series of the resumed run lists every output time, as the uninterrupted one
    assert (out / "fields" / "series.pvd").read_text() == (reference_dir / "fields" / "series.pvd").read_text()
    assert sorted(p.name for p in (out / "fields").glob("*.vtu")) == sorted(p.name for p in (reference_dir / "fields").glob("*.vtu"))


def test_resume_refuses_an_edited_scenario_and_a_damaged_checkpoint(tmp_path, monkeypatch, capsys):
    out = interrupted_column(tmp_path, monkeypatch, "edited")
    toml = out / "scenario.toml"
    toml.write_text(toml.read_text().replace("stress = 10000.0", "stress = 20000.0"))
    capsys.readouterr()
    assert main(["run", "--resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "column.npz was written for another scenario.toml" in err and "Traceback" not in err
    assert (out / "checkpoints" / "column.npz").exists()  # nothing lost

    out = interrupted_column(tmp_path, monkeypatch, "damaged")
    (out / "checkpoints" / "column.npz").write_bytes(np.random.default_rng(0).bytes(2000))
    capsys.readouterr()
    assert main(["run", "--resume", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "column.npz: not a readable checkpoint" in err and "pickle" not in err and len(err.strip().splitlines()) == 1


def test_resume_without_a_checkpoint_says_so_and_runs_from_the_start(tmp_path, monkeypatch, capsys):
    out = interrupted_column(tmp_path, monkeypatch, "lost")
    (out / "checkpoints" / "column.npz").unlink()
    capsys.readouterr()
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert "has no checkpoint yet; the run starts from the beginning" in capsys.readouterr().err
    assert (out / "summary.json").exists()


@pytest.mark.slow
@pytest.mark.xdist_group("second")  # the longest tests of the first worker (tests/conftest.py)
def test_active_air_run_resumes_to_the_same_isochrones(tmp_path, monkeypatch):
    """The (N, 2) pressures of active air go through the checkpoint and back."""
    args = ["--quiet", "--set", "column.spacing=0.01", "--set", "column.width=0.04", "--set", "time_factors=[0.0002, 0.001, 0.002]",
            "--set", "unsaturated.reference_cells=50"]
    assert main(["run", "pd-active-air-consolidation", "--out", str(tmp_path / "reference"), *args]) == 0
    restore = crash_at_step(monkeypatch, 88)  # after the checkpoint at T_v = 0.001 (about 81 steps), before 0.002 (about 95)
    out = tmp_path / "interrupted"
    assert main(["run", "pd-active-air-consolidation", "--out", str(out), *args]) == 3
    assert (out / "checkpoints" / "column.npz").exists()
    restore()
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert (out / "isochrones.csv").read_text() == (tmp_path / "reference" / "isochrones.csv").read_text()


@pytest.mark.parametrize("override, message", [
    ("fluid.permeability=-1e-12", "fluid.permeability = -1e-12"),
    ("column.height=0.203", "not a whole number of spacing"),
    ("numerics.strategy='sequential'", "numerics.strategy"),
])
def test_bad_coupled_scenarios_are_rejected(override, message):
    with pytest.raises(loader.ScenarioError, match=message):
        loader.load("pd-consolidation", [override])


def test_richards_reference_converges_under_refinement():
    """The finite-volume reference against itself on a 16x finer grid: first order, as its
    half-cell Dirichlet face makes it."""
    from poromech.porous_media.retention import VanGenuchtenSoil
    from poromech.reference.finite_volume import richards_column

    soil = VanGenuchtenSoil(10e3, 2.0, 0.5, 0.4, 1e-12)
    kwargs = dict(time_step_start=1e-3, growth=1.05, time_step_max=2.0)
    fine = richards_column(soil, 0.2, 1600, 5e3, 30e3, [200.0], **kwargs)[200.0]
    x_fine = (np.arange(1600) + 0.5) * 0.2 / 1600
    errors = []
    for cells in (25, 50, 100):
        coarse = richards_column(soil, 0.2, cells, 5e3, 30e3, [200.0], **kwargs)[200.0]
        x = (np.arange(cells) + 0.5) * 0.2 / cells
        errors.append(np.max(np.abs(coarse - np.interp(x, x_fine, fine))))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > 0.8) and observed_order([1 / 25, 1 / 50, 1 / 100], errors) > 0.8
    assert errors[-1] < 0.02 * 25e3


@pytest.mark.slow
def test_pd_unsaturated_drying_follows_the_reference_and_improves_with_the_horizon(tmp_path):
    out = tmp_path / "fine"
    assert main(["run", "pd-unsaturated-drying", "--out", str(out), "--quiet", "--set", "numerics.reference_cells=400"]) == 0
    fine = json.loads((out / "summary.json").read_text())
    coarse_dir = tmp_path / "coarse"
    assert main(["run", "pd-unsaturated-drying", "--out", str(coarse_dir), "--quiet", "--set", "numerics.reference_cells=400",
                 "--set", "column.spacing=0.01"]) == 0
    coarse = json.loads((coarse_dir / "summary.json").read_text())
    # each bond's conductivity the mean over its pressures (path mean), bond-based operator:
    # measured 2.5 / 0.62 / 0.12 % at dx = 0.5 cm (delta = 1 cm), 8.2 / 2.2 / 0.45 % at 1 cm;
    # the arithmetic pair mean blended with the correspondence operator gave 22 / 13 / 7 %
    for t in (50, 200, 1000):
        key = f"relative_l2_error_t={t}"
        assert fine[key] < 0.05
        assert observed_order([0.01, 0.005], [coarse[key], fine[key]]) > 1.4  # measured 1.7 / 1.8 / 1.9
    profiles = read_csv(out / "profiles.csv")
    assert np.all(np.diff(profiles["suction_Pa"][profiles["time_s"] == 1000.0]) < 0)  # drier toward x = 0


def test_hydrostatic_columns_stay_at_rest_under_gravity():
    """With the elevation head the flow acts on p + rho_w g z: a hydrostatic column (the
    potential uniform, a water table at the held base, the top a no-flux mirror that copies the
    potential) does not move, in the Richards solver and in the saturated storage solver; the
    finite-volume reference drains to the same state; the coupled solvers refuse gravity."""
    from poromech.reference.finite_volume import richards_column
    from poromech.peridynamics.flow import FlowSolver
    from poromech.peridynamics.coupling import FixedStressFlow
    from poromech.scenarios.pd_unsaturated_flow import build

    scn = loader.load("pd-unsaturated-drainage").model
    solver, inside = build(scn)
    flow = solver.flow
    gamma, x = scn.soil.water_unit_weight, flow.model.cloud.positions[:, 0]
    rest = flow.complete(-gamma * x)  # s = rho_w g x above the table
    p = rest.copy()
    for _ in range(3):
        p, _ = solver.step(p, 50.0)
    assert np.max(np.abs(p - rest)[inside]) < 1e-6 * gamma * scn.column.length
    saturated = FlowSolver(flow.model, np.full(flow.model.size, 1e-8), np.full(flow.model.size, 1e-9), flow.fixed, 0.0,
                           flow.ghosts, flow.partners, flow.signs, 0.3, elevation_head=gamma * x)
    q = saturated.complete(-gamma * x)
    for _ in range(3):
        q = saturated.step(q, 10.0)
    assert np.max(np.abs(q - rest)[inside]) < 1e-6 * gamma * scn.column.length
    assert np.max(np.abs(saturated.flux(q)[inside])) < 1e-12 * 1e-8 * gamma
    soil = scn.soil.build()
    late = richards_column(soil, 0.5, 50, 500.0, 0.0, [1e6], time_step_start=1e-3, growth=1.1, time_step_max=1e3,
                           unit_weight=gamma)[1e6]
    assert np.max(np.abs(late - gamma * (np.arange(50) + 0.5) * 0.01)) < 0.1  # [Pa]
    with pytest.raises(ValueError, match="neglects gravity"):
        FixedStressFlow(saturated, 1.0, 1e7)


@pytest.mark.slow
def test_pd_gravity_drainage_follows_the_reference_and_converges(tmp_path):
    summaries = {}
    for name, spacing in (("fine", 0.01), ("coarse", 0.02)):
        out = tmp_path / name
        assert main(["run", "pd-unsaturated-drainage", "--out", str(out), "--quiet", "--set", f"column.spacing={spacing}",
                     "--set", "numerics.reference_cells=200"]) == 0
        summaries[name] = json.loads((out / "summary.json").read_text())
    # measured 0.19 / 0.097 / 0.037 % at dx = 1 cm, 0.69 / 0.35 / 0.14 % at 2 cm (delta = 2 dx)
    for t in (100, 1000, 10000):
        key = f"relative_l2_error_t={t}"
        assert summaries["fine"][key] < 0.005
        assert observed_order([0.02, 0.01], [summaries["coarse"][key], summaries["fine"][key]]) > 1.8  # measured about 2


def test_coupled_column_with_prescribed_inflow_reaches_the_darcy_pressure():
    scn, problem, flow, inside, top, modulus = column()
    y = problem.model.cloud.positions[:, 1]
    c = scn.fluid.permeability / scn.fluid.fluid_viscosity
    q, area = 1e-7, scn.column.width * scn.column.thickness
    flow.set_face_flux(top, q, area)
    solver = PoroelasticSolver(problem, flow, np.zeros((problem.model.size, 0)))
    u, p = np.zeros((problem.model.size, 2)), np.zeros(problem.model.size)
    for _ in range(3):
        step = solver.step(u, p, 1e6, 1.0)
        u, p = step.u, step.p
    below = inside & (y < scn.column.height - 2 * problem.model.families.horizon)
    assert np.allclose(p[below], q / c * y[below], atol=0.005 * q / c * scn.column.height)


def test_two_sided_drainage_follows_terzaghi_and_converges(tmp_path):
    """Drained base and top (the top plane by the flow's own anti-mirror ghosts above the free
    surface)."""
    fine = json.loads((run(tmp_path, "fine", "column.drainage='base-and-top'") / "summary.json").read_text())
    coarse = json.loads((run(tmp_path, "coarse", "column.drainage='base-and-top'", "column.spacing=0.01",
                             "column.width=0.04") / "summary.json").read_text())
    keys = [f"relative_l2_error_Tv={tv:g}" for tv in (0.05, 0.1, 0.2, 0.5, 1.0)]
    # measured 1.6 / 1.0 / 0.64 / 1.3 / 2.5 % at dx = 0.5 cm, 9.8 / 4.7 / 2.4 / 4.3 / 8.4 % at 1 cm (with the
    # top row held at p = 0 instead: 3.4 / 2.6 / 2.3 / 2.4 / 2.6 %, converging at 1.4-1.8)
    assert max(fine[k] for k in keys) < 0.03
    assert all(observed_order([0.01, 0.005], [coarse[k], fine[k]]) > 1.6 for k in keys)  # measured 1.7-2.6


def test_unsaturated_consolidation_reference_converges_and_is_terzaghi_when_linear():
    """The 1-D finite-volume reference of the coupled unsaturated column: second order under
    refinement, and for a tiny load (linear regime) Terzaghi's solution with the coefficients
    linearised about s_0 (the remaining 0.2-0.6 % is backward Euler's time error)."""
    from poromech.porous_media.retention import VanGenuchtenSoil
    from poromech.reference.finite_volume import unsaturated_consolidation_column
    from poromech.reference.terzaghi import Terzaghi

    soil = VanGenuchtenSoil(10e3, 2.0, 0.5, 0.4, 1e-12, 1e-3, 0.0, 0.4 / 2.2e9)
    modulus, s0, height = 2.69e6, 10e3, 0.2
    sat, cap = float(soil.saturation(s0)), float(soil.capacity(s0))
    dshift = sat - cap / soil.porosity * s0
    load = 10.0
    cv = float(soil.conductivity(s0)) / (cap + soil.storage + sat * dshift / modulus)
    p0 = sat * load / (modulus * (cap + soil.storage) + sat * dshift)
    t_c = height**2 / cv
    times = np.cumsum(np.minimum(1e-5 * 1.05 ** np.arange(2000), 0.002)) * t_c
    times = times[times <= 1.0 * t_c]
    profiles, _ = unsaturated_consolidation_column(soil, modulus, 1.0, height, 200, s0, load, times)
    y = (np.arange(200) + 0.5) * height / 200
    assert profiles[0, 0] + s0 == pytest.approx(p0, rel=1e-4)
    terzaghi = Terzaghi(height, cv, modulus, p0)
    for k in (int(np.searchsorted(times, 0.05 * t_c)), len(times)):
        ref = terzaghi.pore_pressure(y, times[k - 1])
        assert np.linalg.norm(profiles[k] + s0 - ref) / np.linalg.norm(ref) < 0.01
    # strongly nonlinear load (the excess is 40 % of s_0): refinement against 400 cells
    errors = []
    fine, _ = unsaturated_consolidation_column(soil, modulus, 1.0, height, 400, s0, 200e3, times[:200])
    for cells in (50, 100):
        coarse, _ = unsaturated_consolidation_column(soil, modulus, 1.0, height, cells, s0, 200e3, times[:200])
        errors.append(np.max(np.abs(coarse[-1] - fine[-1].reshape(cells, -1).mean(axis=1))))
    assert observed_order([1 / 50, 1 / 100], errors) > 1.8  # second order: measured 4.2x per halving (2.07)


@pytest.mark.slow
def test_pd_unsaturated_consolidation_follows_the_reference_and_converges(tmp_path):
    fine_dir, coarse_dir = tmp_path / "fine", tmp_path / "coarse"
    assert main(["run", "pd-unsaturated-consolidation", "--out", str(fine_dir), "--quiet"]) == 0
    assert main(["run", "pd-unsaturated-consolidation", "--out", str(coarse_dir), "--quiet", "--set", "column.spacing=0.01",
                 "--set", "column.width=0.04"]) == 0
    fine = json.loads((fine_dir / "summary.json").read_text())
    coarse = json.loads((coarse_dir / "summary.json").read_text())
    keys = [f"relative_l2_error_Tv={tv:g}" for tv in (0.05, 0.2, 1.0)]
    # measured 0.35 / 0.16 / 0.39 % at dx = 0.5 cm and 1.6 / 0.71 / 1.4 % at 1 cm
    assert max(fine[k] for k in keys) < 0.006
    assert all(observed_order([0.01, 0.005], [coarse[k], fine[k]]) > 1.7 for k in keys)  # measured 2.2 / 2.2 / 1.9
    assert fine["settlement_relative_error_end"] < 1e-4
    assert fine["fixed_stress_iterations"] > fine["steps"]  # the split iterates
    fields = sorted((fine_dir / "fields").glob("*.vtu"))
    assert fields and "degree_of_saturation" in fields[-1].read_text(errors="ignore")


def test_adaptive_steps_hold_the_global_error_to_the_tolerance():
    """The controller on backward Euler for y' = -y to t = 5: the global error falls with the
    tolerance about in proportion, and every step's estimated ratio respects it."""
    from poromech.stepping import TimeStepControl

    results = {}
    for tol in (1e-2, 1e-3):
        control = TimeStepControl("adaptive", 1e-4, 10.0, 1.0, tol)
        t, y, steps = 0.0, 1.0, 0
        while t < 5.0 * (1 - 1e-12):
            dt = min(control.dt, 5.0 - t)
            y_new = y / (1.0 + dt)
            if control.accept(dt, np.array([y_new - y])):
                t, y, steps = t + dt, y_new, steps + 1
        results[tol] = (abs(y / np.exp(-5.0) - 1.0), steps)
    (err_loose, steps_loose), (err_tight, steps_tight) = results[1e-2], results[1e-3]
    assert err_tight < err_loose / 5.0
    assert err_loose < 5 * 1e-2 * 5.0  # about tolerance x number of e-folds
    assert steps_tight > steps_loose


def test_adaptive_consolidation_lands_on_the_output_times(tmp_path):
    coarse = ["column.spacing=0.01", "column.width=0.04"]
    out = run(tmp_path, "adaptive", *coarse, "numerics.time_stepping='adaptive'", "numerics.time_step_max=0.2",
              "numerics.error_tolerance=1e-2")
    summary = json.loads((out / "summary.json").read_text())
    geometric = json.loads((run(tmp_path, "geometric", *coarse) / "summary.json").read_text())
    iso = read_csv(out / "isochrones.csv")
    assert sorted(set(iso["time_factor"])) == [0.05, 0.1, 0.2, 0.5, 1.0]
    assert summary["relative_l2_error_Tv=1"] < 0.05
    curve = read_csv(out / "settlement.csv")
    assert len(curve["time_s"]) == summary["steps"] < geometric["steps"]


def test_constant_small_steps_stay_stable():
    """Backward Euler held at one small step (where a weakly stabilised skeleton, G_s = 0.005,
    made the undrained storage S + V K^-1 C indefinite and the pressure grow 200-fold per step
    within 15 steps on this column): the pressure stays bounded and decays. The largest
    pressure measured is 1.004 p0 (1.29 p0 while the mechanics still saw the flow's anti-mirror
    ghost pressures below the drained base)."""
    scn, problem, flow, inside, top, modulus = column()
    sol, p0, cv = reference(scn, modulus)
    solver = PoroelasticSolver(problem, flow, np.zeros((problem.model.size, 0)))
    start = solver.equilibrium(np.where(inside, p0, 0.0), 1.0)
    u, p = start.u, start.p
    dt = 3e-4 * scn.column.height**2 / cv
    peaks = []
    for _ in range(60):
        step = solver.step(u, p, dt, 1.0)
        u, p = step.u, step.p
        peaks.append(np.max(np.abs(p[inside])))
    assert max(peaks) < 1.05 * p0
    assert np.all(np.diff(peaks[5:]) <= 1e-9 * p0)


@pytest.mark.parametrize("override, message", [
    ("column.drainage='base-and-top'", "column.drainage = 'base-and-top'"),
    ("numerics.strategy='monolithic'", "numerics.strategy = 'monolithic'"),
    ("unsaturated.n=0.8", "unsaturated.n = 0.8"),
    ("unsaturated.air='trapped'", "unsaturated.air = 'trapped'"),
    ("unsaturated.air_viscosity=-1e-5", "unsaturated.air_viscosity = -1e-05"),
    ("load.start='equilibrium'", "load.start = 'equilibrium'"),
])
def test_bad_unsaturated_columns_name_the_key(override, message):
    with pytest.raises(loader.ScenarioError, match=message):
        loader.load("pd-unsaturated-consolidation", [override])


def active_air_column(*overrides):
    """The active-air example's column at dx = 1 cm, with incompressible water (Hilf's case)."""
    scn = loader.load("pd-active-air-consolidation", ["column.spacing=0.01", "column.width=0.04", *overrides]).model
    column = build_column(scn)
    return scn, column.problem, column.flow, column.inside, column.modulus


def test_two_phase_reference_starts_as_hilf_and_converges_under_refinement():
    """The 1-D two-phase reference: its undrained step is Hilf's closed form (water volume
    kept, Boyle's law for the air), and its profiles converge under refinement."""
    from poromech.reference.hilf import hilf_undrained_compression
    from poromech.reference.finite_volume import two_phase_consolidation_column

    scn, problem, flow, inside, modulus = active_air_column("fluid.fluid_bulk_modulus=1e20")
    soil, air, s0, load = scn.soil(), scn.unsaturated.pore_air(), scn.unsaturated.initial_suction, scn.load.stress
    p_w, p_a, eps = hilf_undrained_compression(soil, air, modulus, load, s0)
    assert p_a > 0.3 * load and p_w + s0 > p_a  # the trapped air carries a third of the load; the suction drops
    pw, pa, settle = two_phase_consolidation_column(soil, air, modulus, 1.0, 0.2, 50, s0, load, [])
    assert np.allclose(pw[0], p_w, rtol=1e-10) and np.allclose(pa[0], p_a, rtol=1e-10)
    assert settle[0] == pytest.approx(-eps * 0.2, rel=1e-10)
    t_c = 0.2**2 / reference(scn, modulus)[2]
    times = np.cumsum(1e-6 * 1.1 ** np.arange(60)) * t_c  # to T_v = 3.3e-3: the air escapes
    fine_w, fine_a, _ = two_phase_consolidation_column(soil, air, modulus, 1.0, 0.2, 400, s0, load, times)
    errors = []
    for cells in (50, 100):
        w, a, _ = two_phase_consolidation_column(soil, air, modulus, 1.0, 0.2, cells, s0, load, times)
        errors.append([np.sqrt(np.mean((x[k] - ref[k].reshape(cells, -1).mean(axis=1)) ** 2))
                       for k in (40, 60) for x, ref in ((w, fine_w), (a, fine_a))])
    # RMS errors of p_w and p_a at T_v = 4.4e-4 and 3.0e-3: measured 3.3x, 2.9x, 4.8x, 3.2x per
    # halving (at earlier times the air's boundary layer is still thinner than a coarse cell)
    assert all(observed_order([1 / 50, 1 / 100], pair) > 1.14 for pair in zip(errors[0], errors[1]))


def test_pd_active_air_undrained_start_is_hilf():
    from poromech.reference.hilf import hilf_undrained_compression
    from poromech.scenarios.pd_consolidation import air_flow

    scn, problem, flow, inside, modulus = active_air_column("fluid.fluid_bulk_modulus=1e20")
    soil, air, s0 = scn.soil(), scn.unsaturated.pore_air(), scn.unsaturated.initial_suction
    n = problem.model.size
    initial = np.column_stack([np.full(n, -s0), np.zeros(n)])
    solver = PoroelasticSolver(problem, flow, np.zeros((n, 0)), strategy="fixed-stress", drained_bulk_modulus=modulus,
                               tolerance=1e-12, soil=soil, initial_pressure=initial, air=air, air_flow=air_flow(scn, flow))
    start = solver.undrained_start(1.0, initial)
    p_w, p_a, eps = hilf_undrained_compression(soil, air, modulus, scn.load.stress, s0)
    # uniform through the column, next to the drained base too (measured 8e-8)
    assert np.allclose(start.p[inside, 0], p_w, rtol=1e-6) and np.allclose(start.p[inside, 1], p_a, rtol=1e-6)
    assert np.allclose(solver.volumetric_strain(start.u)[inside], eps, rtol=1e-6)


def test_two_phase_flow_conserves_water_and_air():
    """A sealed body (no held points, no ghosts) under a non-uniform volume change: at the
    converged split (24 iterations to 1e-8 Pa) the water and the air each balance to round-off."""
    from poromech.peridynamics.flow import FlowSolver
    from poromech.peridynamics.coupling import TwoPhaseFixedStressFlow

    scn, problem, flow, inside, modulus = active_air_column()
    soil, air, s0 = scn.soil(), scn.unsaturated.pore_air(), scn.unsaturated.initial_suction
    model = problem.model
    n = model.size
    sealed = [FlowSolver(model, np.ones(n), np.ones(n), np.zeros(n, bool)) for _ in range(2)]
    split = TwoPhaseFixedStressFlow(*sealed, 1.0, modulus, soil, air)
    y = model.cloud.positions[:, 1]
    eps = -0.02 * (y - y.min()) / np.ptp(y)  # compressed at the top, not at the bottom
    p_n = np.column_stack([np.full(n, -s0), np.zeros(n)])
    p = p_n.copy()
    dt = 0.05 * 0.2**2 / reference(scn, modulus)[2]
    for _ in range(100):
        p_next = split.solve(p_n, p, np.zeros(n), eps, dt)
        change = np.max(np.abs(p_next - p))
        p = p_next
        if change < 1e-12 * s0:
            break
    assert change < 1e-12 * s0
    vol = model.cloud.volumes
    sat = split.saturation(p)
    (water, gas), (water_n, gas_n) = split.contents(p), split.contents(p_n)
    rho = air.density_ratio(p[:, 1])
    for gain, coupling in ((water - water_n, sat * eps), (gas - gas_n, (1.0 - sat) * rho * eps)):
        terms = vol * (gain + coupling)  # what each point took in through its bonds
        assert np.abs(terms).sum() > 0.1 * np.abs(vol * coupling).sum()  # the fluid moved between points
        assert abs(terms.sum()) < 1e-11 * np.abs(vol * coupling).sum()  # and none was lost (measured 3e-13, 7e-13)


def test_the_two_phase_system_stacks_its_blocks_as_scipy_does():
    """The water and air operators on the two-phase system's diagonal, stacked from their CSR
    arrays, are SciPy's block_diag of them, entry for entry and with sorted indices."""
    import scipy.sparse as sp

    from poromech.peridynamics.coupling import _diagonal_blocks

    upper = sp.random(40, 40, density=0.1, random_state=1, format="csr")
    lower = sp.random(40, 40, density=0.2, random_state=2, format="csr")
    stacked = _diagonal_blocks(upper, lower)
    assert stacked.shape == (80, 80) and stacked.has_sorted_indices
    assert (stacked != sp.block_diag([upper, lower], format="csr")).nnz == 0


@pytest.mark.slow
@pytest.mark.xdist_group("second")  # the longest tests of the first worker (tests/conftest.py)
def test_pd_active_air_consolidation_follows_the_reference_and_converges(tmp_path):
    """Two-stage consolidation with active air (the air escapes first): PD against the 1-D
    two-phase reference, at dx = 0.5 and 1 cm, to T_v = 0.05."""
    results = {}
    for name, extra in (("fine", []), ("coarse", ["column.spacing=0.01", "column.width=0.04"])):
        args = ["run", "pd-active-air-consolidation", "--out", str(tmp_path / name), "--quiet",
                "--set", "time_factors=[0.0002, 0.002, 0.05]"]
        for item in extra:
            args += ["--set", item]
        assert main(args) == 0
        results[name] = json.loads((tmp_path / name / "summary.json").read_text())
    fine, coarse = results["fine"], results["coarse"]
    water = [f"relative_l2_error_Tv={tv:g}" for tv in (0.0002, 0.002, 0.05)]
    gas = [f"air_error_over_undrained_Tv={tv:g}" for tv in (0.0002, 0.002)]
    assert fine["initial_pore_air_pressure_Pa"] > 0.3 * 200e3  # the load compresses the air
    assert max(fine[k] for k in water) < 0.08 and max(fine[k] for k in gas) < 0.01
    # at least first order (measured 1.86 / 1.16 / 2.18 for the water, 1.63 for the air at T_v = 2e-4)
    assert all(observed_order([0.01, 0.005], [coarse[k], fine[k]]) > 1.0 for k in water + gas)
