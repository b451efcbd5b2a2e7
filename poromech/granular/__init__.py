"""Grain-scale effective stress (seed 002): DEM in 2-D and 3-D, the contact-force stress
sigma' = (1/V) sum sym(f x l) with fabric and force statistics, DEM-fluid consolidation and
the granular element method."""

from .contact_stress import Contacts, coordination_number, effective_stress, fabric_tensor, read_contacts_csv
from .dem import DEM2D, DEM3D, ContactLaw, DiscPacking, expand_radii, lattice_sphere_packing, polydisperse_packing
from .dem_fluid import FluidColumn, ServoConsolidation
from .gem import GEMProblem, GEMResult

__all__ = [
    "ContactLaw", "Contacts", "DEM2D", "DEM3D", "DiscPacking", "FluidColumn", "GEMProblem", "GEMResult",
    "ServoConsolidation", "coordination_number", "effective_stress", "expand_radii", "fabric_tensor",
    "lattice_sphere_packing", "polydisperse_packing", "read_contacts_csv",
]
