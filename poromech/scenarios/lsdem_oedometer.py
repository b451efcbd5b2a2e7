"""``kind = "lsdem-oedometer"``: oedometric compression of a packing of level-set grains, 2-D or
3-D (seed 002 App. B, whose constrained modulus came from LS-DEM).

Grain classes (``[[packing.grains]]``) give a shape and a count: ``disc``, ``ellipse``,
``superellipse``, ``rounded-polygon`` (2-D), ``sphere``, ``ellipsoid``, ``superquadric`` or
``mesh`` (a closed STL/OBJ surface, 3-D). They are placed at random (seeded) at half size with
random orientations in a box sized for ``solid_fraction``, grown to full size with frictionless
relaxation (radius expansion), relaxed with friction, then compressed by the top wall (y in 2-D,
z in 3-D) at constant speed with the other walls fixed; at the end the walls stop and the
packing relaxes, where the contact-force stress (Eq. 16, walls included) must equal the wall
stress. ``[level_set]`` sets the grid and the surface-node spacing, on which LS-DEM's stiffness
depends (k_n and k_s act at every penetrating node): a ``[sweep]`` over
``level_set.node_spacing`` gives the constrained modulus against the spacing, with the seed's
4.062 MPa in the figure and the spacing that reproduces it.

Files: ``oedometer.csv`` (``axial_strain``, wall and contact stress along the loading axis,
compression positive, lateral wall stress, kinetic energy; a ``case`` column with a sweep),
``contacts_final.csv`` (per node contact, or per grain pair with ``output.aggregate_contacts``,
in the format ``poromech stress`` reads), ``fields/series.pvd`` (the grains' surface nodes as
points with grain id and velocity), figures ``stress_strain.png``, ``grains.png`` (2-D),
``modulus_node_spacing.png`` (sweep). Key figures: ``constrained_modulus_Pa``, the final wall and
contact stresses and their relative difference, ``grains``, ``node_contacts``,
``final_solid_fraction``, ``node_contact_evaluations_per_second``, ``memory_bytes``; with a sweep, one entry per case and
``node_spacing_for_reference_modulus_m``.
"""

from __future__ import annotations

from functools import partial

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator, model_validator

from ..granular import contact_stress as cs
from ..granular import level_set as ls
from ..granular import lsdem
from ..granular.dem import ContactLaw
from ..io.results import ResultWriter, merge_case_curves
from ..progress import Progress
from ..resources import MemoryEstimate, sized
from ..studies import run_cases
from .dem_oedometer import (RECORDS_FOR_THE_MODULUS, ContactSpec, OedometerLoadingSpec, compress, constrained_modulus,
                            oedometer_row, require_contacts, top_wall_velocity)
from .schema import StrictModel, SweepSpec, input_file, study_field
from .sweep import expand_sweep

SHAPES_2D = ("disc", "ellipse", "superellipse", "rounded-polygon")
SHAPES_3D = ("sphere", "ellipsoid", "superquadric", "mesh")
REFERENCE_MODULUS_PA = 4.062e6  # seed 002 App. B, LS-DEM of its packing


