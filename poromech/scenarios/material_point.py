"""``kind = "material-point"``: one material point along a laboratory path.

Paths are lists of stages (``[[path]]``): ``isotropic``, ``oedometric``, ``drained-triaxial``,
``undrained-triaxial`` (isochoric, incompressible constituents), ``suction`` (wetting/drying at
constant net stress) and ``table`` (any mixed stress/strain-controlled target). The axial
direction is z. An optional ``[sweep]`` repeats the run for several values of one key (e.g. three
suctions) and draws all cases in the same figures.

``material_point.csv`` columns (soil-mechanics presentation: **compression positive** for strains
and pressures, unlike the tension-positive kernels): ``case``, ``stage``, ``axial_strain``,
``volumetric_strain``, ``p_eff_Pa`` (mean effective stress), ``q_Pa``, ``p_net_Pa`` (mean net
stress), ``axial_stress_Pa`` and ``lateral_stress_Pa`` (net zz and xx), ``pore_pressure_Pa`` (excess pore water pressure of undrained stages, else 0),
``suction_Pa``, ``degree_of_saturation``, ``void_ratio``, ``specific_volume``, then the law's
internal variables: ``plastic_volumetric_strain``, ``plastic_shear_strain`` and for Cam-Clay
``preconsolidation_pressure_Pa`` and ``apparent_preconsolidation_pressure_Pa``; for
Drucker-Prager ``accumulated_plastic_strain`` and ``cohesion_Pa``.

Figures: ``q_axial_strain.png``, ``e_lnp.png``, ``stress_path.png`` (with the critical state or
failure line and the initial and final yield surfaces), and ``suction_path.png`` when suction
changes.

Key figures in summary.json, per case: ``peak_q_Pa``, ``axial_strain_at_peak``, ``final_q_Pa``,
``final_p_eff_Pa``, ``final_void_ratio``, ``final_volumetric_strain``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Field, model_validator

from ..drivers.material_point import (
    MaterialPointDriver,
    PathResult,
    PointState,
    Stage,
    drained_triaxial_stage,
    isotropic_stage,
    oedometric_stage,
    suction_stage,
    tensor_shear_to_mandel,
    undrained_triaxial_stage,
)
from ..io.results import ResultWriter
from ..materials.law import Law
from ..materials.tensors import IDENTITY
from ..progress import Progress
from ..resources import MemoryEstimate, sized
from ..studies import run_cases
from .schema import NanAllowed, StrictModel, SweepSpec, VanGenuchtenSpec, study_field
from .material_tables import CamClaySpec, MaterialSpec, build_law
from .sweep import expand_sweep, pretty_label


class IsotropicStage(StrictModel):
    """Isotropic loading to a mean net stress [Pa, compression positive]."""

    type: Literal["isotropic"]
    pressure: float = Field(gt=0, description="final isotropic net stress, compression positive [Pa]")
    steps: int = Field(100, ge=1, description="load steps")


class OedometricStage(StrictModel):
    """Oedometric (1-D) loading to an axial strain [-, compression positive]."""

    type: Literal["oedometric"]
    axial_strain: float = Field(description="axial strain added, compression positive [-]")
    steps: int = Field(200, ge=1, description="load steps")


class DrainedTriaxialStage(StrictModel):
    """Drained triaxial compression to an axial strain at constant cell pressure."""

    type: Literal["drained-triaxial"]
    axial_strain: float = Field(gt=0, description="axial strain added at constant cell pressure, compression positive [-]")
    steps: int = Field(300, ge=1, description="load steps")


class UndrainedTriaxialStage(StrictModel):
    """Undrained triaxial compression to an axial strain (no volume change)."""

    type: Literal["undrained-triaxial"]
    axial_strain: float = Field(gt=0, description="axial strain added at constant volume, compression positive [-]")
    steps: int = Field(300, ge=1, description="load steps")


class SuctionStage(StrictModel):
    """A change of matric suction [Pa] at constant net stress (wetting or drying)."""

    type: Literal["suction"]
    suction: float = Field(ge=0, description="final matric suction s = p_a - p_w [Pa]")
    steps: int = Field(100, ge=1, description="steps")


class TableStage(StrictModel):
    """Targets per Mandel-ordered component [xx, yy, zz, yz, xz, xy] (tensor shear), tension
    positive: each component is given in exactly one of ``strain`` or ``stress``, the other holding
    nan."""

    type: Literal["table"]
    strain: list[NanAllowed] = Field(min_length=6, max_length=6, description="target strains, nan where stress-controlled [-]")
    stress: list[NanAllowed] = Field(min_length=6, max_length=6, description="target net stresses, nan where strain-controlled, tension positive [Pa]")
    suction: float | None = Field(None, ge=0, description="suction at the end of the stage [Pa]")
    steps: int = Field(100, ge=1, description="steps")

    @model_validator(mode="after")
    def _one_each(self) -> "TableStage":
        for k, (e, s) in enumerate(zip(self.strain, self.stress)):
            if math.isnan(e) == math.isnan(s):
                raise ValueError(f"component {k}: give exactly one of strain[{k}] or stress[{k}] (the other nan)")
        return self


PathStage = Annotated[
    Union[IsotropicStage, OedometricStage, DrainedTriaxialStage, UndrainedTriaxialStage, SuctionStage, TableStage],
    Field(discriminator="type"),
]


class RetentionSpec(VanGenuchtenSpec):
    """The ``[hydraulics]`` table of a material: the retention curve and the Biot coefficient."""

    biot: float = Field(1.0, gt=0, le=1, description="B = 1 - K/K_s [-]")


class InitialSpec(StrictModel):
    """The initial state: confining pressure, porosity, suction and the preconsolidation pressure or
    the overconsolidation ratio."""

    confining_pressure: float = Field(gt=0, description="initial isotropic net stress, compression positive [Pa]")
    porosity: float = Field(gt=0, lt=1, description="initial porosity [-]")
    suction: float = Field(0.0, ge=0, description="initial matric suction s = p_a - p_w [Pa]")
    preconsolidation_pressure: float | None = Field(None, gt=0, description="Cam-Clay p_c (saturated), compression positive [Pa]")
    overconsolidation_ratio: float | None = Field(None, ge=1, description="Cam-Clay p_c / p'_0 (alternative to preconsolidation_pressure) [-]")

    @model_validator(mode="after")
    def _one_pc(self) -> "InitialSpec":
        if self.preconsolidation_pressure is not None and self.overconsolidation_ratio is not None:
            raise ValueError("give preconsolidation_pressure or overconsolidation_ratio, not both")
        return self


class MaterialPointScenario(StrictModel):
    """A scenario of one material point along a stress/strain path (the laws' own tests: triaxial,
    oedometer, wetting)."""

    kind: Literal["material-point"]
    title: str = Field("Material point", description="free text shown in figures")
    material: MaterialSpec
    initial: InitialSpec
    hydraulics: RetentionSpec | None = Field(None, description="retention curve; needed when suction is non-zero")
    path: list[PathStage] = Field(min_length=1, description="stages run in order")
    sweep: SweepSpec | None = study_field()

    @model_validator(mode="after")
    def _consistent(self) -> "MaterialPointScenario":
        uses_suction = self.initial.suction > 0 or any(getattr(s, "suction", None) for s in self.path)
        if uses_suction and self.hydraulics is None:
            raise ValueError("a non-zero suction needs a [hydraulics] retention curve")
        if isinstance(self.material, CamClaySpec):
            if self.initial.preconsolidation_pressure is None and self.initial.overconsolidation_ratio is None:
                raise ValueError("cam-clay needs initial.preconsolidation_pressure or initial.overconsolidation_ratio")
        if self.sweep is not None:
            expand_sweep(self)  # every case must be a valid scenario before anything runs
        return self


# -- building and running ------------------------------------------------------------------
def _stage_builder(spec, index: int):
    if isinstance(spec, IsotropicStage):
        return lambda pt: isotropic_stage(spec.pressure, spec.steps)
    if isinstance(spec, OedometricStage):
        return lambda pt: oedometric_stage(pt.strain, spec.axial_strain, spec.steps)
    if isinstance(spec, DrainedTriaxialStage):
        return lambda pt: drained_triaxial_stage(pt, spec.axial_strain, spec.steps)
    if isinstance(spec, UndrainedTriaxialStage):
        return lambda pt: undrained_triaxial_stage(pt.strain, spec.axial_strain, spec.steps)
    if isinstance(spec, SuctionStage):
        return lambda pt: suction_stage(pt, spec.suction, spec.steps)
    strain = np.array(spec.strain, dtype=float)
    stress = np.array(spec.stress, dtype=float)
    control = ~np.isnan(stress)
    target = np.where(control, tensor_shear_to_mandel(np.nan_to_num(stress)), tensor_shear_to_mandel(np.nan_to_num(strain)))
    return Stage(spec.steps, target, control, suction=spec.suction, label=f"table {index + 1}")


@dataclass(frozen=True)
class InitialMaterial:
    """A law in its initial state: isotropic net stress, constant suction, passive air."""

    law: Law
    driver: MaterialPointDriver
    start: PointState  # strain (elastic, reaching the initial stress) and state
    specific_volume: float
    saturation: float
    biot: float


def initial_material(material, initial: InitialSpec, hydraulics: RetentionSpec | None) -> InitialMaterial:
    """Build the law and its initial state (shared by every kind that starts from [initial]):
    effective stress -(confining + B S_r s) 1 (seed 000 Eq. 156 with p_a = 0), p_c from the
    preconsolidation pressure or the OCR."""
    retention = None
    saturation = 1.0
    if hydraulics is not None:
        retention = hydraulics.curve()
        saturation = float(retention.saturation(initial.suction))
    biot = hydraulics.biot if hydraulics else 1.0
    p_eff0 = -(initial.confining_pressure + biot * saturation * initial.suction)
    if initial.preconsolidation_pressure is not None:
        p_c0 = -initial.preconsolidation_pressure
    else:
        p_c0 = (initial.overconsolidation_ratio or 1.0) * p_eff0
    v0 = 1.0 / (1.0 - initial.porosity)
    law = build_law(material, initial_specific_volume=v0, initial_mean_stress=p_eff0,
                    preconsolidation_pressure=p_c0, suction=initial.suction, saturation=saturation)
    driver = MaterialPointDriver(law, retention, biot)
    start = driver.initial_point(p_eff0 * IDENTITY, law.initial_state, initial.suction)
    return InitialMaterial(law, driver, start, v0, saturation, biot)


def _setup(scenario: MaterialPointScenario):
    init = initial_material(scenario.material, scenario.initial, scenario.hydraulics)
    return init.law, init.driver, init.start, init.specific_volume


def run_case(scenario: MaterialPointScenario, progress: Progress, case: str = ""):
    """One case: the law, its initial state and the driver along the path; returns the path's table."""
    law, driver, start, v0 = _setup(scenario)
    stages = [_stage_builder(spec, i) for i, spec in enumerate(scenario.path)]
    total = sum(spec.steps for spec in scenario.path)
    with progress.task(f"material point {case}".strip(), total=total) as advance:
        result: PathResult = driver.run(start, stages, progress=advance, steps=total)
    undrained = [i for i, spec in enumerate(scenario.path) if isinstance(spec, UndrainedTriaxialStage)]
    return law, result.soil_mechanics_table(law, v0, undrained, case)


