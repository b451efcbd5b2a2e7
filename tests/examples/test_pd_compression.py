"""The peridynamic compression scenario: result contract, equilibrium of the initial state,
checkpoint and resume, failure messages, and the seed 000 trends on a coarse 2-D cloud."""

import json

import meshio
import numpy as np
import pytest

from poromech.cli import DEFAULT_EXAMPLE, main
from poromech.io.results import read_csv
from poromech.scenarios import loader

# a small, fast variant of the coarse example
FAST = ["specimen.spacing=0.01", "specimen.horizon=0.03", "loading.steps=12", "output.frame_every=4", "output.checkpoint_every=4"]


def run(tmp_path, name, *overrides, status=0):
    args = ["run", "pd-compression-coarse", "--out", str(tmp_path / name), "--quiet"]
    for item in overrides:
        args += ["--set", item]
    assert main(args) == status
    return tmp_path / name


def test_default_example_is_the_seed_specimen():
    scenario = loader.load(DEFAULT_EXAMPLE).model
    assert scenario.kind == "pd-compression"
    sp = scenario.specimen
    assert (sp.width, sp.height, sp.thickness, sp.spacing, sp.horizon) == (0.10, 0.20, 0.024, 0.004, 0.012)
    assert scenario.sweep.values == [20e3, 30e3, 40e3]
    from poromech.scenarios.pd_compression import build_specimen

    spec = build_specimen(scenario.model_copy(update={"sweep": None}))
    assert int(spec.inside.sum()) == 7500  # 25 x 50 x 6, as in seed 000


def test_result_contract(tmp_path):
    out = run(tmp_path, "fast", *FAST)
    curve = read_csv(out / "load_curve.csv")
    assert {"step", "time_s", "axial_strain", "axial_stress_Pa", "platen_force_N", "iterations"} <= set(curve)
    # the initial state is in equilibrium with the confining pressure: the platen carries it
    assert curve["axial_stress_Pa"][0] == pytest.approx(100e3, rel=1e-9)
    assert curve["axial_strain"][-1] == pytest.approx(0.075)
    assert np.allclose(curve["time_s"], curve["axial_strain"] * 0.2 / 1.5e-4)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("peak_axial_stress_Pa", "axial_strain_at_peak", "points", "bonds", "total_iterations"):
        assert key in summary
    pvd = (out / "fields" / "single" / "series.pvd").read_text()
    frames = sorted((out / "fields" / "single").glob("*.vtu"))
    assert frames and all(f.name in pvd for f in frames)
    mesh = meshio.read(frames[-1])
    for name in ("displacement_m", "specific_volume", "plastic_volumetric_strain",
                 "effective_preconsolidation_pressure_Pa", "plastic_shear_strain"):
        assert name in mesh.point_data
    for name in ("load_curve", "specific_volume", "plastic_shear_strain"):
        assert (out / "figures" / f"{name}.png").exists()
    assert not (out / "checkpoints" / "single.npz").exists()  # removed once complete


