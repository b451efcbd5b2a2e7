"""``kind = "pd-consolidation"``: Terzaghi consolidation of a saturated column by coupled
peridynamic flow and deformation (seed 000 Eqs. 78, 105, 118-123), against the analytical
solution.

Set-up (2-D plane strain): a column ``width x height`` with ``y = 0`` the drained and fixed face,
as in ``poromech.analytic.terzaghi``; with ``column.drainage = "base-and-top"`` the top row of
points is also held at p = 0 (two-sided drainage, H_dr = L/2, the drained plane half a spacing
below the top surface). Fictitious layers two horizons thick surround the column
on the sides and below it: mirror ghosts for the mechanics (lateral confinement, and a smooth
base whose mirror continues the linear displacement field exactly), mirror ghosts for the flow
(no flux through the sides; p = 0 on the base plane by the anti-mirror). The top is a free
surface loaded by the total stress ``load.stress`` (as the peridynamic force of that uniform
stress) and is impermeable (a free surface has no bonds to carry flux).

Initial state: the classical start of the consolidation problem, the undrained pore pressure
``p0 = alpha q / (alpha^2 + S E_oed)`` everywhere with the skeleton in equilibrium with it
(the equal-order u-p undrained step itself checkerboards when the fluid is nearly
incompressible, see ``poromech.peridynamics.poroelastic``). Then backward Euler with steps
growing geometrically from ``time_step_start`` (as a fraction of the consolidation time
H^2 / c_v) by ``growth`` up to ``time_step_max``, landing on every output time factor;
``c_v = (k / mu) / (S + alpha^2 / E_oed)``.

Files: ``isochrones.csv`` (``time_factor``, ``y_m``, ``pore_pressure_Pa``,
``pore_pressure_analytic_Pa``, one row per point of the column), ``settlement.csv``
(``time_s``, ``time_factor``, ``settlement_m``, ``settlement_analytic_m``, of the top points),
``fields/`` (displacement, pore pressure, volumetric strain), ``figures/consolidation.png``.
Key figures: ``relative_l2_error_Tv=...`` (over the column's points), ``steps``,
``fixed_stress_iterations``, ``points``, ``bonds``, ``consolidation_coefficient_m2_per_s``,
``initial_pore_pressure_Pa``.
"""

from __future__ import annotations

import math
import time
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..analytic.terzaghi import Terzaghi
from ..geometry.cloud import grid_with_layers
from ..geometry.families import build_families
from ..io.results import ResultWriter
from ..peridynamics.flow import FlowSolver, mirror_ghosts
from ..peridynamics.model import CorrespondenceModel
from ..peridynamics.poroelastic import PoroelasticSolver
from ..peridynamics.solvers import Problem
from ..materials.elastic import constrained_modulus
from ..progress import Progress
from .base import StrictModel, require_whole_cells
from .cases import checkpoint_path, remove_checkpoints, save_arrays
from .materials import ElasticSpec, build_law


class PDColumnSpec(StrictModel):
    height: float = Field(gt=0, description="column height L [m] (drained and fixed at y = 0)")
    width: float = Field(gt=0, description="column width [m]")
    spacing: float = Field(gt=0, description="grid spacing dx [m]")
    horizon_factor: float = Field(3.0, ge=2.0, le=5.0, description="horizon / spacing [-]")
    thickness: float = Field(0.01, gt=0, description="out-of-plane thickness of the plane-strain cloud [m]")
    drainage: Literal["base", "base-and-top"] = Field(
        "base", description="drained faces: the base (anti-mirror plane), or also the top (its row of points held at p = 0)"
    )

    @model_validator(mode="after")
    def _whole(self) -> "PDColumnSpec":
        require_whole_cells({"column.height": self.height, "column.width": self.width}, self.spacing, "spacing")
        return self


class SaturatedFluidSpec(StrictModel):
    porosity: float = Field(gt=0, lt=1, description="porosity n [-]")
    permeability: float = Field(gt=0, description="intrinsic permeability k [m^2]")
    fluid_viscosity: float = Field(1.0e-3, gt=0, description="dynamic viscosity mu [Pa s]")
    fluid_bulk_modulus: float = Field(2.2e9, gt=0, description="pore fluid bulk modulus K_f [Pa]")
    grain_bulk_modulus: float | None = Field(None, gt=0, description="grain bulk modulus K_s [Pa]; absent = incompressible")
    biot_coefficient: float = Field(1.0, gt=0, le=1, description="Biot coefficient alpha [-]")

    def storage(self) -> float:
        """S = (alpha - n) / K_s + n / K_f [1/Pa]."""
        grains = 0.0 if self.grain_bulk_modulus is None else (self.biot_coefficient - self.porosity) / self.grain_bulk_modulus
        return grains + self.porosity / self.fluid_bulk_modulus


class PDConsolidationLoadSpec(StrictModel):
    stress: float = Field(gt=0, description="total vertical stress on the top, compression positive [Pa]")


