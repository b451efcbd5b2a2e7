"""``kind = "pd-consolidation"``: consolidation of a saturated or unsaturated column by coupled
peridynamic flow and deformation (seed 000 Eqs. 78, 105, 118-123), against Terzaghi's solution
(saturated) or a 1-D finite-volume solution of the same nonlinear equations (unsaturated).

Set-up (2-D plane strain): a column ``width x height`` with ``y = 0`` the drained and fixed face,
as in ``poromech.analytic.terzaghi``; with ``column.drainage = "base-and-top"`` the top row of
points is also held at the drained pressure (two-sided drainage, H_dr = L/2, the drained plane
half a spacing below the top surface). Fictitious layers two horizons thick surround the column
on the sides and below it: mirror ghosts for the mechanics (lateral confinement, and a smooth
base whose mirror continues the linear displacement field exactly), mirror ghosts for the flow
(no flux through the sides; the drained pressure on the base plane by the anti-mirror). The top
is a free surface loaded by the total stress ``load.stress`` (as the peridynamic force of that
uniform stress) and is impermeable (a free surface has no bonds to carry flux).

Saturated: the classical start, the undrained pore pressure ``p0 = alpha q / (alpha^2 + S E_oed)``
everywhere with the skeleton in equilibrium with it (the equal-order u-p undrained step itself
checkerboards when the fluid is nearly incompressible, see ``poromech.peridynamics.poroelastic``);
``c_v = (k / mu) / (S + alpha^2 / E_oed)``.

Unsaturated (``[unsaturated]``, passive air): the column starts at the uniform suction s_0 (the
reference state, u = 0), the base holds p_w = -s_0, and the load enters as one undrained step
of the coupled solver (fixed-stress split, modified Picard for the retention curve and the
relative permeability). The reference, :func:`poromech.analytic.richards.unsaturated_consolidation_column`,
takes the same step times on ``unsaturated.reference_cells`` cells, so the comparison measures
the peridynamic discretisation; T_v uses c_v of the equations linearised about s_0.
With ``unsaturated.air = "active"`` the pore air is a second unknown, starting at atmospheric
pressure and drained at the base with the water (:class:`poromech.peridynamics.poroelastic.TwoPhaseFixedStressFlow`);
the reference is then :func:`poromech.analytic.richards.two_phase_consolidation_column`.

Time steps (backward Euler): ``numerics.time_stepping = "geometric"`` grows them from
``time_step_start`` (as a fraction of the consolidation time H^2 / c_v) by ``growth`` up to
``time_step_max``; ``"adaptive"`` sizes them from a local error estimate against
``error_tolerance`` (see :class:`TimeStepControl`). Either lands on every output time factor.

Files: ``isochrones.csv`` (``time_factor``, ``y_m``, ``pore_pressure_Pa``,
``pore_pressure_reference_Pa``, one row per point of the column), ``settlement.csv``
(``time_s``, ``time_factor``, ``settlement_m``, ``settlement_reference_m``, of the top points),
``fields/`` (displacement, pore pressure, volumetric strain; suction and degree of saturation
when unsaturated), ``figures/consolidation.png``. With active air, ``isochrones.csv`` also has
``pore_air_pressure_Pa`` and ``pore_air_pressure_reference_Pa``, the fields the air pressure,
and ``figures/pore_air_pressure.png`` the air's isochrones.
Key figures: ``relative_l2_error_Tv=...`` (of the excess pressure over the column's points),
``air_error_over_undrained_Tv=...`` (active air: the RMS error of p_a over its undrained value),
``settlement_relative_error_end``, ``steps``, ``rejected_steps``, ``fixed_stress_iterations``,
``points``, ``bonds``, ``consolidation_coefficient_m2_per_s``, ``initial_pore_pressure_Pa``
(the undrained excess), ``initial_pore_air_pressure_Pa`` (active air).
"""

from __future__ import annotations

import math
import time
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..analytic.terzaghi import Terzaghi
from ..errors import SolverError
from ..geometry.cloud import grid_with_layers
from ..geometry.families import build_families
from ..io.results import ResultWriter
from ..peridynamics.flow import FlowSolver, mirror_ghosts
from ..peridynamics.model import CorrespondenceModel
from ..peridynamics.poroelastic import PoroelasticSolver, air_flow_like
from ..peridynamics.solvers import Problem
from ..materials.elastic import constrained_modulus
from ..progress import Progress
from .base import PoreAirSpec, StrictModel, VanGenuchtenSpec, require_whole_cells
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


