"""Storage of a saturated porous medium: how much fluid a unit volume takes up per unit pore
pressure at constant volumetric strain.

Biot storage (Biot 1941; Coussy 2004 Eq. 4.35), the inverse of the Biot modulus M::

    S = 1 / M = (alpha - n) / K_s + n / K_f        [1/Pa]

with the porosity n, the Biot coefficient alpha = 1 - K / K_s, the grain and fluid bulk moduli
K_s, K_f [Pa]; incompressible grains (K_s = inf) leave n / K_f.
"""

from __future__ import annotations

import math

import numpy as np


def biot_storage(porosity, fluid_bulk_modulus: float, biot_coefficient: float = 1.0,
                 grain_bulk_modulus: float = math.inf):
    """S = (alpha - n) / K_s + n / K_f [1/Pa]; ``porosity`` a number or an array."""
    if not np.all((np.asarray(porosity) > 0.0) & (np.asarray(porosity) < 1.0)):
        raise ValueError(f"porosity must lie in (0, 1), got {porosity!r}")
    if not (fluid_bulk_modulus > 0 and grain_bulk_modulus > 0):
        raise ValueError("fluid and grain bulk moduli must be positive")
    return (biot_coefficient - porosity) / grain_bulk_modulus + porosity / fluid_bulk_modulus


def biot_modulus(porosity: float, fluid_bulk_modulus: float, biot_coefficient: float = 1.0,
                 grain_bulk_modulus: float = math.inf) -> float:
    """M = 1 / S [Pa]."""
    return 1.0 / biot_storage(porosity, fluid_bulk_modulus, biot_coefficient, grain_bulk_modulus)
