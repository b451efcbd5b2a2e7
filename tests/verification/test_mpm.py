"""Material point method: shape functions, conservation, an elastic bar's frequency, two-phase
consolidation against Terzaghi (with refinement), wave speeds of the u-U equations, rigid-plate
reactions, the seed 001 panel's softening band, failure messages, checkpoint and resume."""

import json
import math

import meshio
import numpy as np
import pytest

from poromech.cli import main
from poromech.errors import SolverError
from poromech.io.results import read_csv
from poromech.mpm import Grid, MPMModel, PoreFluid, block_points
from poromech.mpm.grid import SHAPE_KINDS, shape_functions
from poromech.mpm.kernels import diffuse_pressure
from poromech.scenarios import loader
from poromech.materials import elastic_law

ELASTIC = elastic_law(young_modulus=1e6, poisson_ratio=0.0)


@pytest.mark.parametrize("shape", ["linear", "gimp"])
@pytest.mark.parametrize("dim", [2, 3])
def test_shape_functions_partition_unity_and_reproduce_linear_fields(shape, dim, rng):
    h = 0.1
    grid = Grid.covering(np.zeros(dim), np.ones(dim), h, padding=2)
    x = np.zeros((200, 3))
    x[:, :dim] = rng.uniform(0.0, 1.0, size=(200, dim))
    kind = SHAPE_KINDS[shape]
    support = grid.support_size(kind)
    node, w, g = np.zeros((200, support), np.int64), np.zeros((200, support)), np.zeros((200, support, 3))
    assert shape_functions(x, grid.origin, grid.spacing, np.array(grid.shape), dim, kind, np.full(3, h / 4), node, w, g) == -1
    coords = grid.node_coordinates()
    assert np.allclose(w.sum(axis=1), 1.0, atol=1e-12)
    assert np.allclose(g.sum(axis=1), 0.0, atol=1e-9)
    # sum N_I x_I = x and sum x_I (x) grad N_I = identity (linear completeness)
    assert np.allclose(np.einsum("pk,pka->pa", w, coords[node]), x, atol=1e-12)
    grad_x = np.einsum("pka,pkb->pab", coords[node], g)
    eye = np.zeros((3, 3))
    eye[:dim, :dim] = np.eye(dim)
    assert np.allclose(grad_x, eye, atol=1e-9)


def test_pressure_diffusion_diffuses_at_its_fraction_of_c_v_and_removes_the_two_cell_mode():
    """``diffuse_pressure`` on a 2 x 1 m block of GIMP points (h = 5 cm, 2 per cell): a linear
    field is kept inside; a cosine decays at ``fraction c_v k^2`` (measured 0.95-1.02 of it at 20
    cells per wavelength, 0.98-1.01 at 40: the error falls as (h / wavelength)^2); a pressure
    alternating from node to node loses three quarters in one full relaxation."""
    h = 0.05
    grid = Grid.covering([0.0, 0.0], [2.0, 1.0], h, padding=2)
    pos, vol = block_points([0.0, 0.0], [2.0, 1.0], h, 2)
    kind = SHAPE_KINDS["gimp"]
    n, support = len(pos), grid.support_size(kind)
    node, w, g = np.zeros((n, support), np.int64), np.zeros((n, support)), np.zeros((n, support, 3))
    shape_functions(pos, grid.origin, grid.spacing, np.array(grid.shape), 2, kind, np.full(3, h / 4), node, w, g)
    porosity, fluid_modulus, constrained, mobility_inverse = 0.3, 1e8, 1.35e7, 1e-3 / 1e-10
    c_v = 1.0 / (mobility_inverse * (porosity / fluid_modulus + 1.0 / constrained))

    def relaxed(p, fraction, dt):
        out = p.copy()
        diffuse_pressure(1, node, w, pos, vol, np.full(n, porosity), 1.0, 0.0, 1.0 / fluid_modulus,
                         np.full(n, mobility_inverse), constrained, np.zeros((n, 3, 3)), 2, dt, fraction,
                         int(np.prod(grid.shape)), out)
        return out

    x, y = pos[:, 0], pos[:, 1]
    inside = (x > 3 * h) & (x < 2.0 - 3 * h) & (y > 3 * h) & (y < 1.0 - 3 * h)
    linear = 1.0 + 2.0 * x - 3.0 * y
    assert np.abs(relaxed(linear, 1.0, 1.0) - linear)[inside].max() < 1e-12
    for cells, tolerance in ((20, 0.06), (40, 0.025)):
        k = 2.0 * np.pi / (cells * h)
        p = np.cos(k * x)
        fraction, dt = 0.05, 1e-5
        rate = (relaxed(p, fraction, dt) - p) / dt
        where = inside & (np.abs(p) > 0.5)
        assert rate[where] / (-fraction * c_v * k**2 * p[where]) == pytest.approx(1.0, abs=tolerance)
    two_cell = np.cos(np.pi * y / h)
    assert np.abs(relaxed(two_cell, 1.0, 1.0))[inside].max() <= 0.26 * np.abs(two_cell[inside]).max()


