"""``kind = "pd-desiccation"``: desiccation cracking of a soil layer on a rough base, dried from
its top by peridynamic Richards flow, the suction raising the effective stress (seed 000
Eq. 78) until the restrained shrinkage breaks bonds
(:mod:`poromech.peridynamics.desiccation`).

Set-up (plane strain, a cross-section): the layer ``layer.length`` along x by
``layer.thickness`` along y, saturated and stress-free at t = 0, bonded to a rigid base, between
mould walls; water evaporating from its top at ``drying.evaporation_rate`` from t = 0+.
Elastic skeleton (E, nu) with the fracture energy G_c, its critical stretch scattered from
point to point by ``drying.strength_scatter``; van Genuchten-Mualem soil for the flow.

Files: ``drying.csv`` (``time_s``, ``mean_suction_Pa``, ``mean_saturation``, ``water_content``
(volumetric, n S_r), ``broken_pairs``, ``surface_cracks``, per flow step), ``cracks.csv``
(``time_s``, ``x_m``: the cracks that reach the top at each output time),
``figures/damage.png`` (the damage field at each output time), ``figures/drying.png``
(saturation and the number of cracks against time), ``fields/`` (damage, suction, saturation
and displacement at the output times, for ParaView). Key figures: ``first_crack_time_s``, the
layer's ``saturation_at_first_crack``, ``water_content_at_first_crack`` and
``mean_suction_at_first_crack_Pa``, and at the end ``crack_count``, ``crack_spacing_m`` (the
length over the count) and ``spacing_over_thickness``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..geometry.cloud import grid_with_layers_size
from ..geometry.families import bonds_per_lattice_point
from ..io.results import ResultWriter
from ..peridynamics.desiccation import dry, drying_layer
from ..progress import Progress
from ..resources import MemoryEstimate, sized
from .pd_unsaturated_flow import UnsaturatedSoilSpec
from .schema import IncreasingTimes, StrictModel, require_whole_cells


class LayerSpec(StrictModel):
    """The layer [m]: length, thickness, grid spacing and horizon factor."""

    length: float = Field(gt=0, description="layer length along x [m]")
    thickness: float = Field(gt=0, description="layer thickness along y [m]")
    spacing: float = Field(gt=0, description="grid spacing dx [m]")
    horizon_factor: float = Field(3.0, ge=2.0, le=5.0, description="horizon / spacing [-]")

    @model_validator(mode="after")
    def _whole(self) -> "LayerSpec":
        require_whole_cells({"layer.length": self.length, "layer.thickness": self.thickness}, self.spacing, "spacing")
        if self.thickness < 3 * self.spacing:
            raise ValueError(f"layer.thickness = {self.thickness} m holds fewer than 3 cells of {self.spacing} m")
        return self


class SkeletonSpec(StrictModel):
    """The elastic skeleton and its fracture energy."""

    young_modulus: float = Field(gt=0, description="Young's modulus E of the skeleton [Pa]")
    poisson_ratio: float = Field(ge=0, lt=0.5, description="Poisson's ratio nu [-]")
    fracture_energy: float = Field(gt=0, description="fracture energy G_c [J/m^2]")
    stabilization: float = Field(1.0, ge=0, description="zero-energy penalty G_s [-] (1: cracks stay sharp)")


class DryingSpec(StrictModel):
    """The evaporation from the top face from t = 0+, and the scatter of the layer's strength."""

    evaporation_rate: float = Field(gt=0, description="water volume evaporating per unit area and time from the top [m/s]")
    strength_scatter: float = Field(0.02, ge=0, lt=1, description="the critical stretch varies by +- this share from point to point [-]")
    seed: int = Field(0, ge=0, description="seed of the strength scatter [-]")


class DesiccationNumericsSpec(StrictModel):
    """Flow steps, the mechanics' tolerance and the crack threshold."""

    time_step_start: float = Field(1.0, gt=0, description="first flow step [s]")
    growth: float = Field(1.2, ge=1.0, le=2.0, description="factor between consecutive flow steps [-]")
    time_step_max: float = Field(200.0, gt=0, description="largest flow step [s]")
    tolerance: float = Field(1e-6, gt=0, lt=1e-2, description="ADR's relative residual [-]")
    crack_threshold: float = Field(0.4, gt=0, lt=1, description="damage of a top-row point that counts as cracked [-]")
    breaks_per_pass: int = Field(4, ge=1, description="bond pairs broken, the most overstretched first, between equilibria [-]")


