"""``kind = "problem"`` with a ``[pore_fluid]``: the bodies' pore water flows and loads the
skeleton, solved by coupled peridynamics (:mod:`poromech.peridynamics.seepage`) in equal
backward-Euler time steps from the undrained response at t = 0; saturated, or with
``[pore_fluid.retention]`` unsaturated (passive air) from ``initial_suction``.

Files as the mechanical problem's, and: the VTU frames carry ``pore_pressure_Pa``; per region of
``output.pressures`` the curve has ``REGION_pore_pressure_Pa`` (the mean over its points),
drawn in ``figures/pore_pressure.png``; the plates' displacements against time in
``figures/settlement.png``; the summary adds ``final_REGION_pore_pressure_Pa``. Plate forces and region reactions are the
supports' forces on the skeleton and the pore water together (the total stress). Units SI; pore
pressure positive in compression.
"""

from __future__ import annotations

import time

import numpy as np

from pydantic import Field, model_validator

from ..conditions import flow as cf
from ..peridynamics.poroelastic import CoupledStep
from ..stepping import Checkpoint, RecordCurve, ShowProgress, WholeSteps, WriteFrames, integrate
from .pd_consolidation import SaturatedFluidSpec
from .schema import VanGenuchtenSpec


class PoreFluidSpec(SaturatedFluidSpec):
    """The pore water of a problem: saturated, or with ``retention`` unsaturated (passive air,
    Richards' flow, Bishop's chi = S_r) from a uniform initial suction."""

    retention: VanGenuchtenSpec | None = Field(None, description="van Genuchten retention with Mualem relative "
                                               "permeability: the pore water is unsaturated")
    initial_suction: float = Field(0.0, ge=0, description="uniform initial matric suction s0, with retention [Pa]")
    split_tolerance: float = Field(1e-8, gt=0, lt=1, description="unsaturated: the fixed-stress split's relative "
                                   "pressure change at convergence [-]")

    @model_validator(mode="after")
    def _suction_needs_retention(self) -> "PoreFluidSpec":
        if self.initial_suction > 0 and self.retention is None:
            raise ValueError("initial_suction needs a [pore_fluid.retention] table")
        return self


def seepage(spec: PoreFluidSpec) -> cf.Seepage:
    """The problem's seepage of its ``[pore_fluid]`` table."""
    storage = spec.storage()
    soil = None if spec.retention is None else spec.retention.soil(spec.porosity, spec.permeability, spec.fluid_viscosity,
                                                                   storage)
    return cf.Seepage(spec.permeability, storage, spec.fluid_viscosity, spec.biot_coefficient, soil, spec.initial_suction)


def run_coupled(scn, problem, writer, progress, label, resume) -> dict:
    """One case of a problem with seepage: its curve, final fields and summary."""
    from ..peridynamics.seepage import CoupledProblemStepping, assemble_seepage
    from ..peridynamics.setup import assemble
    from .problem_runs import case_summary, forces_line, frame_stops

    dis, num = scn.discretization, scn.numerics
    started = time.perf_counter()
    setup = assemble(problem, dis.horizon_factor * dis.spacing, num.stabilization, num.influence, num.stabilization_scaling)
    fluid = scn.pore_fluid
    coupled = assemble_seepage(setup, problem.seepage, tolerance=fluid.split_tolerance)
    model, solver = setup.model, coupled.solver
    stepping = CoupledProblemStepping(coupled, scn.loading.duration, scn.loading.steps)
    reactions = {name: setup.mask(name) for name in problem.reactions}
    pressures = {name: problem.masks(name) for name in scn.output.pressures}
    series = label or "single"
    points = np.column_stack([model.cloud.positions[setup.real], np.zeros(setup.size)])[:, :3]
    cells = [("vertex", np.arange(setup.size)[:, None])]

    def row(run) -> dict:
        st = run.state
        step = CoupledStep(st.u, st.p, 0)
        values = {"step": st.stop, "time_s": st.t}
        for plate, mask in setup.plates:
            values[f"{plate.body}_displacement_m"] = float(np.mean(st.u[mask, plate.axis]))
            values[f"{plate.body}_force_N"] = float(solver.reaction(step, mask)[plate.axis])
        for name, mask in reactions.items():
            for a, value in enumerate(solver.reaction(step, mask)):
                values[f"{name}_reaction_{'xyz'[a]}_N"] = float(value)
        p = coupled.pressure(st.p)
        for name, mask in pressures.items():
            values[f"{name}_pore_pressure_Pa"] = float(np.mean(p[mask]))
        return values

    def fields(st) -> dict:
        stress = model.evaluate(st.u, setup.initial_state).stress.copy()  # effective: the law's
        out = setup.fields(st.u, stress, setup.initial_state)
        out["pore_pressure_Pa"] = coupled.pressure(st.p)
        return out

    def frame(run) -> None:
        writer.field_frame(run.state.t, points, cells, fields(run.state), series=series)

    curve = RecordCurve("curve", row, initial=row)
    control = WholeSteps()
    callbacks = [curve, WriteFrames(writer, frame, frame_stops(scn), series=[series])]
    checkpoint = Checkpoint.for_case(writer, label, scn.output.checkpoint_every, control, callbacks, keep_final=True)
    callbacks += [checkpoint, ShowProgress(progress, f"PD problem with seepage {label}".strip(), forces_line(row))]
    st = integrate(stepping, control, callbacks, resume_from=checkpoint if resume else None).state
    final = fields(st)
    ground = setup.deformable[setup.real]
    xy = (model.cloud.positions[setup.real] + st.u[setup.real])[ground, :2]
    case = case_summary(scn, problem, label, curve.table(), xy, {k: v[ground] for k, v in final.items()}, setup.size,
                 time.perf_counter() - started)
    table = curve.table()
    for name in pressures:
        case["summary"][f"final_{name}_pore_pressure_Pa"] = float(table[f"{name}_pore_pressure_Pa"][-1])
    return case