class UnsaturatedColumnSpec(VanGenuchtenSpec, PoreAirSpec):
    """An unsaturated column: van Genuchten retention and Mualem relative permeability,
    Bishop's chi = S_r (seed 000 Eqs. 78, 132). Passive air stays at atmospheric pressure
    (p_a = 0, p_w = -s); active air is a second unknown that is compressed, flows and drains
    at the base (ideal gas, Mualem-van Genuchten air relative permeability)."""

    initial_suction: float = Field(gt=0, description="uniform initial matric suction s_0, held on the drained faces [Pa]")
    reference_cells: int = Field(400, ge=50, description="cells of the 1-D finite-volume reference [-]")


class PDConsolidationLoadSpec(StrictModel):
    stress: float = Field(gt=0, description="total vertical stress on the top, compression positive [Pa]")


class PDConsolidationNumericsSpec(StrictModel):
    strategy: Literal["auto", "monolithic", "fixed-stress"] = Field(
        "auto", description="hydro-mechanical coupling; auto: monolithic when saturated, fixed-stress when unsaturated")
    tolerance: float = Field(1e-8, gt=0, lt=1e-2, description="fixed-stress: relative pressure change that ends the iteration [-]")
    time_stepping: Literal["geometric", "adaptive"] = Field(
        "geometric", description="geometric: steps grow by `growth`; adaptive: steps follow the local error estimate")
    error_tolerance: float = Field(3e-3, gt=0, lt=1, description="adaptive: local error of a step over its change of settlement [-]")
    time_step_start: float = Field(1e-4, gt=0, description="first step as a fraction of H^2 / c_v [-]")
    time_step_max: float = Field(0.002, gt=0, description="largest step as a fraction of H^2 / c_v [-]")
    growth: float = Field(1.05, ge=1.0, le=2.0, description="geometric: factor between consecutive steps [-]")
    stabilization: float = Field(0.1, ge=0, description=(
        "non-affine stabilisation G_s [-]; below about 0.05 the near-zero-energy modes of the "
        "skeleton give the undrained storage negative modes, which backward Euler amplifies at constant steps"))
    bond_fraction: float = Field(0.3, ge=0, le=1, description="share of the bond-based Darcy operator in the blend [-]")


class PDConsolidationScenario(StrictModel):
    kind: Literal["pd-consolidation"]
    title: str = Field("PD consolidation", description="free text shown in figures")
    column: PDColumnSpec
    material: ElasticSpec
    fluid: SaturatedFluidSpec
    unsaturated: UnsaturatedColumnSpec | None = Field(None, description="unsaturated column (passive or active air); absent = saturated")
    load: PDConsolidationLoadSpec
    numerics: PDConsolidationNumericsSpec = PDConsolidationNumericsSpec()
    time_factors: list[float] = Field([0.05, 0.1, 0.2, 0.5, 1.0], min_length=1, description="T_v of the outputs [-]")
    checkpoint_every: int = Field(1, ge=1, description="output times between checkpoints [-]")

    @model_validator(mode="after")
    def _strategy(self) -> "PDConsolidationScenario":
        if self.unsaturated is not None and self.numerics.strategy == "monolithic":
            raise ValueError("numerics.strategy = 'monolithic': an unsaturated column is solved by 'fixed-stress' (or 'auto')")
        if self.unsaturated is not None and self.column.drainage != "base":
            raise ValueError(f"column.drainage = {self.column.drainage!r}: an unsaturated column is drained at its base only "
                             "(its 1-D reference is one-sided); use 'base'")
        return self

    @property
    def strategy(self) -> str:
        if self.numerics.strategy != "auto":
            return self.numerics.strategy
        return "fixed-stress" if self.unsaturated is not None else "monolithic"

    def soil(self):
        """The unsaturated soil (``poromech.analytic.richards.VanGenuchtenSoil``), or None."""
        un, fl = self.unsaturated, self.fluid
        return None if un is None else un.soil(fl.porosity, fl.permeability, fl.fluid_viscosity, fl.storage())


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
    p_drained = drained_pressure(scn)
    conductivity = np.full(n, fl.permeability / fl.fluid_viscosity)
    top = inside & (y > col.height - dx)
    held = np.zeros(n, bool)
    keep = np.ones(len(ghosts), bool)
    if col.drainage == "base-and-top":
        held = top.copy()
        keep = ~held[partners]  # lateral ghosts of held points are held too
        held[ghosts[~keep]] = True
    ghosts, partners, signs = ghosts[keep], partners[keep], signs[keep]
    offsets = np.where(signs < 0, 2.0 * p_drained, 0.0) if p_drained != 0.0 else None  # p = p_drained on the base plane
    flow = FlowSolver(model, conductivity, np.full(n, fl.storage()), held, p_drained, ghosts, partners, signs,
                      scn.numerics.bond_fraction, offsets)
    return problem, flow, inside, top, modulus


