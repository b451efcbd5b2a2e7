"""Single-point paths against closed forms of critical-state soil mechanics and plasticity."""

import math

import numpy as np
import pytest

from poromech.scenarios import loader
from poromech.scenarios.material_point import run_case
from poromech.progress import Progress

QUIET = Progress(quiet=True)
LAMBDA, KAPPA, M, V0 = 0.11, 0.03, 1.0, 2.0
E, NU = 50e6, 0.3
K = E / (3 * (1 - 2 * NU))


def case(example, *overrides, material=None):
    """Run one example with ``--set``-style overrides; ``material`` replaces keys of [material]
    (None values delete them)."""
    data = loader.apply_overrides(loader.read_toml(loader.resolve_source(example)), overrides)
    for key, value in (material or {}).items():
        if value is None:
            data["material"].pop(key, None)
        else:
            data["material"][key] = value
    scenario = loader.validate(data, example, loader.EXAMPLES_DIR).model
    return run_case(scenario, QUIET)[1]


KAPPA_ELASTICITY = {"elasticity": "pressure-dependent", "shear_modulus": 19.2e6, "young_modulus": None, "poisson_ratio": None}


def test_drained_triaxial_nc_ends_at_critical_state():
    cols = case("mcc-drained-nc")
    # path q = 3 (p' - p'0) meets q = M p' at p' = 3 p'0 / (3 - M) = 150 kPa
    assert cols["q_Pa"][-1] / cols["p_eff_Pa"][-1] == pytest.approx(M, rel=5e-3)
    assert cols["p_eff_Pa"][-1] == pytest.approx(150e3, rel=5e-3)
    assert np.allclose(cols["q_Pa"], 3 * (cols["p_eff_Pa"] - 100e3), atol=1e-3)


def test_undrained_triaxial_nc_linear_elasticity():
    cols = case("mcc-undrained-nc")
    p = cols["p_eff_Pa"][-1]
    # on the CSL p_c = 2 p'; with linear elasticity and no volume change:
    # 2 p' = p_c0 exp((p'0 - p') / (K (lambda - kappa)/v0))   (compression positive)
    predicted = 0.5 * 100e3 * math.exp((100e3 - p) / (K * (LAMBDA - KAPPA) / V0))
    assert p == pytest.approx(predicted, rel=1e-6)
    assert cols["q_Pa"][-1] == pytest.approx(M * p, rel=1e-6)
    assert np.allclose(cols["volumetric_strain"], 0.0, atol=1e-15)
    # excess pore pressure = total minus effective mean stress change (B = 1)
    assert cols["pore_pressure_Pa"][-1] == pytest.approx(100e3 + cols["q_Pa"][-1] / 3 - p, rel=1e-9)


def test_undrained_triaxial_nc_pressure_dependent_elasticity():
    cols = case("mcc-undrained-nc", material=KAPPA_ELASTICITY)
    # classical result: p'_f = p'_0 (p_c0 / (2 p'_0))^Lambda, Lambda = (lambda - kappa) / lambda
    predicted = 100e3 * 0.5 ** ((LAMBDA - KAPPA) / LAMBDA)
    assert cols["p_eff_Pa"][-1] == pytest.approx(predicted, rel=1e-4)


def test_oedometric_nc_follows_ncl_slope():
    """1-D loading of NC clay with kappa-elasticity at constant Poisson's ratio: after a short
    transient the stress ratio is constant (K0) and e-ln p' has the NCL slope lambda."""
    cols = case("mcc-drained-nc", "path=[{type='oedometric', axial_strain=0.2, steps=400}]",
                material={**KAPPA_ELASTICITY, "shear_modulus": None, "poisson_ratio": 0.3})
    tail = slice(-200, None)
    slope = -np.polyfit(np.log(cols["p_eff_Pa"][tail]), cols["void_ratio"][tail], 1)[0]
    assert slope == pytest.approx(LAMBDA, rel=1e-6)
    eta = cols["q_Pa"][tail] / cols["p_eff_Pa"][tail]
    assert np.ptp(eta) < 1e-6


