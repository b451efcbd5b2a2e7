"""Hilf's (1948) undrained compression of an unsaturated soil: the closed-form (one scalar
equation) reference of the undrained step of the active-air solvers."""

from __future__ import annotations

from ..porous_media.pore_air import PoreAir
from ..porous_media.retention import VanGenuchtenSoil, suction_from_effective_saturation


def hilf_undrained_compression(soil: VanGenuchtenSoil, air: PoreAir, modulus: float, load: float,
                               initial_suction: float) -> tuple[float, float, float]:
    """Hilf's (1948) undrained compression of an unsaturated soil, with the van Genuchten
    curve: neither fluid leaves, the water is incompressible (its volume ``(n + eps) S_r``
    stays ``n S_r0``), the air obeys Boyle's law (``(n + eps)(1 - S_r) (p_a + p_atm)`` stays
    ``n (1 - S_r0) p_atm``), no air dissolves, incompressible grains (alpha = 1); a uniform
    oedometric strain eps (tension positive) under the total stress ``load`` (compression
    positive) with ``M eps = -load + pbar - pbar_0``, ``pbar = S_r p_w + (1 - S_r) p_a``
    (Bishop, chi = S_r). Starts at ``p_w = -s_0``, ``p_a = 0``. Returns (p_w, p_a, eps)."""
    from scipy.optimize import brentq

    n, atm = soil.porosity, air.atmospheric_pressure
    if soil.residual_saturation != 0.0:
        raise ValueError("hilf_undrained_compression takes a soil without residual saturation")
    sat0 = float(soil.saturation(initial_suction))
    pbar0 = -sat0 * initial_suction

    def state(eps):
        sat = n * sat0 / (n + eps)
        suction = float(suction_from_effective_saturation(sat, soil.air_entry_pressure, soil.n, soil.m))
        p_a = atm * (n * (1.0 - sat0) / ((n + eps) * (1.0 - sat)) - 1.0)
        return p_a - suction, p_a, sat

    def residual(eps):
        p_w, p_a, sat = state(eps)
        return modulus * eps + load - (sat * p_w + (1.0 - sat) * p_a - pbar0)

    eps = brentq(residual, -load / modulus, 0.0, xtol=1e-16, rtol=1e-14)
    p_w, p_a, _ = state(eps)
    return p_w, p_a, eps