class PDConsolidationNumericsSpec(StrictModel):
    strategy: Literal["monolithic", "fixed-stress"] = Field("monolithic", description="hydro-mechanical coupling")
    tolerance: float = Field(1e-8, gt=0, lt=1e-2, description="fixed-stress: relative pressure change that ends the iteration [-]")
    time_step_start: float = Field(1e-4, gt=0, description="first step as a fraction of H^2 / c_v [-]")
    time_step_max: float = Field(0.002, gt=0, description="largest step as a fraction of H^2 / c_v [-]")
    growth: float = Field(1.05, ge=1.0, le=2.0, description="factor between consecutive steps [-]")
    stabilization: float = Field(0.005, ge=0, description="non-affine stabilisation G_s [-]")
    bond_fraction: float = Field(0.3, ge=0, le=1, description="share of the bond-based Darcy operator in the blend [-]")


class PDConsolidationScenario(StrictModel):
    kind: Literal["pd-consolidation"]
    title: str = Field("PD consolidation", description="free text shown in figures")
    column: PDColumnSpec
    material: ElasticSpec
    fluid: SaturatedFluidSpec
    load: PDConsolidationLoadSpec
    numerics: PDConsolidationNumericsSpec = PDConsolidationNumericsSpec()
    time_factors: list[float] = Field([0.05, 0.1, 0.2, 0.5, 1.0], min_length=1, description="T_v of the outputs [-]")
    checkpoint_every: int = Field(1, ge=1, description="output times between checkpoints [-]")


def build_column(scn: PDConsolidationScenario):
    """(problem, flow, inside mask, top mask, constrained modulus)."""
    col = scn.column
    dx = col.spacing
    horizon = col.horizon_factor * dx
    layers = int(math.ceil(2.0 * horizon / dx - 1e-9))
    cloud = grid_with_layers([col.width, col.height], dx, (layers, layers, layers, 0), col.thickness)
    mat = scn.material
    modulus = constrained_modulus(mat.young_modulus, mat.poisson_ratio)
    model = CorrespondenceModel(cloud, build_families(cloud, horizon), build_law(mat), modulus,
                                scn.numerics.stabilization)
    n, d = cloud.size, 2
    problem = Problem(model, np.zeros((n, d), bool), np.zeros((n, d)), np.zeros((n, d)), np.zeros((n, d)))
    problem.add_symmetry_plane(0, 0.0, side=-1)
    problem.add_symmetry_plane(0, col.width, side=+1)
    problem.add_symmetry_plane(1, 0.0, side=-1)
    problem.body_force = -model.force_of_uniform_stress(np.array([0.0, -scn.load.stress, 0.0, 0.0, 0.0, 0.0]))
    x, y = cloud.positions.T
    inside = (x > 0) & (x < col.width) & (y > 0)
    ghosts, partners, signs = mirror_ghosts(cloud.positions, inside, [(0, 0.0, 1), (0, col.width, 1), (1, 0.0, -1)], dx)
    fl = scn.fluid
    flow = FlowSolver(model, np.full(n, fl.permeability / fl.fluid_viscosity), np.full(n, fl.storage()),
                      np.zeros(n, bool), 0.0, ghosts, partners, signs, scn.numerics.bond_fraction)
    top = inside & (y > col.height - dx)
    if col.drainage == "base-and-top":
        held = top.copy()
        mirrored = held[partners]  # lateral ghosts of held points are held too
        held[ghosts[mirrored]] = True
        flow = FlowSolver(model, flow.conductivity, flow.storage, held, 0.0, ghosts[~mirrored], partners[~mirrored],
                          signs[~mirrored], scn.numerics.bond_fraction)
    return problem, flow, inside, top, modulus


def reference(scn: PDConsolidationScenario, modulus: float) -> tuple[Terzaghi, float, float]:
    fl = scn.fluid
    a, s = fl.biot_coefficient, fl.storage()
    cv = fl.permeability / fl.fluid_viscosity / (s + a * a / modulus)
    p0 = a * scn.load.stress / (a * a + s * modulus)
    drainage = "two-sided" if scn.column.drainage == "base-and-top" else "one-sided"
    return Terzaghi(scn.column.height, cv, modulus, p0, drainage=drainage), p0, cv


