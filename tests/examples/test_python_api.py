"""The Python scripts of ``examples/python`` (each a PD, MPM or DEM run in about 20 lines with
at most three imports) run and give what their physics says."""

import ast
import runpy
from pathlib import Path

import numpy as np
import pytest

SCRIPTS = Path(__file__).parents[2] / "examples" / "python"


def run_script(name: str) -> dict:
    return runpy.run_path(str(SCRIPTS / f"{name}.py"), run_name="__main__")


def test_scripts_use_at_most_three_imports():
    for path in SCRIPTS.glob("*.py"):
        tree = ast.parse(path.read_text())
        imports = [node for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))]
        assert len(imports) <= 3, path.name
        assert len(path.read_text().splitlines()) <= 30, path.name


def test_pd_consolidation_script_follows_terzaghi():
    from poromech.reference.terzaghi import degree_of_consolidation

    g = run_script("pd_consolidation")
    column, table = g["column"], g["table"]
    y_top = float(np.mean(column.y[column.top]))
    # the undrained excess carries the whole load (incompressible constituents): U(T_v) of the final
    # settlement, T_v on the drainage path from the drained base to the loaded row
    time_factor = g["cv"] * table["time_s"][-1] / y_top**2
    expected = float(degree_of_consolidation(time_factor)[0]) * column.load_stress * y_top / column.modulus
    assert g["p0"] == pytest.approx(column.load_stress, rel=1e-3)
    assert table["settlement_m"][-1] == pytest.approx(expected, rel=0.015)  # measured -1.1 % at dx = 1 cm


def test_pd_compression_script_loads_and_yields():
    table = run_script("pd_compression")["table"]
    stress = table["axial_stress_Pa"]
    assert stress[0] == pytest.approx(50e3, rel=0.02)  # the confining pressure before the platen moves
    assert np.all(np.diff(stress) > 0)
    # the elastic slope of plane strain would give 50 kPa + E/(1 - nu^2) 3 % = 710 kPa: it yields well below
    assert stress[-1] < 0.5 * (50e3 + 20e6 / (1 - 0.3**2) * 0.03)


def test_mpm_panel_script_reaches_the_unconfined_strength():
    table = run_script("mpm_panel")["table"]
    # Mohr-Coulomb's unconfined strength 2 c cos(phi) / (1 - sin(phi)) = 69.3 kPa over the 0.2 m width;
    # the rough plates confine the ends and raise it (measured 15.1 kN/m)
    ucs = 2 * 20e3 * np.cos(np.radians(30)) / (1 - np.sin(np.radians(30)))
    assert ucs * 0.2 < table["force_N"].max() < 1.3 * ucs * 0.2


@pytest.mark.xdist_group("second")  # beside the grain-scale tests, which compile the DEM kernels (tests/conftest.py)
def test_dem_packing_script_contact_stress_equals_wall_stress():
    g = run_script("dem_packing")
    assert g["wall"] > 1e3
    assert abs(g["contact"] - g["wall"]) < 1e-4 * g["wall"]  # measured 1.1e-6 after relaxation
