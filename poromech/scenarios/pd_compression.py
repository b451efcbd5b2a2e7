"""``kind = "pd-compression"``: plane-strain compression of an unsaturated soil specimen by
correspondence peridynamics (seed 000 Section 5).

Set-up (seed 000): a specimen ``width x height`` (x, y) and ``thickness`` (z); in 3-D the cloud
has points through the thickness and ``u_z = 0`` everywhere (plane strain), in 2-D it is a
plane-strain cloud with that thickness. Fictitious layers one horizon thick above and below the
specimen carry the platens (seed 000 end of Sec. 2.3): the bottom one is fixed, the top one moves
down; ``platens = "rough"`` also fixes their x displacement, ``"smooth"`` leaves it free (one point
pinned). The confining pressure acts on both lateral faces as the peridynamic force of the uniform
initial total stress (``CorrespondenceModel.force_of_uniform_stress``), so the initial state is in
exact equilibrium. Without [coupling] the matric suction is constant, passive air (seed 000 Eq. 124): the law sees
``sigma_bar = sigma + B S_r s 1``.

Quasi-static load stepping with adaptive dynamic relaxation, or with Newton-Krylov
(``numerics.solver = "newton"``, ADR taking the steps on which it stalls); a step that does not
converge is halved (``numerics.max_cuts`` times) before the run stops with a message naming the step, the
axial strain and the worst point. Checkpoints every ``output.checkpoint_every`` steps let
``poromech run --resume DIR`` continue a killed run to the same result.

Coupled (``[coupling]``): the pore water flows while the specimen is loaded; the pore pressure
enters the force state (Eq. 78: ``alpha p``, or ``alpha S_r p_w`` for an unsaturated specimen
with passive air, whose points' suction and degree of saturation also feed Cam-Clay's apparent
preconsolidation pressure), and the water balance (Eqs. 43, 118-123, with the retention curve
and Mualem relative permeability when unsaturated) is solved by backward Euler in a
fixed-stress split around the mechanics (Aitken-relaxed, iterated per load step to
``coupling.tolerance``). ``coupling.drained_faces`` names the faces held at ``p_w = -s_b``
(``s_b = coupling.boundary_suction``, by default the initial suction; 0 wets the specimen from
those faces); the others are closed. The time axis then matters: ``platen_velocity`` sets how
drained the test is. With ``coupling.air = "active"`` the pore air is a second unknown
(compressed, flowing, drained at p_a = 0 on the same faces) and the force state takes
``alpha (S_r p_w + (1 - S_r) p_a)``. The load curve gains ``mean_pore_pressure_Pa`` (and
``mean_pore_air_pressure_Pa``) and ``split_iterations``, the fields ``pore_pressure_Pa`` (and
``suction_Pa``, ``degree_of_saturation``, ``pore_air_pressure_Pa``), the figures
``pore_pressure_Pa.png``.

Files: ``load_curve.csv`` (``case``, ``step``, ``time_s``, ``axial_strain``, ``axial_stress_Pa``
(compressive platen stress, positive), ``platen_force_N``, ``iterations``); ``fields/CASE/*.vtu``
with ``series.pvd`` (displacement, specific volume, plastic volumetric strain (compression
positive), effective (apparent) preconsolidation pressure, plastic shear strain, mean effective
stress p' and q (compression positive), the effective stress tensor); figures ``load_curve.png``
(seed Fig. 9/13) and one contour figure per field (Figs. 3-8, 11-12).
Key figures in summary.json: ``peak_axial_stress_Pa`` and ``axial_strain_at_peak`` (per case
when a sweep runs), ``first_peak_axial_stress_Pa`` and ``axial_strain_at_first_peak`` (the
first local maximum: a specimen that hardens again after it has its largest stress at the
end), ``points``, ``bonds``, ``total_iterations``.
"""

from __future__ import annotations

