"""``kind = "mpm-compression"``: plane-strain panel compressed between rigid plates under
displacement control (seed 001 Fig. 2), single-phase or saturated two-phase u-U MPM.

Geometry: a panel ``width x height``. ``model = "quarter"`` (seed 001, gravity neglected) keeps
the quarter ``[0, W/2] x [0, H/2]`` with symmetry planes x = 0 and y = 0 and the top plate at
y = H/2 moving down at ``plate_velocity`` (each of the two plates of the full panel moves at that
speed toward the other); ``model = "full"`` keeps the whole panel on a fixed rough base with the
top plate moving. The plates are rough, smooth or frictional (Coulomb) and impermeable or drained (two-phase).

``force_N`` is the force on the full plate per metre of thickness (twice the quarter's reaction
in the quarter model); ``displacement_m`` is the travel of one plate. Softening after
bifurcation: with a Drucker-Prager material whose ``softening_on_localization`` is true, the
bifurcation check flags the points and records their band normals; with
``localization_softening = "strain"`` their cohesion softens with the plastic strain, with
``"decohesion"`` (seed 001's strong decohesion) the points of one band across the panel embed
softening discontinuities (:mod:`poromech.mpm.band_tracking`; one band in the quarter model,
up to two in the full one). An optional weak zone (``imperfection``, strain softening only)
starts pre-softened.

Files: ``load_curve.csv`` (``case``, ``time_s``, ``displacement_m``, ``force_N``,
``mean_pore_pressure_Pa``); ``fields/CASE`` and ``fields/CASE_fluid`` VTU series (solid points:
displacement, stresses, plastic shear strain, decohesion flag, pore pressure, porosity; fluid
points: velocity); ``figures/load_displacement.png`` (all meshes in one figure, seed Fig. 2b),
``figures/plastic_shear_strain.png``, ``figures/pore_pressure_Pa.png`` and, with decohesion,
``figures/discontinuity_jump_m.png`` (contours at the snapshot displacements). Key figures:
``peak_force_N``, ``displacement_at_peak_m``, ``final_force_N``, ``softening_ratio`` (final /
peak force), ``decohesion_points`` (flagged by the check), ``band_points`` (carrying a
discontinuity), ``plate_work_J_per_m``, ``discontinuity_dissipation_J_per_m``,
``band_normal_angle_deg`` (the band's normal with decohesion, else the median over the flagged
points, from x), ``points``, ``steps``, ``time_step_s``, ``case_wall_time_s`` (per case with a
sweep).
"""

from __future__ import annotations

from functools import partial

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..io.results import ResultWriter, merge_case_curves
from ..materials.decohesion import max_length
from ..materials.elastic import moduli_from_young
from ..mpm.band_tracking import BAND_WIDTH_CELLS
from ..mpm import Grid, MPMModel, block_points
from ..mpm.output import point_fields, write_frame
from ..mpm.solver import block_size, explicit_stepping
from ..progress import Progress
from ..resources import MemoryEstimate, sized
from ..stepping import Checkpoint, RecordCurve, ShowProgress, Snapshots, WholeSteps, WriteFrames
from ..stepping import integrate, remove_checkpoints
from ..studies import run_cases
from .material_tables import DruckerPragerSpec, MaterialSpec, build_law
from .mpm_tables import GridSpec, MPMNumericsSpec, PoreFluidSpec, explicit_run_size, stable_step_of
from .schema import IncreasingTimes, StrictModel, SweepSpec, require_whole_cells, study_field
from .sweep import expand_sweep, pretty_label


CONTOURS = ("plastic_shear_strain", "discontinuity_jump_m", "pore_pressure_Pa")  # the fields of the contour figures

class PanelSpec(StrictModel):
    """The panel [m]: width, height, quarter model by symmetry or full, density."""

    width: float = Field(gt=0, description="panel width W along x [m]")
    height: float = Field(gt=0, description="panel height H along y [m]")
    model: Literal["quarter", "full"] = Field("quarter", description="quarter model by symmetry, or the full panel on a fixed base")
    density: float | None = Field(None, gt=0, description="single phase: density rho [kg/m^3] (absent with [fluid])")


