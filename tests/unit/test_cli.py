"""The command line: commands, validation messages, overrides, result files, overwrite guard."""

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import meshio
import numpy as np
import pytest

from poromech.cli import main
from poromech.io.results import read_csv, sha256_of_file
from poromech.scenarios import loader


def run_cli(*args):
    """Run the CLI in a subprocess (exercises the installed entry point's module path)."""
    return subprocess.run([sys.executable, "-m", "poromech.cli", *args], capture_output=True, text=True)


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD = """
kind = "terzaghi"
[column]
height = 1.0
[soil]
constrained_modulus = 1e7
consolidation_coefficient = 1e-6
[load]
stress = 1e5
[output]
time_steps = 20
frames = 3
"""


def test_version_and_help():
    out = run_cli("--version")
    assert out.returncode == 0 and out.stdout.startswith("poromech ")
    for cmd in ([], ["run"], ["check"], ["examples"]):
        out = run_cli(*cmd, "-h")
        assert out.returncode == 0 and "usage:" in out.stdout


def test_examples_lists_names_and_location(capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    assert "terzaghi" in out and "consolidation-fit" in out
    assert "TOML files live in" in out


def test_check_prints_resolved_toml(tmp_path, capsys):
    assert main(["check", str(write(tmp_path, GOOD))]) == 0
    resolved = tomllib.loads(capsys.readouterr().out)
    assert resolved["output"]["tolerance"] == 1e-10  # default filled in
    assert resolved["column"]["drainage"] == "one-sided"


@pytest.mark.parametrize(
    "text, key, expect",
    [
        (GOOD.replace("height = 1.0", "height = -1.0"), "column.height", "greater than 0"),
        (GOOD.replace("height = 1.0", 'height = "tall"'), "column.height", "valid number"),
        (GOOD.replace("height = 1.0", "height = 1.0\nheigth = 2.0"), "column.heigth", "unknown key; expected one of: drainage, height"),
        (GOOD.replace("stress = 1e5", ""), "load.stress", "missing required key"),
        (GOOD.replace('kind = "terzaghi"', 'kind = "terzagi"'), "kind", "unknown kind"),
        (GOOD.replace("consolidation_coefficient = 1e-6", ""), "soil", "give consolidation_coefficient"),
        (GOOD.replace("[load]", "[load\n"), "s.toml", "not valid TOML"),
    ],
)
def test_bad_scenarios_exit_2_naming_the_key(tmp_path, text, key, expect):
    out = run_cli("run", str(write(tmp_path, text)), "--out", str(tmp_path / "out"))
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert key in out.stderr and expect in out.stderr, out.stderr
    assert not (tmp_path / "out").exists()  # nothing started


def test_negative_permeability_message(tmp_path):
    text = GOOD.replace("consolidation_coefficient = 1e-6", "permeability = -1e-12\nfluid_viscosity = 1e-3")
    out = run_cli("check", str(write(tmp_path, text)))
    assert out.returncode == 2
    assert "soil.permeability = -1e-12: Input should be greater than 0" in out.stderr


def test_set_overrides_are_typed_and_validated(tmp_path, capsys):
    path = write(tmp_path, GOOD)
    assert main(["check", str(path), "--set", "load.stress=2.5e5", "--set", "column.drainage=two-sided"]) == 0
    resolved = tomllib.loads(capsys.readouterr().out)
    assert resolved["load"]["stress"] == 2.5e5
    assert resolved["column"]["drainage"] == "two-sided"
    assert main(["check", str(path), "--set", "column.drainage=sideways"]) == 2
    assert "column.drainage = 'sideways'" in capsys.readouterr().err
    assert main(["check", str(path), "--set", "nonsense"]) == 2


def test_run_writes_the_documented_result_directory(tmp_path):
    out_dir = tmp_path / "res"
    assert main(["run", str(write(tmp_path, GOOD)), "--out", str(out_dir), "--quiet"]) == 0
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["kind"] == "terzaghi"
    assert summary["scenario_sha256"] == sha256_of_file(out_dir / "scenario.toml")
    assert summary["final_settlement_m"] == pytest.approx(1e5 * 1.0 / 1e7)
    assert summary["wall_time_s"] > 0 and summary["poromech_version"]

    curve = read_csv(out_dir / "consolidation.csv")
    assert list(curve) == [
        "time_s", "time_factor", "degree_of_consolidation", "settlement_m", "pore_pressure_at_undrained_face_Pa"
    ]
    assert len(curve["time_s"]) == 21
    assert np.all(np.diff(curve["degree_of_consolidation"]) > 0)
    assert np.allclose(curve["time_factor"], 1e-6 * curve["time_s"] / 1.0**2)

    pvd = (out_dir / "fields" / "series.pvd").read_text()
    vtus = sorted((out_dir / "fields").glob("*.vtu"))
    assert len(vtus) == 3 and all(v.name in pvd for v in vtus)
    mesh = meshio.read(vtus[-1])
    assert mesh.cells[0].type == "line"
    assert set(mesh.point_data) == {"pore_pressure_Pa", "displacement_m"}
    assert mesh.point_data["displacement_m"].shape == (101, 3)
    for name in ("isochrones", "degree_of_consolidation", "settlement"):
        assert (out_dir / "figures" / f"{name}.png").stat().st_size > 10_000

    # the resolved scenario reproduces the run exactly
    again = tmp_path / "again"
    assert main(["run", str(out_dir / "scenario.toml"), "--out", str(again), "--quiet"]) == 0
    assert (again / "consolidation.csv").read_text() == (out_dir / "consolidation.csv").read_text()
    assert sha256_of_file(again / "scenario.toml") == summary["scenario_sha256"]


def test_overwrite_protection(tmp_path, capsys):
    path = write(tmp_path, GOOD)
    out_dir = tmp_path / "res"
    out_dir.mkdir()
    (out_dir / "precious.txt").write_text("keep me")
    assert main(["run", str(path), "--out", str(out_dir), "--quiet"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (out_dir / "precious.txt").read_text() == "keep me"
    assert main(["run", str(path), "--out", str(out_dir), "--quiet", "--overwrite"]) == 0
    assert (out_dir / "summary.json").exists()


def test_default_run_is_the_default_example(tmp_path, monkeypatch):
    from poromech.cli import DEFAULT_EXAMPLE

    monkeypatch.chdir(tmp_path)
    small = ["specimen.dimension=2", "specimen.spacing=0.01", "specimen.horizon=0.03", "loading.steps=3",
             "sweep={key='initial.suction', values=[30e3]}"]
    assert main(["run", "--quiet"] + [arg for item in small for arg in ("--set", item)]) == 0
    summary = json.loads(Path(f"results/{DEFAULT_EXAMPLE}/summary.json").read_text())
    assert summary["kind"] == "pd-compression"


def test_consolidation_fit_example(tmp_path):
    out_dir = tmp_path / "fit"
    assert main(["run", "consolidation-fit", "--out", str(out_dir), "--quiet"]) == 0
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["consolidation_coefficient_m2_per_s"] == pytest.approx(3.04e-4, rel=0.02)
    assert summary["constrained_modulus_Pa"] == pytest.approx(3.49e6, rel=0.02)
    assert (out_dir / "figures" / "fit_settlement.png").exists()
    assert set(read_csv(out_dir / "fitted_curves.csv")) == {"time_s", "pore_pressure_fit_Pa", "settlement_fit_m"}


def test_fit_with_missing_data_file(tmp_path):
    text = (Path(__file__).parents[2] / "poromech/examples/consolidation-fit.toml").read_text()
    out = run_cli("check", str(write(tmp_path, text)))
    assert out.returncode == 2
    assert "data.file" in out.stderr and "not found" in out.stderr


def test_result_files_have_ordinary_permissions(tmp_path):
    import os
    import stat

    out = tmp_path / "perm"
    assert main(["run", str(write(tmp_path, GOOD)), "--out", str(out), "--quiet"]) == 0
    mask = os.umask(0)
    os.umask(mask)
    mode = stat.S_IMODE((out / "summary.json").stat().st_mode)
    assert mode == 0o666 & ~mask


def test_every_built_in_example_validates():
    """Each shipped TOML passes its schema (a typo in an example would otherwise surface only
    when someone runs it)."""
    for name, kind, _title, _path in loader.list_examples():
        assert loader.load(name).kind == kind
