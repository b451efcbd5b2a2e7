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


def unsaturated_consolidation(soil, suction: float, storage: float, biot: float, modulus: float,
                              load: float) -> tuple[float, float]:
    """(c_v, p_0) of an unsaturated column with passive air, linearised about ``suction`` [Pa];
    ``soil`` a :class:`poromech.porous_media.retention.VanGenuchtenSoil`."""
    sat, cap = float(soil.saturation(suction)), float(soil.capacity(suction))
    dshift = biot * (sat - cap / soil.porosity * suction)
    cv = float(soil.conductivity(suction)) / (cap + storage + biot * sat * dshift / modulus)
    p0 = biot * sat * load / (modulus * (cap + storage) + biot * sat * dshift)
    return cv, p0