def run(scenario: PDConsolidationScenario, writer: ResultWriter, progress: Progress, resume: bool = False) -> dict:
    from ..plots.mpm import consolidation_figure  # shared with the MPM column

    tic = time.perf_counter()
    problem, flow, inside, top, modulus = build_column(scenario)
    sol, p0, cv = reference(scenario, modulus)
    height, load, alpha = scenario.column.height, scenario.load.stress, scenario.fluid.biot_coefficient
    state = np.zeros((problem.model.size, 0))
    solver = PoroelasticSolver(problem, flow, state, biot=alpha, strategy=scenario.numerics.strategy,
                               drained_bulk_modulus=modulus, tolerance=scenario.numerics.tolerance)
    y = problem.model.cloud.positions[:, 1]
    t_c = sol.drainage_path**2 / cv  # T_v = c_v t / H_dr^2
    num = scenario.numerics
    ckpt = checkpoint_path(writer, "column")
    targets = sorted(scenario.time_factors)
    iso = {k: [] for k in ("time_factor", "y_m", "pore_pressure_Pa", "pore_pressure_analytic_Pa")}
    curve = {k: [] for k in ("time_s", "time_factor", "settlement_m", "settlement_analytic_m")}
    errors: dict[str, float] = {}
    done, steps, iterations, t, dt = 0, 0, 0, 0.0, num.time_step_start * t_c
    if resume and ckpt.exists():
        data = np.load(ckpt, allow_pickle=False)
        u, p = data["u"], data["p"]
        done, steps, iterations = int(data["done"]), int(data["steps"]), int(data["iterations"])
        t, dt = float(data["t"]), float(data["dt"])
        for table, prefix in ((iso, "iso_"), (curve, "curve_")):
            for k in table:
                table[k] = list(data[prefix + k])
        errors = {str(k): float(v) for k, v in zip(data["error_keys"], data["error_values"])}
    else:
        start = solver.equilibrium(np.where(inside, p0, 0.0), 1.0)
        u, p = start.u, start.p
    y_top = float(np.mean(y[top]))

    def settlement_analytic(time_s: float) -> float:
        u_an = np.ravel(sol.displacement(np.array([y_top]), time_s))[0] if time_s > 0 else 0.0
        return float(u_an + (load - p0 * alpha) * y_top / modulus)

    def record(tv: float) -> None:
        ref = sol.pore_pressure(y[inside], t)
        errors[f"relative_l2_error_Tv={tv:g}"] = float(np.linalg.norm(p[inside] - ref) / np.linalg.norm(ref))
        order = np.argsort(y[inside], kind="stable")
        iso["time_factor"] += [tv] * int(inside.sum())
        iso["y_m"] += list(y[inside][order])
        iso["pore_pressure_Pa"] += list(p[inside][order])
        iso["pore_pressure_analytic_Pa"] += list(ref[order])
        pts = problem.model.cloud.positions
        writer.field_frame(t, pts, [("vertex", np.arange(len(pts))[:, None])],
                           {"displacement_m": u, "pore_pressure_Pa": p, "volumetric_strain": solver.volumetric_strain(u),
                            "column": inside.astype(float)})

    def save() -> None:
        arrays = dict(u=u, p=p, done=done, steps=steps, iterations=iterations, t=t, dt=dt,
                      error_keys=np.array(list(errors) or [""]), error_values=np.array(list(errors.values()) or [0.0]))
        arrays.update({f"iso_{k}": np.asarray(v) for k, v in iso.items()})
        arrays.update({f"curve_{k}": np.asarray(v) for k, v in curve.items()})
        save_arrays(ckpt, arrays)

    errors.pop("", None)
    with progress.task("PD consolidation", total=len(targets)) as advance:
        advance(done)
        while done < len(targets):
            t_target = targets[done] * t_c
            while t < t_target * (1 - 1e-12):
                step = min(dt, t_target - t)
                result = solver.step(u, p, step, 1.0)
                u, p = result.u, result.p
                iterations += result.iterations
                t += step
                steps += 1
                dt = min(dt * num.growth, num.time_step_max * t_c)
                curve["time_s"].append(t)
                curve["time_factor"].append(t / t_c)
                curve["settlement_m"].append(-float(np.mean(u[top, 1])))
                curve["settlement_analytic_m"].append(settlement_analytic(t))
            record(targets[done])
            done += 1
            if done % scenario.checkpoint_every == 0 and done < len(targets):
                save()
            advance(1, info=f"T_v = {targets[done - 1]:g}")
    iso_data = {k: np.asarray(v) for k, v in iso.items()}
    curve_data = {k: np.asarray(v) for k, v in curve.items()}
    writer.csv("isochrones.csv", iso_data)
    writer.csv("settlement.csv", curve_data)
    fine = np.linspace(0.0, height, 201)
    lines = {tv: (sol.pore_pressure(fine, tv * t_c), fine) for tv in targets}
    writer.figure("figures/consolidation.png", consolidation_figure(iso_data, lines, curve_data, p0, scenario.title,
                                                                     drained="bottom", method="PD"))
    remove_checkpoints(writer)
    return {
        **errors,
        "consolidation_coefficient_m2_per_s": cv,
        "initial_pore_pressure_Pa": p0,
        "steps": steps,
        "fixed_stress_iterations": iterations if scenario.numerics.strategy == "fixed-stress" else None,
        "points": int(problem.model.size),
        "column_points": int(inside.sum()),
        "bonds": int(problem.model.families.size),
        "solve_wall_time_s": time.perf_counter() - tic,
    }
