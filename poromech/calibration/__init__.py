"""Parameter identification from measured curves: c_v and E of a consolidation test."""

from .consolidation import ConsolidationFit, fit_consolidation, synthetic_consolidation_data

__all__ = ["ConsolidationFit", "fit_consolidation", "synthetic_consolidation_data"]