class GrainClassSpec(StrictModel):
    """One class of level-set grains: an analytic shape, a polygon or a mesh file, with its count and size."""

    shape: Literal["disc", "ellipse", "superellipse", "rounded-polygon", "sphere", "ellipsoid", "superquadric", "mesh"]
    count: int = Field(ge=1, description="grains of this class")
    diameter: float | None = Field(None, gt=0, description="disc or sphere diameter [m]")
    semi_axes: list[float] | None = Field(None, min_length=2, max_length=3, description="semi-axes a, b (, c) [m]")
    exponents: list[float] | None = Field(None, min_length=1, max_length=2,
                                          description="superellipse n, or superquadric e1, e2 (2: ellipsoid) [-]")
    vertices: list[list[float]] | None = Field(None, min_length=3, description="polygon vertices, centred [m]")
    corner_radius: float | None = Field(None, gt=0, description="rounding of the polygon's corners [m]")
    file: Path | None = Field(None, strict=False, description="closed surface mesh (STL, OBJ, PLY)")
    mesh_unit: float = Field(1.0, gt=0, description="metres per unit of the mesh file [-]")

    @field_validator("file")
    @classmethod
    def _resolve(cls, value: Path | None, info: ValidationInfo) -> Path | None:
        return None if value is None else input_file(value, info)

    @model_validator(mode="after")
    def _needs(self) -> "GrainClassSpec":
        needed = {"disc": ["diameter"], "sphere": ["diameter"], "ellipse": ["semi_axes"], "ellipsoid": ["semi_axes"],
                  "superellipse": ["semi_axes", "exponents"], "superquadric": ["semi_axes", "exponents"],
                  "rounded-polygon": ["vertices", "corner_radius"], "mesh": ["file"]}[self.shape]
        missing = [k for k in needed if getattr(self, k) is None]
        if missing:
            raise ValueError(f"shape = {self.shape!r} needs {' and '.join(missing)}")
        axes = {"ellipse": 2, "superellipse": 2, "ellipsoid": 3, "superquadric": 3}.get(self.shape)
        if axes and len(self.semi_axes) != axes:
            raise ValueError(f"shape = {self.shape!r} needs {axes} semi_axes, got {len(self.semi_axes)}")
        if self.semi_axes and min(self.semi_axes) <= 0:
            raise ValueError("semi_axes must be positive")
        return self

    @property
    def dimension(self) -> int:
        """The grain's dimension (2 or 3), from its shape."""
        return 2 if self.shape in SHAPES_2D else 3

    @property
    def size(self) -> float:
        """The smallest length of the grain [m] (for the default grid)."""
        if self.diameter is not None:
            return self.diameter / 2
        if self.semi_axes is not None:
            return min(self.semi_axes)
        if self.corner_radius is not None:
            return self.corner_radius + 0.5 * float(np.ptp(np.asarray(self.vertices), axis=0).min())
        return float("nan")  # a mesh: known once read


class LSPackingSpec(StrictModel):
    """The packing of level-set grains: the classes, solid fraction, length, density, box aspect, seed
    and growth."""

    grains: list[GrainClassSpec] = Field(min_length=1, description="grain classes (shape and count)")
    solid_fraction: float = Field(0.80, gt=0.1, lt=0.95, description="grain volume (2-D: area) over box volume at full size [-]")
    length: float = Field(0.0254, gt=0, description="out-of-plane length of 2-D grains [m]")
    density: float = Field(1250.0, gt=0, description="grain density [kg/m^3]")
    aspect: float = Field(1.0, gt=0, description="box height over width (2-D) [-]")
    seed: int = Field(1, ge=0, le=2**32 - 1, description="random seed of the placement and orientations")
    growth_stages: int = Field(10, ge=1, le=1000, description="stages of radius expansion")
    growth_steps: int = Field(1000, ge=1, description="time steps per growth stage")

    @model_validator(mode="after")
    def _one_dimension(self) -> "LSPackingSpec":
        if len({g.dimension for g in self.grains}) != 1:
            raise ValueError(f"grain shapes mix 2-D ({', '.join(SHAPES_2D)}) and 3-D ({', '.join(SHAPES_3D)})")
        if sum(g.count for g in self.grains) < 2:
            raise ValueError("at least 2 grains are needed")
        return self


class LevelSetSpec(StrictModel):
    """The level sets: the surface node spacing and the grid spacing [m], and how many node contacts to
    keep."""

    node_spacing: float = Field(gt=0, description="distance between surface nodes [m]")
    grid_spacing: float | None = Field(None, gt=0, description="level-set grid spacing [m]; absent: a tenth of each grain's smallest semi-axis")
    node_contacts: Literal["every", "deepest"] = Field("every", description="every penetrating node, or the deepest per pair (disc-DEM law)")


class LSOutputSpec(StrictModel):
    """What the LS-DEM run writes besides its curves."""

    aggregate_contacts: bool = Field(False, description="contacts_final.csv: one row per grain pair instead of per node")


