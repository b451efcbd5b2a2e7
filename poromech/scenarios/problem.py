"""``kind = "problem"``: a user's own boundary-value problem — bodies, named regions, materials
and conditions on the regions — solved by correspondence peridynamics (``method = "pd"``,
quasi-static load stepping) or by the explicit material point method (``method = "mpm"``).

The same file runs by either method: the bodies and regions are geometry, and each method turns
the conditions into its own (:mod:`poromech.peridynamics.setup`, :mod:`poromech.mpm.setup`; see
there how a traction, a rigid plate or a symmetry plane is applied). A body is a box, a volume
mesh (Gmsh ``.msh``, Abaqus ``.inp``, Exodus, VTU; its physical groups become regions with
``group``) or a closed surface (STL/OBJ/PLY); a rigid body is a plate or a footing. Bodies
may name different materials: each point follows its body's law (one composite law,
:mod:`poromech.materials.composite`). Values that
follow time (a displacement, a traction, a plate's force) take a number, an expression in ``t``
or a table of ``[t, value]`` pairs (:mod:`poromech.conditions.time_functions`).

Units SI; stress and traction positive in tension, pressure positive in compression; forces
[N] per the plane-strain thickness in 2-D.

Files: ``curves.csv`` (``case``, ``step``, ``time_s``; per plate ``PLATE_displacement_m``
along its axis and ``PLATE_force_N``, the force it exerts on the ground along its axis; per
region in ``output.reactions`` ``REGION_reaction_x_N``...), ``fields/CASE/*.vtu`` with
``series.pvd`` (displacement, stresses, p', q, plastic shear strain), figures
``load_displacement.png`` and ``plastic_shear_strain.png`` (with ``[pore_fluid]`` see
:mod:`poromech.scenarios.problem_seepage`: pore pressures in the frames, ``pore_pressure.png``). Key figures in summary.json per
case: ``peak_PLATE_force_N`` and ``peak_PLATE_pressure_Pa`` (the force over the plate's contact
length or area), ``late_mean_PLATE_pressure_Pa`` (its mean over the last quarter of the run:
the limit pressure of a push into a perfectly plastic body, which an explicit method's
oscillating force overstates at its peak), ``PLATE_pressure_at_capacity_displacement_Pa`` (with
``output.capacity_displacement``), ``points``, ``wall_time_s``. Under load control a PD run ends
when the next load cannot be carried — the limit load of a perfectly plastic body, or, for a
hardening soil, where the discretisation no longer follows the footing's edge (about two
spacings of displacement jump) — and an MPM run when the plate has plunged (moved more than its
width): ``load_control_stopped`` and ``stop_note`` say so, and the curve's last row is the last
load carried (PD) or the last record before the plunge (MPM).
"""

from __future__ import annotations

from functools import partial

from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Field, model_validator

from ..conditions import problem as cp
from ..geometry import regions as rg
from ..io.results import ResultWriter, merge_case_curves
from ..progress import Progress
from ..resources import MemoryEstimate, sized
from ..stepping import remove_checkpoints
from ..studies import run_cases
from .material_point import InitialSpec, RetentionSpec, initial_material
from .material_tables import CamClaySpec, DruckerPragerSpec, ElasticSpec, build_law
from .mpm_tables import MPMNumericsSpec
from .problem_runs import plate_names, run_mpm, run_pd
from .problem_seepage import PoreFluidSpec, run_coupled, seepage
from .problem_tables import (FLOW_CONDITIONS, BodySpec, ConditionSpec, DiscretizationSpec, LoadingSpec, PlateSpec,
                             ProblemNumericsSpec, ProblemOutputSpec, RegionSpec)
from .schema import StrictModel, SweepSpec, study_field
from .sweep import expand_sweep, pretty_label