@pytest.mark.slow
def test_point_off_the_grid_is_reported():
    grid = Grid.covering([0.0, 0.0], [1.0, 1.0], 0.1, padding=2)
    pos, vol = block_points([0.0, 0.0], [1.0, 1.0], 0.1, 2)
    model = MPMModel(grid, ELASTIC, pos, vol, density=1000.0)
    model.solid.velocity[:, 0] = 50.0  # drifts out of the padding within a few steps
    with pytest.raises(SolverError, match=r"a solid point left the grid .* at point \d+ \(x = "):
        model.advance(400, 1e-4)


def _free_two_phase_block(rng):
    grid = Grid.covering([0.0, 0.0], [0.4, 0.4], 0.05, padding=4)
    pos, vol = block_points([0.0, 0.0], [0.4, 0.4], 0.05, 2)
    fluid = PoreFluid(porosity=0.3, solid_density=2600.0, fluid_density=1000.0, fluid_bulk_modulus=5e7, permeability=1e-9)
    model = MPMModel(grid, ELASTIC, pos, vol, fluid=fluid)
    model.solid.velocity[:, :2] = rng.normal(scale=0.05, size=(model.solid.size, 2))
    model.fluid_points.velocity[:, :2] = rng.normal(scale=0.05, size=(model.solid.size, 2))
    return model


def test_mass_exact_and_momentum_of_a_free_body_conserved(rng):
    model = _free_two_phase_block(rng)
    masses = model.total_mass()
    p0 = model.momentum()
    dt = 0.5 * model.critical_time_step()
    model.advance(300, dt)
    assert model.total_mass() == masses  # masses are carried by the points: exact
    scale = np.sum(model.solid.mass) * 0.05
    assert np.max(np.abs(model.momentum() - p0)) < 1e-12 * scale
    assert np.any(model.solid.pressure != 0.0)  # the phases did interact


def test_time_step_above_the_stable_step_stops_with_the_limit(rng):
    model = _free_two_phase_block(rng)
    limit = model.critical_time_step()
    with pytest.raises(SolverError, match=r"exceeds the stable step .* at step 1 "):
        model.advance(5, 1.5 * limit)


@pytest.mark.parametrize("shape", ["linear", "gimp"])
def test_elastic_bar_vibrates_at_its_analytical_frequency(shape):
    """Fixed-free bar released with the first mode's velocity: omega = pi c / (2 L)."""
    length, h, density, modulus = 1.0, 0.05, 1000.0, 1e6
    pos, vol = block_points([0.0, 0.0], [length, h], h / 2, 1)
    grid = Grid.covering([0.0, 0.0], [length, h], h, padding=2)
    model = MPMModel(grid, ELASTIC, pos, vol, density=density, shape=shape, flip=1.0)
    model.fixed_face(0, 0.0, side=-1, phases=("solid",), rough=False)
    model.fix(np.ones(grid.node_count, bool), 1, ("solid",))
    model.solid.velocity[:, 0] = 0.01 * np.sin(np.pi * model.solid.position[:, 0] / (2 * length))
    period = 4 * length / np.sqrt(modulus / density)
    dt = 0.1 * model.critical_time_step()
    x0 = model.solid.position[:, 0].copy()
    times, mean_u = [], []
    for _ in range(int(2.6 * period / dt)):
        model.advance(1, dt)
        times.append(model.time)
        mean_u.append(np.mean(model.solid.position[:, 0] - x0))
    u = np.array(mean_u)
    crossings = np.nonzero(np.diff(np.sign(u[5:])) != 0)[0] + 5
    # interpolate each zero crossing of the mean displacement
    t = np.array(times)
    tc = t[crossings] - u[crossings] * (t[crossings + 1] - t[crossings]) / (u[crossings + 1] - u[crossings])
    measured = 2 * np.mean(np.diff(tc))
    assert measured == pytest.approx(period, rel=0.01)


