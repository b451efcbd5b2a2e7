"""Explicit material point method, single-phase and two-phase u-U (seed 001)."""

from .grid import Grid
from .solver import MPMModel, PoreFluid, block_points, explicit_stepping

__all__ = ["Grid", "MPMModel", "PoreFluid", "block_points", "explicit_stepping"]