class ProblemScenario(StrictModel):
    """A boundary-value problem of bodies, regions and conditions, by PD or MPM."""

    kind: Literal["problem"]
    title: str = Field("Boundary-value problem", description="free text shown in figures")
    method: Literal["pd", "mpm"] = Field(description="correspondence peridynamics or the material point method")
    discretization: DiscretizationSpec
    materials: dict[str, Annotated[Union[ElasticSpec, DruckerPragerSpec, CamClaySpec], Field(discriminator="model")]]
    initial: InitialSpec | None = Field(None, description="pd: a uniform initial stress (a surcharge on every free face) "
                                                          "and suction; Cam-Clay needs it")
    hydraulics: RetentionSpec | None = Field(None, description="the retention curve of an unsaturated initial state")
    pore_fluid: PoreFluidSpec | None = Field(None, description="pd: pore water that flows and loads the skeleton (Biot; "
                                             "unsaturated with a retention table), under pore_pressure, suction, drained "
                                             "and flux conditions")
    bodies: list[BodySpec] = Field(min_length=1)
    regions: dict[str, RegionSpec] = {}
    conditions: list[ConditionSpec] = []
    loading: LoadingSpec
    numerics: ProblemNumericsSpec = ProblemNumericsSpec()
    mpm: MPMNumericsSpec = MPMNumericsSpec()
    output: ProblemOutputSpec = ProblemOutputSpec()
    sweep: SweepSpec | None = study_field()

    @model_validator(mode="after")
    def _consistent(self) -> "ProblemScenario":
        bodies = {b.name for b in self.bodies}
        if len(bodies) != len(self.bodies):
            raise ValueError("body names must be unique")
        for b in self.bodies:
            if b.material is not None and b.material not in self.materials:
                raise ValueError(f"body {b.name!r}: material {b.material!r} is not in [materials] "
                                 f"(it has {', '.join(self.materials) or 'none'})")
            if self.method == "mpm" and not b.rigid and not b.density > 0:
                raise ValueError(f"body {b.name!r}: the material point method needs a positive density")
        for name, m in self.materials.items():
            if isinstance(m, CamClaySpec):
                if self.initial is None:
                    raise ValueError(f"materials.{name}: cam-clay needs an [initial] state (its stress and preconsolidation)")
                if m.elasticity != "linear":
                    raise ValueError(f"materials.{name}: the problem kind needs linear elasticity (its P-wave modulus sets "
                                     "the stabilisation)")
                if self.initial.preconsolidation_pressure is None and self.initial.overconsolidation_ratio is None:
                    raise ValueError("cam-clay needs initial.preconsolidation_pressure or initial.overconsolidation_ratio")
        if self.initial is not None:
            soils = sorted({b.material for b in self.bodies if not b.rigid})
            if len(soils) > 1:
                raise ValueError(f"[initial]: a uniform initial stress needs one material for the deformable bodies "
                                 f"(they have {', '.join(soils)})")
            if self.method != "pd":
                raise ValueError("[initial]: an initial stress state is available with method = 'pd' only")
            if self.initial.suction > 0 and self.hydraulics is None:
                raise ValueError("a non-zero initial.suction needs a [hydraulics] retention curve")
        for name, region in self.regions.items():
            for part in region.union or []:
                if part not in self.regions or part == name:
                    raise ValueError(f"region {name!r}: union part {part!r} is not another region")
        for c in self.conditions:
            if isinstance(c, PlateSpec):
                if (c.displacement is None) == (c.force is None):
                    raise ValueError(f"plate on {c.body!r}: give displacement or force, exactly one")
                if not isinstance(c.friction, str) and self.method == "pd":
                    raise ValueError(f"plate on {c.body!r}: friction = {c.friction!r}: Coulomb friction is available with "
                                     "method = 'mpm' only (a peridynamic plate is 'rough' or 'smooth')")
        for key in ("reactions", "pressures"):
            for name in getattr(self.output, key):
                if name not in self.regions:
                    raise ValueError(f"output.{key}: region {name!r} is not defined")
        flow_conditions = [k for k, c in enumerate(self.conditions) if isinstance(c, FLOW_CONDITIONS)]
        if self.pore_fluid is None and (flow_conditions or self.output.pressures):
            where = f"conditions[{flow_conditions[0]}]" if flow_conditions else "output.pressures"
            raise ValueError(f"{where}: the pore water's conditions and outputs need a [pore_fluid] table")
        if self.pore_fluid is not None:
            if self.method != "pd":
                raise ValueError("[pore_fluid]: the pore water flows with method = 'pd' only")
            if self.initial is not None:
                raise ValueError("[pore_fluid]: a problem with seepage starts unstressed; give no [initial] table")
        if self.output.reactions and self.method == "mpm":
            raise ValueError("output.reactions: region reactions are recorded with method = 'pd' (MPM records its plates' forces)")
        problem = definition(self)  # every region, time function and condition, checked before any work
        if problem.seepage is not None:
            from ..peridynamics.seepage import check_seepage

            try:
                check_seepage(problem)
            except ValueError as exc:
                raise ValueError(f"[pore_fluid]: {exc}") from None
        try:
            problem.point_law()
        except ValueError as exc:  # several materials: laws that one composite kernel can carry
            raise ValueError(f"bodies: {exc}") from None
        for geostatic in problem.of_type(cp.Geostatic):  # a K0 beyond the yield surface
            for b in problem.bodies:
                if not b.rigid:
                    cp.geostatic_strain(geostatic, b.law, b.body.cloud.positions, np.full(b.body.cloud.size, b.density))
        if self.sweep is not None:
            expand_sweep(self)
        return self


