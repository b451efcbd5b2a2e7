"""``kind = "problem"``: the README's complete example, the strip footing on a coarse mesh by
both methods against Prandtl, and the schema's refusals (before any work)."""

import csv
import json
import math
import re
import tomllib
from pathlib import Path

import pytest

from poromech.cli import main

README = Path(__file__).resolve().parents[2] / "README.md"
PRANDTL = (2.0 + math.pi) * 1.0e4  # (2 + pi) c_u [Pa] of the example's clay


def loader_text(example: str) -> str:
    """The text of a shipped example's TOML, with its data paths made absolute."""
    from poromech.scenarios.loader import example_path

    path = example_path(example)
    return path.read_text().replace('"data/', f'"{path.parent}/data/')


def _rows(path: Path) -> list[dict[str, float]]:
    with path.open() as handle:
        return [{k: float(v) if k != "case" else v for k, v in row.items()} for row in csv.DictReader(handle)]


def test_the_readme_problem_runs_and_its_plate_follows_the_force_history(tmp_path):
    """The TOML block of the README's "Your own problem", coarsened: the plate's force follows
    the history to 2e-4 at every step (load control) and the footing settles."""
    block = re.search(r"## Your own problem.*?```toml\n(.*?)```", README.read_text(), re.S).group(1)
    scenario = tmp_path / "footing.toml"
    scenario.write_text(block)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--set", "discretization.spacing=0.125",
                 "--set", "loading.steps=4"]) == 0
    rows = _rows(out / "curves.csv")
    assert [r["time_s"] for r in rows] == pytest.approx([0.0, 0.25, 0.5, 0.75, 1.0])
    for r in rows[1:]:
        assert r["footing_force_N"] == pytest.approx(-2.0e4 * r["time_s"], rel=2e-4)
    settlements = [r["footing_displacement_m"] for r in rows]
    assert all(b < a for a, b in zip(settlements, settlements[1:]))
    assert (out / "figures" / "load_displacement.png").is_file() and (out / "fields" / "single" / "series.pvd").is_file()


