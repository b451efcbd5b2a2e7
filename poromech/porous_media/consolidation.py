"""Consolidation coefficients and undrained responses of a 1-D (oedometric) column: the
constants that set the time factor T_v = c_v t / H_dr^2 and the initial excess pore pressure.

Saturated (Biot, constrained modulus M_oed of the skeleton, storage S, Biot coefficient alpha)::

    c_v = (k / mu) / (S + alpha^2 / M_oed),      p_0 = alpha q / (alpha^2 + S M_oed)

Unsaturated with passive air, linearised about the suction s_0 (retention capacity
C = n dS_r/dp_w, Bishop's chi = S_r so the pore shift is alpha S_r p_w and its derivative
phi' = alpha (S_r - C s_0 / n))::

    c_v = (k k_r / mu) / (C + S + alpha S_r phi' / M_oed),   p_0 = alpha S_r q / (M_oed (C + S) + alpha S_r phi')

Pressures positive in compression; q the applied total vertical stress [Pa].
"""

from __future__ import annotations


def saturated_consolidation(conductivity: float, storage: float, biot: float, modulus: float,
                            load: float) -> tuple[float, float]:
    """(c_v [m^2/s], undrained excess p_0 [Pa]) of a saturated column; ``conductivity`` k / mu."""
    cv = conductivity / (storage + biot * biot / modulus)
    p0 = biot * load / (biot * biot + storage * modulus)
    return cv, p0


def plate_compression_consolidation(conductivity: float, storage: float, biot: float, shear_modulus: float,
                                    p_wave_modulus: float, strain: float) -> tuple[float, float]:
    """(c [m^2/s], undrained excess p_0 [Pa]) of a saturated plane-strain block compressed by a
    vertical strain ``strain`` (> 0 shortening) between smooth rigid plates, its lateral faces
    free and drained (the displacement-controlled Mandel problem). The fields depend on x only:
    sigma_xx = 0 everywhere and eps_yy is held, so d(eps_v) = alpha dp / M, and the pressure
    obeys ``(S + alpha^2 / M) dp/dt = (k / mu) d2p/dx2`` from ``p_0 = 2 alpha G eps / M /
    (S + alpha^2 / M)``: Terzaghi's solution across the width (G the shear, M the P-wave
    modulus of the skeleton)."""
    compliance = storage + biot * biot / p_wave_modulus
    return conductivity / compliance, 2.0 * biot * shear_modulus * strain / p_wave_modulus / compliance


def unsaturated_consolidation(soil, suction: float, storage: float, biot: float, modulus: float,
                              load: float) -> tuple[float, float]:
    """(c_v, p_0) of an unsaturated column with passive air, linearised about ``suction`` [Pa];
    ``soil`` a :class:`poromech.porous_media.retention.VanGenuchtenSoil`."""
    sat, cap = float(soil.saturation(suction)), float(soil.capacity(suction))
    dshift = biot * (sat - cap / soil.porosity * suction)
    cv = float(soil.conductivity(suction)) / (cap + storage + biot * sat * dshift / modulus)
    p0 = biot * sat * load / (modulus * (cap + storage) + biot * sat * dshift)
    return cv, p0
