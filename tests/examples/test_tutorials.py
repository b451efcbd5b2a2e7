"""The tutorials of ``examples/tutorials`` run at small sizes, write their figures, and give
what their physics says (the docs show the same scripts, run at full size)."""

import runpy
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

from poromech.io.results import read_csv

TUTORIALS = Path(__file__).parents[2] / "examples" / "tutorials"


def run_tutorial(name: str, *args: str) -> dict:
    argv = sys.argv
    sys.argv = [name, *args]
    try:
        return runpy.run_path(str(TUTORIALS / f"{name}.py"), run_name="__main__")
    finally:
        sys.argv = argv


def test_pd_specimen_from_pieces(tmp_path):
    g = run_tutorial("pd_specimen_from_pieces", str(tmp_path), "--spacing", "0.01")
    assert (tmp_path / "figures" / "pd_specimen.png").exists()
    curve = read_csv(tmp_path / "load_curve.csv")
    assert abs(curve["platen_stress_Pa"][0]) < 1.0 and curve["axial_strain"][-1] == pytest.approx(0.04)  # unloaded start
    # rough platens confine the ends: the peak lies above the plane-strain unconfined strength of
    # the non-associated cone, below the associated one's 2 c cos(phi) / (1 - sin(phi)) = 69.3 kPa times 2
    assert 30e3 < curve["platen_stress_Pa"].max() < 2 * 69.3e3
    last = meshio.read(sorted((tmp_path / "fields").glob("*.vtu"))[-1])
    assert np.max(last.point_data["plastic_strain"]) > 0.01  # it yielded
    assert g["n"] == last.points.shape[0]


def test_material_point_own_parameters_reaches_the_critical_state(tmp_path):
    g = run_tutorial("material_point_own_parameters", str(tmp_path), "--steps", "100")
    assert (tmp_path / "figures" / "material_point.png").exists()
    assert g["ratio"] == pytest.approx(g["M"], rel=0.005)  # measured 0.9983
    assert g["p"][-1] == pytest.approx(g["p_cs"], rel=0.005)  # 224.8 against 225 kPa


def test_fit_consolidation_data_recovers_the_parameters(tmp_path):
    g = run_tutorial("fit_consolidation_data", str(tmp_path))
    assert (tmp_path / "figures" / "consolidation_fit.png").exists()
    fit = g["fit"]  # the shipped data: c_v = 3.04e-4 m^2/s, E = 3.49 MPa with 2 % noise
    assert fit.consolidation_coefficient == pytest.approx(3.04e-4, rel=0.02)  # measured 3.022e-4
    assert fit.constrained_modulus == pytest.approx(3.49e6, rel=0.02)  # measured 3.501e6