def preflight(scn: MaterialPointScenario) -> MemoryEstimate:
    """Every case's initial state can be built; the tables of all cases (about 40 columns a step)."""
    rows = 0
    for label, case in expand_sweep(scn):
        try:
            _setup(case)
        except ValueError as exc:
            raise ValueError(f"{label + ': ' if label else ''}{exc}") from None
        rows += sum(stage.steps for stage in case.path) + 1
    return sized("path[].steps", value=40 * rows)


def _material_point_case(label: str, variant: MaterialPointScenario, progress: Progress):
    return (label, variant, *run_case(variant, progress, label))


def run(scenario: MaterialPointScenario, writer: ResultWriter, progress: Progress) -> dict:
    """Runs the cases, writes their curves and the figures (q against strain, e-ln p', stress paths);
    returns the summary."""
    from ..plots import material_point as plots

    cases = run_cases(expand_sweep(scenario), _material_point_case, progress)

    merged = {key: np.concatenate([c[3][key] for c in cases]) for key in cases[0][3]}
    if not any(label for label, *_ in cases):
        merged.pop("case")
    writer.csv("material_point.csv", merged)

    yield_curves = [plots.yield_curve(variant.material, law, cols) for _, variant, law, cols in cases]
    curves = [(pretty_label(label), cols) for label, _, _, cols in cases]
    writer.figure("figures/q_axial_strain.png", plots.q_axial_strain(curves, scenario.title))
    writer.figure("figures/e_lnp.png", plots.e_lnp(curves, scenario.title))
    writer.figure("figures/stress_path.png", plots.stress_path(curves, yield_curves, scenario.title))
    if any(np.ptp(cols["suction_Pa"]) > 0 for _, cols in curves):
        writer.figure("figures/suction_path.png", plots.suction_path(curves, scenario.title))

    summary_cases = []
    for label, _, _, cols in cases:
        peak = int(np.argmax(cols["q_Pa"]))
        summary_cases.append({
            "case": label or "single",
            "peak_q_Pa": float(cols["q_Pa"][peak]),
            "axial_strain_at_peak": float(cols["axial_strain"][peak]),
            "final_q_Pa": float(cols["q_Pa"][-1]),
            "final_p_eff_Pa": float(cols["p_eff_Pa"][-1]),
            "final_void_ratio": float(cols["void_ratio"][-1]),
            "final_volumetric_strain": float(cols["volumetric_strain"][-1]),
        })
    figures: dict = {"material_model": scenario.material.model, "steps": int(len(merged["q_Pa"]))}
    if len(summary_cases) == 1:
        figures.update({k: v for k, v in summary_cases[0].items() if k != "case"})
    else:
        figures["cases"] = summary_cases
    return figures