class LSDEMOedometerScenario(StrictModel):
    """A scenario of an oedometric compression of level-set grains (LS-DEM), 2-D or 3-D."""

    kind: Literal["lsdem-oedometer"]
    title: str = Field("LS-DEM oedometric compression", description="free text shown in figures")
    packing: LSPackingSpec
    level_set: LevelSetSpec
    contact: ContactSpec = ContactSpec()
    loading: OedometerLoadingSpec = OedometerLoadingSpec()
    output: LSOutputSpec = LSOutputSpec()
    sweep: SweepSpec | None = study_field()

    @model_validator(mode="after")
    def _cases(self) -> "LSDEMOedometerScenario":
        if self.sweep is not None:
            expand_sweep(self)  # every case must be a valid scenario before anything runs
        return self


def build_shape(spec: GrainClassSpec, lv: LevelSetSpec) -> ls.LevelSetShape:
    """The level set of one grain class."""
    if spec.shape == "mesh":
        return ls.shape_from_mesh_file(spec.file, lv.grid_spacing, lv.node_spacing, spec.mesh_unit)
    return ls.analytic_shape(spec.shape, lv.grid_spacing or 0.1 * spec.size, lv.node_spacing, spec.diameter,
                             spec.semi_axes, spec.exponents, spec.vertices, spec.corner_radius)


def _nodes_per_grain(spec: GrainClassSpec, lv: LevelSetSpec) -> float:
    """A bound on a grain's surface nodes from its size, without building it."""
    if spec.shape == "mesh":
        return 1e4
    r = spec.diameter / 2 if spec.diameter else max(spec.semi_axes or [0.0]) or float(np.abs(spec.vertices).max()) + spec.corner_radius
    return ls.estimated_node_count(r, spec.dimension, lv.node_spacing)