from functools import partial

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..io.results import ResultWriter, merge_case_curves
from ..peridynamics.coupling import FixedStressFlow, FixedStressSplit, TwoPhaseFixedStressFlow, air_flow_like
from ..peridynamics.flow import volumetric_operator
from ..peridynamics.loading import QuasiStaticLoading
from ..peridynamics.observers import CompressionRecord
from ..peridynamics.newton import load_step_solver
from ..peridynamics.solvers import LoadStepSolver, Problem
from ..peridynamics.specimen import Specimen, compression_specimen, compression_specimen_size
from ..porous_media import biot_storage
from ..progress import Progress
from ..stepping import Checkpoint, CutOnFailure, RecordCurve, ShowProgress, Snapshots, WriteFrames, at_stops
from ..stepping import every_stop, integrate, remove_checkpoints
from ..studies import run_cases
from .material_point import InitialSpec, RetentionSpec, initial_material
from .material_tables import CamClaySpec, MaterialSpec
from .schema import IncreasingTimes, PoreAirSpec, StrictModel, SweepSpec, study_field
from .sweep import expand_sweep, pretty_label
from ..resources import MemoryEstimate, sized


class SpecimenSpec(StrictModel):
    """The specimen [m]: width, height, thickness, grid spacing and horizon, 2-D (plane strain) or 3-D."""

    width: float = Field(gt=0, description="specimen width along x [m]")
    height: float = Field(gt=0, description="specimen height along y [m]")
    thickness: float = Field(gt=0, description="specimen thickness along z (plane strain) [m]")
    spacing: float = Field(gt=0, description="nominal grid spacing dx [m] (cells stretch to fill the box)")
    horizon: float = Field(gt=0, description="peridynamic horizon delta [m]")
    dimension: Literal[2, 3] = Field(3, description="3: points through the thickness with u_z = 0 (seed 000); 2: plane-strain cloud")

    @model_validator(mode="after")
    def _horizon(self) -> "SpecimenSpec":
        if self.horizon <= self.spacing:
            raise ValueError(f"horizon ({self.horizon:g} m) must exceed the spacing ({self.spacing:g} m); seed 000 uses 3 spacings")
        if self.horizon > 0.5 * min(self.width, self.height):
            raise ValueError("horizon is larger than half the specimen: refine the grid or shrink the horizon")
        return self


class LoadingSpec(StrictModel):
    """The loading: platen velocity [m/s], final axial strain, load steps, rough or smooth platens."""

    platen_velocity: float = Field(gt=0, description="top platen speed [m/s] (sets the time axis of the quasi-static run)")
    final_axial_strain: float = Field(gt=0, lt=0.5, description="axial strain at the end, compression positive [-]")
    steps: int = Field(ge=1, description="load steps")
    platens: Literal["rough", "smooth"] = Field("rough", description="rough: platen layers fixed in x; smooth: free in x")


class ImperfectionSpec(StrictModel):
    """A weak zone that seeds the band: its centre and radius [m] and its preconsolidation factor."""

    center: list[float] = Field(min_length=2, max_length=2, description="centre (x, y) of a weaker disc [m]")
    radius: float = Field(gt=0, description="radius of the disc [m]")
    preconsolidation_factor: float = Field(gt=0, le=1, description="p_c inside the disc over p_c elsewhere [-]")


class NumericsSpec(StrictModel):
    """The PD numerics: stabilisation, influence function, the load step's solver (adaptive
    dynamic relaxation or Newton-Krylov), its tolerance and iterations, load-step cuts."""

    formulation: Literal["point", "bond-associated"] = Field("point", description=(
        "correspondence model: the law at each point with a zero-energy penalty, or on bond-associated "
        "deformation gradients (no penalty; dynamic relaxation, drained)"))
    stabilization: float = Field(0.1, ge=0, description="zero-energy-mode penalty G_s (dimensionless) [-]")
    influence: Literal["constant", "inverse", "gaussian"] = Field("constant", description="influence function omega")
    solver: Literal["adr", "newton"] = Field(
        "adr", description="load-step solver: adaptive dynamic relaxation, or Newton-Krylov with the consistent tangent")
    tolerance: float = Field(1e-4, gt=0, lt=1, description="residual tolerance of a load step relative to the reactions [-]")
    max_iterations: int = Field(20_000, ge=10, description="ADR iterations per load step before it is cut [-]")
    newton_iterations: int = Field(30, ge=1, description="Newton iterations per load step before it is cut [-]")
    max_cuts: int = Field(4, ge=0, description="halvings of a load step that does not converge [-]")

    def build_solver(self, problem: Problem) -> LoadStepSolver:
        """The load-step solver these numerics name, for ``problem``
        (:func:`~poromech.peridynamics.newton.load_step_solver`)."""
        return load_step_solver(problem, self.solver, self.tolerance, self.max_iterations, self.newton_iterations)