def air_flow(scn: PDConsolidationScenario, water: FlowSolver) -> FlowSolver | None:
    """The air's boundary conditions for an active-air column: the water's mirror ghosts, the
    base plane at atmospheric pressure (p_a = 0 by the anti-mirror), the sides no-flux; None
    unless ``unsaturated.air = "active"``."""
    if scn.unsaturated is None or scn.unsaturated.air != "active":
        return None
    return air_flow_like(water, scn.soil(), scn.unsaturated.pore_air(), scn.unsaturated.initial_suction)


def drained_pressure(scn: PDConsolidationScenario) -> float:
    """Water pressure held on the drained faces [Pa]: 0 saturated, -s_0 unsaturated."""
    return -scn.unsaturated.initial_suction if scn.unsaturated is not None else 0.0


def reference(scn: PDConsolidationScenario, modulus: float) -> tuple[Terzaghi, float, float]:
    """(Terzaghi solution, initial excess pore pressure p0 [Pa], c_v [m^2/s]). Unsaturated, the
    coefficients are those of the water balance linearised about s_0 (storage
    ``C + S_s + alpha S_r phi'/M`` with ``phi' = alpha (S_r + p dS_r/dp)``): they set the time
    factor T_v; the reference itself is then the nonlinear 1-D column
    (:func:`poromech.analytic.richards.unsaturated_consolidation_column`)."""
    fl = scn.fluid
    a, s = fl.biot_coefficient, fl.storage()
    drainage = "two-sided" if scn.column.drainage == "base-and-top" else "one-sided"
    soil = scn.soil()
    if soil is None:
        cv = fl.permeability / fl.fluid_viscosity / (s + a * a / modulus)
        p0 = a * scn.load.stress / (a * a + s * modulus)
    else:
        s0 = scn.unsaturated.initial_suction
        sat, cap = float(soil.saturation(s0)), float(soil.capacity(s0))
        dshift = a * (sat - cap / soil.porosity * s0)
        cv = float(soil.conductivity(s0)) / (cap + s + a * sat * dshift / modulus)
        p0 = a * sat * scn.load.stress / (modulus * (cap + s) + a * sat * dshift)
    return Terzaghi(scn.column.height, cv, modulus, p0, drainage=drainage), p0, cv


