"""The tables of ``kind = "problem"`` (:mod:`poromech.scenarios.problem`): bodies, regions,
conditions, the discretisation, the loading and the outputs, each building its object of
:mod:`poromech.conditions.problem`, :mod:`poromech.conditions.flow` or
:mod:`poromech.geometry.regions`. Units SI; stress and
traction positive in tension, pressure positive in compression."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import AfterValidator, Field, ValidationInfo, field_validator, model_validator

from ..conditions import flow as cf
from ..conditions import problem as cp
from .pd_compression import NumericsSpec
from .schema import StrictModel, input_file

AXES = {"x": 0, "y": 1, "z": 2}
Axis = Literal["x", "y", "z"]


def _time_value(value):
    """A value that follows time, checked where it is written (its key in the message)."""
    from ..conditions.time_functions import time_function

    time_function(value)
    return value


TimeValue = Annotated[Union[float, str, list[list[float]]], AfterValidator(_time_value)]  # a number, an expression, [[t, v], ...]
_TIME_VALUE = "a number, an expression in t, or a table [[t, value], ...]"


class BoxSpec(StrictModel):
    """An axis-aligned box [m]."""

    lower: list[float] = Field(min_length=2, max_length=3, description="lowest corner [m]")
    upper: list[float] = Field(min_length=2, max_length=3, description="highest corner [m]")

    @model_validator(mode="after")
    def _ordered(self) -> "BoxSpec":
        if len(self.lower) != len(self.upper) or any(u <= lo for lo, u in zip(self.lower, self.upper)):
            raise ValueError("upper must exceed lower in every coordinate, with as many coordinates")
        return self


class BodySpec(StrictModel):
    """A body: its geometry (one of box, mesh, surface), its material or ``rigid``, its density."""

    name: str = Field(min_length=1, description="the body's name, for plates and outputs")
    box: BoxSpec | None = None
    mesh: Path | None = Field(None, strict=False, description="a volume mesh read by meshio (relative to the scenario file)")
    surface: Path | None = Field(None, strict=False, description="a closed surface (STL, OBJ, PLY) read by trimesh")
    unit: float = Field(1.0, gt=0, description="length of one file unit [m]")
    group: str | None = Field(None, description="mesh: only the elements of this physical group / element set")
    points: Literal["grid", "elements"] = Field("grid", description="a regular grid clipped to the mesh (PD: the spacing; MPM: "
                                                "spacing / points_per_cell), or from the elements (PD: one point per element; "
                                                "MPM: points_per_cell^d per element)")
    material: str | None = Field(None, description="name of a [materials] table; none for a rigid body")
    rigid: bool = Field(False, description="a rigid body (a plate, a footing): moved by a plate condition, else fixed")
    density: float = Field(0.0, ge=0, description="mass density rho [kg/m^3] (gravity; the MPM's inertia)")

    @field_validator("mesh", "surface", mode="after")
    @classmethod
    def _exists(cls, value, info: ValidationInfo):
        return None if value is None else input_file(value, info, f"{info.field_name} file")

    @model_validator(mode="after")
    def _consistent(self) -> "BodySpec":
        if sum(g is not None for g in (self.box, self.mesh, self.surface)) != 1:
            raise ValueError(f"body {self.name!r}: give exactly one of box, mesh, surface")
        if self.group is not None and self.mesh is None:
            raise ValueError(f"body {self.name!r}: group selects elements of a mesh; give mesh")
        if self.rigid == (self.material is not None):
            raise ValueError(f"body {self.name!r}: a deformable body names its material; a rigid one has none")
        return self


class PlaneSpec(StrictModel):
    """The points within ``tolerance`` of a plane."""

    point: list[float] = Field(min_length=2, max_length=3, description="a point of the plane [m]")
    normal: list[float] = Field(min_length=2, max_length=3, description="its normal [-]")
    tolerance: float = Field(ge=0, description="half-thickness of the selected layer [m]")


class HalfSpaceSpec(StrictModel):
    """The points with (x - point) . normal <= 0."""

    point: list[float] = Field(min_length=2, max_length=3, description="a point of the bounding plane [m]")
    normal: list[float] = Field(min_length=2, max_length=3, description="the outward normal [-]")


class NearSurfaceSpec(StrictModel):
    """The points within ``distance`` of a closed surface."""

    surface: Path = Field(strict=False, description="a closed surface (STL, OBJ, PLY)")
    distance: float = Field(gt=0, description="distance [m]")
    unit: float = Field(1.0, gt=0, description="length of one file unit [m]")

    @field_validator("surface", mode="after")
    @classmethod
    def _exists(cls, value, info: ValidationInfo):
        return input_file(value, info, "surface file")


class RegionSpec(StrictModel):
    """A named region: exactly one of box, plane, half_space, near_surface, group (a mesh's
    physical group or element/node set), union (other regions' names), everything."""

    box: BoxSpec | None = None
    plane: PlaneSpec | None = None
    half_space: HalfSpaceSpec | None = None
    near_surface: NearSurfaceSpec | None = None
    group: str | None = Field(None, description="a physical group / element set / node set of a body's mesh")
    union: list[str] | None = Field(None, min_length=1, description="the names of other regions")
    everything: bool = Field(False, description="every point of every body")

    @model_validator(mode="after")
    def _one(self) -> "RegionSpec":
        given = [k for k in ("box", "plane", "half_space", "near_surface", "group", "union") if getattr(self, k) is not None]
        if len(given) + self.everything != 1:
            raise ValueError("give exactly one of box, plane, half_space, near_surface, group, union, everything")
        return self


class DisplacementSpec(StrictModel):
    """Prescribed displacement components [m] of a region (absent components stay free)."""

    type: Literal["displacement"]
    region: str
    x: TimeValue | None = Field(None, description=f"u_x [m]: {_TIME_VALUE}")
    y: TimeValue | None = Field(None, description=f"u_y [m]: {_TIME_VALUE}")
    z: TimeValue | None = Field(None, description=f"u_z [m]: {_TIME_VALUE}")

    def build(self) -> cp.Displacement:
        """The condition."""
        parts = {AXES[a]: getattr(self, a) for a in AXES if getattr(self, a) is not None}
        if not parts:
            raise ValueError(f"the displacement on {self.region!r} prescribes no component (x, y or z)")
        return cp.Displacement(self.region, parts)


class TractionSpec(StrictModel):
    """A traction [Pa] on a face with outward ``normal``."""

    type: Literal["traction"]
    region: str
    normal: list[float] = Field(min_length=2, max_length=3, description="the face's outward normal [-]")
    x: TimeValue = Field(0.0, description=f"t_x [Pa]: {_TIME_VALUE}")
    y: TimeValue = Field(0.0, description=f"t_y [Pa]: {_TIME_VALUE}")
    z: TimeValue = Field(0.0, description=f"t_z [Pa]: {_TIME_VALUE}")

    def build(self) -> cp.Traction:
        """The condition."""
        return cp.Traction(self.region, tuple(self.normal), {AXES[a]: getattr(self, a) for a in "xyz"[: len(self.normal)]})


class PressureSpec(StrictModel):
    """A pressure [Pa, compression positive] on a face with outward ``normal``."""

    type: Literal["pressure"]
    region: str
    normal: list[float] = Field(min_length=2, max_length=3, description="the face's outward normal [-]")
    value: TimeValue = Field(description=f"p [Pa]: {_TIME_VALUE}")

    def build(self) -> cp.Traction:
        """The condition (a traction -p n)."""
        return cp.pressure(self.region, self.normal, self.value)


class GravitySpec(StrictModel):
    """Gravity on every deformable body (with its density)."""

    type: Literal["gravity"]
    acceleration: list[float] = Field(min_length=2, max_length=3, description="g [m/s^2], e.g. [0, -9.81]")

    def build(self) -> cp.Gravity:
        """The condition."""
        return cp.Gravity(tuple(self.acceleration))


class GeostaticSpec(StrictModel):
    """Gravity with the K0 initial stress in equilibrium with it."""

    type: Literal["geostatic"]
    acceleration: list[float] = Field(min_length=2, max_length=3, description="g [m/s^2], downwards along one axis")
    surface: float = Field(description="the ground surface's coordinate along that axis [m]")
    k0: float = Field(gt=0, description="horizontal over vertical effective stress K0 [-]")

    def build(self) -> cp.Geostatic:
        """The condition."""
        return cp.Geostatic(tuple(self.acceleration), self.surface, self.k0)


class SymmetrySpec(StrictModel):
    """A mirror plane x[axis] = coordinate, the bodies on its side ``side``."""

    type: Literal["symmetry"]
    axis: Axis
    coordinate: float = Field(description="the plane's coordinate [m]")
    side: Literal[1, -1] = Field(1, description="+1: the bodies lie on the side of larger coordinates")

    def build(self) -> cp.Symmetry:
        """The condition."""
        return cp.Symmetry(AXES[self.axis], self.coordinate, self.side)


class PlateSpec(StrictModel):
    """A rigid body moved along ``axis`` by a displacement history [m] or, under load control,
    by a force history [N] (the force it exerts on the ground along +axis)."""

    type: Literal["plate"]
    body: str
    axis: Axis
    displacement: TimeValue | None = Field(None, description=f"displacement along the axis [m]: {_TIME_VALUE}")
    force: TimeValue | None = Field(None, description=f"force on the ground along the axis [N]: {_TIME_VALUE}")
    friction: Union[Literal["rough", "smooth"], float] = Field(
        "rough", description="rough: no slip; smooth: free to slip; a number mu >= 0: Coulomb friction (mpm only) [-]")

    @field_validator("friction", mode="before")
    @classmethod
    def _one_friction(cls, value):
        """One message for either kind of mistake (a union would report one per member)."""
        if value in ("rough", "smooth") or (isinstance(value, (int, float)) and not isinstance(value, bool) and value >= 0):
            return value
        raise ValueError("expected 'rough', 'smooth' or a Coulomb coefficient >= 0")

    def build(self) -> cp.RigidPlate:
        """The condition."""
        return cp.RigidPlate(self.body, AXES[self.axis], self.displacement, self.force, self.friction)


class PorePressureSpec(StrictModel):
    """The pore pressure held at a region's points (give the layer a horizon's thickness)."""

    type: Literal["pore_pressure"]
    region: str
    value: TimeValue = Field(description=f"pore pressure, compression positive [Pa]: {_TIME_VALUE}")

    def build(self) -> cf.PorePressure:
        """The condition."""
        return cf.PorePressure(self.region, self.value)


class SuctionSpec(StrictModel):
    """The matric suction held at a region's points (p_w = -s; passive air)."""

    type: Literal["suction"]
    region: str
    value: TimeValue = Field(description=f"matric suction s = p_a - p_w [Pa]: {_TIME_VALUE}")

    def build(self) -> cf.PorePressure:
        """The condition."""
        return cf.suction(self.region, self.value)


class DrainedSpec(StrictModel):
    """A plane face x[axis] = coordinate of the body that drains at ``pressure``."""

    type: Literal["drained"]
    axis: Axis
    coordinate: float = Field(description="the face's coordinate [m]")
    pressure: TimeValue = Field(0.0, description=f"the pore pressure on the face [Pa]: {_TIME_VALUE}")

    def build(self) -> cf.Drained:
        """The condition."""
        return cf.Drained(AXES[self.axis], self.coordinate, self.pressure)


class FluxSpec(StrictModel):
    """An inflow through the face whose points a region holds."""

    type: Literal["flux"]
    region: str
    value: TimeValue = Field(description=f"water volume entering per unit area and time [m/s]: {_TIME_VALUE}")

    def build(self) -> cf.Flux:
        """The condition."""
        return cf.Flux(self.region, self.value)


ConditionSpec = Annotated[Union[DisplacementSpec, TractionSpec, PressureSpec, GravitySpec, GeostaticSpec, SymmetrySpec, PlateSpec,
                                PorePressureSpec, SuctionSpec, DrainedSpec, FluxSpec],
                          Field(discriminator="type")]
FLOW_CONDITIONS = (PorePressureSpec, SuctionSpec, DrainedSpec, FluxSpec)


class DiscretizationSpec(StrictModel):
    """The resolution: grid spacing (PD points, MPM cells), plane-strain thickness, horizon,
    material points per cell."""

    spacing: float = Field(gt=0, description="PD point spacing / MPM cell size [m]")
    dimension: Literal[2, 3] = Field(2, description="2: plane strain; 3")
    thickness: float = Field(1.0, gt=0, description="plane-strain thickness [m]")
    horizon_factor: float = Field(3.0, gt=1, le=6, description="pd: horizon over spacing [-]")
    points_per_cell: int = Field(2, ge=1, le=4, description="mpm: material points per cell and direction [-]")
    padding: int = Field(2, ge=1, le=8, description="mpm: grid cells beyond the bodies [-]")


class LoadingSpec(StrictModel):
    """The time axis: duration and steps (PD load steps; MPM records)."""

    duration: float = Field(gt=0, description="end time [s] (the time functions' t)")
    steps: int = Field(ge=1, description="pd: load steps; mpm: records of the curves [-]")


class ProblemOutputSpec(StrictModel):
    """What a problem writes."""

    reactions: list[str] = Field([], description="regions whose support reactions are recorded")
    frames: int = Field(10, ge=1, description="VTU frames over the run [-]")
    checkpoint_every: int = Field(10, ge=1, description="pd: checkpoint every N load steps [-]")
    capacity_displacement: float | None = Field(None, gt=0, description="report each plate's pressure when it has moved "
                                                "this far (a capacity by settlement, e.g. 10 % of a footing's width) [m]")
    pressures: list[str] = Field([], description="pd with [pore_fluid]: regions whose mean pore pressure is recorded")


class ProblemNumericsSpec(NumericsSpec):
    """The PD numerics of a problem, with the scaling of the zero-energy penalty."""

    stabilization_scaling: Literal["elastic", "secant"] = Field(
        "secant", description="the penalty's stiffness: elastic throughout, or scaled down where points flow plastically")