class CouplingSpec(PoreAirSpec):
    """Pore water flowing through the specimen while it is loaded (the seed's test made coupled).
    Saturated (``initial.suction = 0``) or unsaturated (the ``[hydraulics]`` retention curve,
    Mualem relative permeability, Bishop's chi = S_r), with passive air at atmospheric pressure
    or active air (``air = "active"``: a second flowing, compressible phase, drained on the same
    faces at atmospheric pressure; Bishop's mean pressure in the force state). The
    pore pressure enters the force state (Eq. 78) and, for Cam-Clay, the suction and degree of
    saturation of each point's state (the apparent preconsolidation pressure, Eq. 129); the water
    balance (Eqs. 43, 123) is solved by backward Euler in a fixed-stress split around the
    mechanics, iterated per load step to ``tolerance``."""

    permeability: float = Field(gt=0, description="intrinsic permeability k [m^2]")
    fluid_viscosity: float = Field(1.0e-3, gt=0, description="dynamic viscosity mu [Pa s]")
    fluid_bulk_modulus: float = Field(2.2e9, gt=0, description="pore water bulk modulus K_f [Pa]")
    drained_faces: list[Literal["top", "bottom", "left", "right"]] = Field(
        ["top", "bottom"], description="faces held at the drained pressure: top/bottom are the platen layers, "
                                       "left/right the outermost column of specimen points; [] = closed")
    boundary_suction: float | None = Field(None, ge=0, description="suction held on the drained faces [Pa]; default initial.suction "
                                                                   "(a different value wets or dries the specimen while it is loaded)")
    tolerance: float = Field(1e-3, gt=0, lt=0.1, description="relative pressure change that ends the split iteration [-]")
    max_iterations: int = Field(20, ge=1, description="split iterations per load step [-]")
    bond_fraction: float = Field(0.3, ge=0, le=1, description="share of the bond-based Darcy operator [-]")


class PDOutputSpec(StrictModel):
    """What the specimen writes: snapshots at axial strains, frames, checkpoints."""

    snapshot_strains: IncreasingTimes = Field([0.03, 0.0525, 0.075], description="axial strains of the contour figures [-]")
    frame_every: int = Field(10, ge=1, description="write a VTU frame every N load steps")
    checkpoint_every: int = Field(10, ge=1, description="write a checkpoint every N load steps")


class PDCompressionScenario(StrictModel):
    """A scenario of seed 000's plane-strain compression of an (unsaturated) specimen by correspondence
    PD, with or without coupled flow."""

    kind: Literal["pd-compression"]
    title: str = Field("Peridynamic plane-strain compression", description="free text shown in figures")
    specimen: SpecimenSpec
    material: MaterialSpec
    hydraulics: RetentionSpec | None = None
    initial: InitialSpec
    loading: LoadingSpec
    imperfection: ImperfectionSpec | None = None
    coupling: CouplingSpec | None = None
    numerics: NumericsSpec = NumericsSpec()
    output: PDOutputSpec = PDOutputSpec()
    sweep: SweepSpec | None = study_field()

    @model_validator(mode="after")
    def _consistent(self) -> "PDCompressionScenario":
        if self.coupling is not None and self.coupling.boundary_suction and self.hydraulics is None:
            raise ValueError("coupling.boundary_suction > 0 needs a [hydraulics] retention curve")
        if self.initial.suction > 0 and self.hydraulics is None:
            raise ValueError("a non-zero suction needs a [hydraulics] retention curve")
        if self.coupling is not None and self.coupling.air == "active" and not (
                self.initial.suction > 0 or self.coupling.boundary_suction):
            raise ValueError("coupling.air = 'active': active air needs an unsaturated specimen (initial.suction > 0)")
        if isinstance(self.material, CamClaySpec):
            if self.initial.preconsolidation_pressure is None and self.initial.overconsolidation_ratio is None:
                raise ValueError("cam-clay needs initial.preconsolidation_pressure or initial.overconsolidation_ratio")
            if self.material.elasticity != "linear":
                raise ValueError("pd-compression needs linear elasticity (its P-wave modulus sets the stabilisation)")
        if self.numerics.formulation == "bond-associated":
            if self.numerics.solver == "newton":
                raise ValueError("numerics.formulation = 'bond-associated' has no consistent tangent yet: "
                                 "use numerics.solver = 'adr'")
            if self.coupling is not None:
                raise ValueError("numerics.formulation = 'bond-associated' is drained only for now: remove [coupling]")
        if self.sweep is not None:
            expand_sweep(self)
        return self