class PDDesiccationScenario(StrictModel):
    """A drying soil layer that cracks."""

    kind: Literal["pd-desiccation"]
    title: str = Field("PD desiccation cracking", description="free text shown in figures")
    layer: LayerSpec
    soil: UnsaturatedSoilSpec
    skeleton: SkeletonSpec
    drying: DryingSpec
    times: IncreasingTimes = Field(description="output times [s]: fields, damage snapshots, crack positions")
    numerics: DesiccationNumericsSpec = DesiccationNumericsSpec()


def preflight(scn: PDDesiccationScenario) -> MemoryEstimate:
    """The flow's cloud with its ghost layers and the mechanics' (the layer and its base), their
    bonds, the flow's sparse solves, and the damage fields kept for the figures."""
    lay = scn.layer
    layers = int(math.ceil(2.0 * lay.horizon_factor - 1e-9))
    flow_points = grid_with_layers_size([lay.length, lay.thickness], lay.spacing, (layers,) * 4)
    cells_along = int(round(lay.length / lay.spacing))
    mech_points = cells_along * (int(round(lay.thickness / lay.spacing)) + int(math.ceil(lay.horizon_factor)))
    per_point = bonds_per_lattice_point(lay.horizon_factor, 2)
    return sized("layer.spacing", pd_point=flow_points + mech_points, pd_bond=(flow_points + mech_points) * per_point,
                 pd_flow_bond=flow_points * per_point, pd_implicit_bond=flow_points * per_point / 10,
                 value=8 * mech_points * 5 * (len(scn.times) + 1))


def build(scn: PDDesiccationScenario):
    """The drying layer of the scenario (:func:`poromech.peridynamics.desiccation.drying_layer`)."""
    lay, sk = scn.layer, scn.skeleton
    dr = scn.drying
    return drying_layer(lay.length, lay.thickness, lay.spacing, scn.soil.build(), dr.evaporation_rate, sk.young_modulus,
                        sk.poisson_ratio, sk.fracture_energy, lay.horizon_factor, sk.stabilization, dr.strength_scatter,
                        dr.seed)


def run(scenario: PDDesiccationScenario, writer: ResultWriter, progress: Progress) -> dict:
    """Dries the layer to the last output time; writes the drying curve, the cracks, the damage
    figures and the fields; returns the key figures."""
    from ..plots.peridynamics import desiccation_damage, desiccation_drying

    layer = build(scenario)
    num = scenario.numerics
    times = sorted(scenario.times)
    positions = layer.problem.model.cloud.positions
    threshold = num.crack_threshold
    crack_rows: dict[str, list] = {"time_s": [], "x_m": []}

    with progress.task("PD desiccation", total=times[-1]) as advance:
        last = [0.0]

        def step(t, record):
            advance(t - last[0], f"t = {t:.4g} s, S_r = {record.mean_saturation[-1]:.3f}, "
                                 f"{record.surface_cracks[-1]} cracks")
            last[0] = t

        def at_output(t, record):
            damage, suction, u = record.frames[-1][1:]
            saturation = layer.soil.saturation(suction)
            writer.field_frame(t, positions, [("vertex", np.arange(len(positions))[:, None])],
                               {"damage": damage, "suction_Pa": suction, "saturation": np.where(layer.base, np.nan, saturation),
                                "displacement_m": np.column_stack([u, np.zeros(len(u))])})
            for x in layer.surface_cracks(threshold):
                crack_rows["time_s"].append(t)
                crack_rows["x_m"].append(float(x))

        record = dry(layer, times, num.time_step_start, num.growth, num.time_step_max, num.tolerance, step,
                     at_output=at_output, crack_threshold=threshold, breaks_per_pass=num.breaks_per_pass)
    writer.csv("drying.csv", {"time_s": record.times, "mean_suction_Pa": record.mean_suction,
                              "mean_saturation": record.mean_saturation, "water_content": record.water_content,
                              "broken_pairs": record.broken_pairs, "surface_cracks": record.surface_cracks})
    writer.csv("cracks.csv", crack_rows)
    writer.figure("figures/damage.png", desiccation_damage(positions, record.frames, scenario.title))
    writer.figure("figures/drying.png", desiccation_drying(record, scenario.title))
    first = record.first_crack()
    count = record.surface_cracks[-1]
    figures = {"crack_count": count, "steps": len(record.times), "points": int(positions.shape[0]),
               "broken_pairs": record.broken_pairs[-1], "final_saturation": record.mean_saturation[-1]}
    if first is not None:
        figures.update(first_crack_time_s=record.times[first], saturation_at_first_crack=record.mean_saturation[first],
                       water_content_at_first_crack=record.water_content[first],
                       mean_suction_at_first_crack_Pa=record.mean_suction[first])
    if count:
        spacing = scenario.layer.length / count
        figures.update(crack_spacing_m=spacing, spacing_over_thickness=spacing / scenario.layer.thickness)
    return figures
