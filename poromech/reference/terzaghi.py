"""Terzaghi one-dimensional consolidation (seed 002, Eqs. 17-19; Terzaghi 1925).

Set-up and conventions
----------------------
A column of height ``L`` [m] of linear poroelastic soil with incompressible grains and fluid is
loaded at ``t = 0+`` by a constant total vertical stress of magnitude ``stress`` [Pa] (positive
numbers mean compression). Coordinates: ``0 <= y <= L`` with ``y = 0`` the drained face, which is
also the fixed face (``u(0, t) = 0``), as in seed 002 Eq. 18. The load acts on the face ``y = L``.

* ``drainage="one-sided"``: ``y = 0`` drained (p = 0), ``y = L`` impermeable; the drainage path is
  ``H_dr = L``.
* ``drainage="two-sided"``: both faces drained; ``H_dr = L / 2`` and the solution is the one-sided
  one mirrored about the mid-plane.

Pore pressure ``p`` is positive in compression (seed 000 convention); the displacement ``u``
returned here is the shortening of the segment ``[0, y]`` (positive in compression, metres), so the
settlement of the loaded face is ``u(L, t)``. In the tension-positive frame of the rest of poromech
the vertical displacement is ``-u``.

With ``T_v = c_v t / H_dr**2`` and odd ``n``, the one-sided solution is (seed 002 writes it with
``t_bar = c_v t / (4 L**2)``, so that ``(n pi)**2 t_bar = (n pi / 2)**2 T_v``)::

    p(y, t) / stress = sum 4/(n pi) sin(n pi y / (2 H)) exp(-(n pi / 2)**2 T_v)        (17)
    u(y, t) = stress/E sum 8H/(n pi)**2 [1 - cos(n pi y / (2 H))] [1 - exp(-(n pi/2)**2 T_v)]  (18)
    s(t) = u(H, t) = stress H / E * U(T_v),  U = 1 - sum 8/(n pi)**2 exp(-(n pi / 2)**2 T_v)  (19)

Truncation
----------
Each evaluation uses whichever of two exact series needs fewer terms for the requested absolute
error bound ``tol`` (relative to ``stress``, or to ``stress H / E`` for displacements):

* the Fourier series above, whose tail after the first omitted odd index ``N`` is bounded by
  ``a_N exp(-(N pi/2)**2 T_v) / (1 - exp(-N pi**2 T_v))`` (geometric majorant, since
  ``(N + 2k)**2 >= N**2 + 4 N k``), ``a_N`` the term's amplitude;
* the method-of-images series (short-time form), an alternating series of complementary error
  functions whose terms decrease monotonically, so the tail is bounded by the first omitted term.

Early times, where the Fourier series is slow, are served by the image series and vice versa, so
the cost stays at a handful of terms for every ``T_v``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.special import erfc

Drainage = Literal["one-sided", "two-sided"]

_MAX_TERMS = 100_000


def _ierfc(z: np.ndarray) -> np.ndarray:
    """First repeated integral of erfc: int_z^inf erfc(s) ds."""
    return np.exp(-z * z) / np.sqrt(np.pi) - z * erfc(z)


def drainage_path(height: float, drainage: Drainage) -> float:
    """Longest drainage path H_dr [m]: L for one-sided, L/2 for two-sided drainage."""
    if drainage == "one-sided":
        return height
    if drainage == "two-sided":
        return 0.5 * height
    raise ValueError(f"drainage must be 'one-sided' or 'two-sided', got {drainage!r}")


def _fourier_terms_needed(time_factor: float, amplitude_first: float, power: int, tol: float) -> int:
    """Smallest number of odd terms K such that the Fourier tail after K terms is below ``tol``.

    The n-th amplitude is ``amplitude_first / n**power``; returns ``_MAX_TERMS + 1`` if more would
    be needed (the caller then uses the image series)."""
    if time_factor <= 0.0:
        return _MAX_TERMS + 1
    for k in range(_MAX_TERMS + 1):
        n = 2 * k + 1
        decay = (n * np.pi / 2.0) ** 2 * time_factor
        ratio = np.exp(-n * np.pi**2 * time_factor)
        bound = amplitude_first / n**power * np.exp(-decay) / max(1.0 - ratio, 1e-300)
        if bound < tol:
            return k
    return _MAX_TERMS + 1


def _image_terms_needed(time_factor: float, tol: float) -> int:
    """Number of image pairs K so that the first omitted pair (index K) is below ``tol``.

    Pair k has magnitude at most ``2 erfc(k a / (2 sqrt(T_v)))`` with ``a = 2`` (domain length in
    units of H_dr); the same bound, times ``2 sqrt(T_v)``, holds for the integrated series."""
    if time_factor <= 0.0:
        return 1
    root = 2.0 * np.sqrt(time_factor)
    scale = max(1.0, root)
    for k in range(1, _MAX_TERMS):
        if 2.0 * scale * erfc(2.0 * k / root) < tol:
            return k
    return _MAX_TERMS


@dataclass(frozen=True)
class Terzaghi:
    """Analytical 1-D consolidation of a column (see the module docstring for conventions).

    Parameters
    ----------
    height : float
        Column height L [m].
    consolidation_coefficient : float
        c_v [m^2/s].
    constrained_modulus : float
        Oedometric (constrained) modulus E [Pa].
    stress : float
        Applied total vertical stress [Pa], positive in compression.
    drainage : "one-sided" or "two-sided"
    tol : float
        Absolute truncation bound, relative to ``stress`` (pressures) or ``stress * H_dr / E``
        (displacements).
    """

    height: float
    consolidation_coefficient: float
    constrained_modulus: float
    stress: float
    drainage: Drainage = "one-sided"
    tol: float = 1e-10

    def __post_init__(self) -> None:
        for name in ("height", "consolidation_coefficient", "constrained_modulus"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        if not np.isfinite(self.stress):
            raise ValueError(f"stress must be finite, got {self.stress!r}")
        if not 0.0 < self.tol < 1.0:
            raise ValueError(f"tol must lie in (0, 1), got {self.tol!r}")
        drainage_path(self.height, self.drainage)

    # -- dimensionless helpers -------------------------------------------------------------
    @property
    def drainage_path(self) -> float:
        """H_dr [m]."""
        return drainage_path(self.height, self.drainage)

    def time_factor(self, time: np.ndarray | float) -> np.ndarray:
        """T_v = c_v t / H_dr^2 [-]."""
        return self.consolidation_coefficient * np.asarray(time, dtype=float) / self.drainage_path**2

    def time_from_factor(self, time_factor: np.ndarray | float) -> np.ndarray:
        """t [s] for a given T_v."""
        return np.asarray(time_factor, dtype=float) * self.drainage_path**2 / self.consolidation_coefficient

    def _distance_to_drain(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dimensionless distance z = y'/H_dr in [0, 1] from the nearest drained face, and the
        side (+1 from y = 0, -1 from y = L for the upper half of a two-sided column)."""
        y = np.asarray(y, dtype=float)
        if np.any((y < -1e-12 * self.height) | (y > self.height * (1 + 1e-12))):
            raise ValueError(f"y must lie in [0, {self.height}] m")
        h = self.drainage_path
        if self.drainage == "one-sided":
            return np.clip(y / h, 0.0, 1.0), np.ones_like(y)
        upper = y > h
        z = np.where(upper, (self.height - y) / h, y / h)
        return np.clip(z, 0.0, 1.0), np.where(upper, -1.0, 1.0)

    # -- normalised series on z in [0, 1], T_v > 0 ---------------------------------------------
    def _pressure_ratio(self, z: np.ndarray, tv: float) -> np.ndarray:
        k_fourier = _fourier_terms_needed(tv, 4.0 / np.pi, 1, self.tol)
        k_image = _image_terms_needed(tv, self.tol)
        if k_fourier <= k_image:
            n = 2.0 * np.arange(max(k_fourier, 1)) + 1.0
            m = n * np.pi / 2.0
            terms = (4.0 / (n * np.pi)) * np.sin(np.outer(z, m)) * np.exp(-(m**2) * tv)
            return terms.sum(axis=1)
        root = 2.0 * np.sqrt(tv)
        total = np.zeros_like(z)
        for k in range(k_image):
            sign = 1.0 if k % 2 == 0 else -1.0
            total += sign * (erfc((2.0 * k + z) / root) + erfc((2.0 * (k + 1) - z) / root))
        return 1.0 - total

    def _integrated_pressure_ratio(self, z: np.ndarray, tv: float) -> np.ndarray:
        """int_0^z p/stress dz' (z in units of H_dr)."""
        k_fourier = _fourier_terms_needed(tv, 16.0 / np.pi**2, 2, self.tol)
        k_image = _image_terms_needed(tv, self.tol)
        if k_fourier <= k_image:
            n = 2.0 * np.arange(max(k_fourier, 1)) + 1.0
            m = n * np.pi / 2.0
            terms = (2.0 / m**2) * (1.0 - np.cos(np.outer(z, m))) * np.exp(-(m**2) * tv)
            return terms.sum(axis=1)
        root = 2.0 * np.sqrt(tv)
        total = np.zeros_like(z)
        for k in range(k_image):
            sign = 1.0 if k % 2 == 0 else -1.0
            a = 2.0 * k
            b = 2.0 * (k + 1)
            # int_0^z erfc((a + x)/root) dx and int_0^z erfc((b - x)/root) dx
            first = root * (_ierfc(a / root) - _ierfc((a + z) / root))
            second = root * (_ierfc((b - z) / root) - _ierfc(b / root))
            total += sign * (first + second)
        return z - total

    # -- public fields -------------------------------------------------------------------------
    def pore_pressure(self, y: np.ndarray | float, time: float) -> np.ndarray:
        """Excess pore pressure p(y, t) [Pa], positive in compression (Eq. 17).

        At ``t = 0`` returns the undrained response ``p = stress`` (``0`` on a drained face)."""
        z, _ = self._distance_to_drain(np.atleast_1d(y))
        if time < 0:
            raise ValueError("time must be non-negative")
        if time == 0.0:
            return np.where(z > 0.0, self.stress, 0.0)
        return self.stress * self._pressure_ratio(z, float(self.time_factor(time)))

    def displacement(self, y: np.ndarray | float, time: float) -> np.ndarray:
        """Shortening u(y, t) of the segment [0, y] [m], positive in compression (Eq. 18)."""
        y = np.atleast_1d(np.asarray(y, dtype=float))
        if time <= 0.0:
            return np.zeros_like(y)
        tv = float(self.time_factor(time))
        h = self.drainage_path
        scale = self.stress * h / self.constrained_modulus
        z, side = self._distance_to_drain(y)
        strain_integral = z - self._integrated_pressure_ratio(z, tv)  # int of (1 - p/stress)
        if self.drainage == "one-sided":
            return scale * strain_integral
        lower_half = 1.0 - self._integrated_pressure_ratio(np.array([1.0]), tv)[0]
        return np.where(side > 0, scale * strain_integral, scale * (2.0 * lower_half - strain_integral))

    def degree_of_consolidation(self, time: np.ndarray | float) -> np.ndarray:
        """Average degree of consolidation U(t) = s(t) / s(inf) [-]."""
        times = np.atleast_1d(np.asarray(time, dtype=float))
        out = np.empty_like(times)
        for i, t in enumerate(times):
            if t <= 0.0:
                out[i] = 0.0
            else:
                tv = float(self.time_factor(t))
                out[i] = 1.0 - self._integrated_pressure_ratio(np.array([1.0]), tv)[0]
        return out

    def settlement(self, time: np.ndarray | float) -> np.ndarray:
        """Settlement of the loaded face s(t) = stress L / E * U [m], positive downward (Eq. 19)."""
        return self.final_settlement * self.degree_of_consolidation(time)

    @property
    def final_settlement(self) -> float:
        """s(inf) = stress L / E [m]."""
        return self.stress * self.height / self.constrained_modulus

    def pressure_at_undrained_face(self, time: np.ndarray | float) -> np.ndarray:
        """Pore pressure where drainage is farthest away [Pa]: y = L (one-sided) or the mid-plane
        (two-sided)."""
        times = np.atleast_1d(np.asarray(time, dtype=float))
        y_far = self.drainage_path
        return np.array([self.pore_pressure(y_far, t)[0] for t in times])