def _consolidation(tmp_path, name, *overrides):
    out = tmp_path / name
    args = ["run", "mpm-consolidation", "--out", str(out), "--quiet"]
    for item in overrides:
        args += ["--set", item]
    assert main(args) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_consolidation_matches_terzaghi_and_improves_under_refinement(tmp_path):
    """Relative L2 error of p below 3 % for T_v >= 0.05 (issue), smaller on the finer grid."""
    times = "output.time_factors=[0.05, 0.1, 0.2, 0.5]"
    fine_dir, fine = _consolidation(tmp_path, "fine", times)
    _, coarse = _consolidation(tmp_path, "coarse", times, "grid.spacing=0.1")
    keys = [f"relative_l2_error_Tv={tv:g}" for tv in (0.05, 0.1, 0.2, 0.5)]
    assert max(fine[k] for k in keys) < 0.03
    assert sum(fine[k] for k in keys) < sum(coarse[k] for k in keys)
    curve = read_csv(fine_dir / "consolidation.csv")
    late = curve["time_factor"] > 0.2
    assert np.allclose(curve["settlement_m"][late], curve["settlement_analytic_m"][late], rtol=0.03)
    assert (fine_dir / "figures" / "consolidation.png").exists()
    assert (fine_dir / "fields" / "solid_fluid" / "series.pvd").exists()


@pytest.mark.parametrize("permeability, regime", [(1e-13, "undrained"), (1e-6, "fast")])
def test_wave_speed_matches_the_limits_of_the_u_U_equations(tmp_path, permeability, regime):
    out = tmp_path / regime
    assert main(["run", "mpm-wave", "--out", str(out), "--quiet", "--set", f"fluid.permeability={permeability}"]) == 0
    s = json.loads((out / "summary.json").read_text())
    predicted = s["undrained_wave_speed_m_per_s" if regime == "undrained" else "fast_wave_speed_m_per_s"]
    assert s[f"measured_speed_{regime}_threshold_m_per_s"] == pytest.approx(predicted, rel=0.02)


def test_smooth_plate_reaction_balances_the_stress_and_the_plane_strain_stiffness():
    """Quarter panel between smooth plates, slowly compressed: the plate force equals the
    stress resultant of the points, and E / (1 - nu^2) eps W up to the plate's rigid band."""
    young, nu = 1e6, 0.3
    law = elastic_law(young_modulus=young, poisson_ratio=nu)
    w, h, dx = 0.5, 1.0, 0.05
    pos, vol = block_points([0.0, 0.0], [w, h], dx, 2)
    model = MPMModel(Grid.covering([0.0, 0.0], [w, h], dx, padding=3), law, pos, vol, density=1000.0, damping=0.5)
    model.symmetry_plane(0, 0.0)
    model.symmetry_plane(1, 0.0)
    model.add_plate(1, h, -0.01, friction=0.0)
    model.ramp_time = 0.05
    dt = 0.5 * model.critical_time_step()
    model.advance(int(0.3 / dt), dt)
    before = h - model.plates[0, 2]
    rep = model.advance(10, dt)
    strain = 0.5 * (before + h - model.plates[0, 2]) / h  # at the middle of the averaging window
    force = -2.0 * rep.reaction[0, 1]  # both halves of the full plate
    resultant = -2.0 * w * np.mean(model.solid.stress[:, 1])  # uniform stress: its mean
    assert force == pytest.approx(resultant, rel=0.02)
    # the band (half a cell) moves with the plate: at most ~dx / (2 h) stiffer
    assert abs(force / (young / (1 - nu**2) * strain * 2 * w) - 1.0) < 0.5 * dx / h


def test_coulomb_plate_slides_at_mu_times_the_normal_reaction():
    """A block pressed on a moving frictional base by gravity: the base drags it with mu m g."""
    mu, density, g = 0.3, 1000.0, 9.81
    pos, vol = block_points([0.0, 0.0], [0.4, 0.2], 0.05, 2)
    law = elastic_law(young_modulus=1e7, poisson_ratio=0.2)
    model = MPMModel(Grid.covering([-1.0, 0.0], [1.4, 0.2], 0.05, padding=3), law, pos, vol, density=density,
                     gravity=(0.0, -g, 0.0), damping=0.7)
    model.add_plate(1, 0.0, 0.0, side=+1, friction=mu)
    dt = 0.5 * model.critical_time_step()
    model.advance(int(0.1 / dt), dt)  # settle on the base (damped)
    model.damping = 0.0
    model.solid.velocity[:, 0] = 0.5  # then slide
    v0 = np.average(model.solid.velocity[:, 0], weights=model.solid.mass)
    rep = model.advance(int(0.05 / dt), dt)
    v1 = np.average(model.solid.velocity[:, 0], weights=model.solid.mass)
    weight = model.solid.mass.sum() * g
    assert -rep.reaction[0, 0] == pytest.approx(mu * weight, rel=0.05)  # friction opposes the slip
    assert (v0 - v1) / (0.05 - 0.0) == pytest.approx(mu * g, rel=0.05)


