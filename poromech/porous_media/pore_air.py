"""Active pore air: an ideal gas in the pores (seed 000 Eq. 43 for the air phase), and the
fluid contents of an unsaturated unit volume with both fluids moving.

Pressures are gauge [Pa, compression positive], relative to the atmosphere; air amounts are
volumes at atmospheric pressure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .retention import VanGenuchtenSoil, air_relative_permeability, effective_saturation


@dataclass(frozen=True)
class PoreAir:
    """Active pore air: an ideal gas at constant temperature (density proportional to the
    absolute pressure), flowing by Darcy's law with the Mualem-van Genuchten air relative
    permeability (``poromech.porous_media.retention.air_relative_permeability``). Pressures are
    gauge, relative to ``atmospheric_pressure``; air amounts are volumes at atmospheric
    pressure."""

    viscosity: float = 1.8e-5  # mu_a [Pa s]
    atmospheric_pressure: float = 101325.0  # [Pa]

    def density_ratio(self, p_a):
        """rho_a / rho_a(atmospheric) = (p_a + p_atm) / p_atm [-] (Boyle)."""
        return (np.asarray(p_a, dtype=float) + self.atmospheric_pressure) / self.atmospheric_pressure

    def conductivity(self, soil: VanGenuchtenSoil, suction):
        """k k_ra / mu_a [m^2 / (Pa s)]."""
        se = effective_saturation(np.asarray(suction, dtype=float), soil.air_entry_pressure, soil.n, soil.m)
        return soil.permeability * air_relative_permeability(se, soil.m) / self.viscosity


def two_phase_storage(soil: VanGenuchtenSoil, air: PoreAir, p_w, p_a):
    """What a unit volume holds and how it changes with the two pressures: (water, air,
    d water/d p_w, d water/d p_a, d air/d p_w, d air/d p_a), with ``water = n S_r + S_s p_w``
    [-] and ``air = n (1 - S_r) rho_a / rho_atm`` [-] (a volume at atmospheric pressure),
    ``S_r = S_r(p_a - p_w)``. The constitutive relation of the two-phase balances, shared by the peridynamic
    two-phase flow and its 1-D reference (as a material law is)."""
    suction = p_a - p_w
    sat = soil.saturation(suction)
    cap = soil.capacity(suction)  # -n dS_r/ds
    rho = air.density_ratio(p_a)
    water = soil.porosity * sat + soil.storage * p_w
    gas = soil.porosity * (1.0 - sat) * rho
    return (water, gas, cap + soil.storage, -cap, -rho * cap,
            soil.porosity * (1.0 - sat) / air.atmospheric_pressure + rho * cap)