@pytest.mark.parametrize("solver", ["adr", "newton"])
def test_resume_continues_to_the_same_result(tmp_path, monkeypatch, solver):
    reference = run(tmp_path, "reference", *FAST, f"numerics.solver={solver!r}".replace("'", '"'))
    from poromech.errors import SolverError
    from poromech.peridynamics import newton, solvers

    solver_class = newton.NewtonSolver if solver == "newton" else solvers.QuasiStaticSolver
    original = solver_class.solve
    calls = {"n": 0}

    def dying_solve(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 7:  # after the checkpoint of step 4
            raise SolverError("simulated crash")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(solver_class, "solve", dying_solve)
    out = run(tmp_path, "interrupted", *FAST, f"numerics.solver={solver!r}".replace("'", '"'), status=3)
    assert not (out / "summary.json").exists()
    assert (out / "checkpoints" / "single.npz").exists()
    monkeypatch.setattr(solver_class, "solve", original)
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert (out / "load_curve.csv").read_text() == (reference / "load_curve.csv").read_text()
    assert main(["run", "--resume", str(out), "--quiet"]) == 2  # complete: nothing to resume


def test_non_convergence_names_step_and_point(tmp_path, capsys):
    run(tmp_path, "stuck", *FAST, "numerics.max_iterations=10", "numerics.max_cuts=1", status=3)
    err = capsys.readouterr().err
    assert "load step 1 of 12" in err and "worst point at x =" in err and "did not converge" in err


@pytest.mark.parametrize(
    "override, message",
    [
        ("specimen.horizon=0.004", "horizon (0.004 m) must exceed the spacing"),
        ("initial.suction=-5", "initial.suction = -5"),
        ("loading.platens='sticky'", "loading.platens"),
        ("material.elasticity='pressure-dependent'", "young_modulus applies to linear elasticity only"),
        ("material.young_modulus=-1", "material.young_modulus = -1"),
    ],
)
def test_bad_input_is_caught_before_work(tmp_path, capsys, override, message):
    assert main(["check", "pd-compression-coarse", "--set", override]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("override, message", [
    ("coupling.air='active'", "coupling.air = 'active': active air needs an unsaturated specimen"),
    ("coupling.air='gas'", "coupling.air = 'gas': Input should be 'passive' or 'active'"),
    ("coupling.air_viscosity=0", "coupling.air_viscosity = 0"),
])
def test_bad_coupling_is_caught_before_work(capsys, override, message):
    assert main(["check", "pd-coupled-compression", "--set", override]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.slow
def test_seed_trends_on_a_coarse_cloud(tmp_path):
    """Coarse 2-D cloud (dx = 0.5 cm): the platen stress peaks and softens, the peak grows with
    suction, the softening is stronger at higher suction, and plastic shear strain localises."""
    out = run(tmp_path, "trend", "sweep={key='initial.suction', values=[20e3, 40e3]}")
    summary = json.loads((out / "summary.json").read_text())
    cases = {c["case"]: c for c in summary["cases"]}
    low, high = cases["suction=20000"], cases["suction=40000"]
    assert low["peak_axial_stress_Pa"] < high["peak_axial_stress_Pa"]
    drop_low = low["peak_axial_stress_Pa"] - low["final_axial_stress_Pa"]
    drop_high = high["peak_axial_stress_Pa"] - high["final_axial_stress_Pa"]
    assert 0 < drop_low < drop_high
    mesh = meshio.read(sorted((out / "fields" / "suction=40000").glob("*.vtu"))[-1])
    y = mesh.points[:, 1]
    shear = mesh.point_data["plastic_shear_strain"][(y > 0) & (y < 0.2)]
    # localised: the most strained tenth of the points has over five times the plastic shear
    # strain of the less strained half, and the peak is three times the median
    ordered = np.sort(shear)[::-1]
    assert ordered[: len(shear) // 10].mean() > 5.0 * ordered[len(shear) // 2:].mean()
    assert ordered[0] > 3.0 * np.median(shear)


def test_coupled_saturated_compression_builds_pore_pressure_only_when_fast(tmp_path):
    """[coupling]: loaded fast the pore water cannot leave and carries part of the load; loaded
    very slowly the same specimen stays drained."""
    coupled = ["specimen.spacing=0.01", "specimen.horizon=0.03", "loading.steps=3", "loading.final_axial_strain=0.003",
               "initial.suction=0", "coupling.permeability=1e-13", "output.snapshot_strains=[0.003]"]
    fast = run(tmp_path, "fast", *coupled, "loading.platen_velocity=0.05")
    slow = run(tmp_path, "slow", *coupled, "loading.platen_velocity=1e-8")
    p_fast = read_csv(fast / "load_curve.csv")["mean_pore_pressure_Pa"][-1]
    p_slow = read_csv(slow / "load_curve.csv")["mean_pore_pressure_Pa"][-1]
    sigma_fast = read_csv(fast / "load_curve.csv")["axial_stress_Pa"][-1]
    assert p_fast > 0.1 * (sigma_fast - 100e3)  # a clear share of the added load
    assert abs(p_slow) < 0.01 * p_fast
    iterations = read_csv(fast / "load_curve.csv")["split_iterations"][1:]
    assert np.all(iterations >= 2)
    import meshio

    frames = sorted((fast / "fields" / "single").glob("*.vtu"))
    assert "pore_pressure_Pa" in meshio.read(frames[-1]).point_data


def test_coupled_example_fast_loading_lowers_the_peak_and_suppresses_softening(tmp_path):
    """pd-coupled-compression (OCR 8, B ~ 0.5) on the 1 cm cloud at its three rates: loaded fast,
    pore pressure builds up before the peak and lowers it, then dilatancy draws it negative and
    the specimen hardens; loaded slowly it stays nearly drained, peaks higher and softens.
    Measured: first peaks 518.7 (15 mm/s) against 539.0 kPa (0.15 mm/s), ends 547.0 and 523.7 kPa;
    at 150 mm/s no drop at all (549.5 kPa at the end)."""
    import csv

    out = tmp_path / "example"
    args = ["run", "pd-coupled-compression", "--out", str(out), "--quiet"]
    for item in ("specimen.spacing=0.01", "specimen.horizon=0.03", "loading.steps=20", "output.snapshot_strains=[0.075]"):
        args += ["--set", item]
    assert main(args) == 0
    cases = {c["case"]: c for c in json.loads((out / "summary.json").read_text())["cases"]}
    undrained, fast, slow = (cases[f"platen_velocity={v}"] for v in ("0.15", "0.015", "0.00015"))
    assert fast["first_peak_axial_stress_Pa"] < slow["first_peak_axial_stress_Pa"] - 10e3
    assert slow["final_axial_stress_Pa"] < 0.98 * slow["peak_axial_stress_Pa"]  # softens
    assert fast["final_axial_stress_Pa"] > fast["first_peak_axial_stress_Pa"]  # hardens after its first peak
    assert undrained["final_axial_stress_Pa"] == undrained["peak_axial_stress_Pa"]  # never softens
    with (out / "load_curve.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    p_undrained, p_fast, p_slow = (np.array([float(r["mean_pore_pressure_Pa"]) for r in rows if r["case"] == c["case"]])
                                   for c in (undrained, fast, slow))
    assert p_fast.max() > 50e3 and p_fast[-1] < -10e3  # build-up, then dilatancy
    assert p_undrained.max() > p_fast.max()
    assert np.abs(p_slow).max() < 0.25 * p_fast.max()
    assert (out / "figures" / "pore_pressure_Pa.png").exists()


def unsaturated_coupled(*overrides):
    from poromech.scenarios import loader

    base = ["specimen.spacing=0.01", "specimen.horizon=0.03", "initial.suction=30e3", "coupling.permeability=1e-10",
            "hydraulics.air_entry_pressure=10e3", "hydraulics.n=2.0", "hydraulics.m=0.5"]
    return loader.load("pd-coupled-unsaturated-compression", [*base, *overrides]).model.model_copy(update={"sweep": None})


def test_unsaturated_split_closes_the_water_balance_of_a_sealed_specimen():
    """Sealed (no drained face) and loaded in one step: no water leaves, so summed over the
    points, sum V (n (S_r - S_r0) + S_s (p - p0) + alpha S_r eps_v) = 0 (the backward-Euler water
    balance of the split at convergence; inside, the water redistributes), and compression
    lowers the suction."""
    from poromech.peridynamics.solvers import QuasiStaticSolver
    from poromech.scenarios import pd_compression as pc

    scn = unsaturated_coupled("coupling.drained_faces=[]", "coupling.tolerance=1e-8", "coupling.max_iterations=60")
    spec = pc.build_specimen(scn)
    splitter = pc.flow_split(scn, spec)
    split = splitter.flow
    assert split.soil is not None and not np.any(split.flow.fixed)
    solver = QuasiStaticSolver(spec.problem, 1e-8, scn.numerics.max_iterations)
    n = spec.model.size
    p_old = np.full(n, -30e3)
    load = 0.002 * spec.height
    res, (p, eps, iterations) = splitter.solve(solver, spec.problem, np.zeros((n, 2)), spec.state0, load,
                                              "test", p_old, np.zeros(n), load / scn.loading.platen_velocity)
    assert res.converged and 1 < iterations < 60
    soil = split.soil
    balance = soil.porosity * (soil.saturation(-p) - soil.saturation(-p_old)) + soil.storage * (p - p_old) + split.saturation(p) * eps
    inside = spec.inside
    volumes = spec.model.cloud.volumes
    assert abs(np.sum(volumes * balance)) < 1e-6 * np.sum(volumes * np.abs(split.saturation(p) * eps))
    assert np.mean(p[inside]) > -30e3  # compressed: wetter
    suction_index = spec.model.law.state_index("suction")
    assert np.allclose(res.state[inside, suction_index], -p[inside])  # the law saw the new suction


def test_active_air_split_keeps_water_and_air_in_a_sealed_specimen():
    """As above with active air: neither fluid leaves, the air is compressed (Boyle), and the
    law sees the suction p_a - p_w."""
    from poromech.peridynamics.solvers import QuasiStaticSolver
    from poromech.scenarios import pd_compression as pc

    scn = unsaturated_coupled("coupling.drained_faces=[]", "coupling.tolerance=1e-8", "coupling.max_iterations=60",
                              "coupling.air='active'")
    spec = pc.build_specimen(scn)
    splitter = pc.flow_split(scn, spec)
    split = splitter.flow
    solver = QuasiStaticSolver(spec.problem, 1e-8, scn.numerics.max_iterations)
    n = spec.model.size
    p_old = split.at_suction(30e3)
    load = 0.002 * spec.height
    res, (p, eps, iterations) = splitter.solve(solver, spec.problem, np.zeros((n, 2)), spec.state0, load,
                                              "test", p_old, np.zeros(n), load / scn.loading.platen_velocity)
    assert res.converged and 1 < iterations < 60
    volumes, inside = spec.model.cloud.volumes, spec.inside
    sat, rho = split.saturation(p), split.air.density_ratio(p[:, 1])
    (water, gas), (water_0, gas_0) = split.contents(p), split.contents(p_old)
    for gain, coupling in ((water - water_0, sat * eps), (gas - gas_0, (1.0 - sat) * rho * eps)):
        assert abs(np.sum(volumes * (gain + coupling))) < 1e-6 * np.sum(volumes * np.abs(coupling))
    assert np.mean(p[inside, 1]) > 100.0  # the air is compressed
    suction_index = spec.model.law.state_index("suction")
    assert np.allclose(res.state[inside, suction_index], p[inside, 1] - p[inside, 0])


def test_wetting_through_the_platens_weakens_the_specimen(tmp_path):
    """The platens hold s = 0 while a 30 kPa specimen is loaded slowly: water enters, the
    suction and with it the apparent preconsolidation pressure fall, and the peak drops below
    that of the same specimen kept at 30 kPa."""
    from poromech.cli import main as cli

    out = tmp_path / "wetting"
    args = ["run", "pd-coupled-unsaturated-compression", "--out", str(out), "--quiet"]
    for item in ["specimen.spacing=0.01", "specimen.horizon=0.03", "loading.steps=12", "loading.final_axial_strain=0.03",
                 "loading.platen_velocity=1.5e-5", "coupling.permeability=1e-10", "output.snapshot_strains=[0.03]",
                 "sweep.values=[30e3, 0.0]"]:
        args += ["--set", item]
    assert cli(args) == 0
    cases = {c["case"]: c for c in json.loads((out / "summary.json").read_text())["cases"]}
    peaks = {"dry": cases["boundary_suction=30000"]["peak_axial_stress_Pa"], "wetted": cases["boundary_suction=0"]["peak_axial_stress_Pa"]}
    assert peaks["wetted"] < 0.9 * peaks["dry"]  # measured 401.6 against 489.0 kPa


def test_drained_lateral_faces_start_a_fast_load_without_oscillation():
    """Drained left and right faces (free for the skeleton) are anti-mirror ghosts of a flow body
    that reaches beyond them: one fast coupled step leaves a smooth pressure across the width
    (measured max |second difference| 0.004 of the largest pressure; holding the faces' points
    at p = 0 gave 0.95 and a 4 % wiggle inside)."""
    from poromech.peridynamics.solvers import QuasiStaticSolver
    from poromech.scenarios import pd_compression as pc

    scn = loader.load("pd-coupled-compression", ["coupling.drained_faces=['left', 'right']",
                                                 "loading.platen_velocity=0.15"]).model.model_copy(update={"sweep": None})
    spec = pc.build_specimen(scn)
    splitter = pc.flow_split(scn, spec)
    n = spec.model.size
    assert splitter.flow.flow.model.size > n and not np.any(splitter.flow.flow.fixed[:n] & spec.inside)
    load = 0.001 * spec.height
    solver = QuasiStaticSolver(spec.problem, 1e-8, scn.numerics.max_iterations)
    result, (p, _, _) = splitter.solve(solver, spec.problem, np.zeros((n, 2)), spec.state0, load, "test",
                                       splitter.flow.at_suction(0.0), np.zeros(n), load / 0.15)
    assert result.converged
    x, y = spec.model.cloud.positions.T
    rows = np.unique(y[spec.inside])
    line = np.nonzero(spec.inside & np.isclose(y, rows[len(rows) // 2]))[0]
    across = p[line[np.argsort(x[line])]]
    assert across.min() > 0.9 * across.max()  # undrained inside, the faces drain over a horizon
    assert np.max(np.abs(np.diff(across, 2))) < 0.02 * across.max()