class PlateSpec(StrictModel):
    """The rigid plates: velocity, travel, ramp, rough or frictional surface, drained or impermeable."""

    plate_velocity: float = Field(gt=0, description="speed of the top plate toward the panel [m/s]")
    final_displacement: float = Field(gt=0, description="plate travel at the end [m]")
    ramp_time: float = Field(0.0, ge=0, description="time over which the plate speed rises linearly [s]")
    surface: Literal["rough", "smooth", "frictional"] = Field(
        "rough", description="rough: no slip at the plates; smooth: free slip; frictional: Coulomb slip"
    )
    friction_coefficient: float | None = Field(None, gt=0, description="frictional plates: Coulomb coefficient mu [-]")
    drainage: Literal["impermeable", "drained"] = Field("impermeable", description="two-phase: may fluid cross the plates")


    @model_validator(mode="after")
    def _friction(self) -> "PlateSpec":
        if (self.surface == "frictional") != (self.friction_coefficient is not None):
            raise ValueError("friction_coefficient is given exactly when surface = 'frictional'")
        return self

    def friction(self) -> float:
        """The plates' Coulomb friction coefficient (infinite for rough plates)."""
        return {"rough": np.inf, "smooth": 0.0}.get(self.surface, self.friction_coefficient)


class ImperfectionSpec(StrictModel):
    """A square zone whose Drucker-Prager cohesion starts softened (pre-existing plastic strain)."""

    center: list[float] = Field(min_length=2, max_length=2, description="zone centre (x, y) [m], in the model's coordinates")
    size: float = Field(gt=0, description="side of the square zone [m]")
    plastic_strain: float = Field(gt=0, description="initial accumulated plastic strain in the zone [-]")


class CompressionOutputSpec(StrictModel):
    """What the panel writes: records of the load curve, frames, snapshots at plate displacements,
    checkpoints."""

    records: int = Field(200, ge=2, description="rows of the load curve per case [-]")
    frames: int = Field(10, ge=1, description="VTU frames per case [-]")
    snapshot_displacements: IncreasingTimes = Field([], description="plate travels of the contour figures [m]; default the end")
    checkpoint_every: int = Field(20, ge=1, description="records between checkpoints [-]")


class MPMCompressionScenario(StrictModel):
    """A scenario of seed 001's panel compressed between rigid plates by the two-phase MPM."""

    kind: Literal["mpm-compression"]
    title: str = Field("MPM plane-strain compression", description="free text shown in figures")
    panel: PanelSpec
    grid: GridSpec
    material: MaterialSpec
    fluid: PoreFluidSpec | None = None
    plates: PlateSpec
    imperfection: ImperfectionSpec | None = None
    numerics: MPMNumericsSpec = MPMNumericsSpec()
    output: CompressionOutputSpec = CompressionOutputSpec()
    sweep: SweepSpec | None = study_field()

    @model_validator(mode="after")
    def _consistent(self) -> "MPMCompressionScenario":
        if (self.fluid is None) == (self.panel.density is None):
            raise ValueError("give panel.density for a single-phase panel, or a [fluid] table for a saturated one (not both)")
        w, h = self.model_extent()
        require_whole_cells({"the model's width": w, "the model's height": h}, self.grid.spacing, "grid.spacing")
        if self.imperfection is not None and not isinstance(self.material, DruckerPragerSpec):
            raise ValueError("imperfection needs a Drucker-Prager material (it pre-softens its cohesion)")
        mat = self.material
        if isinstance(mat, DruckerPragerSpec) and mat.localization_softening == "decohesion" and mat.softening_on_localization:
            if self.imperfection is not None:
                raise ValueError("imperfection pre-softens the cohesion by strain softening; it does not apply to decohesion")
            # the slip mode's limit with the cohesion as the strength: wider bands snap back
            _, shear = moduli_from_young(mat.young_modulus, mat.poisson_ratio)
            spacings = (self.sweep.values_of("grid.spacing") if self.sweep is not None else None) or [self.grid.spacing]
            coarsest = max(float(v) for v in spacings)
            widest = coarsest * BAND_WIDTH_CELLS
            limit = max_length(shear, mat.fracture_energy, max(mat.cohesion, 1e-9))
            if widest > limit:
                raise ValueError(f"material.fracture_energy = {mat.fracture_energy:g} J/m^2 allows decohesion bands up to "
                                 f"2 G G_f / c^2 = {limit:.3g} m wide, but the bands of the {coarsest:g} m grid are "
                                 f"{widest:.3g} m wide ({BAND_WIDTH_CELLS} cells): raise fracture_energy or refine the grid")
        return self

    def end_time(self) -> float:
        """The time [s] at which the plate has travelled ``final_displacement``: x(t) = v (t - ramp/2)
        after the ramp."""
        return self.plates.final_displacement / self.plates.plate_velocity + 0.5 * self.plates.ramp_time

    def model_extent(self) -> tuple[float, float]:
        """The model's width and height [m] (half of each for the quarter model)."""
        if self.panel.model == "quarter":
            return 0.5 * self.panel.width, 0.5 * self.panel.height
        return self.panel.width, self.panel.height