def test_column_under_gravity_reaches_the_geostatic_stress():
    density, g, height = 2000.0, 9.81, 1.0
    law = elastic_law(young_modulus=5e6, poisson_ratio=0.0)
    pos, vol = block_points([0.0, 0.0], [0.1, height], 0.05, 2)
    model = MPMModel(Grid.covering([0.0, 0.0], [0.1, height], 0.05, padding=3), law, pos, vol, density=density,
                     gravity=(0.0, -g, 0.0), damping=0.7)
    model.symmetry_plane(0, 0.0)
    model.symmetry_plane(0, 0.1, side=+1)
    model.fixed_face(1, 0.0, rough=True)
    dt = 0.5 * model.critical_time_step()
    model.advance(int(0.5 / dt), dt)
    y0 = pos[:, 1]
    expected = -density * g * (height - y0)
    inner = y0 < 0.9 * height
    assert np.allclose(model.solid.stress[inner, 1], expected[inner], atol=0.02 * density * g * height)


def test_three_dimensional_free_block_conserves_momentum(rng):
    law = elastic_law(young_modulus=1e6, poisson_ratio=0.25)
    pos, vol = block_points([0.0, 0.0, 0.0], [0.2, 0.2, 0.2], 0.05, 2)
    model = MPMModel(Grid.covering([0.0] * 3, [0.2] * 3, 0.05, padding=3), law, pos, vol, density=1500.0)
    model.solid.velocity[:] = rng.normal(scale=0.02, size=(model.solid.size, 3))
    p0 = model.momentum()
    model.advance(100, 0.5 * model.critical_time_step())
    assert np.max(np.abs(model.momentum() - p0)) < 1e-12 * model.solid.mass.sum()
    assert np.any(model.solid.stress[:, 2] != 0.0) and np.any(model.solid.stress[:, 3] != 0.0)


def test_drucker_prager_return_at_the_residual_cohesion_within_round_off():
    """A state met in the panel: the cone root sits where the cohesion reaches its residual
    value and the residual there is round-off (it used to be reported as a failure)."""
    from poromech.materials import drucker_prager

    strain = np.array([0.02787044918721154, -0.031169848672914783, 0.0, 0.0, 0.0, -0.00253001660837263])
    state = np.array([0.027124390709505154, -0.028652912467059928, 0.0015285217575547235, 0.0, 0.0,
                      -0.0021890537664840384, 0.051719271172694724, 0.0, 0.0])
    k, g = 1e7 / (3 * 0.4), 1e7 / 2.6
    params = drucker_prager.params(k, g, 20.0, 20e3, dilatancy_angle=0.0, softening="linear",
                                   softening_modulus=-320e3, residual_cohesion=4e3)
    stress, new, tangent = np.zeros(6), np.zeros(9), np.zeros((6, 6))
    assert drucker_prager.update(params, strain, state, stress, new, tangent) == 1
    dev = stress.copy()
    dev[:3] -= stress[:3].mean()
    sqrt_j2 = np.linalg.norm(dev) / np.sqrt(2)
    assert sqrt_j2 + params[2] * stress[:3].mean() == pytest.approx(params[3] * 4e3, rel=1e-9)


COARSE_PANEL = ["sweep.values=[0.05]", "output.records=40", "output.frames=2", "output.checkpoint_every=10",
                "output.snapshot_displacements=[0.02]"]


def _panel(tmp_path, name, *overrides, status=0, example="mpm-compression"):
    out = tmp_path / name
    args = ["run", example, "--out", str(out), "--quiet"]
    for item in (*COARSE_PANEL, *overrides):
        args += ["--set", item]
    assert main(args) == status
    return out