# -- wiring ------------------------------------------------------------------------------------
def _region(spec: RegionSpec, specs: dict[str, RegionSpec], made: dict[str, rg.Region], within: tuple[str, ...] = ()) -> rg.Region:
    """The region of a table; ``within``: the unions being built (a union that contains itself is refused)."""
    if spec.everything:
        return rg.Everything()
    if spec.box is not None:
        return rg.Box(tuple(spec.box.lower), tuple(spec.box.upper))
    if spec.plane is not None:
        return rg.Plane(tuple(spec.plane.point), tuple(spec.plane.normal), spec.plane.tolerance)
    if spec.half_space is not None:
        return rg.HalfSpace(tuple(spec.half_space.point), tuple(spec.half_space.normal))
    if spec.near_surface is not None:
        from ..geometry.surfaces import read_surface

        return rg.NearSurface(read_surface(spec.near_surface.surface, spec.near_surface.unit), spec.near_surface.distance)
    if spec.group is not None:
        return rg.MeshGroup(spec.group)
    parts = []
    for name in spec.union:
        if name in within:
            raise ValueError(f"regions: the union {' -> '.join(within + (name,))} contains itself")
        parts.append(made[name] if name in made else _region(specs[name], specs, made, within + (name,)))
    return rg.Union(tuple(parts))


def _cloud(spec: BodySpec, scn: ProblemScenario):
    """The body's points: PD at the spacing, MPM at spacing / points_per_cell."""
    from ..geometry.cloud import box_grid
    from ..geometry.mesh import read_mesh

    dis = scn.discretization
    thickness = dis.thickness if dis.dimension == 2 else None
    step = dis.spacing if scn.method == "pd" else dis.spacing / dis.points_per_cell
    if spec.box is not None:
        if len(spec.box.lower) != dis.dimension:
            raise ValueError(f"body {spec.name!r}: the box has {len(spec.box.lower)} coordinates, the problem is {dis.dimension}-D")
        return rg.Body(box_grid(spec.box.lower, spec.box.upper, step, thickness), spec.name)
    if spec.mesh is not None:
        mesh = read_mesh(spec.mesh, spec.unit, dis.dimension)
        if spec.points == "grid":
            made = mesh.grid_inside(step, thickness)
        else:
            made = mesh.cloud(thickness) if scn.method == "pd" else mesh.particles(dis.points_per_cell, thickness)
        body = rg.Body.from_mesh(made, spec.name)
        if spec.group is None:
            return body
        keep = rg.MeshGroup(spec.group).mask(body)
        if not keep.any():
            raise ValueError(f"body {spec.name!r}: the mesh group {spec.group!r} holds no point at this spacing")
        return rg.Body(body.cloud.subset(keep), spec.name, body.element[keep], body.mesh)
    from ..geometry.surfaces import read_surface

    if dis.dimension != 3:
        raise ValueError(f"body {spec.name!r}: a closed surface makes a 3-D body; set discretization.dimension = 3")
    return rg.Body(read_surface(spec.surface, spec.unit).grid_inside(step), spec.name)


def _initial_materials(scn: ProblemScenario) -> dict:
    """Each material's law in the [initial] state (``initial_material``), or None without one."""
    if scn.initial is None:
        return {name: None for name in scn.materials}
    return {name: initial_material(m, scn.initial, scn.hydraulics) for name, m in scn.materials.items()}