def preflight(scn: PDCompressionScenario) -> MemoryEstimate:
    """The memory of the largest case (the cases of a sweep run one after the other) and of the
    curves and contour snapshots that every case keeps until the figures are drawn."""
    solvers, kept = [], 0.0
    for _, case in expand_sweep(scn):
        sp = case.specimen
        points, bonds = compression_specimen_size(sp.width, sp.height, sp.thickness, sp.spacing, sp.horizon, sp.dimension)
        # bond-associated: the law's state on every pair (half the bonds), committed, trial and
        # checkpointed (at most 24 variables for the laws here)
        bond_states = 3 * 24 * bonds / 2 if case.numerics.formulation == "bond-associated" else 0
        solvers.append(sized("specimen.spacing", pd_point=points, pd_bond=bonds,
                             pd_flow_bond=bonds if case.coupling is not None else 0, value=bond_states))
        kept += 12 * (case.loading.steps + 1) + 12 * points * len(case.output.snapshot_strains)
    return max(solvers, key=lambda e: e.total) + sized("specimen.spacing", value=kept)


# -- wiring ------------------------------------------------------------------------------------
def build_specimen(scn: PDCompressionScenario) -> Specimen:
    """The specimen of the scenario: the cloud, platens, law and initial state, with the imperfection."""
    sp, init = scn.specimen, scn.initial
    material = initial_material(scn.material, init, scn.hydraulics)
    imp = scn.imperfection
    return compression_specimen(
        width=sp.width, height=sp.height, thickness=sp.thickness, spacing=sp.spacing, horizon=sp.horizon,
        dimension=sp.dimension, law=material.law, confining_pressure=init.confining_pressure,
        specific_volume=material.specific_volume, platens=scn.loading.platens, initial_strain=material.start.strain,
        initial_state=material.start.state, suction=init.suction, saturation=material.saturation, biot=material.biot,
        stabilization=scn.numerics.stabilization, influence=scn.numerics.influence, formulation=scn.numerics.formulation,
        weak_disc=None if imp is None else (tuple(imp.center), imp.radius, imp.preconsolidation_factor))


def flow_split(scn: PDCompressionScenario, spec: Specimen) -> FixedStressSplit:
    """The fixed-stress split of a coupled specimen: drained faces at ``p_w = -s_b``, no flux
    elsewhere; Biot storage n / K_f; unsaturated, the ``[hydraulics]`` retention curve with
    Mualem relative permeability (active air drains on the same faces at atmospheric pressure)."""
    cp, init, hyd = scn.coupling, scn.initial, scn.hydraulics
    boundary_suction = init.suction if cp.boundary_suction is None else cp.boundary_suction
    storage = biot_storage(init.porosity, cp.fluid_bulk_modulus)
    soil = None
    if hyd is not None and (init.suction > 0 or boundary_suction > 0):
        soil = hyd.soil(init.porosity, cp.permeability, cp.fluid_viscosity, storage)
    biot = hyd.biot if hyd is not None else 1.0
    flow = spec.drained_flow(cp.drained_faces, cp.permeability / cp.fluid_viscosity, storage, -boundary_suction,
                             cp.bond_fraction)
    bulk = spec.model.law.bulk_modulus
    # the skeleton's volumetric strain from its own families (the flow's may reach beyond it)
    volumetric = volumetric_operator(spec.model, flow.gradient if flow.model is spec.model else None)
    if cp.air == "active":
        air = cp.pore_air()
        half = TwoPhaseFixedStressFlow(flow, air_flow_like(flow, soil, air, init.suction), biot, bulk, soil, air, volumetric)
    else:
        half = FixedStressFlow(flow, biot, bulk, soil, volumetric)
    return FixedStressSplit(half, spec.model.law, cp.tolerance, cp.max_iterations)


@dataclass
class CaseResult:
    label: str
    curve: dict[str, np.ndarray]
    snapshots: list[tuple[float, np.ndarray, dict[str, np.ndarray]]]  # (axial strain, deformed xy, fields)
    iterations: int
    points: int
    bonds: int
    wall_s: float