def _read_case_csv(path):
    import csv

    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {k: np.array([r[k] for r in rows]) if k == "case" else np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.mark.slow
def test_seed_panel_with_strain_softening_softens_into_a_band(tmp_path):
    out = _panel(tmp_path, "panel", example="mpm-compression-strain-softening")
    s = json.loads((out / "summary.json").read_text())
    curve = _read_case_csv(out / "load_curve.csv")
    assert {"case", "displacement_m", "force_N"} <= set(curve)
    assert s["peak_force_N"] == pytest.approx(np.max(curve["force_N"]))
    assert s["softening_ratio"] < 0.8  # the force falls well below the peak after it
    assert 0.0 < s["displacement_at_peak_m"] < 0.015
    assert s["decohesion_points"] > 0
    # the plastic strain concentrates in a band: most of it on a small part of the panel
    frames = sorted((out / "fields" / "spacing=0.05").glob("*.vtu"))
    mesh = meshio.read(frames[-1])
    eps = mesh.point_data["plastic_shear_strain"]
    top = np.sort(eps)[::-1]
    share = np.cumsum(top) / top.sum()
    assert np.searchsorted(share, 0.7) < 0.35 * eps.size  # 70 % of it in under 35 % of the points
    assert "pore_pressure_Pa" in mesh.point_data
    assert (out / "fields" / "spacing=0.05_fluid" / "series.pvd").exists()
    assert 30.0 < s["band_normal_angle_deg"] % 90.0 < 60.0 or s["band_normal_angle_deg"] is None


def test_panel_resume_continues_to_the_same_result(tmp_path, monkeypatch):
    reference = _panel(tmp_path, "reference", "plates.final_displacement=0.006")
    original = MPMModel.advance
    calls = {"n": 0}

    def dying_advance(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 25:  # after the checkpoint of record 20
            raise SolverError("simulated crash")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(MPMModel, "advance", dying_advance)
    out = _panel(tmp_path, "interrupted", "plates.final_displacement=0.006", status=3)
    assert (out / "checkpoints").exists() and not (out / "summary.json").exists()
    monkeypatch.setattr(MPMModel, "advance", original)
    assert main(["run", "--resume", str(out), "--quiet"]) == 0
    assert (out / "load_curve.csv").read_text() == (reference / "load_curve.csv").read_text()


@pytest.mark.parametrize(
    "kind, override, message",
    [
        ("mpm-compression", "fluid.permeability=-1", "fluid.permeability = -1"),
        ("mpm-compression", "grid.spacing=0.03", "not a whole number of grid.spacing"),
        ("mpm-compression", "panel.density=2000", "give panel.density for a single-phase panel"),
        ("mpm-compression-strain-softening", "material.localization_softening=decohesion", "needs fracture_energy"),
        ("mpm-consolidation", "fluid.porosity=1.5", "fluid.porosity = 1.5"),
        ("mpm-wave", "column.probe_depths=[3.0, 1.0]", "must increase"),
    ],
)
def test_bad_mpm_scenarios_are_rejected_before_any_work(kind, override, message, capsys):
    with pytest.raises(loader.ScenarioError, match=message.replace("(", r"\(").replace("[", r"\[")):
        loader.load(kind, [override])


def test_decohesion_refuses_bands_too_wide_for_their_fracture_energy():
    """2 G G_f / c^2 = 0.0096 m for G_f = 0.5 J/m^2: the coarsest mesh's bands (three 5 cm cells)
    would snap back; G_f = 8 J/m^2 allows 0.154 m."""
    with pytest.raises(loader.ScenarioError, match="allows decohesion bands up to"):
        loader.load("mpm-compression", ["material.fracture_energy=0.5"])
    loader.load("mpm-compression", ["material.fracture_energy=8.0"])


@pytest.mark.slow
def test_seed_panel_with_decohesion_forms_one_band_that_dissipates_the_fracture_energy(tmp_path):
    """The coarse panel with the seed's strong decohesion: the band that crosses the panel from its
    centre embeds discontinuities, the force drops after the peak, and the band dissipates G_f per
    unit length: G_f times the four bands' length of the full panel (the quarter's band mirrored)."""
    out = _panel(tmp_path, "decohesion", "plates.final_displacement=0.014", "output.snapshot_displacements=[0.014]")
    s = json.loads((out / "summary.json").read_text())
    assert 0.008 < s["displacement_at_peak_m"] < 0.012 and s["softening_ratio"] < 0.7
    normal = math.radians(s["band_normal_angle_deg"])
    direction = abs(math.tan(normal + 0.5 * math.pi))  # the band's slope
    chord = min(0.5 * math.hypot(1.0, direction), 1.0 * math.hypot(1.0, 1.0 / direction))  # centre to the free side
    assert s["discontinuity_dissipation_J_per_m"] == pytest.approx(4 * 20.0 * chord, rel=0.1)  # measured -3 %
    assert s["discontinuity_dissipation_J_per_m"] < s["plate_work_J_per_m"]
    frame = meshio.read(sorted((out / "fields" / "spacing=0.05").glob("*.vtu"))[-1])
    jumps = frame.point_data["discontinuity_jump_m"]
    slipping = frame.points[jumps > 1e-3, :2]
    assert len(slipping) > 20 and jumps.max() > 5e-3
    # they lie on one straight band through the panel's centre, three cells wide
    offset = slipping @ np.array([math.cos(normal), math.sin(normal)])
    assert np.ptp(offset) < 3 * 0.05 + 0.02