class TimeStepControl:
    """Step sizes for backward Euler. ``geometric``: each step ``growth`` times the last.
    ``adaptive``: the local error of a step in a monitored quantity x is estimated from the change
    of its rate, ``e = dt / (dt + dt_prev) |dx - (dt / dt_prev) dx_prev|`` (the leading error
    term of backward Euler, ``dt^2/2 x''``, by a divided difference), and held to ``tolerance``
    times the step's own change ``|dx|``: this ratio is first order in dt, so the global error,
    which accumulates the local ones, ends up roughly proportional to the tolerance, where a
    bound on e alone lets it grow as its square root. A step over the tolerance is repeated with
    a smaller one; the next step is ``dt 0.9 tolerance / ratio``, within a factor 0.2-2 of the
    last, between the first step ``dt`` and ``dt_max``. The floor matters: just after the load
    the pressure is not smooth in time at the drained face. The column monitors the settlement
    of its top: a global, smooth measure, where single points near the drained face are not
    smooth in time just after the load."""

    def __init__(self, kind: str, dt: float, dt_max: float, growth: float, tolerance: float) -> None:
        self.kind, self.dt, self.dt_max, self.growth, self.tolerance = kind, dt, dt_max, growth, tolerance
        self.dt_min = dt
        self.rejected = 0
        self._previous: tuple[float, np.ndarray] | None = None

    def judge(self, dt: float, dp: np.ndarray) -> bool:
        """Whether the step of size ``dt`` that changed the monitored quantity by ``dp`` is
        accepted; sets the next step size either way."""
        if self.kind == "geometric":
            self.dt = min(self.dt * self.growth, self.dt_max)
            return True
        change = float(np.linalg.norm(dp))
        if self._previous is None or change == 0.0:
            ratio = 0.0  # the first step has no rate to compare with; it is taken small
        else:
            dt_prev, dp_prev = self._previous
            ratio = dt / (dt + dt_prev) * float(np.linalg.norm(dp - dt / dt_prev * dp_prev)) / change
        factor = 2.0 if ratio == 0.0 else min(2.0, max(0.2, 0.9 * self.tolerance / ratio))
        self.dt = min(max(dt * factor, self.dt_min), self.dt_max)
        if ratio > self.tolerance and dt > self.dt_min * (1 + 1e-9):
            self.rejected += 1
            return False
        self._previous = (dt, dp.copy())
        return True

    def state(self) -> dict:
        prev = self._previous
        return dict(control_dt=self.dt, control_rejected=self.rejected, control_prev_dt=prev[0] if prev else 0.0,
                    control_prev_dp=prev[1] if prev else np.zeros(0))

    def restore(self, data) -> None:
        self.dt, self.rejected = float(data["control_dt"]), int(data["control_rejected"])
        dp = np.asarray(data["control_prev_dp"])
        self._previous = (float(data["control_prev_dt"]), dp) if dp.size else None


