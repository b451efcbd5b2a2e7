"""The material-point scenario kind through the command line: every built-in example runs, the
CSV has the documented columns, sweeps work, bad material tables are caught."""

import json

import pytest

from poromech.cli import main
from poromech.io.results import read_csv
from poromech.scenarios import loader

MATERIAL_POINT_EXAMPLES = [name for name, kind, *_ in loader.list_examples() if kind == "material-point"]
DOCUMENTED = {
    "stage", "axial_strain", "volumetric_strain", "p_eff_Pa", "q_Pa", "p_net_Pa", "axial_stress_Pa",
    "lateral_stress_Pa", "pore_pressure_Pa", "suction_Pa", "degree_of_saturation", "void_ratio",
    "specific_volume", "plastic_volumetric_strain", "plastic_shear_strain",
}


def test_expected_examples_exist():
    assert set(MATERIAL_POINT_EXAMPLES) >= {
        "mcc-drained-nc", "mcc-undrained-nc", "mcc-drained-oc", "mcc-undrained-oc",
        "unsaturated-triaxial", "unsaturated-wetting", "drucker-prager-softening",
    }


@pytest.mark.parametrize("name", MATERIAL_POINT_EXAMPLES)
def test_example_runs_and_writes_documented_files(tmp_path, name):
    out = tmp_path / name
    assert main(["run", name, "--out", str(out), "--quiet"]) == 0
    cols = read_csv_any(out / "material_point.csv")
    assert DOCUMENTED <= set(cols)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == "material-point"
    for fig in ("q_axial_strain", "e_lnp", "stress_path"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 10_000
    if "cam-clay" == summary["material_model"]:
        assert {"preconsolidation_pressure_Pa", "apparent_preconsolidation_pressure_Pa"} <= set(cols)


def read_csv_any(path):
    """The CSV may hold a text column (``case``) when a sweep ran; read the numeric ones."""
    lines = path.read_text().splitlines()
    names = lines[0].split(",")
    return {n: [row.split(",")[i] for row in lines[1:]] for i, n in enumerate(names)}


def test_sweep_cases_in_one_csv(tmp_path):
    out = tmp_path / "sweep"
    assert main(["run", "unsaturated-triaxial", "--out", str(out), "--quiet", "--set", "path=[{type='drained-triaxial', axial_strain=0.05, steps=50}]"]) == 0
    cols = read_csv_any(out / "material_point.csv")
    assert sorted(set(cols["case"])) == ["suction=20000", "suction=30000", "suction=40000"]
    summary = json.loads((out / "summary.json").read_text())
    assert [c["case"] for c in summary["cases"]] == ["suction=20000", "suction=30000", "suction=40000"]


def test_single_case_csv_is_numeric(tmp_path):
    out = tmp_path / "single"
    assert main(["run", "mcc-drained-nc", "--out", str(out), "--quiet", "--set", "path=[{type='drained-triaxial', axial_strain=0.01, steps=10}]"]) == 0
    cols = read_csv(out / "material_point.csv")
    assert len(cols["q_Pa"]) == 11


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["material.swelling_index=0.5"], "compression_index (lambda) must exceed swelling_index"),
        (["material.young_modulus=-1"], "material.young_modulus = -1"),
        (["material.model='von-mises'"], "material: Input tag 'von-mises'"),
        (["material.yung=1"], "material.yung: unknown key; expected one of: compression_index, critical_state_slope"),
        (["initial.suction=1e4"], "needs a [hydraulics] retention curve"),
        (["path=[{type='triaxial', axial_strain=0.1}]"], "path[0]"),
        (["path=[{type='table', strain=[0,0,0,0,0,0], stress=[0,0,0,0,0,0]}]"], "give exactly one of strain[0] or stress[0]"),
        (["sweep={key='initial.nope', values=[1]}"], "no key 'nope'"),
        (["sweep={key='initial.porosity', values=[1.5]}"], "porosity"),
    ],
)
def test_bad_material_point_scenarios(capsys, overrides, message):
    args = ["check", "mcc-drained-nc"]
    for item in overrides:
        args += ["--set", item]
    status = main(args)
    err = capsys.readouterr().err
    assert status == 2
    assert message in err


def test_stress_beyond_strength_reports_where(tmp_path, capsys):
    # asking for a deviatoric stress beyond the cone's strength under stress control cannot converge
    out = tmp_path / "fail"
    status = main(["run", "drucker-prager-softening", "--out", str(out), "--quiet", "--set",
                   "path=[{type='table', steps=20, strain=[nan, nan, nan, 0, 0, 0], stress=[-5e4, -5e4, -1e6, nan, nan, nan]}]"])
    assert status == 3
    err = capsys.readouterr().err
    assert "stage 1" in err and "step" in err
    assert (out / "scenario.toml").exists() and not (out / "summary.json").exists()