def preflight(scn: LSDEMOedometerScenario) -> MemoryEstimate:
    """Every case's grains (node counts from their sizes); about three contacts a grain, each
    holding both grains' node slots."""
    worst = None
    for label, case in expand_sweep(scn):
        lv, pk, ld = case.level_set, case.packing, case.loading
        if ld.steps // ld.record_every < RECORDS_FOR_THE_MODULUS:
            raise ValueError(f"loading.record_every = {ld.record_every} leaves {ld.steps // ld.record_every} rows over "
                             f"loading.steps = {ld.steps}; at least {RECORDS_FOR_THE_MODULUS} are needed to fit the "
                             "constrained modulus over the second half of the loading")
        for g in pk.grains:
            if lv.grid_spacing is not None and g.shape != "mesh" and lv.grid_spacing > 0.5 * g.size:
                raise ValueError(f"level_set.grid_spacing = {lv.grid_spacing:g} m does not resolve a {g.shape} of "
                                 f"smallest semi-axis {g.size:g} m; at most half of it")
            if g.shape != "mesh" and lv.node_spacing > g.size:
                raise ValueError(f"{label + ': ' if label else ''}level_set.node_spacing = {lv.node_spacing:g} m exceeds "
                                 f"a {g.shape}'s smallest semi-axis {g.size:g} m: too few nodes to find its contacts")
        grains = sum(g.count for g in pk.grains)
        nodes = sum(g.count * _nodes_per_grain(g, lv) for g in pk.grains)
        estimate = sized("level_set.node_spacing", dem_particle=grains, value=8 * (ld.steps // ld.record_every + 2),
                         lsdem_node=nodes, lsdem_slot=6 * nodes)
        worst = estimate if worst is None or estimate.total > worst.total else worst
    return worst


def run_case(scn: LSDEMOedometerScenario, writer: ResultWriter, progress: Progress, label: str = ""):
    """One case of the sweep: builds the packing, compresses it and writes its curves and frames;
    returns its summary."""
    pk, lv, ct, ld = scn.packing, scn.level_set, scn.contact, scn.loading
    law = ContactLaw(ct.normal_stiffness, ct.tangential_stiffness, ct.friction, ct.damping)
    prefix = f"{label}: " if label else ""
    with progress.task(f"{prefix}packing by radius expansion", total=pk.growth_stages) as advance:
        shapes = [build_shape(g, lv) for g in pk.grains]
        grains, walls = lsdem.random_packing(shapes, [g.count for g in pk.grains], pk.solid_fraction, pk.density,
                                             pk.seed, pk.length, pk.aspect)
        sim = lsdem.LSDEM(grains, law, walls, node_contacts=lv.node_contacts)
        lsdem.grow(sim, pk.growth_stages, pk.growth_steps, progress=lambda k, n: advance(1))
    dim = sim.dim
    axis = "yz"[dim - 2]
    height0 = sim.walls[-1] - sim.walls[-2]
    series = label.replace("=", "_")
    owner = sim.node_owner

    def frame(t: float) -> None:
        writer.field_frame(t, sim.node_positions(), [("vertex", np.arange(len(owner))[:, None])],
                           {"grain": owner, "velocity_m_per_s": np.pad(sim.v[owner], ((0, 0), (0, 3 - dim)))}, series=series)

    rows, rate = compress(sim, top_wall_velocity(sim.walls, ld, sim.dt), ld, lambda: oedometer_row(sim, sim.walls, height0),
                          frame, writer, progress, f"{prefix}oedometric compression")
    contacts = sim.contacts(aggregate=scn.output.aggregate_contacts)
    require_contacts(contacts, pk, ld.axial_strain)
    wall = -sim.wall_stress()[-1]
    contact = -cs.effective_stress(contacts, sim.volume, include_walls=True)[-1, -1]
    figures = {
        "node_spacing_m": lv.node_spacing,
        "constrained_modulus_Pa": constrained_modulus(rows, ld.axial_strain, f"wall_stress_{axis}{axis}_Pa"),
        "final_wall_stress_Pa": float(wall), "final_contact_stress_Pa": float(contact),
        "contact_wall_relative_difference": float(abs(contact - wall) / abs(wall)),
        "grains": int(len(grains.shape_index)), "nodes": int(sim.grain_nodes),
        "node_contacts": int(np.count_nonzero(sim.depth > 0)), "final_solid_fraction": sim.solid_fraction,
        "time_step_s": sim.dt, "node_contact_evaluations_per_second": rate, "memory_bytes": sim.nbytes(),
    }
    return rows, contacts, sim, figures


def _case_of(label: str, variant, progress: Progress, *, writer: ResultWriter):
    """One case of the study (:func:`poromech.studies.run_cases`)."""
    return (label, *run_case(variant, writer, progress, label))

def run(scenario: LSDEMOedometerScenario, writer: ResultWriter, progress: Progress) -> dict:
    """Runs the cases, writes the merged curves, the modulus against the node spacing and the figures;
    returns the summary."""
    from ..plots import granular as plots

    cases = run_cases(expand_sweep(scenario), partial(_case_of, writer=writer), progress)
    writer.csv("oedometer.csv", merge_case_curves([(label, rows) for label, rows, *_ in cases]))
    label, rows, contacts, sim, figures = cases[-1]
    writer.csv("contacts_final.csv", cs.contact_columns(contacts))
    writer.figure("figures/stress_strain.png", plots.lsdem_stress_strain(
        [(label, rows, f["constrained_modulus_Pa"]) for label, rows, _, _, f in cases], scenario.title, REFERENCE_MODULUS_PA))
    if sim.dim == 2:
        writer.figure("figures/grains.png", plots.grain_outlines(sim, contacts, scenario.title))
    if len(cases) == 1:
        return figures
    spacing = np.array([f["node_spacing_m"] for *_, f in cases])
    modulus = np.array([f["constrained_modulus_Pa"] for *_, f in cases])
    slope, intercept = np.polyfit(np.log(spacing), np.log(modulus), 1)
    writer.figure("figures/modulus_node_spacing.png",
                  plots.modulus_against_node_spacing(spacing, modulus, (slope, intercept), REFERENCE_MODULUS_PA, scenario.title))
    return {"cases": [{"case": label, **f} for label, *_, f in cases],
            "modulus_node_spacing_exponent": float(slope),
            "node_spacing_for_reference_modulus_m": float(np.exp((np.log(REFERENCE_MODULUS_PA) - intercept) / slope)),
            "reference_modulus_Pa": REFERENCE_MODULUS_PA}
