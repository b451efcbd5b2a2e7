"""Point-wise constitutive laws as Numba kernels behind one interface (:class:`Law`).

Build a law from named moduli and parameters, e.g. ``elastic_law(young_modulus=50e6,
poisson_ratio=0.3)``; stress and strain are positive in tension, pressures negative in
compression inside a state (as the kernels see them)."""

from .cam_clay import law as cam_clay_law
from .drucker_prager import law as drucker_prager_law
from .elastic import law as elastic_law
from .law import Law

__all__ = ["Law", "cam_clay_law", "drucker_prager_law", "elastic_law"]
