"""Closed forms and independent references that the solvers are verified against. Nothing
here shares code with a solver it checks.

* :mod:`~poromech.reference.terzaghi`: Terzaghi's 1-D consolidation (seed 002 Eqs. 17-19).
* :mod:`~poromech.reference.hilf`: Hilf's undrained compression of an unsaturated soil.
* :mod:`~poromech.reference.mandel`: Mandel's plane-strain consolidation under a constant force.
* :mod:`~poromech.reference.finite_volume`: 1-D finite-volume columns (Richards flow, passive-
  and active-air consolidation), each with its own Picard or Newton iteration.
"""

from .finite_volume import richards_column, two_phase_consolidation_column, unsaturated_consolidation_column
from .hilf import hilf_undrained_compression
from .mandel import Mandel
from .terzaghi import Terzaghi, degree_of_consolidation, time_factor_for_degree

__all__ = [
    "Mandel", "Terzaghi", "degree_of_consolidation", "hilf_undrained_compression", "richards_column", "time_factor_for_degree",
    "two_phase_consolidation_column", "unsaturated_consolidation_column",
]
