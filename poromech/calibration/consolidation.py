"""Calibrate c_v and the constrained modulus E from measured consolidation data.

Seed 002 fitted c_v and E by hand (Fig. 4B-C). Here both are estimated by weighted nonlinear least
squares (scipy ``least_squares``) on the Terzaghi solution (``poromech.reference.terzaghi``):

* pore pressure at a sensor height constrains c_v only (p / stress does not depend on E);
* settlement constrains both (its final value gives E, its time scale c_v).

The parameters are fitted as logarithms (so they stay positive). The fit runs twice: first with
each series scaled by its largest magnitude, then with each series weighted by the inverse of its
own residual standard deviation from the first pass, so a noisy series does not swamp a clean one.
Standard errors come from the Gauss-Newton covariance ``s^2 (J^T J)^-1`` of the second pass,
mapped from log space by the delta method (``std(x) = x std(log x)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..errors import SolverError
from ..reference.terzaghi import Drainage, Terzaghi, drainage_path


@dataclass(frozen=True)
class ConsolidationFit:
    consolidation_coefficient: float  # m^2/s
    consolidation_coefficient_std: float  # m^2/s
    constrained_modulus: float | None  # Pa (None when only pore pressures were given)
    constrained_modulus_std: float | None  # Pa
    pore_pressure_rms: float | None  # Pa, residual RMS
    settlement_rms: float | None  # m, residual RMS
    points: int
    solution: Terzaghi


def _half_time(time: np.ndarray, signal: np.ndarray, rising: bool) -> float:
    """Time at which ``signal`` first crosses half of its range (an order-of-magnitude guess)."""
    order = np.argsort(time)
    t, s = time[order], signal[order]
    level = 0.5 * (np.nanmax(s) + np.nanmin(s))
    hit = np.nonzero(s >= level if rising else s <= level)[0]
    return float(t[hit[0]]) if hit.size and t[hit[0]] > 0 else float(np.median(t[t > 0]))


def fit_consolidation(
    height: float,
    stress: float,
    time: np.ndarray,
    *,
    drainage: Drainage = "one-sided",
    pore_pressure: np.ndarray | None = None,
    sensor_height: float | None = None,
    settlement: np.ndarray | None = None,
    initial_consolidation_coefficient: float | None = None,
    initial_constrained_modulus: float | None = None,
) -> ConsolidationFit:
    """Fit c_v [m^2/s] (and E [Pa] when settlements are given) to measured time series.

    ``time`` [s]; ``pore_pressure`` [Pa, compression positive] measured at ``sensor_height`` [m]
    (y, from the drained face); ``settlement`` [m, positive downward]; ``stress`` [Pa, compression
    positive] is the applied load."""
    time = np.asarray(time, dtype=float)
    if pore_pressure is None and settlement is None:
        raise ValueError("give pore_pressure and/or settlement data")
    if pore_pressure is not None and sensor_height is None:
        raise ValueError("pore_pressure data need the sensor_height y [m]")
    if np.any(~np.isfinite(time)) or np.any(time < 0):
        raise ValueError("times must be finite and non-negative")
    series = {}
    if pore_pressure is not None:
        series["p"] = np.asarray(pore_pressure, dtype=float)
    if settlement is not None:
        series["s"] = np.asarray(settlement, dtype=float)
    for name, values in series.items():
        if values.shape != time.shape:
            raise ValueError(f"{name} data and time have different lengths")
        if np.any(~np.isfinite(values)):
            raise ValueError(f"{name} data contain NaN or infinite values")

    h_dr = drainage_path(height, drainage)
    fit_modulus = "s" in series
    if initial_consolidation_coefficient is None:
        if "s" in series:
            initial_consolidation_coefficient = 0.197 * h_dr**2 / _half_time(time, series["s"], rising=True)
        else:
            initial_consolidation_coefficient = 0.3 * h_dr**2 / _half_time(time, series["p"], rising=False)
    if fit_modulus and initial_constrained_modulus is None:
        initial_constrained_modulus = stress * height / max(np.max(np.abs(series["s"])), 1e-300)
    modulus_placeholder = initial_constrained_modulus or 1.0

    def model(x: np.ndarray) -> Terzaghi:
        with np.errstate(over="ignore"):
            cv, modulus = float(np.exp(x[0])), float(np.exp(x[1]) if fit_modulus else modulus_placeholder)
        if not (0 < cv < math.inf and 0 < modulus < math.inf):
            raise SolverError(f"the consolidation fit diverged (c_v = {cv:.3g} m^2/s, E = {modulus:.3g} Pa): "
                              "the data do not follow a Terzaghi consolidation closely enough to fit one")
        return Terzaghi(height, cv, modulus, stress, drainage, tol=1e-9)

    def predictions(x: np.ndarray) -> dict[str, np.ndarray]:
        sol = model(x)
        out = {}
        if "p" in series:
            out["p"] = np.array([sol.pore_pressure(sensor_height, t)[0] for t in time])
        if "s" in series:
            out["s"] = sol.settlement(time)
        return out

    def residuals(x: np.ndarray, weights: dict[str, float]) -> np.ndarray:
        pred = predictions(x)
        return np.concatenate([(pred[k] - series[k]) * weights[k] for k in series])

    x0 = [np.log(initial_consolidation_coefficient)]
    if fit_modulus:
        x0.append(np.log(initial_constrained_modulus))
    x0 = np.array(x0)
    weights = {k: 1.0 / max(np.max(np.abs(v)), 1e-300) for k, v in series.items()}
    first = least_squares(residuals, x0, args=(weights,), x_scale=1.0, method="lm")
    pred = predictions(first.x)
    dof_each = {k: max(len(v) - len(x0) / len(series), 1.0) for k, v in series.items()}
    rms = {k: float(np.sqrt(np.sum((pred[k] - series[k]) ** 2) / dof_each[k])) for k in series}
    weights = {k: 1.0 / max(rms[k], 1e-12 * np.max(np.abs(series[k])) + 1e-300) for k in series}
    second = least_squares(residuals, first.x, args=(weights,), method="lm")

    m = second.fun.size
    n = second.x.size
    s2 = float(second.fun @ second.fun) / max(m - n, 1)
    jtj = second.jac.T @ second.jac
    cov_log = np.linalg.pinv(jtj) * s2
    std_log = np.sqrt(np.clip(np.diag(cov_log), 0.0, None))
    cv = float(np.exp(second.x[0]))
    modulus = float(np.exp(second.x[1])) if fit_modulus else None
    pred = predictions(second.x)
    return ConsolidationFit(
        consolidation_coefficient=cv,
        consolidation_coefficient_std=cv * float(std_log[0]),
        constrained_modulus=modulus,
        constrained_modulus_std=modulus * float(std_log[1]) if fit_modulus else None,
        pore_pressure_rms=float(np.sqrt(np.mean((pred["p"] - series["p"]) ** 2))) if "p" in series else None,
        settlement_rms=float(np.sqrt(np.mean((pred["s"] - series["s"]) ** 2))) if "s" in series else None,
        points=int(m),
        solution=model(second.x),
    )


def synthetic_consolidation_data(
    solution: Terzaghi,
    times: np.ndarray,
    sensor_height: float,
    noise: float,
    seed: int,
) -> dict[str, np.ndarray]:
    """Pore pressure at ``sensor_height`` and settlement at ``times`` from ``solution`` with
    Gaussian noise of standard deviation ``noise`` times each signal's largest magnitude."""
    rng = np.random.default_rng(seed)
    times = np.asarray(times, dtype=float)
    p = np.array([solution.pore_pressure(sensor_height, t)[0] for t in times])
    s = solution.settlement(times)
    p_noisy = p + rng.normal(0.0, noise * np.max(np.abs(p)), p.shape)
    s_noisy = s + rng.normal(0.0, noise * np.max(np.abs(s)), s.shape)
    return {"time_s": times, "pore_pressure_Pa": p_noisy, "settlement_m": s_noisy}


SYNTHETIC_EXAMPLE = {
    "height": 0.06,
    "consolidation_coefficient": 3.04e-4,
    "constrained_modulus": 3.49e6,
    "stress": 2.0e4,
    "points": 60,
    "time_factor_end": 1.5,
    "noise": 0.02,
    "seed": 2024,
}


def synthetic_example_data(**changes) -> dict[str, np.ndarray]:
    """The data set shipped with the ``consolidation-fit`` example (see ``SYNTHETIC_EXAMPLE``):
    times log-spaced from T_v = 1e-3 to ``time_factor_end``, sensor at the impermeable face."""
    spec = {**SYNTHETIC_EXAMPLE, **changes}
    sol = Terzaghi(spec["height"], spec["consolidation_coefficient"], spec["constrained_modulus"], spec["stress"])
    times = sol.time_from_factor(np.geomspace(1e-3, spec["time_factor_end"], spec["points"]))
    return synthetic_consolidation_data(sol, times, spec["height"], spec["noise"], spec["seed"])