def run_case(scn: PDCompressionScenario, writer: ResultWriter, progress: Progress, label: str = "", resume: bool = False) -> CaseResult:
    """One case (a suction, a mesh): compresses the specimen and writes its curve, frames and
    snapshots; returns its summary."""
    spec = build_specimen(scn)
    ld, out = scn.loading, scn.output
    split = flow_split(scn, spec) if scn.coupling is not None else None
    loading = QuasiStaticLoading(
        spec.problem, scn.numerics.build_solver(spec.problem), spec.state0,
        ld.final_axial_strain * spec.height, ld.steps, split=split,
        initial_pressure=split.flow.at_suction(scn.initial.suction) if split else None, load_rate=ld.platen_velocity,
        length=spec.height)
    record = CompressionRecord(spec, split, ld.platen_velocity)
    snapshot_steps = {min(max(int(round(e / ld.final_axial_strain * ld.steps)), 1), ld.steps) for e in out.snapshot_strains}
    control = CutOnFailure(scn.numerics.max_cuts)
    curve = RecordCurve("curve", record.row, initial=record.first_row)
    snapshots = Snapshots(record.snapshot, at_stops(snapshot_steps), at="strain")
    frames = WriteFrames(writer, record.frame_writer(writer, label or "single"),
                         every_stop(out.frame_every, also=snapshot_steps, last=ld.steps), series=[label or "single"])
    callbacks = [curve, frames, snapshots]
    checkpoint = Checkpoint.for_case(writer, label, out.checkpoint_every, control, callbacks, keep_final=True)
    callbacks += [checkpoint, ShowProgress(progress, f"PD compression {label}".strip(), record.progress_info, every_step=True)]
    run = integrate(loading, control, callbacks, resume_from=checkpoint if resume else None)
    return CaseResult(label, curve.table(), snapshots.taken, run.state.total_iterations, spec.model.size,
                      spec.model.families.size, checkpoint.wall_time())


def _case_of(label: str, variant, progress: Progress, *, writer: ResultWriter, resume: bool):
    """One case of the study (:func:`poromech.studies.run_cases`)."""
    return run_case(variant, writer, progress, label, resume)

def run(scenario: PDCompressionScenario, writer: ResultWriter, progress: Progress, resume: bool = False) -> dict:
    """Runs the cases, writes the merged load curves and the contour figures; returns the summary."""
    from ..plots import peridynamics as plots

    results = run_cases(expand_sweep(scenario), partial(_case_of, writer=writer, resume=resume), progress)
    writer.csv("load_curve.csv", merge_case_curves([(r.label, r.curve) for r in results]))
    writer.figure("figures/load_curve.png", plots.load_curves([(pretty_label(r.label), r.curve) for r in results], scenario.title))
    for name in ("specific_volume", "plastic_volumetric_strain", "effective_preconsolidation_pressure_Pa", "plastic_shear_strain",
                 "pore_pressure_Pa"):
        panels = [(f"{pretty_label(r.label) + ', ' if r.label else ''}axial strain {s:.2%}", xy, f[name])
                  for r in results for s, xy, f in r.snapshots if name in f]
        if panels:
            writer.figure(f"figures/{name}.png", plots.contour_panels(panels, name, scenario.specimen.spacing))
    cases = []
    for r in results:
        stress = r.curve["axial_stress_Pa"]
        peak = int(np.argmax(stress))
        drops = np.nonzero(np.diff(stress) < 0)[0]
        first = int(drops[0]) if drops.size else len(stress) - 1  # the first local maximum
        cases.append({
            "case": r.label or "single",
            "peak_axial_stress_Pa": float(stress[peak]),
            "axial_strain_at_peak": float(r.curve["axial_strain"][peak]),
            "first_peak_axial_stress_Pa": float(stress[first]),
            "axial_strain_at_first_peak": float(r.curve["axial_strain"][first]),
            "final_axial_stress_Pa": float(r.curve["axial_stress_Pa"][-1]),
            "points": r.points,
            "bonds": r.bonds,
            "total_iterations": r.iterations,
            "case_wall_time_s": r.wall_s,
        })
    remove_checkpoints(writer)
    if len(cases) == 1:
        return {k: v for k, v in cases[0].items() if k != "case"}
    return {"cases": cases}
