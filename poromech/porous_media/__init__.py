"""The physics of porous media shared by every discretisation: retention and relative
permeability, pore air, Biot storage and the effective-stress split.

Stress positive in tension; pore pressures positive in compression; suction s = p_a - p_w."""

from . import effective_stress
from .effective_stress import mean_pore_pressure, net_stress, suction, total_stress
from .pore_air import PoreAir, two_phase_storage
from .retention import VanGenuchtenCurve, VanGenuchtenSoil, degree_of_saturation, effective_saturation, relative_permeability
from .storage import biot_modulus, biot_storage

__all__ = [
    "PoreAir", "VanGenuchtenCurve", "VanGenuchtenSoil", "biot_modulus", "biot_storage", "degree_of_saturation", "effective_saturation",
    "effective_stress", "mean_pore_pressure", "net_stress", "relative_permeability", "suction", "total_stress",
    "two_phase_storage",
]