def degree_of_consolidation(time_factor: np.ndarray | float, tol: float = 1e-12) -> np.ndarray:
    """U(T_v) for a unit column with H_dr = 1 (convenience wrapper)."""
    column = Terzaghi(1.0, 1.0, 1.0, 1.0, "one-sided", tol)
    return column.degree_of_consolidation(np.asarray(time_factor, dtype=float))


def time_factor_for_degree(degree: float, tol: float = 1e-12) -> float:
    """Inverse of U(T_v) by bracketing root search: the T_v at which U = ``degree``."""
    from scipy.optimize import brentq

    if not 0.0 < degree < 1.0:
        raise ValueError("degree must lie in (0, 1)")
    return float(brentq(lambda tv: degree_of_consolidation(tv, tol)[0] - degree, 1e-14, 50.0, xtol=1e-15))


_GAUSS = np.polynomial.legendre.leggauss(16)


def ramp_average(fn, time: float, ramp: float):
    """Response at ``time`` to a load ramped linearly over ``ramp`` [s]: Duhamel's integral of the
    step response ``fn(t)``, i.e. its average over the ramp (16-point Gauss-Legendre)."""
    if ramp <= 0.0:
        return fn(time)
    x, w = _GAUSS
    shifts = 0.5 * ramp * (x + 1.0)
    return sum(0.5 * wi * fn(time - si) for wi, si in zip(w, shifts) if time - si > 0.0)
