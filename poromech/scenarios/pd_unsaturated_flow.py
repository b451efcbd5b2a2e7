"""``kind = "pd-unsaturated-flow"``: drying, wetting or gravity drainage of an unsaturated soil
column by peridynamic Richards flow (seed 000 Eqs. 43, 103-105, 118-123 with van
Genuchten-Mualem), against the finite-volume reference of ``poromech.analytic.richards`` on a
much finer grid.

Set-up (2-D, rigid skeleton, passive air): a column ``length`` along x and ``width`` along y at
a uniform initial suction; from t = 0+ the suction ``boundary_suction`` is held on the plane
x = 0 (anti-mirror ghosts with an offset); no flux at x = length and through the sides (mirror
ghosts). Horizontal by default; with ``column.gravity = true`` x is the height above the held
face and the flow follows the potential p_w + rho_w g x (a water table at the base: the column
drains towards the hydrostatic suction s_b + rho_w g x).

Files: ``profiles.csv`` (``time_s``, ``x_m``, ``suction_Pa``, ``suction_reference_Pa``,
``saturation``, ``saturation_reference``, along the column's centre line),
``figures/profiles.png``, ``fields/`` (suction and saturation). Key figures per output time:
``max_suction_error_t=...`` (max |s - s_ref| over the column, relative to the largest change of
the reference, |s_b - s_0| when drying from a face) and
``relative_l2_error_t=...`` (of s - s_0), ``steps``, ``points``, ``reference_cells``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..analytic.richards import VanGenuchtenSoil, richards_column
from ..geometry.cloud import grid_with_layers
from ..geometry.families import build_families
from ..io.results import ResultWriter
from ..peridynamics.flow import FlowSolver, UnsaturatedFlowSolver, mirror_ghosts
from ..peridynamics.model import CorrespondenceModel
from ..progress import Progress
from .base import StrictModel, VanGenuchtenSpec, require_whole_cells
from .materials import ElasticSpec, build_law


class FlowColumnSpec(StrictModel):
    length: float = Field(gt=0, description="column length along x [m]")
    width: float = Field(gt=0, description="column width along y [m]")
    spacing: float = Field(gt=0, description="grid spacing dx [m]")
    horizon_factor: float = Field(3.0, ge=2.0, le=5.0, description="horizon / spacing [-]")
    gravity: bool = Field(False, description="vertical column: x is the height above the held face (potential p + rho_w g x)")

    @model_validator(mode="after")
    def _whole(self) -> "FlowColumnSpec":
        require_whole_cells({"column.length": self.length, "column.width": self.width}, self.spacing, "spacing")
        return self


class UnsaturatedSoilSpec(VanGenuchtenSpec):
    porosity: float = Field(gt=0, lt=1, description="porosity n [-]")
    permeability: float = Field(gt=0, description="intrinsic permeability k [m^2]")
    fluid_viscosity: float = Field(1.0e-3, gt=0, description="water viscosity mu [Pa s]")
    storage: float = Field(1.0e-8, gt=0, description="storage S_s of water and skeleton [1/Pa]")
    water_unit_weight: float = Field(9810.0, gt=0, description="rho_w g, with column.gravity [N/m^3]")

    def build(self) -> VanGenuchtenSoil:
        return self.soil(self.porosity, self.permeability, self.fluid_viscosity, self.storage)


class SuctionSpec(StrictModel):
    initial_suction: float = Field(ge=0, description="uniform initial suction s_0 [Pa]")
    boundary_suction: float = Field(ge=0, description="suction held at x = 0 from t = 0+ [Pa]")


class UnsaturatedNumericsSpec(StrictModel):
    time_step_start: float = Field(1e-3, gt=0, description="first time step [s]")
    growth: float = Field(1.1, ge=1.0, le=2.0, description="factor between consecutive steps [-]")
    time_step_max: float = Field(5.0, gt=0, description="largest time step [s]")
    bond_fraction: float = Field(0.3, ge=0, le=1, description="share of the bond-based Darcy operator [-]")
    reference_cells: int = Field(800, ge=50, description="cells of the finite-volume reference [-]")


class PDUnsaturatedFlowScenario(StrictModel):
    kind: Literal["pd-unsaturated-flow"]
    title: str = Field("PD unsaturated flow", description="free text shown in figures")
    column: FlowColumnSpec
    soil: UnsaturatedSoilSpec
    suction: SuctionSpec
    times: list[float] = Field([50.0, 200.0, 1000.0], min_length=1, description="output times [s]")
    numerics: UnsaturatedNumericsSpec = UnsaturatedNumericsSpec()


def build(scn: PDUnsaturatedFlowScenario):
    col = scn.column
    dx = col.spacing
    horizon = col.horizon_factor * dx
    layers = int(math.ceil(2.0 * horizon / dx - 1e-9))
    cloud = grid_with_layers([col.length, col.width], dx, (layers,) * 4, dx)
    law = build_law(ElasticSpec(model="elastic", young_modulus=1.0, poisson_ratio=0.0))  # rigid skeleton: unused
    model = CorrespondenceModel(cloud, build_families(cloud, horizon), law, 1.0, 0.0)
    x, y = cloud.positions.T
    inside = (x > 0) & (x < col.length) & (y > 0) & (y < col.width)
    planes = [(0, 0.0, -1), (0, col.length, 1), (1, 0.0, 1), (1, col.width, 1)]
    ghosts, partners, signs = mirror_ghosts(cloud.positions, inside, planes, dx)
    offsets = np.where(x[ghosts] < 0.0, -2.0 * scn.suction.boundary_suction, 0.0)  # p_w = -s_b on x = 0
    n = cloud.size
    soil = scn.soil.build()
    head = scn.soil.water_unit_weight * x if col.gravity else None
    flow = FlowSolver(model, np.ones(n), np.ones(n), np.zeros(n, bool), 0.0, ghosts, partners, signs,
                      scn.numerics.bond_fraction, offsets, elevation_head=head)
    return UnsaturatedFlowSolver(flow, soil), inside


def run(scenario: PDUnsaturatedFlowScenario, writer: ResultWriter, progress: Progress) -> dict:
    from ..plots.style import new_figure

    solver, inside = build(scenario)
    soil = solver.soil
    flow = solver.flow
    pos = flow.model.cloud.positions
    x, y = pos.T
    s0, sb = scenario.suction.initial_suction, scenario.suction.boundary_suction
    num = scenario.numerics
    times = sorted(scenario.times)
    with progress.task("finite-volume reference", total=None):
        ref = richards_column(soil, scenario.column.length, num.reference_cells, s0, sb, times,
                              time_step_start=num.time_step_start, growth=num.growth, time_step_max=num.time_step_max,
                              unit_weight=scenario.soil.water_unit_weight if scenario.column.gravity else 0.0)
    x_ref = (np.arange(num.reference_cells) + 0.5) * scenario.column.length / num.reference_cells
    p = flow.complete(np.full(pos.shape[0], -s0))
    centre = inside & np.isclose(y, np.unique(y[inside])[len(np.unique(y[inside])) // 2])
    rows = {k: [] for k in ("time_s", "x_m", "suction_Pa", "suction_reference_Pa", "saturation", "saturation_reference")}
    figures: dict[str, float] = {}
    t, dt, steps = 0.0, num.time_step_start, 0
    change = max(abs(sb - s0), max(float(np.max(np.abs(r - s0))) for r in ref.values()), 1.0)  # the largest change
    with progress.task("PD unsaturated flow", total=len(times)) as advance:
        for target in times:
            while t < target * (1 - 1e-12):
                p, taken = solver.step(p, min(dt, target - t))
                t += taken
                steps += 1
                dt = min(taken * num.growth, num.time_step_max)
            s = -p
            s_ref = np.interp(x[inside], x_ref, ref[target])
            figures[f"max_suction_error_t={target:g}"] = float(np.max(np.abs(s[inside] - s_ref)) / change)
            figures[f"relative_l2_error_t={target:g}"] = float(np.linalg.norm(s[inside] - s_ref) / np.linalg.norm(s_ref - s0))
            order = np.argsort(x[centre])
            xc = x[centre][order]
            rows["time_s"] += [target] * xc.size
            rows["x_m"] += list(xc)
            rows["suction_Pa"] += list(s[centre][order])
            rows["suction_reference_Pa"] += list(np.interp(xc, x_ref, ref[target]))
            rows["saturation"] += list(soil.saturation(s[centre][order]))
            rows["saturation_reference"] += list(soil.saturation(np.interp(xc, x_ref, ref[target])))
            writer.field_frame(t, pos, [("vertex", np.arange(len(pos))[:, None])],
                               {"suction_Pa": s, "saturation": soil.saturation(s), "column": inside.astype(float)})
            advance(1, info=f"t = {t:g} s")
    data = {k: np.asarray(v) for k, v in rows.items()}
    writer.csv("profiles.csv", data)
    fig, (left, right) = new_figure(ncols=2)
    for k, target in enumerate(times):
        sel = data["time_s"] == target
        left.plot(data["x_m"][sel] * 100, data["suction_Pa"][sel] / 1e3, "o", ms=3, color=f"C{k}")
        left.plot(x_ref * 100, ref[target] / 1e3, "-", lw=1, color=f"C{k}", label=f"t = {target:g} s")
        right.plot(data["x_m"][sel] * 100, data["saturation"][sel], "o", ms=3, color=f"C{k}")
        right.plot(x_ref * 100, soil.saturation(ref[target]), "-", lw=1, color=f"C{k}")
    axis_label = "height x above the water table [cm]" if scenario.column.gravity else "x [cm]"
    left.set_xlabel(axis_label)
    left.set_ylabel("suction [kPa]")
    left.legend(fontsize="small", title="dots PD, lines finite volumes", title_fontsize="small")
    left.set_title(scenario.title, fontsize="medium")
    right.set_xlabel(axis_label)
    right.set_ylabel("degree of saturation [-]")
    writer.figure("figures/profiles.png", fig)
    return {**figures, "steps": steps, "points": int(pos.shape[0]), "column_points": int(inside.sum()),
            "reference_cells": num.reference_cells}
