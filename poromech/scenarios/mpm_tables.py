"""Tables shared by the material point scenarios (``mpm-*`` kinds): the background grid, the
pore fluid and the numerics of an :class:`poromech.mpm.MPMModel`."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from ..mpm import Grid, PoreFluid, block_points
from ..mpm.solver import MPMModel
from ..resources import LARGEST_POINT_STEPS, LARGEST_STEP_COUNT, MemoryEstimate, sized
from .schema import StrictModel


class GridSpec(StrictModel):
    """The background grid: cell size [m], shape functions, points per cell and direction, padding cells."""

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
        """The pore fluid of the u-U formulation."""
        return PoreFluid(
            porosity=self.porosity, solid_density=self.solid_density, fluid_density=self.fluid_density,
            fluid_bulk_modulus=self.fluid_bulk_modulus, permeability=self.permeability,
            fluid_viscosity=self.fluid_viscosity,
            grain_bulk_modulus=math.inf if self.grain_bulk_modulus is None else self.grain_bulk_modulus,
            biot_coefficient=self.biot_coefficient,
        )


class MPMNumericsSpec(StrictModel):
    """The explicit MPM's numerics: time step or Courant number, FLIP fraction, pressure projection,
    drag, damping, threads."""

    time_step: float | None = Field(None, gt=0, description="time step dt [s]; absent = courant x the stable step")
    courant: float = Field(0.5, gt=0, le=1, description="fraction of the stable step used when time_step is absent [-]")
    flip: float = Field(0.99, ge=0, le=1, description="FLIP fraction of the particle velocity update (1 = pure FLIP, 0 = PIC) [-]")
    pressure_projection: bool = Field(True, description="project the volumetric rate on the nodes (anti-locking, no checkerboard p)")
    pressure_diffusion: float = Field(0.0, ge=0, le=1, description="numerical diffusion of the pore pressure's two-cell "
                                      "mode, as a fraction of the consolidation coefficient (0 = off) [-]")
    volumetric_smoothing: bool = Field(False, description="project the solid's volumetric strain rate on the nodes too "
                                                          "(anti-locking of nearly incompressible plastic flow)")
    drag: Literal["implicit", "explicit"] = Field("implicit", description="time integration of the fluid-solid drag")
    damping: float = Field(0.0, ge=0, lt=1, description="Cundall local damping of the mixture (quasi-static runs) [-]")
    damping_end: float | None = Field(None, gt=0, description="time after which the damping is off [s]; absent = never")
    threads: int | None = Field(None, ge=1, description="Numba threads; absent = 1 below 4,000 points, all above")
    localization_interval: int = Field(20, ge=1, description="steps between bifurcation checks of the plastic points [-]")

    def apply(self, model: MPMModel) -> float:
        """Copy the settings into ``model``; returns the time step [s] (checked every step)."""
        model.flip = self.flip
        model.pressure_projection = self.pressure_projection
        model.pressure_diffusion = self.pressure_diffusion
        model.volumetric_smoothing = self.volumetric_smoothing
        model.explicit_drag = self.drag == "explicit"
        model.damping = self.damping
        model.damping_end = math.inf if self.damping_end is None else self.damping_end
        model.threads = self.threads
        model.localization_interval = self.localization_interval
        return self.chosen_step(model.critical_time_step())

    def chosen_step(self, stable: float) -> float:
        """The time step [s] given the stable step [s]: ``time_step`` (refused above the stable
        step) or ``courant`` times the stable step."""
        if self.time_step is not None:
            if self.time_step > stable:
                raise ValueError(f"numerics.time_step = {self.time_step:.4g} s exceeds the stable step {stable:.4g} s")
            return self.time_step
        return self.courant * stable


def stable_step_of(grid: GridSpec, law, density: float | None, fluid: PoreFluid | None, numerics: MPMNumericsSpec) -> float:
    """The stable step [s] of a body of this material on this grid at rest, from a block of 4 x 4
    cells (its interior nodes are those of any larger body at the start): the time step a
    preflight checks and counts the steps with, before the real body is built."""
    h = grid.spacing
    pos, vol = block_points([0.0, 0.0], [4 * h, 4 * h], h, grid.points_per_cell)
    probe = MPMModel(Grid.covering([0.0, 0.0], [4 * h, 4 * h], h, padding=grid.padding), law, pos, vol, density=density,
                     fluid=fluid, shape=grid.shape_functions, points_per_cell=grid.points_per_cell)
    probe.explicit_drag = numerics.drag == "explicit"
    return probe.critical_time_step()


def explicit_run_size(size_key: str, steps: float, points: int, nodes: int, kept_values: float) -> MemoryEstimate:
    """The memory of an explicit MPM run; refuses (ValueError) more than LARGEST_STEP_COUNT steps
    or LARGEST_POINT_STEPS point updates."""
    if steps > LARGEST_STEP_COUNT or steps * points > LARGEST_POINT_STEPS:
        raise ValueError(f"the run would take {steps:.3g} time steps of {points} points, more than "
                         f"{LARGEST_STEP_COUNT:.0e} steps or {LARGEST_POINT_STEPS:.0e} point updates; shorten it or coarsen {size_key}")
    return sized(size_key, mpm_point=points, mpm_node=nodes, value=kept_values)
