"""Verification helpers shared by the tests, the examples and the benchmarks: error norms
against a reference and the observed order of convergence by a log-log fit (as scikit-fem's
``tests/test_convergence.py`` and PorePy's convergence analysis do)."""

from __future__ import annotations

from typing import Callable, Mapping, Sequence

import numpy as np


def relative_l2_error(values, reference, offset: float = 0.0) -> float:
    """``|values - reference| / |reference - offset|`` (Euclidean norms over the points); the
    ``offset`` is subtracted from the reference only (e.g. the drained pressure, so that the
    error is relative to the excess)."""
    values, reference = np.asarray(values, dtype=float), np.asarray(reference, dtype=float)
    return float(np.linalg.norm(values - reference) / np.linalg.norm(reference - offset))


def rms_error(values, reference, scale: float = 1.0) -> float:
    """Root-mean-square of ``values - reference`` over ``scale``."""
    diff = np.asarray(values, dtype=float) - np.asarray(reference, dtype=float)
    return float(np.linalg.norm(diff) / (scale * np.sqrt(diff.size)))


def observed_order(sizes: Sequence[float], errors: Sequence[float]) -> float:
    """Slope of log(error) against log(size) by least squares: the observed order of
    convergence (2 for a second-order method refined in h)."""
    sizes, errors = np.asarray(sizes, dtype=float), np.asarray(errors, dtype=float)
    if sizes.size < 2 or np.any(sizes <= 0) or np.any(errors <= 0):
        raise ValueError("observed_order needs at least two positive sizes and positive errors")
    return float(np.polyfit(np.log(sizes), np.log(errors), 1)[0])


def reference_at(table: Mapping[str, np.ndarray], reference: Callable[[np.ndarray, float], np.ndarray],
                 time_key: str = "time_factor", position_key: str = "y_m") -> np.ndarray:
    """The reference ``reference(positions, time)`` at every row of a table of profiles (one
    block of rows per output time)."""
    out = np.empty_like(table[position_key])
    for time in np.unique(table[time_key]):
        rows = np.isclose(table[time_key], time)
        out[rows] = reference(table[position_key][rows], time)
    return out


def errors_at_times(table: Mapping[str, np.ndarray], times, value_key: str, reference_key: str,
                    norm: Callable[..., float] = relative_l2_error, *args, time_key: str = "time_factor") -> dict[float, float]:
    """``norm(values, reference, *args)`` over the rows of each output time of a profile table."""
    out = {}
    for time in times:
        rows = np.isclose(table[time_key], time)
        out[time] = norm(table[value_key][rows], table[reference_key][rows], *args)
    return out
