"""The fit recovers known parameters from synthetic noisy data."""

import numpy as np
import pytest

from poromech.reference.terzaghi import Terzaghi
from poromech.calibration.consolidation import (
    SYNTHETIC_EXAMPLE,
    fit_consolidation,
    synthetic_consolidation_data,
    synthetic_example_data,
)
from poromech.io.results import read_csv
from poromech.scenarios.loader import EXAMPLES_DIR

TRUE_CV = SYNTHETIC_EXAMPLE["consolidation_coefficient"]
TRUE_E = SYNTHETIC_EXAMPLE["constrained_modulus"]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_recovers_cv_and_modulus_with_two_percent_noise(seed):
    data = synthetic_example_data(seed=seed)
    fit = fit_consolidation(
        0.06, 2.0e4, data["time_s"], pore_pressure=data["pore_pressure_Pa"], sensor_height=0.06,
        settlement=data["settlement_m"],
    )
    assert fit.consolidation_coefficient == pytest.approx(TRUE_CV, rel=0.02)
    assert fit.constrained_modulus == pytest.approx(TRUE_E, rel=0.02)
    # the reported standard errors are of the size of the actual errors (not wildly off)
    assert abs(fit.consolidation_coefficient - TRUE_CV) < 4 * fit.consolidation_coefficient_std
    assert abs(fit.constrained_modulus - TRUE_E) < 4 * fit.constrained_modulus_std


def test_pressure_only_fits_cv_only():
    data = synthetic_example_data(seed=7)
    fit = fit_consolidation(0.06, 2.0e4, data["time_s"], pore_pressure=data["pore_pressure_Pa"], sensor_height=0.06)
    assert fit.constrained_modulus is None
    assert fit.consolidation_coefficient == pytest.approx(TRUE_CV, rel=0.02)


def test_settlement_only_two_sided_standard_errors_are_calibrated():
    # From settlements alone c_v is less well determined (about 2.6 % standard error at this noise
    # level), so check the honesty of the reported errors over many noise draws instead:
    # z = (estimate - truth) / std should have unit spread.
    sol = Terzaghi(0.1, 5e-7, 8e6, 5e4, "two-sided")
    times = sol.time_from_factor(np.geomspace(1e-3, 2.0, 80))
    z_cv, z_e = [], []
    for seed in range(12):
        data = synthetic_consolidation_data(sol, times, 0.05, 0.02, seed=seed)
        fit = fit_consolidation(0.1, 5e4, times, drainage="two-sided", settlement=data["settlement_m"])
        z_cv.append((fit.consolidation_coefficient - 5e-7) / fit.consolidation_coefficient_std)
        z_e.append((fit.constrained_modulus - 8e6) / fit.constrained_modulus_std)
        assert fit.constrained_modulus == pytest.approx(8e6, rel=0.03)
    for z in (np.array(z_cv), np.array(z_e)):
        assert np.all(np.abs(z) < 4.0)
        assert 0.5 < np.sqrt(np.mean(z**2)) < 1.6


def test_shipped_example_data_is_reproducible():
    shipped = read_csv(EXAMPLES_DIR / "data" / "consolidation_synthetic.csv")
    regenerated = synthetic_example_data()
    for key, values in regenerated.items():
        assert np.allclose(shipped[key], values, rtol=1e-14, atol=0)


def test_fit_rejects_nan_data():
    data = synthetic_example_data()
    data["settlement_m"][3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fit_consolidation(0.06, 2e4, data["time_s"], settlement=data["settlement_m"])
