"""Output of a material point model: the solid points' fields for VTU frames (stress tension
positive, pore pressure compression positive) and the frames themselves."""

from __future__ import annotations

import math

import numpy as np

from ..io.results import ResultWriter
from ..materials.composite import CompositeLaw
from ..materials.tensors import mean_stress_and_q
from .solver import MPMModel


def point_fields(model: MPMModel) -> dict[str, np.ndarray]:
    """Fields of the solid points for VTU output (stress tension positive, p compression positive;
    ``material``, each point's index into a composite law's materials)."""
    s = model.solid
    stress = s.stress
    mean, q = mean_stress_and_q(stress)
    fields = {
        "displacement_m": s.position - s.reference_position,
        "velocity_m_per_s": s.velocity,
        "effective_stress_xx_Pa": stress[:, 0],
        "effective_stress_yy_Pa": stress[:, 1],
        "effective_stress_xy_Pa": stress[:, 5] / math.sqrt(2.0),
        "mean_effective_stress_Pa": mean,
        "deviatoric_stress_q_Pa": q,
        "volume_m3": s.volume,
    }
    fields["plastic_shear_strain"] = model.law.report(s.state, "plastic_shear_strain")  # zero for an elastic law
    if model.law.reports("decohesion"):
        fields["decohesion"] = model.law.report(s.state, "decohesion")
    if isinstance(model.law, CompositeLaw):
        fields["material"] = model.law.material_of(s.state).astype(float)
    jumps = model.discontinuity_jumps()
    if jumps is not None:
        fields["discontinuity_jump_m"] = jumps
    if model.two_phase:
        fields["pore_pressure_Pa"] = s.pressure
        fields["porosity"] = s.porosity
    return fields


def write_frame(writer: ResultWriter, model: MPMModel, series: str) -> None:
    """One VTU frame of the solid points (and of the fluid points, series ``SERIES_fluid``)."""
    n = model.solid.size
    cells = [("vertex", np.arange(n)[:, None])]
    writer.field_frame(model.time, model.solid.position, cells, point_fields(model), series=series)
    if model.fluid_points is not None:
        f = model.fluid_points
        writer.field_frame(model.time, f.position, [("vertex", np.arange(len(f.mass))[:, None])],
                           {"velocity_m_per_s": f.velocity, "mass_kg": f.mass}, series=f"{series}_fluid")
