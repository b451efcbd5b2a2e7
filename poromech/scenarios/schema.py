"""Shared pieces of the scenario schemas.

Every scenario model forbids unknown keys, so a typo is an error rather than a silently ignored
setting, and every physical field states its SI unit in its description (shown by
``poromech check`` and written as a comment into the resolved ``scenario.toml``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class StrictModel(BaseModel):
    """Base for scenario tables: unknown keys are errors, assignments are validated."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, validate_default=True)


class SweepSpec(StrictModel):
    """Run the same scenario once per value of one key (e.g. three suctions or three meshes)."""

    key: str = Field(description="dotted key of the scenario to vary, e.g. 'state.suction'")
    values: list[float | int | str] = Field(min_length=1, description="values the key takes, one run each")


class VanGenuchtenSpec(StrictModel):
    """Van Genuchten retention with Mualem relative permeability, the fields every table of an
    unsaturated soil shares (``poromech.porous_media.retention``)."""

    air_entry_pressure: float = Field(gt=0, description="van Genuchten s_a [Pa]")
    n: float = Field(gt=1, description="van Genuchten n [-]")
    m: float | None = Field(None, gt=0, lt=1, description="van Genuchten m [-]; default 1 - 1/n")
    residual_saturation: float = Field(0.0, ge=0, lt=1, description="S_res [-]")

    @property
    def m_value(self) -> float:
        """m, or 1 - 1/n when not given [-]."""
        return self.m if self.m is not None else 1.0 - 1.0 / self.n

    def curve(self):
        """The retention curve (``poromech.porous_media.retention.VanGenuchtenCurve``)."""
        from ..porous_media.retention import VanGenuchtenCurve

        return VanGenuchtenCurve(self.air_entry_pressure, self.n, self.m_value, self.residual_saturation)

    def soil(self, porosity: float, permeability: float, viscosity: float, storage: float):
        """The soil as the flow solvers take it (``poromech.porous_media.retention.VanGenuchtenSoil``)."""
        from ..porous_media.retention import VanGenuchtenSoil

        return VanGenuchtenSoil(self.air_entry_pressure, self.n, self.m_value, porosity, permeability, viscosity,
                                self.residual_saturation, storage)


class PoreAirSpec(StrictModel):
    """The pore air of an unsaturated body: passive (at atmospheric pressure) or active (a second
    flowing, compressible phase), the fields every coupled table with unsaturated flow shares."""

    air: Literal["passive", "active"] = Field("passive", description="pore air at atmospheric pressure, or a second flowing phase")
    air_viscosity: float = Field(1.8e-5, gt=0, description="active air: dynamic viscosity mu_a [Pa s]")
    atmospheric_pressure: float = Field(101325.0, gt=0, description="active air: absolute pressure of the atmosphere [Pa]")

    def pore_air(self):
        """The active pore air (``poromech.porous_media.pore_air.PoreAir``), or None when passive."""
        from ..porous_media.pore_air import PoreAir

        return PoreAir(self.air_viscosity, self.atmospheric_pressure) if self.air == "active" else None


def require_whole_cells(lengths: dict[str, float], spacing: float, spacing_name: str) -> None:
    """Raise ValueError unless every named length [m] is a whole number (>= 1) of ``spacing``."""
    for name, length in lengths.items():
        cells = length / spacing
        if abs(cells - round(cells)) > 1e-6 or round(cells) < 1:
            raise ValueError(f"{name} = {length:g} m is not a whole number of {spacing_name} = {spacing:g} m")
