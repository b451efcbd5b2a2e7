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

Quasi-static load stepping with adaptive dynamic relaxation; a step that does not converge is
halved (``numerics.max_cuts`` times) before the run stops with a message naming the step, the
axial strain and the worst point. Checkpoints every ``output.checkpoint_every`` steps let
``poromech run --resume DIR`` continue a killed run to the same result.

Coupled (``[coupling]``): the pore water flows while the specimen is loaded; the pore pressure
enters the force state (Eq. 78: ``alpha p``, or ``alpha S_r p_w`` for an unsaturated specimen
with passive air, whose points' suction and degree of saturation also feed Cam-Clay's apparent
preconsolidation pressure), and the water balance (Eqs. 43, 118-123, with the retention curve
and Mualem relative permeability when unsaturated) is solved by backward Euler in a
fixed-stress split around the ADR mechanics (Aitken-relaxed, iterated per load step to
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

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..errors import SolverError
from ..geometry.cloud import grid_from_counts
from ..geometry.families import build_families
from ..io.results import ResultWriter
from ..materials.tensors import IDENTITY
from ..peridynamics.model import CorrespondenceModel, pore_shift
from ..peridynamics.solvers import Problem, QuasiStaticSolver
from ..progress import Progress
from .base import PoreAirSpec, StrictModel, SweepSpec
from .material_point import InitialSpec, RetentionSpec, initial_material
from .materials import CamClaySpec, MaterialSpec
from .cases import checkpoint_path, merge_case_curves, remove_checkpoints, save_arrays, snapshot_arrays, snapshots_from
from .sweep import expand_sweep, pretty_label


class SpecimenSpec(StrictModel):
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
    platen_velocity: float = Field(gt=0, description="top platen speed [m/s] (sets the time axis of the quasi-static run)")
    final_axial_strain: float = Field(gt=0, lt=0.5, description="axial strain at the end, compression positive [-]")
    steps: int = Field(ge=1, description="load steps")
    platens: Literal["rough", "smooth"] = Field("rough", description="rough: platen layers fixed in x; smooth: free in x")


class ImperfectionSpec(StrictModel):
    center: list[float] = Field(min_length=2, max_length=2, description="centre (x, y) of a weaker disc [m]")
    radius: float = Field(gt=0, description="radius of the disc [m]")
    preconsolidation_factor: float = Field(gt=0, le=1, description="p_c inside the disc over p_c elsewhere [-]")


class NumericsSpec(StrictModel):
    stabilization: float = Field(0.1, ge=0, description="zero-energy-mode penalty G_s (dimensionless) [-]")
    influence: Literal["constant", "inverse", "gaussian"] = Field("constant", description="influence function omega")
    tolerance: float = Field(1e-4, gt=0, lt=1, description="ADR residual tolerance relative to the reactions [-]")
    max_iterations: int = Field(20_000, ge=10, description="ADR iterations per load step before it is cut")
    max_cuts: int = Field(4, ge=0, description="halvings of a load step that does not converge")


class CouplingSpec(PoreAirSpec):
    """Pore water flowing through the specimen while it is loaded (the seed's test made coupled).
    Saturated (``initial.suction = 0``) or unsaturated (the ``[hydraulics]`` retention curve,
    Mualem relative permeability, Bishop's chi = S_r), with passive air at atmospheric pressure
    or active air (``air = "active"``: a second flowing, compressible phase, drained on the same
    faces at atmospheric pressure; Bishop's mean pressure in the force state). The
    pore pressure enters the force state (Eq. 78) and, for Cam-Clay, the suction and degree of
    saturation of each point's state (the apparent preconsolidation pressure, Eq. 129); the water
    balance (Eqs. 43, 123) is solved by backward Euler in a fixed-stress split around the ADR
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
    snapshot_strains: list[float] = Field([0.03, 0.0525, 0.075], description="axial strains of the contour figures [-]")
    frame_every: int = Field(10, ge=1, description="write a VTU frame every N load steps")
    checkpoint_every: int = Field(10, ge=1, description="write a checkpoint every N load steps")


class PDCompressionScenario(StrictModel):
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
    sweep: SweepSpec | None = None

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
        if self.sweep is not None:
            expand_sweep(self)
        return self


# -- building the body ------------------------------------------------------------------------
@dataclass
class Specimen:
    model: CorrespondenceModel
    problem: Problem
    top: np.ndarray  # mask of the top platen layer
    inside: np.ndarray  # mask of the specimen proper
    state0: np.ndarray  # initial material state per point
    v0: float
    area: float  # platen area [m^2]
    height: float


def _p_wave_modulus(spec) -> float:
    """K + 4G/3 of the material's (linear) elasticity [Pa]."""
    from ..materials.elastic import constrained_modulus

    return constrained_modulus(spec.young_modulus, spec.poisson_ratio)


def build_specimen(scn: PDCompressionScenario) -> Specimen:
    sp = scn.specimen
    d = sp.dimension
    nx = max(int(round(sp.width / sp.spacing)), 1)
    ny = max(int(round(sp.height / sp.spacing)), 1)
    hx, hy = sp.width / nx, sp.height / ny
    # two horizons: the layer points bonded to the specimen then have complete families, so the
    # uniform initial stress crosses the interface without spurious surface forces
    layers = int(math.ceil(2.0 * sp.horizon / hy - 1e-9))
    sizes = [hx, hy]
    counts = [nx, ny + 2 * layers]
    lower = [0.0, -layers * hy]
    if d == 3:
        nz = max(int(round(sp.thickness / sp.spacing)), 1)
        sizes.append(sp.thickness / nz)
        counts.append(nz)
        lower.append(0.0)
    cloud = grid_from_counts(lower, sizes, counts, thickness=sp.thickness if d == 2 else None)
    y = cloud.positions[:, 1]
    bottom = y < 0.0
    top = y > sp.height
    inside = ~(bottom | top)

    # initial state: isotropic net stress, constant suction, passive air (B S_r s enters sigma_bar)
    init = scn.initial
    material = initial_material(scn.material, init, scn.hydraulics)
    law, start, v0 = material.law, material.start, material.specific_volume
    saturation, biot = material.saturation, material.biot
    state0 = np.tile(start.state, (cloud.size, 1))
    if scn.imperfection is not None and law.name == "cam-clay":
        imp = scn.imperfection
        weak = np.hypot(cloud.positions[:, 0] - imp.center[0], cloud.positions[:, 1] - imp.center[1]) <= imp.radius
        state0[weak, law.state_index("preconsolidation_pressure")] *= imp.preconsolidation_factor
        from ..materials.cam_clay import apparent_preconsolidation

        pc, s_, sr, pbar = (law.state_index(n) for n in ("preconsolidation_pressure", "suction", "degree_of_saturation",
                                                         "apparent_preconsolidation_pressure"))
        for i in np.nonzero(weak)[0]:
            state0[i, pbar] = apparent_preconsolidation(law.params, state0[i, pc], state0[i, s_], state0[i, sr])[0]
    initial_strain = np.tile(start.strain, (cloud.size, 1))

    families = build_families(cloud, sp.horizon)
    model = CorrespondenceModel(cloud, families, law, _p_wave_modulus(scn.material), scn.numerics.stabilization,
                                scn.numerics.influence, initial_strain)
    constrained = np.zeros((cloud.size, d), dtype=bool)
    constrained[bottom | top, 1] = True
    if scn.loading.platens == "rough":
        constrained[bottom | top, 0] = True
    else:  # pin one bottom point in x against rigid motion
        pin = np.nonzero(bottom)[0][np.argmin(np.abs(cloud.positions[bottom, 0] - 0.5 * sp.width))]
        constrained[pin, 0] = True
    if d == 3:
        constrained[:, 2] = True
    rate = np.zeros((cloud.size, d))
    rate[top, 1] = -1.0  # load = platen displacement [m]
    total0 = -init.confining_pressure * IDENTITY  # total = net stress (passive air at p_a = 0)
    body = -model.force_of_uniform_stress(total0)
    body[constrained] = 0.0
    shift = np.full(cloud.size, pore_shift(-init.suction, 0.0, saturation, biot))  # passive air, p_w = -s
    problem = Problem(model, constrained, np.zeros((cloud.size, d)), rate, body, shift)
    area = sp.width * sp.thickness
    return Specimen(model, problem, top, inside, state0, v0, area, sp.height)


# -- fields ------------------------------------------------------------------------------------
def point_fields(spec: Specimen, u: np.ndarray, stress: np.ndarray, state: np.ndarray, f_grad: np.ndarray) -> dict[str, np.ndarray]:
    """Point data in the papers' names (compression positive for pressures and volumetric strains)."""
    law = spec.model.law
    d = spec.model.dim
    ev = np.trace(f_grad, axis1=1, axis2=2) - d  # volumetric strain since the reference state
    p = stress[:, :3].mean(axis=1)
    dev = stress - p[:, None] * IDENTITY
    fields = {
        "displacement_m": np.column_stack([u, np.zeros(len(u))]) if d == 2 else u,
        "specific_volume": spec.v0 * (1.0 + ev),
        "plastic_volumetric_strain": -state[:, :3].sum(axis=1),
        "p_eff_Pa": -p,
        "q_Pa": np.sqrt(1.5 * np.sum(dev**2, axis=1)),
        "stress_xx_Pa": stress[:, 0],
        "stress_yy_Pa": stress[:, 1],
        "stress_xy_Pa": stress[:, 5] / math.sqrt(2.0),
    }
    if law.name == "cam-clay":
        fields["effective_preconsolidation_pressure_Pa"] = -state[:, law.state_index("apparent_preconsolidation_pressure")]
        fields["plastic_shear_strain"] = state[:, law.state_index("plastic_shear_strain")]
    elif law.name == "drucker-prager":
        fields["plastic_shear_strain"] = state[:, law.state_index("accumulated_plastic_strain")]
    else:
        fields["plastic_shear_strain"] = np.zeros(len(u))
    return fields


# -- one case ----------------------------------------------------------------------------------
@dataclass
class CaseResult:
    label: str
    curve: dict[str, np.ndarray]
    snapshots: list[tuple[float, np.ndarray, dict[str, np.ndarray]]]  # (axial strain, deformed xy, fields)
    iterations: int
    points: int
    bonds: int
    wall_s: float


def _midplane(spec: Specimen) -> np.ndarray:
    pos = spec.model.cloud.positions
    if spec.model.dim == 2:
        return np.ones(len(pos), dtype=bool)
    z = np.unique(pos[:, 2])
    return np.isclose(pos[:, 2], z[len(z) // 2])


def run_case(scn: PDCompressionScenario, writer: ResultWriter, progress: Progress, label: str = "", resume: bool = False) -> CaseResult:
    tic = time.perf_counter()
    spec = build_specimen(scn)
    prob = spec.problem
    solver = QuasiStaticSolver(prob, scn.numerics.tolerance, scn.numerics.max_iterations)
    n_steps = scn.loading.steps
    final_disp = scn.loading.final_axial_strain * spec.height
    d_load = final_disp / n_steps
    mid = _midplane(spec)
    series = label or "single"

    u = np.zeros((spec.model.size, spec.model.dim))
    state = spec.state0.copy()
    u_prev = u.copy()
    load = 0.0
    step = 0
    columns = ["step", "time_s", "axial_strain", "axial_stress_Pa", "platen_force_N", "iterations"]
    coupled = scn.coupling is not None
    if coupled:
        split = coupled_flow(scn, spec)
        pressure = split.at_suction(scn.initial.suction)
        eps_committed = np.zeros(spec.model.size)
        columns += ["mean_pore_pressure_Pa", "split_iterations"]
        if scn.coupling.air == "active":
            columns.insert(-1, "mean_pore_air_pressure_Pa")
    curve = {k: [] for k in columns}
    snapshots: list = []
    total_iterations = 0
    ckpt = checkpoint_path(writer, label)
    if resume and ckpt.exists():
        data = np.load(ckpt, allow_pickle=False)
        u, u_prev, state = data["u"], data["u_prev"], data["state"]
        if coupled:
            pressure, eps_committed = data["pressure"], data["eps_committed"]
        load, step, total_iterations = float(data["load"]), int(data["step"]), int(data["total_iterations"])
        solver.fictitious_density = float(data["fictitious_density"])
        for k in curve:
            curve[k] = list(data[f"curve_{k}"])
        snapshots = snapshots_from(data, "strain")
        writer.restore_frames(series, list(zip(data["frame_times"], [str(f) for f in data["frame_files"]])))
        if bool(data["finished"]):
            return CaseResult(label, {k: np.asarray(v) for k, v in curve.items()}, snapshots, total_iterations,
                              spec.model.size, spec.model.families.size, float(data["wall_s"]))
    else:
        ev = prob.model.evaluate(u, state, prob.pore_shift)
        for k, v in (("step", 0), ("time_s", 0.0), ("axial_strain", 0.0), ("iterations", 0),
                     ("mean_pore_pressure_Pa", 0.0), ("mean_pore_air_pressure_Pa", 0.0), ("split_iterations", 0)):
            if k in curve:
                curve[k].append(v)
        force = -prob.reaction(ev.force, spec.top)[1]
        curve["platen_force_N"].append(force)
        curve["axial_stress_Pa"].append(force / spec.area)
        fields = point_fields(spec, u, ev.stress, state, ev.deformation_gradient)
        writer.field_frame(0.0, _points3(spec, u), [("vertex", np.arange(spec.model.size)[:, None])], fields, series=series)

    def save(finished: bool) -> None:
        arrays = dict(u=u, u_prev=u_prev, state=state, load=load, step=step, total_iterations=total_iterations,
                      fictitious_density=solver.fictitious_density, finished=finished,
                      wall_s=time.perf_counter() - tic, **snapshot_arrays(snapshots, "strain"),
                      frame_times=np.array([t for t, _ in writer.frames(series)]),
                      frame_files=np.array([f for _, f in writer.frames(series)]))
        arrays.update({f"curve_{k}": np.asarray(v) for k, v in curve.items()})
        if coupled:
            arrays.update(pressure=pressure, eps_committed=eps_committed)
        save_arrays(ckpt, arrays)

    snapshot_steps = {min(max(int(round(e / scn.loading.final_axial_strain * n_steps)), 1), n_steps)
                      for e in scn.output.snapshot_strains}
    with progress.task(f"PD compression {label}".strip(), total=n_steps) as advance:
        advance(step)
        while step < n_steps:
            target = (step + 1) * d_load
            increment = target - load
            cuts = 0
            while True:
                trial = load + increment
                guess = u + (u - u_prev) * (increment / d_load if step > 0 else 0.0)
                where = f"load step {step + 1} of {n_steps} (axial strain {trial / spec.height:.4%})"
                if coupled:
                    res, flow_step = split_step(split, scn.coupling, solver, prob, guess, state, trial, where,
                                                pressure, eps_committed, (trial - load) / scn.loading.platen_velocity)
                else:
                    res = solver.solve(guess, state, trial, where)
                if res.converged:
                    break
                cuts += 1
                if cuts > scn.numerics.max_cuts:
                    worst = prob.model.cloud.positions[res.worst_point]
                    raise SolverError(
                        f"{where} did not converge in {res.iterations} iterations after {cuts - 1} cuts "
                        f"(residual {res.residual:.2e} of the reactions; worst point at x = {np.round(worst, 5)} m)"
                    )
                increment *= 0.5
            u_prev, u = u, res.u
            state = res.state
            load = trial
            if coupled:
                pressure, eps_committed, split_iterations = flow_step
            total_iterations += res.iterations
            if abs(load - target) <= 1e-12 * final_disp:
                load = target
                step += 1
            strain = load / spec.height
            force = -prob.reaction(res.force, spec.top)[1]
            curve["step"].append(step)
            curve["time_s"].append(load / scn.loading.platen_velocity)
            curve["axial_strain"].append(strain)
            curve["axial_stress_Pa"].append(force / spec.area)
            curve["platen_force_N"].append(force)
            curve["iterations"].append(res.iterations)
            if coupled:
                curve["mean_pore_pressure_Pa"].append(float(np.mean(split.water(pressure)[spec.inside])))
                if "mean_pore_air_pressure_Pa" in curve:
                    curve["mean_pore_air_pressure_Pa"].append(float(np.mean(pressure[spec.inside, 1])))
                curve["split_iterations"].append(split_iterations)
            completed = abs(load - target) <= 1e-12 * final_disp
            take_snapshot = completed and step in snapshot_steps
            if completed and (step % scn.output.frame_every == 0 or step == n_steps or take_snapshot):
                fields = point_fields(spec, u, res.stress, state, res.deformation_gradient)
                if coupled:
                    fields["pore_pressure_Pa"] = split.water(pressure).copy()
                    if split.soil is not None:
                        fields["suction_Pa"] = split.suction(pressure)
                        fields["degree_of_saturation"] = split.saturation(pressure)
                    if pressure.ndim == 2:
                        fields["pore_air_pressure_Pa"] = pressure[:, 1].copy()
                writer.field_frame(load / scn.loading.platen_velocity, _points3(spec, u), [("vertex", np.arange(spec.model.size)[:, None])],
                                   fields, series=series)
                if take_snapshot:
                    xy = (prob.model.cloud.positions[:, :2] + u[:, :2])[mid & spec.inside]
                    snapshots.append((strain, xy, {k: v[mid & spec.inside] for k, v in fields.items() if v.ndim == 1}))
            if completed and step % scn.output.checkpoint_every == 0 and step < n_steps:
                save(finished=False)
            advance(1 if completed else 0, info=f"eps {strain:.2%}  {force / spec.area / 1e3:.1f} kPa  {res.iterations} it")
    save(finished=True)  # a resumed sweep skips this case
    return CaseResult(label, {k: np.asarray(v) for k, v in curve.items()}, snapshots, total_iterations,
                      spec.model.size, spec.model.families.size, time.perf_counter() - tic)


def coupled_flow(scn: PDCompressionScenario, spec: Specimen):
    """The fixed-stress flow half: the drained faces held at ``p_w = -s_b`` (the platen layers,
    and/or the outermost columns of specimen points), no flux elsewhere; storage n / K_f, and
    for an unsaturated specimen the retention curve of ``[hydraulics]`` with Mualem relative
    permeability (with active air, the air held at p_a = 0 on the same faces); beta from the
    drained bulk modulus of the elasticity."""
    from ..analytic.richards import VanGenuchtenSoil
    from ..materials.elastic import moduli_from_young
    from ..peridynamics.flow import FlowSolver
    from ..peridynamics.poroelastic import FixedStressFlow, TwoPhaseFixedStressFlow, air_flow_like

    cp, init, hyd = scn.coupling, scn.initial, scn.hydraulics
    n = spec.model.size
    pos = spec.model.cloud.positions
    dx = scn.specimen.width / max(int(round(scn.specimen.width / scn.specimen.spacing)), 1)
    faces = {
        "top": ~spec.inside & (pos[:, 1] > 0.5 * spec.height),
        "bottom": ~spec.inside & (pos[:, 1] < 0.5 * spec.height),
        "left": spec.inside & (pos[:, 0] < 0.5 * dx + 1e-9),
        "right": spec.inside & (pos[:, 0] > scn.specimen.width - 0.5 * dx - 1e-9),
    }
    fixed = np.zeros(n, bool)
    for face in cp.drained_faces:
        fixed |= faces[face]
    boundary_suction = init.suction if cp.boundary_suction is None else cp.boundary_suction
    storage = scn.initial.porosity / cp.fluid_bulk_modulus
    soil = None
    if hyd is not None and (init.suction > 0 or boundary_suction > 0):
        soil = VanGenuchtenSoil(hyd.air_entry_pressure, hyd.n, hyd.m, init.porosity, cp.permeability, cp.fluid_viscosity,
                                hyd.residual_saturation, storage)
    biot = hyd.biot if hyd is not None else 1.0
    flow = FlowSolver(spec.model, np.full(n, cp.permeability / cp.fluid_viscosity), np.full(n, storage), fixed,
                      -boundary_suction, bond_fraction=cp.bond_fraction)
    bulk, _ = moduli_from_young(scn.material.young_modulus, scn.material.poisson_ratio)
    if cp.air == "active":  # the air drains on the same faces, at atmospheric pressure
        air = cp.pore_air()
        return TwoPhaseFixedStressFlow(flow, air_flow_like(flow, soil, air, init.suction), biot, bulk, soil, air)
    return FixedStressFlow(flow, biot, bulk, soil)


def split_step(split, coupling: CouplingSpec, solver, prob, guess, state, load, where, p_old, eps_old, dt):
    """One coupled load step: ADR mechanics with the current pore pressure in the force state
    (and, for Cam-Clay, the current suction and saturation in each point's state), then the
    flow, until the pressure settles. Returns (mechanics result, (p, eps_v, iterations))."""
    scn_tol, max_it = coupling.tolerance, coupling.max_iterations
    law = prob.model.law
    hydraulic_state = law.name == "cam-clay" and split.soil is not None
    if hydraulic_state:
        i_suction, i_saturation = law.state_index("suction"), law.state_index("degree_of_saturation")
    p_k = p_old.copy()
    res = None
    floor = 1.0  # [Pa]: pressures this small count as settled
    omega, r_prev = 1.0, None
    for iteration in range(1, max_it + 1):
        prob.pore_shift = split.pore_shift(p_k)
        state_k = state
        if hydraulic_state:
            state_k = state.copy()
            state_k[:, i_suction] = np.maximum(split.suction(p_k), 0.0)
            state_k[:, i_saturation] = split.saturation(p_k)
        res = solver.solve(guess if res is None else res.u, state_k, load, where)
        if not res.converged:
            return res, None
        eps_k = split.volumetric_strain(res.u)
        r = split.solve(p_old, p_k, eps_old, eps_k, dt) - p_k
        # relative to the excess over the drained pressure (the suction itself can be far larger)
        change = np.linalg.norm(r) / max(np.linalg.norm(p_k + r - split.drained_pressure), floor * np.sqrt(r.size))
        if change < scn_tol:
            p_k = p_k + r
            break
        # Aitken's dynamic relaxation of the split (Irons & Tuck 1969; Kuettler & Wall 2008):
        # plastic states soften the skeleton, the plain fixed-stress iteration then crawls
        if r_prev is not None:
            dr = r - r_prev
            omega = float(np.clip(-omega * np.vdot(r_prev, dr) / max(np.vdot(dr, dr), 1e-300), 0.05, 2.0))
        p_k = p_k + omega * r
        r_prev = r
    prob.pore_shift = split.pore_shift(p_k)
    return res, (p_k, eps_k, iteration)


def _points3(spec: Specimen, u: np.ndarray) -> np.ndarray:
    """Reference positions as 3-D points (ParaView's 'Warp by vector' applies the displacement)."""
    pos = spec.model.cloud.positions
    return np.column_stack([pos, np.zeros(len(pos))]) if pos.shape[1] == 2 else pos


def run(scenario: PDCompressionScenario, writer: ResultWriter, progress: Progress, resume: bool = False) -> dict:
    from ..plots import peridynamics as plots

    results = [run_case(variant, writer, progress, label, resume) for label, variant in expand_sweep(scenario)]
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
