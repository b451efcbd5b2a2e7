"""Mandel's problem: a saturated plane-strain specimen ``-a <= x <= a`` squeezed at t = 0+ by a
constant force between smooth (frictionless) rigid impermeable plates, its lateral faces free
and drained (Mandel 1953; the closed form as in Abousleiman, Cheng, Cui, Detournay & Roegiers
1996, Geotechnique 46, Eqs. 8-11, with the consolidation coefficient of Cheng & Detournay 1988).

With ``2F`` the force per unit thickness on the full width 2a (compression positive; the
papers' notation), B Skempton's coefficient, nu and nu_u the drained and undrained Poisson
ratios and ``alpha_n`` the roots of ``tan(alpha) = (1 - nu) / (nu_u - nu) alpha``::

    p(x, t) = (F B (1 + nu_u) / (3 a)) sum 2 sin(alpha_n) / (alpha_n - sin(alpha_n) cos(alpha_n))
              (cos(alpha_n x / a) - cos(alpha_n)) exp(-alpha_n^2 c t / a^2)
    c = 2 kappa B^2 G (1 - nu) (1 + nu_u)^2 / (9 (1 - nu_u) (nu_u - nu))

(kappa = k / mu [m^2 / (Pa s)]). At t = 0+ the pressure is uniform, ``p0 = F B (1 + nu_u) /
(3 a)``, B times the undrained mean stress (1 + nu_u) 2F / (2a) / 3 of plane strain; at the centre it then rises above p0 before it decays (the Mandel-Cryer effect), since
the drained edges soften and the plates shift load to the still undrained core. Pore pressure
positive in compression; SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


@dataclass(frozen=True)
class Mandel:
    """The closed form for a skeleton of drained bulk and shear moduli ``bulk_modulus``,
    ``shear_modulus`` [Pa], Biot coefficient ``biot``, Biot modulus ``biot_modulus`` M [Pa]
    (1 / storage), mobility ``conductivity`` k / mu [m^2/(Pa s)], half-width ``half_width`` a
    [m] and ``force`` = 2F per unit thickness on the full width [N/m] (compression positive)."""

    bulk_modulus: float
    shear_modulus: float
    biot: float
    biot_modulus: float
    conductivity: float
    half_width: float
    force: float
    terms: int = 400

    @property
    def undrained_bulk_modulus(self) -> float:
        """K_u = K + alpha^2 M [Pa]."""
        return self.bulk_modulus + self.biot**2 * self.biot_modulus

    @property
    def skempton(self) -> float:
        """B = alpha M / K_u [-]."""
        return self.biot * self.biot_modulus / self.undrained_bulk_modulus

    @staticmethod
    def _poisson(bulk: float, shear: float) -> float:
        return (3.0 * bulk - 2.0 * shear) / (2.0 * (3.0 * bulk + shear))

    @property
    def poisson_ratio(self) -> float:
        """Drained nu [-]."""
        return self._poisson(self.bulk_modulus, self.shear_modulus)

    @property
    def undrained_poisson_ratio(self) -> float:
        """Undrained nu_u [-]."""
        return self._poisson(self.undrained_bulk_modulus, self.shear_modulus)

    @property
    def consolidation_coefficient(self) -> float:
        """c [m^2/s] (module docstring)."""
        nu, nu_u, b = self.poisson_ratio, self.undrained_poisson_ratio, self.skempton
        return (2.0 * self.conductivity * b * b * self.shear_modulus * (1.0 - nu) * (1.0 + nu_u) ** 2
                / (9.0 * (1.0 - nu_u) * (nu_u - nu)))

    @property
    def initial_pressure(self) -> float:
        """p0 = F B (1 + nu_u) / (3 a) [Pa] with 2F = ``force``, uniform at t = 0+."""
        return 0.5 * self.force * self.skempton * (1.0 + self.undrained_poisson_ratio) / (3.0 * self.half_width)

    def roots(self) -> np.ndarray:
        """The first ``terms`` roots of tan(alpha) = C alpha, C = (1 - nu) / (nu_u - nu) > 1: one in
        (0, pi/2), then one in each (n pi, n pi + pi/2)."""
        slope = (1.0 - self.poisson_ratio) / (self.undrained_poisson_ratio - self.poisson_ratio)
        f = lambda a: math.sin(a) - slope * a * math.cos(a)  # noqa: E731  (tan a = C a without the poles)
        out = []
        for n in range(self.terms):
            lo, hi = n * math.pi + (1e-9 if n == 0 else 0.0), n * math.pi + 0.5 * math.pi
            out.append(brentq(f, lo + 1e-12, hi - 1e-12) if n else brentq(f, 1e-6, hi - 1e-12))
        return np.array(out)

    def pore_pressure(self, x, t: float) -> np.ndarray:
        """p(x, t) [Pa] at positions ``x`` [m] (``|x| <= a``) and time ``t`` > 0 [s]."""
        if not t > 0:
            return np.full(np.shape(x), self.initial_pressure)
        a = self.half_width
        alpha = self.roots()[:, None]
        x = np.asarray(x, dtype=float)[None, :]
        amplitude = np.sin(alpha) / (alpha - np.sin(alpha) * np.cos(alpha))
        decay = np.exp(-alpha**2 * self.consolidation_coefficient * t / a**2)
        series = np.sum(2.0 * amplitude * (np.cos(alpha * x / a) - np.cos(alpha)) * decay, axis=0)
        return self.initial_pressure * series