def test_isotropic_loading_and_unloading_slopes():
    cols = case(
        "mcc-drained-nc",
        "path=[{type='isotropic', pressure=400e3, steps=200}, {type='isotropic', pressure=150e3, steps=100}]",
        material=KAPPA_ELASTICITY,
    )
    load = cols["stage"] == 1
    unload = cols["stage"] == 2
    for rows, expected in ((load, LAMBDA), (unload, KAPPA)):
        slope = np.polyfit(np.log(cols["p_eff_Pa"][rows]), cols["void_ratio"][rows], 1)[0]
        assert slope == pytest.approx(-expected, rel=1e-6)


def test_strain_increment_independence():
    """Backward-Euler return mapping: q at 10 % axial strain of the OC drained test converges at
    first order as the increments shrink; 150 steps are within 0.5 % of the converged value."""
    q = {}
    for steps in (75, 150, 300, 600, 1200):
        cols = case("mcc-drained-oc", f"path=[{{type='drained-triaxial', axial_strain=0.1, steps={steps}}}]")
        q[steps] = cols["q_Pa"][-1]
    errors = np.array([abs(q[s] - q[1200]) for s in (75, 150, 300)])
    assert errors[1] / q[1200] < 5e-3
    rates = np.log2(errors[:-1] / errors[1:])
    assert np.all((rates > 0.8) & (rates < 1.3))


PHI, C0, S3 = math.radians(20.0), 20e3, 50e3
N_PHI = (1 + math.sin(PHI)) / (1 - math.sin(PHI))
ETA = 6 * math.sin(PHI) / (math.sqrt(3) * (3 - math.sin(PHI)))  # triaxial-compression matching
XI = 6 * math.cos(PHI) / (math.sqrt(3) * (3 - math.sin(PHI)))


def test_drucker_prager_triaxial_strength_is_mohr_coulomb():
    cols = case("drucker-prager-softening", "material.softening=none")
    sigma1 = S3 * N_PHI + 2 * C0 * math.sqrt(N_PHI)
    assert cols["q_Pa"][-1] == pytest.approx(sigma1 - S3, rel=1e-10)
    assert cols["q_Pa"].max() == pytest.approx(sigma1 - S3, rel=1e-10)


def test_drucker_prager_softening_matches_analytic_response():
    cols = case("drucker-prager-softening")
    # on the cone: sigma_1(c) with c = c(ebar); axial strain = elastic + plastic, where the
    # plastic axial strain is ebar / xi (1/sqrt(3) - eta_bar / 3) and eta_bar = 0 (psi = 0)
    ebar = cols["accumulated_plastic_strain"]
    c = cols["cohesion_Pa"]
    sigma1 = (XI * c + S3 * (1 / math.sqrt(3) + 2 * ETA / 3)) / (1 / math.sqrt(3) - ETA / 3)
    plastic = ebar > 0
    assert plastic.sum() > 300
    assert np.allclose(cols["q_Pa"][plastic], sigma1[plastic] - S3, rtol=1e-10)
    eps_a = (sigma1 - S3) / 10e6 + ebar / XI / math.sqrt(3)
    assert np.allclose(cols["axial_strain"][plastic], eps_a[plastic], rtol=1e-9)
    # cohesion follows the linear law down to the residual value
    assert np.allclose(c, np.maximum(C0 - 320e3 * ebar, 4e3), rtol=1e-12)
    assert c[-1] == 4e3


