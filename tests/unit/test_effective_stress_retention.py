"""Effective stress of unsaturated media (seed 000 Eq. 156) and van Genuchten-Mualem."""

import numpy as np
import pytest

from poromech.porous_media import retention as vg
from poromech.porous_media import effective_stress as es

TOTAL = np.array([-100e3, -120e3, -200e3, 0.0, 0.0, 5e3])  # Mandel, tension positive


def test_signs_saturated_terzaghi():
    # a positive (compressive) pore pressure makes the effective stress less compressive
    eff = es.effective_stress(TOTAL, water_pressure=30e3)
    assert np.allclose(eff[:3], TOTAL[:3] + 30e3)
    assert np.allclose(eff[3:], TOTAL[3:])
    assert np.allclose(es.total_stress(eff, 30e3), TOTAL)


def test_equation_156_two_forms_agree():
    p_w, p_a, s_r, b = -20e3, 5e3, 0.6, 0.9
    first = es.effective_stress(TOTAL, p_w, p_a, s_r, b)
    suction = es.suction(p_a, p_w)
    second = TOTAL + (b * p_a - b * s_r * suction) * np.array([1, 1, 1, 0, 0, 0])
    assert np.allclose(first, second)
    # and through the net stress / suction split
    assert np.allclose(es.effective_from_net(es.net_stress(TOTAL, p_a), suction, s_r, p_a, b), first)


def test_suction_adds_compression_with_passive_air():
    eff = es.effective_from_net(TOTAL, suction_value=40e3, saturation=0.25)
    assert np.allclose(eff[:3], TOTAL[:3] - 10e3)


def test_tensor_layout_and_batches():
    tensors = np.stack([np.diag([-1.0, -2.0, -3.0])] * 4)
    out = es.effective_stress(tensors, np.arange(4.0))
    assert np.allclose(out[:, 0, 0], -1.0 + np.arange(4.0))
    assert np.allclose(out[:, 0, 1], 0.0)


def test_biot_coefficient():
    assert es.biot_coefficient(1e8, np.inf) == 1.0
    assert es.biot_coefficient(1e9, 4e10) == pytest.approx(0.975)


def test_van_genuchten_values_inverse_and_derivative():
    s_a, n, m = 10e3, 2.0, 0.5
    s = np.array([0.0, 5e3, 10e3, 20e3, 40e3, 1e6])
    se = vg.effective_saturation(s, s_a, n, m)
    assert se[0] == 1.0
    assert se[2] == pytest.approx(2 ** -0.5)
    assert np.allclose(vg.suction_from_effective_saturation(se[1:], s_a, n, m), s[1:], rtol=1e-12)
    h = 1e-3
    fd = (vg.effective_saturation(s[1:] + h, s_a, n, m) - vg.effective_saturation(s[1:] - h, s_a, n, m)) / (2 * h)
    assert np.allclose(vg.effective_saturation_derivative(s[1:], s_a, n, m), fd, rtol=1e-6)
    assert vg.degree_of_saturation(20e3, s_a, n, m, 0.1) == pytest.approx(0.1 + 0.9 * 5 ** -0.5)


def test_mualem_limits_and_regularisation():
    m, delta = 0.5, 1e-3
    se = np.linspace(0.0, 1.0, 20001)
    kr = vg.relative_permeability(se, m, delta)
    assert kr[0] == 0.0 and kr[-1] == 1.0
    assert np.all(np.diff(kr) >= 0)
    slope = np.diff(kr) / np.diff(se)
    assert np.max(slope) < 200.0  # bounded thanks to the linear cap
    # the raw Mualem slope grows without bound towards full saturation
    x, h = 1.0 - 1e-10, 1e-12
    raw_slope = (vg.relative_permeability(x + h, m, 0.0) - vg.relative_permeability(x - h, m, 0.0)) / (2 * h)
    assert raw_slope > 1e4
    # continuity at the junction
    s_c = 1.0 - delta
    assert vg.relative_permeability(s_c + 1e-12, m, delta) == pytest.approx(vg.relative_permeability(s_c, m, 0.0), rel=1e-6)
    # Mualem closed form at a sample point
    assert vg.relative_permeability(0.5, m, delta) == pytest.approx(0.5**0.5 * (1 - (1 - 0.5**2) ** 0.5) ** 2)