def preflight(scn: MPMCompressionScenario) -> MemoryEstimate:
    """Each case's imperfection lies on material points and its time step is stable; the
    memory of the largest case and the curves and snapshots every case keeps."""
    solvers, kept = [], 0.0
    for label, case in expand_sweep(scn):
        w, h = case.model_extent()
        grid = case.grid
        imp = case.imperfection
        if imp is not None:
            d = grid.spacing / grid.points_per_cell
            for axis, extent in enumerate((w, h)):
                nearest = min(max(round(imp.center[axis] / d - 0.5), 0), round(extent / d) - 1)
                if abs((nearest + 0.5) * d - imp.center[axis]) > 0.5 * imp.size:
                    raise ValueError(f"imperfection: no material point within {imp.size} m around {imp.center} {label}".strip())
        points, nodes = block_size((w, h), grid.spacing, grid.points_per_cell, grid.padding)
        stable = stable_step_of(grid, build_law(case.material), case.panel.density,
                                case.fluid.build() if case.fluid else None, case.numerics)
        steps = case.end_time() / case.numerics.chosen_step(stable)
        snapshots = len(case.output.snapshot_displacements) or 1
        solvers.append(explicit_run_size("grid.spacing", steps, points, nodes, 0.0))
        kept += 8 * (10 * case.output.records + 12 * points * snapshots)
    return max(solvers, key=lambda e: e.total) + sized("grid.spacing", value=kept)


def build_panel(scn: MPMCompressionScenario) -> tuple[MPMModel, float]:
    """The model and the factor from its plate reaction to the full plate's force."""
    w, h = scn.model_extent()
    dx = scn.grid.spacing
    pos, vol = block_points([0.0, 0.0], [w, h], dx, scn.grid.points_per_cell)
    grid = Grid.covering([0.0, 0.0], [w, h], dx, padding=scn.grid.padding)
    law = build_law(scn.material)
    model = MPMModel(grid, law, pos, vol, density=scn.panel.density, fluid=scn.fluid.build() if scn.fluid else None,
                     shape=scn.grid.shape_functions, points_per_cell=scn.grid.points_per_cell,
                     decohesion_bands=1 if scn.panel.model == "quarter" else 2)
    friction = scn.plates.friction()
    impermeable = scn.plates.drainage == "impermeable"
    model.add_plate(1, h, -scn.plates.plate_velocity, side=-1, friction=friction, impermeable=impermeable)
    if scn.panel.model == "quarter":
        model.symmetry_plane(0, 0.0, side=-1)
        model.symmetry_plane(1, 0.0, side=-1)
        factor = 2.0
    else:  # the base is a fixed plate of the same surface
        model.add_plate(1, 0.0, 0.0, side=+1, friction=friction, impermeable=impermeable)
        factor = 1.0
    model.ramp_time = scn.plates.ramp_time
    imp = scn.imperfection
    if imp is not None:
        x, y = model.solid.position[:, 0], model.solid.position[:, 1]
        zone = (np.abs(x - imp.center[0]) <= 0.5 * imp.size) & (np.abs(y - imp.center[1]) <= 0.5 * imp.size)
        if not zone.any():
            raise ValueError(f"imperfection: no material point within {imp.size} m around {imp.center}")
        state = model.solid.state
        state[zone, law.state_index("accumulated_plastic_strain")] = imp.plastic_strain
        state[zone, law.state_index("decohesion_active")] = 1.0  # softening counts from zero plastic strain
        state[zone, law.state_index("plastic_strain_at_decohesion")] = 0.0
    return model, factor


@dataclass
class CaseResult:
    label: str
    curve: dict[str, np.ndarray]
    snapshots: list[tuple[float, np.ndarray, dict[str, np.ndarray]]]
    summary: dict


