"""The pore water of a problem: its saturated Darcy flow coupled with the skeleton (Biot), and
the conditions on it — held pore pressures, drained faces and inflows — each following a time
function.

Units SI; pore pressure positive in compression [Pa]; a flux is the volume of water entering per
unit area of the face and unit time [m/s] (negative: drawn out). A face with no condition is
impermeable (a free peridynamic surface has no bonds to carry flux, a symmetry plane mirrors
the pressure).

* :class:`Seepage`: the hydraulic properties: permeability k [m^2], fluid viscosity mu
  [Pa s], storage S = (alpha - n)/K_s + n/K_f [1/Pa]
  (:func:`poromech.porous_media.storage.biot_storage`) and Biot's alpha [-].
* :class:`PorePressure`: the region's points hold the pressure ``value(t)`` (a well, a drained
  boundary layer, the pressure of a reservoir); :func:`suction` holds a matric suction.
* :class:`Drained`: the plane face ``x[axis] = coordinate`` of the body drains at ``pressure(t)``
  (0 by default) — for a face that is free for the skeleton, the accurate drained condition
  (the flow's families completed beyond it; see :mod:`poromech.peridynamics.seepage`).
* :class:`Flux`: an inflow ``value(t)`` [m/s] through the face whose points the region holds.
"""

from __future__ import annotations

from dataclasses import dataclass

from .time_functions import TimeFunction, time_function


@dataclass(frozen=True)
class Seepage:
    """Darcy flow of the pore water coupled with the skeleton: ``permeability`` k [m^2],
    ``storage`` S [1/Pa], ``fluid_viscosity`` mu [Pa s], ``biot`` alpha [-]. Saturated by
    default; with ``soil`` (a :class:`~poromech.porous_media.retention.VanGenuchtenSoil` of the
    same k, mu and S) unsaturated with passive air (Richards' flow, Bishop's chi = S_r, seed
    000 Eqs. 43, 78, 118), starting at the uniform ``initial_suction`` [Pa]."""

    permeability: float
    storage: float
    fluid_viscosity: float = 1.0e-3
    biot: float = 1.0
    soil: object | None = None
    initial_suction: float = 0.0

    def __post_init__(self) -> None:
        for name in ("permeability", "storage", "fluid_viscosity"):
            if not getattr(self, name) > 0:
                raise ValueError(f"the seepage's {name} must be positive, got {getattr(self, name)!r}")
        if not 0.0 < self.biot <= 1.0:
            raise ValueError(f"Biot's coefficient must lie in (0, 1], got {self.biot!r}")
        if not self.initial_suction >= 0:
            raise ValueError(f"the initial suction must be non-negative, got {self.initial_suction!r}")
        if self.initial_suction > 0 and self.soil is None:
            raise ValueError("an initial suction needs the soil's retention curve (an unsaturated seepage)")

    @property
    def unsaturated(self) -> bool:
        """Whether the water flows by Richards' equation (a retention curve is given)."""
        return self.soil is not None

    @property
    def conductivity(self) -> float:
        """k / mu [m^2/(Pa s)]."""
        return self.permeability / self.fluid_viscosity


@dataclass(frozen=True)
class PorePressure:
    """The pore pressure [Pa, compression positive] held at the region's points."""

    region: str
    value: TimeFunction

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", time_function(self.value))


def suction(region: str, value) -> PorePressure:
    """The matric suction ``value`` [Pa] (a number or a time function) held at the region's
    points: the pore-water pressure -s (passive air at p_a = 0)."""
    return PorePressure(region, _Negated(time_function(value)))


@dataclass(frozen=True)
class _Negated(TimeFunction):
    function: TimeFunction

    def __call__(self, t):
        return -self.function(t)


@dataclass(frozen=True)
class Drained:
    """The plane face ``x[axis] = coordinate`` [m] drains at ``pressure`` [Pa]."""

    axis: int
    coordinate: float
    pressure: TimeFunction = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "pressure", time_function(self.pressure))


@dataclass(frozen=True)
class Flux:
    """An inflow ``value`` [m/s] (volume per unit area and time) through the face whose points
    the region holds."""

    region: str
    value: TimeFunction

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", time_function(self.value))


FlowCondition = PorePressure | Drained | Flux