def run(scenario: PDConsolidationScenario, writer: ResultWriter, progress: Progress, resume: bool = False) -> dict:
    from ..plots.mpm import consolidation_figure  # shared with the MPM column

    tic = time.perf_counter()
    problem, flow, inside, top, modulus = build_column(scenario)
    sol, p0, cv = reference(scenario, modulus)
    soil = scenario.soil()
    air = scenario.unsaturated.pore_air() if soil is not None else None
    p_drained = drained_pressure(scenario)
    height, load, alpha = scenario.column.height, scenario.load.stress, scenario.fluid.biot_coefficient
    state = np.zeros((problem.model.size, 0))
    initial = np.full(problem.model.size, p_drained)
    if air is not None:  # (p_w, p_a): the air starts at atmospheric pressure
        initial = np.column_stack([initial, np.zeros(problem.model.size)])
    solver = PoroelasticSolver(problem, flow, state, biot=alpha, strategy=scenario.strategy,
                               drained_bulk_modulus=modulus, tolerance=scenario.numerics.tolerance, soil=soil,
                               initial_pressure=initial if soil is not None else None, air=air,
                               air_flow=air_flow(scenario, flow))
    water = solver.split.water if solver.split is not None else (lambda p: p)
    suction = solver.split.suction if solver.split is not None else None

    y = problem.model.cloud.positions[:, 1]
    t_c = sol.drainage_path**2 / cv  # T_v = c_v t / H_dr^2
    num = scenario.numerics
    control = TimeStepControl(num.time_stepping, num.time_step_start * t_c, num.time_step_max * t_c, num.growth,
                              num.error_tolerance)
    ckpt = checkpoint_path(writer, "column")
    targets = sorted(scenario.time_factors)
    iso = {k: [] for k in ("time_factor", "y_m", "pore_pressure_Pa") + (("pore_air_pressure_Pa",) if air is not None else ())}
    curve = {k: [] for k in ("time_s", "time_factor", "settlement_m")}
    done, steps, iterations, t = 0, 0, 0, 0.0
    if resume and ckpt.exists():
        data = np.load(ckpt, allow_pickle=False)
        u, p = data["u"], data["p"]
        done, steps, iterations, t = int(data["done"]), int(data["steps"]), int(data["iterations"]), float(data["t"])
        control.restore(data)
        for table, prefix in ((iso, "iso_"), (curve, "curve_")):
            for k in table:
                table[k] = list(data[prefix + k])
    elif soil is None:
        start = solver.equilibrium(np.where(inside, p0, 0.0), 1.0)
        u, p = start.u, start.p
    else:  # the undrained step itself: the unsaturated storage keeps it well posed
        start = solver.undrained_start(1.0, initial)
        u, p = start.u, start.p
    y_top = float(np.mean(y[top]))
    if soil is not None:  # the divergence guard's scale: the nonlinear undrained excess (trapped air raises it)
        p0 = max(abs(p0), float(np.max(np.abs(unsaturated_reference(scenario, modulus, [], y_top)[0][0] - p_drained))))

    def record(tv: float) -> None:
        order = np.argsort(y[inside], kind="stable")
        iso["time_factor"] += [tv] * int(inside.sum())
        iso["y_m"] += list(y[inside][order])
        iso["pore_pressure_Pa"] += list(water(p)[inside][order])
        pts = problem.model.cloud.positions
        fields = {"displacement_m": u, "pore_pressure_Pa": water(p), "volumetric_strain": solver.volumetric_strain(u),
                  "column": inside.astype(float)}
        if soil is not None:
            fields.update(suction_Pa=suction(p), degree_of_saturation=soil.saturation(suction(p)))
        if air is not None:
            iso["pore_air_pressure_Pa"] += list(p[:, 1][inside][order])
            fields["pore_air_pressure_Pa"] = p[:, 1]
        writer.field_frame(t, pts, [("vertex", np.arange(len(pts))[:, None])], fields)

    def save() -> None:
        arrays = dict(u=u, p=p, done=done, steps=steps, iterations=iterations, t=t, **control.state())
        arrays.update({f"iso_{k}": np.asarray(v) for k, v in iso.items()})
        arrays.update({f"curve_{k}": np.asarray(v) for k, v in curve.items()})
        save_arrays(ckpt, arrays)

    with progress.task("PD consolidation", total=len(targets)) as advance:
        advance(done)
        while done < len(targets):
            t_target = targets[done] * t_c
            while t < t_target * (1 - 1e-12):
                step = min(control.dt, t_target - t)
                result = solver.step(u, p, step, 1.0)
                iterations += result.iterations
                excess = water(result.p) - p_drained
                if not np.all(np.isfinite(result.p)) or np.max(np.abs(excess)) > 10.0 * abs(p0) + 1.0:
                    worst = int(np.argmax(np.abs(np.nan_to_num(excess, nan=np.inf))))
                    raise SolverError(f"the pore pressure diverged at step {steps + 1} (t = {t + step:.4g} s, T_v = {(t + step) / t_c:.4g}): "
                                      f"{water(result.p)[worst]:.4g} Pa at x = {np.round(problem.model.cloud.positions[worst], 5)} m, "
                                      f"more than 10 times the undrained excess {p0:.4g} Pa")
                if not control.judge(step, np.atleast_1d(np.mean(result.u[top, 1] - u[top, 1]))):  # settlement
                    continue
                u, p = result.u, result.p
                t += step
                steps += 1
                curve["time_s"].append(t)
                curve["time_factor"].append(t / t_c)
                curve["settlement_m"].append(-float(np.mean(u[top, 1])))
            record(targets[done])
            done += 1
            if done % scenario.checkpoint_every == 0 and done < len(targets):
                save()
            advance(1, info=f"T_v = {targets[done - 1]:g}  {steps} steps")
    iso_data = {k: np.asarray(v) for k, v in iso.items()}
    curve_data = {k: np.asarray(v) for k, v in curve.items()}
    fine = np.linspace(0.0, height, 201)
    if soil is None:
        label = "Terzaghi"
        iso_data["pore_pressure_reference_Pa"] = _reference_at(iso_data, lambda yy, tv: sol.pore_pressure(yy, tv * t_c))
        lines = {tv: (sol.pore_pressure(fine, tv * t_c), fine) for tv in targets}

        def settlement_reference(time_s: np.ndarray) -> np.ndarray:
            u_an = np.array([np.ravel(sol.displacement(np.array([y_top]), ts))[0] for ts in time_s])
            return u_an + (load - p0 * alpha) * y_top / modulus

        curve_data["settlement_reference_m"] = settlement_reference(curve_data["time_s"])
    else:
        label = "1-D reference"
        cells = scenario.unsaturated.reference_cells
        profiles, air_profiles, settle = unsaturated_reference(scenario, modulus, curve_data["time_s"], y_top)
        centres = (np.arange(cells) + 0.5) * height / cells
        row_of = {tv: int(np.argmin(np.abs(curve_data["time_factor"] - tv))) + 1 for tv in targets}
        iso_data["pore_pressure_reference_Pa"] = _reference_at(iso_data, lambda yy, tv: np.interp(yy, centres, profiles[row_of[tv]]))
        lines = {tv: (profiles[row_of[tv]] - p_drained, centres) for tv in targets}
        curve_data["settlement_reference_m"] = settle[1:]
        p0 = float(np.mean(profiles[0]) - p_drained)  # the undrained excess of the nonlinear reference
    errors = {}
    if air is not None:
        iso_data["pore_air_pressure_reference_Pa"] = _reference_at(iso_data, lambda yy, tv: np.interp(yy, centres, air_profiles[row_of[tv]]))
        air_undrained = float(np.mean(air_profiles[0]))
        for tv in targets:  # the air pressure dies out early: measured against its undrained value
            rows = np.isclose(iso_data["time_factor"], tv)
            diff = iso_data["pore_air_pressure_Pa"][rows] - iso_data["pore_air_pressure_reference_Pa"][rows]
            errors[f"air_error_over_undrained_Tv={tv:g}"] = float(np.linalg.norm(diff) / (air_undrained * np.sqrt(rows.sum())))
    for tv in targets:
        rows = np.isclose(iso_data["time_factor"], tv)
        diff = iso_data["pore_pressure_Pa"][rows] - iso_data["pore_pressure_reference_Pa"][rows]
        errors[f"relative_l2_error_Tv={tv:g}"] = float(np.linalg.norm(diff) / np.linalg.norm(iso_data["pore_pressure_reference_Pa"][rows] - p_drained))
    errors["settlement_relative_error_end"] = float(abs(curve_data["settlement_m"][-1] / curve_data["settlement_reference_m"][-1] - 1.0))
    writer.csv("isochrones.csv", iso_data)
    writer.csv("settlement.csv", curve_data)
    plot_iso = dict(iso_data, pore_pressure_Pa=iso_data["pore_pressure_Pa"] - p_drained)  # excess pressures
    plot_curve = dict(curve_data, settlement_analytic_m=curve_data["settlement_reference_m"])
    writer.figure("figures/consolidation.png", consolidation_figure(plot_iso, lines, plot_curve, p0, scenario.title,
                                                                     drained="bottom", method="PD", reference=label,
                                                                     log_time=air is not None))
    if air is not None:
        from ..plots.mpm import air_isochrones_figure

        air_lines = {tv: (air_profiles[row_of[tv]], centres) for tv in targets}
        writer.figure("figures/pore_air_pressure.png", air_isochrones_figure(iso_data, air_lines, air_undrained, scenario.title))
    remove_checkpoints(writer)
    return {
        **errors,
        "consolidation_coefficient_m2_per_s": cv,
        "initial_pore_pressure_Pa": p0,
        **({"initial_pore_air_pressure_Pa": air_undrained} if air is not None else {}),
        "steps": steps,
        "rejected_steps": control.rejected,
        "fixed_stress_iterations": iterations if scenario.strategy == "fixed-stress" else None,
        "points": int(problem.model.size),
        "column_points": int(inside.sum()),
        "bonds": int(problem.model.families.size),
        "solve_wall_time_s": time.perf_counter() - tic,
    }


def unsaturated_reference(scn: PDConsolidationScenario, modulus: float, step_times, measured_at: float):
    """The 1-D finite-volume column of the same equations on ``unsaturated.reference_cells``
    cells and the given step times: (p_w rows, p_a rows or None, settlement per row), the first
    row the undrained state."""
    from ..analytic.richards import two_phase_consolidation_column, unsaturated_consolidation_column

    un, soil, alpha = scn.unsaturated, scn.soil(), scn.fluid.biot_coefficient
    args = (modulus, alpha, scn.column.height, un.reference_cells, un.initial_suction, scn.load.stress, step_times)
    if un.air == "active":
        return two_phase_consolidation_column(soil, un.pore_air(), *args, measured_at=measured_at)
    profiles, settlement = unsaturated_consolidation_column(soil, *args, measured_at=measured_at)
    return profiles, None, settlement


def _reference_at(iso: dict[str, np.ndarray], reference) -> np.ndarray:
    """The reference pressure at every isochrone row: ``reference(y, T_v)`` per output time."""
    out = np.empty_like(iso["y_m"])
    for tv in np.unique(iso["time_factor"]):
        rows = np.isclose(iso["time_factor"], tv)
        out[rows] = reference(iso["y_m"][rows], tv)
    return out