def test_drucker_prager_plane_strain_limit_load_is_mohr_coulomb():
    """Plane strain in x-z (eps_yy = 0), sigma_xx = -sigma_3, compression along z; associative
    and perfectly plastic. With the plane-strain matching the limit load is Mohr-Coulomb's."""
    s3, c0, phi = 50e3, 10e3, 30.0
    cols = case(
        "drucker-prager-softening",
        f"material.friction_angle={phi}", f"material.dilatancy_angle={phi}", f"material.cohesion={c0}",
        "material.matching='plane-strain'", "material.softening='none'", f"initial.confining_pressure={s3}",
        f"path=[{{type='table', steps=600, strain=[nan, 0, -0.3, 0, 0, 0], stress=[{-s3}, nan, nan, nan, nan, nan]}}]",
    )
    n_phi = (1 + math.sin(math.radians(phi))) / (1 - math.sin(math.radians(phi)))
    sigma1 = s3 * n_phi + 2 * c0 * math.sqrt(n_phi)
    # the limit is approached asymptotically as the out-of-plane stress settles
    assert cols["axial_stress_Pa"][-1] == pytest.approx(sigma1, rel=1e-4)
    assert cols["axial_stress_Pa"][-1] <= sigma1
    assert cols["lateral_stress_Pa"][-1] == pytest.approx(s3, rel=1e-12)


def test_unsaturated_peak_grows_with_suction_and_softening_is_stronger():
    scenario = loader.load("unsaturated-triaxial").model
    from poromech.scenarios.sweep import expand_sweep

    peaks, drops = [], []
    for _, variant in expand_sweep(scenario):
        cols = run_case(variant, QUIET)[1]
        peaks.append(cols["q_Pa"].max())
        drops.append(cols["q_Pa"].max() - cols["q_Pa"][-1])
    assert peaks[0] < peaks[1] < peaks[2]
    assert drops[0] < drops[1] < drops[2]


def test_wetting_collapse():
    cols = case("unsaturated-wetting")
    wet = cols["stage"] == 2
    # effective stress falls during wetting, yet the soil compacts: collapse
    assert cols["p_eff_Pa"][wet][-1] < cols["p_eff_Pa"][wet][0]
    assert cols["volumetric_strain"][wet][-1] > cols["volumetric_strain"][wet][0] + 5e-3
    # while it collapses the isotropic state sits on the yield surface: p' = apparent p_c
    collapsing = wet & (np.gradient(cols["plastic_volumetric_strain"]) > 0)
    assert collapsing.sum() > 50
    assert np.allclose(cols["p_eff_Pa"][collapsing], cols["apparent_preconsolidation_pressure_Pa"][collapsing], rtol=1e-9)
    # ends saturated, just inside the saturated NCL (the last few kPa of suction only unload)
    assert cols["degree_of_saturation"][-1] == 1.0
    assert cols["p_eff_Pa"][-1] == pytest.approx(150e3, rel=1e-12)
    assert 150e3 <= cols["preconsolidation_pressure_Pa"][-1] < 1.01 * 150e3
    # volume change = elastic + plastic, the hardening law integrated exactly
    plastic = (LAMBDA - KAPPA) / V0 * math.log(cols["preconsolidation_pressure_Pa"][-1] / 100e3)
    elastic = (cols["p_eff_Pa"][-1] - cols["p_eff_Pa"][0]) / K
    assert cols["volumetric_strain"][-1] == pytest.approx(plastic + elastic, rel=1e-9)


def test_wetting_at_low_stress_only_swells():
    cols = case("unsaturated-wetting", "path=[{type='suction', suction=0.0, steps=50}]")
    assert np.all(np.diff(cols["volumetric_strain"]) <= 1e-15)  # swelling only
    assert np.all(cols["plastic_volumetric_strain"] == 0.0)


def test_sweep_labels_carry_their_units():
    from poromech.scenarios.sweep import pretty_label

    assert pretty_label("suction=30000") == "suction 30 kPa"
    assert pretty_label("spacing=0.004") == "spacing 0.4 cm"
    assert pretty_label("platen_velocity=0.015") == "platen velocity 15 mm/s"
    assert pretty_label("air=active") == "air active"