def run_case(scn: MPMCompressionScenario, writer: ResultWriter, progress: Progress, label: str, resume: bool) -> CaseResult:
    """One mesh: builds the panel, compresses it and writes its curve, frames and snapshots; returns
    its curves and summary."""
    model, factor = build_panel(scn)
    dt = scn.numerics.apply(model)
    _, h = scn.model_extent()
    v = scn.plates.plate_velocity
    t_end = scn.end_time()
    total = int(math.ceil(t_end / dt))
    records = scn.output.records
    per_record = max(total // records, 1)
    frame_every = max(records // scn.output.frames, 1)
    snaps = sorted(scn.output.snapshot_displacements) or [scn.plates.final_displacement]
    series = label or "single"
    stepping = explicit_stepping(model, dt, lambda st: per_record if st.stop < records - 1 else max(total - st.steps, 1), records)

    def travel() -> float:
        return h - float(model.plates[0, 2])

    def snapshot(run):
        fields = point_fields(model)  # the frames' fields: a snapshot keeps copies of the contoured ones
        return travel(), model.solid.position[:, :2].copy(), {k: fields[k].copy() for k in CONTOURS if k in fields}

    def snapshot_due(run, taken):
        return taken < len(snaps) and travel() >= snaps[taken] - 0.5 * v * per_record * dt

    control = WholeSteps()
    curve = RecordCurve("curve", lambda run: {"time_s": model.time, "displacement_m": travel(),
                                              "force_N": -factor * run.state.report.reaction[0, 1],
                                              "mean_pore_pressure_Pa": float(np.mean(model.solid.pressure))})
    snapshots = Snapshots(snapshot, snapshot_due, at="travel", repeat=True)
    frames = WriteFrames(writer, lambda run: write_frame(writer, model, series),
                         lambda run: run.stop % frame_every == 0 or run.stop == records, series=[series, f"{series}_fluid"])
    callbacks = [curve, snapshots, frames]
    checkpoint = Checkpoint.for_case(writer, label, scn.output.checkpoint_every, control, callbacks, keep_final=True)
    info = lambda run: f"{travel() * 1e3:.2f} mm, {-factor * run.state.report.reaction[0, 1] / 1e3:.1f} kN"  # noqa: E731
    callbacks += [checkpoint, ShowProgress(progress, f"MPM compression {label}".strip(), info)]
    run = integrate(stepping, control, callbacks, resume_from=checkpoint if resume else None)

    data = curve.table()
    peak = int(np.argmax(data["force_N"]))
    flagged = model.law.report(model.solid.state, "decohesion") > 0
    # the decohesion bands' normals where bands formed, else the median of the points' analyses
    angles = model.band_normals()
    if angles.size == 0:
        angles = model.solid.band_angle[flagged & np.isfinite(model.solid.band_angle)]
    summary = {
        "case": label or "single",
        "peak_force_N": float(data["force_N"][peak]),
        "displacement_at_peak_m": float(data["displacement_m"][peak]),
        "final_force_N": float(data["force_N"][-1]),
        "softening_ratio": float(data["force_N"][-1] / data["force_N"][peak]),
        "decohesion_points": int(np.count_nonzero(flagged)),
        "band_points": int(np.count_nonzero(model.solid.band_seed >= 0)),
        # energies of the whole panel (the quarter model's times 4) per metre of thickness
        "plate_work_J_per_m": float(factor * np.trapezoid(data["force_N"], data["displacement_m"])),
        "discontinuity_dissipation_J_per_m": factor * factor * model.discontinuity_dissipation(),
        "band_normal_angle_deg": float(np.degrees(np.median(angles))) if angles.size else None,
        "points": int(model.solid.size),
        "steps": run.state.steps,
        "time_step_s": dt,
        "case_wall_time_s": checkpoint.wall_time(),
    }
    return CaseResult(label, data, snapshots.taken, summary)


def _case_of(label: str, variant, progress: Progress, *, writer: ResultWriter, resume: bool):
    """One case of the study (:func:`poromech.studies.run_cases`)."""
    return run_case(variant, writer, progress, label, resume)

def run(scenario: MPMCompressionScenario, writer: ResultWriter, progress: Progress, resume: bool = False) -> dict:
    """Runs the meshes, writes the merged load-displacement curves and the contour figures; returns the
    summary."""
    from ..plots.mpm import load_displacement
    from ..plots.peridynamics import contour_panels

    cases = expand_sweep(scenario)
    results = run_cases(cases, partial(_case_of, writer=writer, resume=resume), progress)
    writer.csv("load_curve.csv", merge_case_curves([(r.label, r.curve) for r in results]))
    writer.figure("figures/load_displacement.png",
                  load_displacement([(pretty_label(r.label), r.curve) for r in results], scenario.title))
    variants = dict(cases)
    for name in CONTOURS:
        panels, spacings = [], []
        for r in results:
            grid = variants[r.label].grid
            for travel, xy, f in r.snapshots:
                if name in f:
                    panels.append((f"{pretty_label(r.label) + ', ' if r.label else ''}plate travel {travel * 1e3:.1f} mm", xy, f[name]))
                    spacings.append(grid.spacing / grid.points_per_cell)
        if panels:
            writer.figure(f"figures/{name}.png", contour_panels(panels, name, spacings))
    remove_checkpoints(writer)
    if len(results) == 1:
        return {k: v for k, v in results[0].summary.items() if k != "case"}
    return {"cases": [r.summary for r in results], "peak_force_N": max(r.summary["peak_force_N"] for r in results)}