def initial_stress(scn: ProblemScenario):
    """The PD initial state of the scenario's [initial] table (the first deformable body's
    material), or None: the effective stress -(p + B S_r s) 1 carried by the elastic strain, the
    total (net) stress -p 1 held by a surcharge p on every free face, and the pore shift
    -B S_r s of passive air at the suction s."""
    if scn.initial is None:
        return None
    from ..materials.tensors import IDENTITY
    from ..peridynamics.model import pore_shift
    from ..peridynamics.setup import InitialStress

    name = next(b.material for b in scn.bodies if not b.rigid)
    made = _initial_materials(scn)[name]
    init = scn.initial
    return InitialStress(made.start.strain, made.start.state, -init.confining_pressure * IDENTITY,
                         float(pore_shift(-init.suction, 0.0, made.saturation, made.biot)))


def definition(scn: ProblemScenario) -> cp.ProblemDefinition:
    """The method-neutral problem of the scenario (builds the bodies' points)."""
    initial = _initial_materials(scn)
    laws = {name: build_law(m) if initial[name] is None else initial[name].law for name, m in scn.materials.items()}
    bodies = [cp.ProblemBody(_cloud(b, scn), None if b.rigid else laws[b.material], b.density, b.rigid) for b in scn.bodies]
    made: dict[str, rg.Region] = {}
    for name, spec in scn.regions.items():
        made[name] = _region(spec, scn.regions, made, (name,))
    return cp.ProblemDefinition(bodies, made, [c.build() for c in scn.conditions], tuple(scn.output.reactions),
                                None if scn.pore_fluid is None else seepage(scn.pore_fluid))


def preflight(scn: ProblemScenario) -> MemoryEstimate:
    """The memory of the largest case: its points and, for PD, their bonds."""
    estimates = []
    for _, case in expand_sweep(scn):
        points = sum(b.body.cloud.size for b in definition(case).bodies)
        if case.method == "pd":
            from ..geometry.families import bonds_per_lattice_point

            bonds = points * bonds_per_lattice_point(case.discretization.horizon_factor, case.discretization.dimension)
            estimates.append(sized("discretization.spacing", pd_point=points, pd_bond=bonds))
        else:
            estimates.append(sized("discretization.spacing", mpm_point=points, mpm_node=points))
    return max(estimates, key=lambda e: e.total)


def run_case(scn: ProblemScenario, writer: ResultWriter, progress: Progress, label: str = "", resume: bool = False) -> dict:
    """One case: assembles the problem by its method, steps it, writes its curve and frames;
    returns its curve, final fields and summary."""
    problem = definition(scn)
    run = run_mpm if scn.method == "mpm" else (run_pd if scn.pore_fluid is None else run_coupled)
    return run(scn, problem, writer, progress, label, resume)


def _case_of(label: str, variant, progress: Progress, *, writer: ResultWriter, resume: bool):
    """One case of the study (:func:`poromech.studies.run_cases`)."""
    return run_case(variant, writer, progress, label, resume)

def run(scenario: ProblemScenario, writer: ResultWriter, progress: Progress, resume: bool = False) -> dict:
    """Runs the cases, writes the merged curves and the figures; returns the summary."""
    from ..plots import peridynamics as plots
    from ..plots.problem import plate_curves, pressure_curves, settlement_curves

    results = run_cases(expand_sweep(scenario), partial(_case_of, writer=writer, resume=resume), progress)
    writer.csv("curves.csv", merge_case_curves([(r["label"], r["curve"]) for r in results]))
    plates = plate_names(definition(scenario)) if scenario.conditions else []
    if plates:
        writer.figure("figures/load_displacement.png",
                      plate_curves([(pretty_label(r["label"]), r["curve"]) for r in results], plates, scenario.title))
    if plates and scenario.pore_fluid is not None:
        writer.figure("figures/settlement.png", settlement_curves([(pretty_label(r["label"]), r["curve"]) for r in results],
                                                                  plates, scenario.title))
    if scenario.output.pressures:
        writer.figure("figures/pore_pressure.png", pressure_curves([(pretty_label(r["label"]), r["curve"]) for r in results],
                                                                   scenario.output.pressures, scenario.title))
    panels = [(pretty_label(r["label"]) or scenario.title, r["xy"], r["plastic_shear_strain"]) for r in results]
    dis = scenario.discretization
    marker = dis.spacing if scenario.method == "pd" else dis.spacing / dis.points_per_cell
    writer.figure("figures/plastic_shear_strain.png", plots.contour_panels(panels, "plastic_shear_strain", marker))
    remove_checkpoints(writer)
    cases = [r["summary"] for r in results]
    if len(cases) == 1:
        return {k: v for k, v in cases[0].items() if k != "case"}
    return {"cases": cases}
