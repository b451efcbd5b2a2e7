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


def test_pd_coupled_consolidation_follows_terzaghi(tmp_path):
    g = run_tutorial("pd_coupled_consolidation", str(tmp_path), "--spacing", "0.01")
    assert (tmp_path / "figures" / "pd_consolidation.png").exists()
    assert g["p0"] == pytest.approx(g["load"], rel=1e-3)  # incompressible grains: the fluid carries the load
    for tv in (0.1, 0.3, 1.0):  # measured 1.7, 2.6 and 1.8 % of p0 at dx = 1 cm (the 2 % edge of T_v = 0.02 is the front)
        assert g["errors"][tv] < 0.03
    settlement, terzaghi, t_c = g["settlement"], g["terzaghi"], g["t_c"]
    # measured -1.1 % at dx = 1 cm and -0.6 % at 0.5 cm: first order in the spacing
    assert settlement["settlement_m"][-1] == pytest.approx(float(terzaghi.settlement(t_c)[0]), rel=0.015)


def test_mpm_panel_peaks_near_the_unconfined_strength_and_softens(tmp_path):
    g = run_tutorial("mpm_panel", str(tmp_path), "--cell", "0.05")
    assert (tmp_path / "figures" / "mpm_panel.png").exists()
    force = g["table"]["force_N_per_m"]
    # Mohr-Coulomb's unconfined strength 2 c cos(phi) / (1 - sin(phi)) times the width; rough
    # plates raise the peak, bifurcation cuts it short (measured 0.95 of it at both cell sizes)
    strength = 2 * 20e3 * np.cos(np.radians(20)) / (1 - np.sin(np.radians(20))) * 0.5
    assert 0.8 * strength < force.max() < 1.1 * strength
    assert force[-1] < 0.6 * force.max()  # softened in bands (measured 0.41)
    assert 0.1 < g["bifurcated"].mean() < 0.9  # in bands, not everywhere


@pytest.mark.xdist_group("second")  # beside the grain-scale tests, which compile the DEM kernels (tests/conftest.py)
def test_dem_packing_effective_stress_equals_the_wall_stress(tmp_path):
    g = run_tutorial("dem_packing_effective_stress", str(tmp_path), "--particles", "60")
    assert (tmp_path / "figures" / "dem_effective_stress.png").exists()
    table = g["table"]
    assert np.all(np.diff(table["effective_stress_yy_Pa"]) > 0)
    # in equilibrium the contact-force stress of the whole box is the walls' stress (measured 1.8e-6)
    assert np.allclose(table["effective_stress_yy_Pa"], table["wall_stress_yy_Pa"], rtol=1e-4)
    assert np.allclose(table["effective_stress_xx_Pa"], table["wall_stress_xx_Pa"], rtol=1e-4)
    # the volume average of the particles' stresses is the same tensor (Eq. 12 summed gives Eq. 16)
    assert np.allclose(table["particle_average_yy_Pa"], table["effective_stress_yy_Pa"], rtol=1e-9)
    assert g["total"][1, 1] == pytest.approx(g["sigma"][1, 1] - 2e3)
