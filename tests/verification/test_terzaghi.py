"""Terzaghi consolidation against classical values and independent evaluations."""

import numpy as np
import pytest

from poromech.reference.terzaghi import Terzaghi, degree_of_consolidation, time_factor_for_degree


def brute_force_fourier(z, tv, terms=200_000):
    """Eq. 17 and the integral of Eq. 18 summed with a fixed, very large number of terms."""
    n = 2.0 * np.arange(terms) + 1.0
    m = n * np.pi / 2.0
    decay = np.exp(-(m**2) * tv)
    p = (4.0 / (n * np.pi) * np.sin(np.outer(z, m)) * decay).sum(axis=1)
    integral = (2.0 / m**2 * (1.0 - np.cos(np.outer(z, m))) * decay).sum(axis=1)
    return p, integral


@pytest.mark.parametrize("degree, expected", [(0.5, 0.197), (0.9, 0.848)])
def test_classical_time_factors(degree, expected):
    # textbook values to three digits; 0.2 % tolerance as required
    assert time_factor_for_degree(degree) == pytest.approx(expected, rel=2e-3)


def test_degree_at_textbook_time_factors():
    assert degree_of_consolidation(0.197)[0] == pytest.approx(0.5, rel=2e-3)
    assert degree_of_consolidation(0.848)[0] == pytest.approx(0.9, rel=2e-3)


def test_short_time_asymptote():
    # U = 2 sqrt(T_v / pi) holds to machine precision for T_v << 1 (image terms negligible)
    tv = np.array([1e-8, 1e-6, 1e-4, 1e-2])
    assert np.allclose(degree_of_consolidation(tv), 2 * np.sqrt(tv / np.pi), rtol=1e-9, atol=0)


def test_initial_pressure_equals_load_in_interior():
    sol = Terzaghi(0.5, 1e-6, 1e7, 3.0e4)
    y = np.linspace(0.0, 0.5, 51)
    p0 = sol.pore_pressure(y, 0.0)
    assert p0[0] == 0.0
    assert np.all(p0[1:] == 3.0e4)
    # just after loading, the interior still carries the whole load
    p_early = sol.pore_pressure(y[5:], sol.time_from_factor(1e-8))
    assert np.allclose(p_early, 3.0e4, rtol=1e-12)


def test_final_settlement():
    sol = Terzaghi(2.0, 3e-7, 5e6, 1e5)
    assert sol.final_settlement == pytest.approx(1e5 * 2.0 / 5e6)
    assert sol.settlement(sol.time_from_factor(50.0))[0] == pytest.approx(sol.final_settlement, rel=1e-12)
    assert sol.displacement(2.0, sol.time_from_factor(50.0))[0] == pytest.approx(sol.final_settlement, rel=1e-12)


@pytest.mark.parametrize("tol", [1e-4, 1e-8, 1e-12])
@pytest.mark.parametrize("tv", [1e-5, 1e-3, 0.05, 0.3, 1.0, 3.0])
def test_truncation_error_below_bound(tv, tol):
    sol = Terzaghi(1.0, 1.0, 1.0, 1.0, tol=tol)
    z = np.linspace(0.0, 1.0, 41)
    p_ref, integral_ref = brute_force_fourier(z, tv)
    if tv < 1e-3:  # the brute-force Fourier series itself is not converged that early
        p_ref = None
    if p_ref is not None:
        assert np.max(np.abs(sol.pore_pressure(z, tv) - p_ref)) < tol
    assert np.max(np.abs(sol.displacement(z, tv) - (z - integral_ref))) < tol + 1e-12


def test_two_sided_mirrors_one_sided():
    one = Terzaghi(1.0, 2e-6, 4e6, 1e4, "one-sided")
    two = Terzaghi(2.0, 2e-6, 4e6, 1e4, "two-sided")
    t = 1.5e5
    y = np.linspace(0, 1, 21)
    assert np.allclose(two.pore_pressure(y, t), one.pore_pressure(y, t))
    assert np.allclose(two.pore_pressure(2.0 - y, t), one.pore_pressure(y, t))
    assert two.settlement(t)[0] == pytest.approx(2 * one.settlement(t)[0], rel=1e-12)
    assert two.displacement(2.0, t)[0] == pytest.approx(two.settlement(t)[0], rel=1e-12)


def test_displacement_consistent_with_pressure():
    # u(y) = int_0^y (stress - p)/E dy: check by quadrature of the pressure field
    sol = Terzaghi(1.0, 1e-6, 2e6, 5e4)
    t = sol.time_from_factor(0.15)
    y = np.linspace(0, 1, 4001)
    strain = (sol.stress - sol.pore_pressure(y, t)) / sol.constrained_modulus
    u_quad = np.concatenate([[0.0], np.cumsum(0.5 * (strain[1:] + strain[:-1]) * np.diff(y))])
    assert np.allclose(sol.displacement(y, t), u_quad, atol=1e-9 * sol.final_settlement)


@pytest.mark.parametrize("bad", [dict(height=0.0), dict(consolidation_coefficient=-1.0), dict(constrained_modulus=np.nan)])
def test_bad_parameters_raise(bad):
    args = dict(height=1.0, consolidation_coefficient=1.0, constrained_modulus=1.0, stress=1.0) | bad
    with pytest.raises(ValueError, match=next(iter(bad))):
        Terzaghi(**args)