@pytest.mark.parametrize("method, tolerance", [("pd", 0.04), ("mpm", 0.10)])
def test_strip_footing_limit_pressure_on_the_coarse_mesh(tmp_path, method, tolerance):
    """The example at its coarsest resolution (12.5 cm, four points or cells across the
    half-width): the limit pressure, the mean over the last quarter of the push, near
    (2 + pi) c_u. Measured: PD 5.00 c_u (-2.8 %), MPM 5.57 c_u (+8.3 %); docs/verification.md
    has the finer resolutions of both methods."""
    out = tmp_path / method
    assert main(["run", "strip-footing", "--out", str(out), "--quiet", "--set", "sweep.values=[0.125]",
                 "--set", f"method={method!r}".replace("'", '"')]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["late_mean_footing_pressure_Pa"] == pytest.approx(PRANDTL, rel=tolerance)
    assert summary["peak_footing_pressure_Pa"] >= summary["late_mean_footing_pressure_Pa"]
    assert summary["footing_displacement_at_peak_m"] < 0.0


@pytest.mark.parametrize("override, message", [
    ("bodies[0].material", None),
    ("output.reactions=[\"nowhere\"]", "output.reactions: region 'nowhere' is not defined"),
    ("conditions=[{type = \"traction\", region = \"top\", normal = [0.0, 1.0], y = -1.0}]", "region 'top', which is not defined"),
    ("materials={}", "material 'clay' is not in [materials]"),
    ("discretization.horizon_factor=0.5", "discretization.horizon_factor"),
    ("conditions=[{type = \"plate\", body = \"ground\", axis = \"y\", displacement = -0.01}]", "not a rigid body"),
    ("conditions=[{type = \"displacement\", region = \"base\", y = \"sin(t\"}]", "expression"),
])
def test_bad_problems_are_refused_before_any_work(tmp_path, capsys, override, message):
    block = re.search(r"## Your own problem.*?```toml\n(.*?)```", README.read_text(), re.S).group(1)
    scenario = tmp_path / "footing.toml"
    scenario.write_text(block)
    if message is None:  # a body naming no material and not rigid
        scenario.write_text(block.replace('material = "clay"\n', "", 1))
        message = "a deformable body names its material"
        args = []
    else:
        args = ["--set", override]
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("friction, message", [("0.3", "Coulomb friction is available with method = 'mpm' only"),
                                               ("-0.3", "conditions[2].friction"), ('"rought"', "conditions[2].friction")])
def test_a_coulomb_plate_is_refused_by_pd_and_a_bad_friction_by_the_schema(tmp_path, capsys, friction, message):
    block = re.search(r"## Your own problem.*?```toml\n(.*?)```", README.read_text(), re.S).group(1)
    scenario = tmp_path / "footing.toml"
    scenario.write_text(block.replace('axis = "y"\nforce =', f'axis = "y"\nfriction = {friction}\nforce =', 1))
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_load_control_carries_prandtls_load_and_plunges_beyond_it(tmp_path):
    """The README's footing under a force history to twice Prandtl's load, coarsened, in eight
    steps: it carries (2 + pi) c_u b with a settlement under 5 % of b, plunges at 1.25 times it
    (measured: 1.8 cm, then 21 cm), and the run ends where the next load cannot be carried,
    saying so. `strip-footing-unsaturated` is the same control on seed 000's soil."""
    block = re.search(r"## Your own problem.*?```toml\n(.*?)```", README.read_text(), re.S).group(1)
    scenario = tmp_path / "footing.toml"
    scenario.write_text(block.replace("[[0.0, 0.0], [1.0, -2.0e4]]", "[[0.0, 0.0], [1.0, -5.1416e4]]"))
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--set", "discretization.spacing=0.125",
                 "--set", "loading.steps=8", "--set", "numerics.max_cuts=0"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["load_control_stopped"] and "carried no more than" in summary["stop_note"]
    rows = {round(r["time_s"], 6): r for r in _rows(out / "curves.csv")}
    at_prandtl, beyond = rows[0.5], rows[0.625]
    assert -at_prandtl["footing_force_N"] == pytest.approx(PRANDTL * 0.5, rel=1e-3)
    assert -at_prandtl["footing_displacement_m"] < 0.05 * 0.5
    assert beyond["footing_displacement_m"] < 5.0 * at_prandtl["footing_displacement_m"]


def test_the_shipped_footing_mesh_is_what_its_script_writes(tmp_path):
    import runpy

    script = runpy.run_path(str(README.parent / "examples" / "meshes" / "strip_footing_mesh.py"))
    script["main"](tmp_path / "footing.msh")
    shipped = README.parent / "poromech" / "examples" / "data" / "strip-footing.msh"
    assert (tmp_path / "footing.msh").read_bytes() == shipped.read_bytes()


@pytest.mark.parametrize("friction, coefficient", [("rough", math.inf), ("smooth", 0.0), (0.3, 0.3)])
def test_a_coulomb_footing_slides_at_its_coefficient_by_mpm(friction, coefficient):
    """The footing's friction reaches the material point plate as its Coulomb coefficient
    (rough: no slip, smooth: none); tests/verification/test_mpm.py checks that such a plate
    drags a sliding block with mu times its weight."""
    from poromech.mpm import kernels as K
    from poromech.mpm.setup import assemble
    from poromech.scenarios import loader
    from poromech.scenarios.problem import definition

    scn = loader.load("strip-footing", ["sweep.values=[0.125]"]).model
    plate = scn.conditions[3]
    scn.conditions[3] = type(plate).model_validate({**plate.model_dump(), "friction": friction})
    plates = assemble(definition(scn), 0.125, 2, 2).model.plates
    assert plates.shape[0] == 1 and plates[0, K.PL_FRICTION] == coefficient


def _layered(block: str) -> str:
    """The README's footing with the top half metre of the ground a stiff elastic crust."""
    ground = 'box = { lower = [0.0, -2.0], upper = [3.0, 0.0] }\nmaterial = "clay"\ndensity = 2000.0\n'
    assert ground in block
    crust = ('box = { lower = [0.0, -2.0], upper = [3.0, -0.5] }\nmaterial = "clay"\ndensity = 2000.0\n\n'
             '[[bodies]]\nname = "crust"\nbox = { lower = [0.0, -0.5], upper = [3.0, 0.0] }\nmaterial = "crust"\n'
             'density = 2200.0\n')
    return block.replace(ground, crust).replace(
        "[[bodies]]", '[materials.crust]\nmodel = "elastic"\nyoung_modulus = 1.0e8\npoisson_ratio = 0.25\n\n[[bodies]]', 1)


def test_two_materials_in_one_problem_reach_their_points(tmp_path, capsys):
    """The README's footing on a ground of two bodies, a stiff crust (10 E) over the clay: each
    point carries its body's material (the VTU's ``material``), and the footing settles less
    under the same load than on the clay alone (measured: 1.10 against 2.19 mm). A uniform
    initial stress with two materials is refused before any work."""
    import meshio

    block = re.search(r"## Your own problem.*?```toml\n(.*?)```", README.read_text(), re.S).group(1)
    settlement = {}
    for name, text in (("clay", block), ("layered", _layered(block))):
        scenario = tmp_path / f"{name}.toml"
        scenario.write_text(text)
        out = tmp_path / name
        assert main(["run", str(scenario), "--out", str(out), "--quiet", "--set", "discretization.spacing=0.125",
                     "--set", "loading.steps=2", "--set", "loading.duration=0.5"]) == 0
        settlement[name] = -_rows(out / "curves.csv")[-1]["footing_displacement_m"]
    frame = meshio.read(sorted((tmp_path / "layered" / "fields" / "single").glob("*.vtu"))[-1])
    y, body, material = frame.points[:, 1] - frame.point_data["displacement_m"][:, 1], frame.point_data["body"], \
        frame.point_data["material"]
    ground = body < 2  # the bodies in file order: clay, crust, footing (which takes the crust's law)
    assert set(material[ground & (y < -0.5)]) == {0.0} and set(material[ground & (y > -0.5)]) == {1.0}
    assert 0.0 < settlement["layered"] < 0.7 * settlement["clay"]
    scenario = tmp_path / "initial.toml"
    scenario.write_text(_layered(block) + "\n[initial]\nconfining_pressure = 1.0e4\nporosity = 0.4\n")
    assert main(["run", str(scenario), "--out", str(tmp_path / "refused")]) == 2
    assert "[initial]: a uniform initial stress needs one material for the deformable bodies" in capsys.readouterr().err


def test_load_control_by_mpm_follows_the_history_and_stops_where_the_plate_plunges(tmp_path):
    """The README's footing by the material point method: the plate, a rigid body under the
    force history and the ground's reaction, carries the load (each record's mean force within
    1 % of the load at the record's middle; measured 0.5 % at most after the first) and
    settles monotonically. Under four times Prandtl's load it plunges (moves more than its
    width), and the run stops there, saying so."""
    block = re.search(r"## Your own problem.*?```toml\n(.*?)```", README.read_text(), re.S).group(1)
    runs = {}
    for name, load in (("readme", "-2.0e4"), ("plunge", "-1.03e5")):
        scenario = tmp_path / f"{name}.toml"
        scenario.write_text(block.replace("[[0.0, 0.0], [1.0, -2.0e4]]", f"[[0.0, 0.0], [1.0, {load}]]"))
        out = tmp_path / name
        assert main(["run", str(scenario), "--out", str(out), "--quiet", "--set", 'method="mpm"',
                     "--set", "discretization.spacing=0.125"]) == 0
        runs[name] = (_rows(out / "curves.csv"), json.loads((out / "summary.json").read_text()))
    rows, summary = runs["readme"]
    for before, row in zip(rows[1:], rows[2:]):
        middle = 0.5 * (before["time_s"] + row["time_s"])
        assert row["footing_force_N"] == pytest.approx(-2.0e4 * middle, rel=1e-2)
    settlements = [r["footing_displacement_m"] for r in rows]
    assert all(b < a for a, b in zip(settlements, settlements[1:])) and "load_control_stopped" not in summary
    rows, summary = runs["plunge"]
    assert summary["load_control_stopped"] and "plunged" in summary["stop_note"]
    assert rows[-1]["time_s"] < 1.0


CONSOLIDATION = """
kind = "problem"
title = "Consolidation under a surface pressure"
method = "pd"

[discretization]
spacing = 0.05

[materials.clay]
model = "elastic"
young_modulus = 1.0e7
poisson_ratio = 0.25

[pore_fluid]
porosity = 0.4
permeability = 1.0e-12
fluid_viscosity = 1.0e-6

[[bodies]]
name = "column"
box = { lower = [0.0, 0.0], upper = [0.4, 1.0] }
material = "clay"

[regions]
top = { plane = { point = [0.0, 1.0], normal = [0.0, 1.0], tolerance = 0.025 } }
base = { plane = { point = [0.0, 0.0], normal = [0.0, 1.0], tolerance = 0.025 } }

[[conditions]]
type = "symmetry"
axis = "y"
coordinate = 0.0

[[conditions]]
type = "symmetry"
axis = "x"
coordinate = 0.0

[[conditions]]
type = "symmetry"
axis = "x"
coordinate = 0.4
side = -1

[[conditions]]
type = "pressure"
region = "top"
normal = [0.0, 1.0]
value = 1.0e4

[[conditions]]
type = "drained"
axis = "y"
coordinate = 1.0

[loading]
duration = 0.1
steps = 40

[output]
pressures = ["base"]
"""


def test_a_problem_with_pore_fluid_consolidates_as_terzaghi(tmp_path, capsys):
    """A column under a surface pressure with a drained top, written as a scenario: the base's
    pore pressure in curves.csv follows Terzaghi's within 2.5 % of p0 from T_v = 0.1 on
    (measured 1.9 % at 5 cm and 40 steps to T_v = 1.2), the frames carry the pore pressure, and a flow condition without
    [pore_fluid] is refused before any work."""
    import meshio

    from poromech.porous_media.consolidation import saturated_consolidation
    from poromech.porous_media.storage import biot_storage
    from poromech.reference.terzaghi import Terzaghi

    scenario = tmp_path / "column.toml"
    scenario.write_text(CONSOLIDATION)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    modulus = 1.0e7 * 0.75 / (1.25 * 0.5)
    cv, p0 = saturated_consolidation(1.0e-6, biot_storage(0.4, 2.2e9), 1.0, modulus, 1.0e4)
    reference = Terzaghi(1.0, cv, modulus, 1.0e4)
    rows = [r for r in _rows(out / "curves.csv") if cv * r["time_s"] >= 0.1]
    errors = [abs(r["base_pore_pressure_Pa"] - float(reference.pore_pressure(1.0 - 0.025, r["time_s"]).squeeze())) / p0
              for r in rows]
    assert max(errors) < 0.025
    frame = meshio.read(sorted((out / "fields" / "single").glob("*.vtu"))[-1])
    assert "pore_pressure_Pa" in frame.point_data and (out / "figures" / "pore_pressure.png").is_file()
    scenario.write_text(CONSOLIDATION.replace("[pore_fluid]\nporosity = 0.4\npermeability = 1.0e-12\nfluid_viscosity = 1.0e-6\n",
                                              ""))
    assert main(["run", str(scenario), "--out", str(tmp_path / "refused")]) == 2
    assert "conditions[4]: the pore water's conditions and outputs need a [pore_fluid] table" in capsys.readouterr().err


def test_an_unsaturated_problem_holds_its_suction_and_drains_towards_it(tmp_path):
    """The column of the saturated scenario made unsaturated (van Genuchten retention, 10 kPa
    initial suction) with its top drained at 20 kPa suction by a `suction` condition on the top
    layer: the held layer stays at -20 kPa, and the column dries towards it (at the base the
    pressure falls from the undrained state's towards -20 kPa, monotonically)."""
    text = CONSOLIDATION.replace("fluid_viscosity = 1.0e-6\n", "fluid_viscosity = 1.0e-6\ninitial_suction = 1.0e4\n\n"
                                 "[pore_fluid.retention]\nair_entry_pressure = 1.0e4\nn = 2.0\n")
    text = text.replace('type = "drained"\naxis = "y"\ncoordinate = 1.0\n', 'type = "suction"\nregion = "top"\nvalue = 2.0e4\n')
    text = text.replace('pressures = ["base"]', 'pressures = ["base", "top"]').replace("steps = 40", "steps = 10")
    text = text.replace("duration = 0.1", "duration = 100.0")  # unsaturated, it drains far more slowly
    scenario = tmp_path / "dry.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    rows = _rows(out / "curves.csv")
    assert all(r["top_pore_pressure_Pa"] == pytest.approx(-2.0e4) for r in rows)
    base = [r["base_pore_pressure_Pa"] for r in rows]
    assert all(b < a for a, b in zip(base, base[1:])) and -2.0e4 < base[-1] < -1.0e4


def test_the_footing_consolidates_to_the_drained_settlement_of_the_mechanics_alone(tmp_path):
    """The `footing-consolidation` example in 30 steps: under the constant load the footing
    settles at once (undrained) and then monotonically, while the pore pressure under it
    drains; at the end it has settled as far as the same ground without pore water under the
    same load by the mechanical solver (relaxation with the plate's force control), an
    independent solve of the drained limit. Measured: 0.011 % apart; the undrained settlement
    is 46 % of the drained one."""
    runs = {}
    text = loader_text("footing-consolidation")
    dry = re.sub(r"\[pore_fluid\].*?\n\n", "", text, flags=re.S)
    dry = re.sub(r'\[\[conditions\]\]\ntype = "drained".*?\n\n', "", dry, flags=re.S)
    dry = dry.replace('[output]\npressures = ["footing_axis"]', "[output]")
    parsed = tomllib.loads(dry)
    assert "pore_fluid" not in parsed and all(c["type"] != "drained" for c in parsed["conditions"])
    for name, body in (("wet", text), ("dry", dry)):
        scenario = tmp_path / f"{name}.toml"
        scenario.write_text(body)
        out = tmp_path / name
        assert main(["run", str(scenario), "--out", str(out), "--quiet", "--set", "loading.steps=30"]
                    + (["--set", "loading.steps=1", "--set", "numerics.tolerance=1e-6"] if name == "dry" else [])) == 0
        runs[name] = _rows(out / "curves.csv")
    wet, dry_rows = runs["wet"], runs["dry"]
    settlement = [-r["footing_displacement_m"] for r in wet]
    pressure = [r["footing_axis_pore_pressure_Pa"] for r in wet]
    assert all(b > a for a, b in zip(settlement, settlement[1:])) and pressure[-1] < 1e-3 * pressure[0]
    drained = -dry_rows[-1]["footing_displacement_m"]
    assert settlement[-1] == pytest.approx(drained, rel=1e-3)
    assert 0.3 < settlement[0] / drained < 0.7
