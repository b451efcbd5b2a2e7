"""Conditions on a body's regions: time functions now; prescribed motion, tractions, pressures
and fluxes on regions follow (issue 18)."""

from .time_functions import Expression, Table, TimeFunction, time_function

__all__ = ["Expression", "Table", "TimeFunction", "time_function"]
