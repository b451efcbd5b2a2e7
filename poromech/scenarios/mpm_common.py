"""Tables shared by the material point scenarios (``mpm-*`` kinds) and the helpers that turn
them into an :class:`poromech.mpm.MPMModel`, step it with a progress bar, checkpoints and
output frames."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..io.results import ResultWriter
from ..mpm import PoreFluid
from ..mpm.solver import MPMModel
from .base import StrictModel
from .cases import save_arrays


class GridSpec(StrictModel):
    spacing: float = Field(gt=0, description="background grid cell size dx [m]")
    shape_functions: Literal["linear", "gimp"] = Field("gimp", description="'linear' hat functions or uniform GIMP")
    points_per_cell: int = Field(2, ge=1, le=4, description="material points per cell along each axis [-]")
    padding: int = Field(3, ge=2, description="empty cells around the body on every side [-]")


class PoreFluidSpec(StrictModel):
    """A saturated two-phase medium (u-U, seed 001); absent = single phase (dry or drained)."""

    porosity: float = Field(gt=0, lt=1, description="initial porosity n [-]")
    solid_density: float = Field(gt=0, description="grain density rho_s [kg/m^3]")
    fluid_density: float = Field(1000.0, gt=0, description="pore fluid density rho_f [kg/m^3]")
    fluid_bulk_modulus: float = Field(gt=0, description="pore fluid bulk modulus K_f [Pa]")
    grain_bulk_modulus: float | None = Field(None, gt=0, description="grain bulk modulus K_s [Pa]; absent = incompressible grains")
    permeability: float = Field(gt=0, description="intrinsic permeability k [m^2]")
    fluid_viscosity: float = Field(1.0e-3, gt=0, description="dynamic viscosity mu [Pa s]")
    biot_coefficient: float = Field(1.0, le=1, description="Biot coefficient alpha, in [n, 1] [-]")

    @model_validator(mode="after")
    def _biot(self) -> "PoreFluidSpec":
        if self.biot_coefficient < self.porosity:
            raise ValueError(f"biot_coefficient = {self.biot_coefficient} must not be below the porosity {self.porosity}")
        return self

    def build(self) -> PoreFluid:
        return PoreFluid(
            porosity=self.porosity, solid_density=self.solid_density, fluid_density=self.fluid_density,
            fluid_bulk_modulus=self.fluid_bulk_modulus, permeability=self.permeability,
            fluid_viscosity=self.fluid_viscosity,
            grain_bulk_modulus=math.inf if self.grain_bulk_modulus is None else self.grain_bulk_modulus,
            biot_coefficient=self.biot_coefficient,
        )


class MPMNumericsSpec(StrictModel):
    time_step: float | None = Field(None, gt=0, description="time step dt [s]; absent = courant x the stable step")
    courant: float = Field(0.5, gt=0, le=1, description="fraction of the stable step used when time_step is absent [-]")
    flip: float = Field(0.99, ge=0, le=1, description="FLIP fraction of the particle velocity update (1 = pure FLIP, 0 = PIC) [-]")
    pressure_projection: bool = Field(True, description="project the volumetric rate on the nodes (anti-locking, no checkerboard p)")
    drag: Literal["implicit", "explicit"] = Field("implicit", description="time integration of the fluid-solid drag")
    damping: float = Field(0.0, ge=0, lt=1, description="Cundall local damping of the mixture (quasi-static runs) [-]")
    damping_end: float | None = Field(None, gt=0, description="time after which the damping is off [s]; absent = never")
    threads: int | None = Field(None, ge=1, description="Numba threads; absent = 1 below 4,000 points, all above")
    localization_interval: int = Field(20, ge=1, description="steps between bifurcation checks of the plastic points [-]")

    def apply(self, model: MPMModel) -> float:
        """Copy the settings into ``model``; returns the time step [s] (checked every step)."""
        model.flip = self.flip
        model.pressure_projection = self.pressure_projection
        model.explicit_drag = self.drag == "explicit"
        model.damping = self.damping
        model.damping_end = math.inf if self.damping_end is None else self.damping_end
        model.threads = self.threads
        model.localization_interval = self.localization_interval
        stable = model.critical_time_step()
        if self.time_step is not None:
            if self.time_step > stable:
                raise ValueError(f"numerics.time_step = {self.time_step:.4g} s exceeds the stable step {stable:.4g} s")
            return self.time_step
        return self.courant * stable


def point_fields(model: MPMModel) -> dict[str, np.ndarray]:
    """Fields of the solid points for VTU output (stress tension positive, p compression positive)."""
    s = model.solid
    stress = s.stress
    mean = stress[:, :3].mean(axis=1)
    dev = stress.copy()
    dev[:, :3] -= mean[:, None]
    q = np.sqrt(1.5 * np.sum(dev * dev, axis=1))
    fields = {
        "displacement_m": s.position - s.reference_position,
        "velocity_m_per_s": s.velocity,
        "effective_stress_xx_Pa": stress[:, 0],
        "effective_stress_yy_Pa": stress[:, 1],
        "effective_stress_xy_Pa": stress[:, 5] / math.sqrt(2.0),
        "mean_effective_stress_Pa": mean,
        "deviatoric_stress_q_Pa": q,
        "volume_m3": s.volume,
    }
    if model.law.name == "drucker-prager":
        fields["plastic_shear_strain"] = s.state[:, 6]
        fields["decohesion"] = s.state[:, 7]
    if model.two_phase:
        fields["pore_pressure_Pa"] = s.pressure
        fields["porosity"] = s.porosity
    return fields


def write_frame(writer: ResultWriter, model: MPMModel, series: str) -> None:
    """One VTU frame of the solid points (and of the fluid points, series ``SERIES_fluid``)."""
    n = model.solid.size
    cells = [("vertex", np.arange(n)[:, None])]
    writer.field_frame(model.time, model.solid.position, cells, point_fields(model), series=series)
    if model.fluid_points is not None:
        f = model.fluid_points
        writer.field_frame(model.time, f.position, [("vertex", np.arange(len(f.mass))[:, None])],
                           {"velocity_m_per_s": f.velocity, "mass_kg": f.mass}, series=f"{series}_fluid")


def save_checkpoint(path: Path, model: MPMModel, extra: dict) -> None:
    save_arrays(path, {**model.checkpoint_arrays(), **extra})


def load_checkpoint(path: Path, model: MPMModel) -> dict:
    data = dict(np.load(path, allow_pickle=False))
    model.restore(data)
    return data
