"""How each case of ``kind = "problem"`` runs (:mod:`poromech.scenarios.problem`): the
peridynamic load stepping, the explicit material point stepping, and the summary of a case,
with the curves, frames and checkpoints each writes. The coupled runs with pore water are in
:mod:`poromech.scenarios.problem_seepage`. Units SI; forces [N] per the plane-strain thickness
in 2-D."""

from __future__ import annotations

import time

import numpy as np

from ..conditions import problem as cp
from ..errors import SolverError
from ..stepping import Checkpoint, CutOnFailure, RecordCurve, ShowProgress, WholeSteps, WriteFrames, every_stop, integrate
from ..stepping.loop import Callback


def plate_length(problem: cp.ProblemDefinition, plate: cp.RigidPlate, thickness: float | None) -> float:
    """The contact length (2-D, times the thickness: an area) or area of a plate [m^2]."""
    cloud = next(b.body.cloud for b in problem.bodies if b.name == plate.body)
    span = np.ptp(cloud.positions, axis=0) + cloud.spacing
    across = [span[a] for a in range(cloud.dim) if a != plate.axis]
    return float(np.prod(across)) * (thickness if cloud.dim == 2 else 1.0)


def frame_stops(scn):
    """When a case writes its VTU frames: ``output.frames`` over the run, and the last stop."""
    return every_stop(max(scn.loading.steps // scn.output.frames, 1), last=scn.loading.steps)


def forces_line(row):
    """The progress bar's line: every plate force of the curve's ``row(run)``, in kN."""
    return lambda run: "  ".join(f"{k.removesuffix('_N')} {v / 1e3:.2f} kN" for k, v in row(run).items() if k.endswith("force_N"))


def plate_names(problem: cp.ProblemDefinition) -> list[str]:
    """The rigid bodies that plate conditions move, in condition order."""
    return [p.body for p in problem.of_type(cp.RigidPlate)]


def run_pd(scn, problem, writer, progress, label, resume) -> dict:
    """One case by correspondence peridynamics: load steps by ADR or Newton-Krylov
    (``numerics.solver``; a plate's force control around it under load control), cut on failure."""
    from ..peridynamics.setup import ProblemLoading, assemble
    from .problem import initial_stress

    dis, num = scn.discretization, scn.numerics
    started = time.perf_counter()
    setup = assemble(problem, dis.horizon_factor * dis.spacing, num.stabilization, num.influence, num.stabilization_scaling,
                     initial_stress(scn))
    solver = num.build_solver(setup.problem)
    loading = ProblemLoading(setup, solver, scn.loading.duration, scn.loading.steps)
    reactions = {name: setup.mask(name) for name in problem.reactions}
    series = label or "single"
    points = np.column_stack([setup.model.cloud.positions[setup.real], np.zeros(setup.size)])[:, :3]
    cells = [("vertex", np.arange(setup.size)[:, None])]

    def row(run) -> dict:
        st = run.state
        values = {"step": st.stop, "time_s": st.load}
        for plate, mask in setup.plates:
            values[f"{plate.body}_displacement_m"] = float(np.mean(st.u[mask, plate.axis]))
            values[f"{plate.body}_force_N"] = setup.plate_force(st.force, plate, mask)
        for name, mask in reactions.items():
            for a, value in enumerate(setup.problem.reaction(st.force, mask)):
                values[f"{name}_reaction_{'xyz'[a]}_N"] = float(value)
        values["iterations"] = st.iterations
        return values

    def frame(run) -> None:
        st = run.state
        writer.field_frame(st.load, points, cells, setup.fields(st.u, st.stress, st.material), series=series)

    curve = RecordCurve("curve", row, initial=row)
    control = CutOnFailure(num.max_cuts)
    frames = WriteFrames(writer, frame, frame_stops(scn), series=[series])
    last = _LastState()
    callbacks = [curve, frames, last]
    checkpoint = Checkpoint.for_case(writer, label, scn.output.checkpoint_every, control, callbacks, keep_final=True)
    info = forces_line(row)
    callbacks += [checkpoint, ShowProgress(progress, f"PD problem {label}".strip(), info, every_step=True)]
    limit = None
    try:
        st = integrate(loading, control, callbacks, resume_from=checkpoint if resume else None).state
    except SolverError as exc:  # under load control, the step beyond the limit load: the run's answer
        if loading.control is None or not loading.control.at_limit or last.run is None:
            raise
        st, limit = last.run.state, str(exc)
        frame(last.run)
    fields = setup.fields(st.u, st.stress, st.material)
    ground = setup.deformable[setup.real]  # the contours leave out the rigid bodies' fictitious layers
    xy = (setup.model.cloud.positions[setup.real] + st.u[setup.real])[ground, :2]
    fields = {k: v[ground] for k, v in fields.items()}
    case = case_summary(scn, problem, label, curve.table(), xy, fields, setup.size, time.perf_counter() - started)
    if limit is not None:
        case["summary"]["load_control_stopped"] = True
        case["summary"]["stop_note"] = (f"the load-controlled plate carried no more than the load at t = {st.load:.6g} s "
                                        f"(the curve's last row): {limit}")
    return case


class _LastState(Callback):
    """Keeps the last accepted step's run (a load-controlled run that ends at the limit load
    reports it)."""

    def __init__(self) -> None:
        self.run = None

    def step(self, run) -> None:
        self.run = run


def run_mpm(scn, problem, writer, progress, label, resume) -> dict:
    """One case by the explicit material point method, recorded in ``loading.steps`` chunks."""
    from ..mpm.output import point_fields
    from ..mpm.setup import Plunged, assemble, problem_stepping

    dis = scn.discretization
    started = time.perf_counter()
    setup = assemble(problem, dis.spacing, dis.points_per_cell, dis.padding, damping=scn.mpm.damping)
    model = setup.model
    dt = scn.mpm.apply(model)
    stepping = problem_stepping(setup, dt, scn.loading.duration, scn.loading.steps)
    series = label or "single"

    def row(run) -> dict:
        values = {"step": run.state.stop, "time_s": model.time}
        report = run.state.report
        for k, (plate, q, _) in enumerate(setup.plates):
            values[f"{plate.body}_displacement_m"] = setup.plate_displacement(k)
            values[f"{plate.body}_force_N"] = float(report.reaction[q, plate.axis]) if report is not None else 0.0
        return values

    def frame(run) -> None:
        s = model.solid
        writer.field_frame(model.time, s.position, [("vertex", np.arange(s.size)[:, None])], point_fields(model), series=series)

    curve = RecordCurve("curve", row, initial=row)
    control = WholeSteps()
    frames = WriteFrames(writer, frame, frame_stops(scn), series=[series])
    callbacks = [curve, frames]
    checkpoint = Checkpoint.for_case(writer, label, scn.output.checkpoint_every, control, callbacks, keep_final=True)
    info = forces_line(row)
    callbacks += [checkpoint, ShowProgress(progress, f"MPM problem {label}".strip(), info)]
    limit = None
    try:
        integrate(stepping, control, callbacks, resume_from=checkpoint if resume else None)
    except Plunged as exc:  # under load control, the ground's limit load: the run's answer
        limit = str(exc)
        frame(None)
    fields = point_fields(model)
    case = case_summary(scn, problem, label, curve.table(), model.solid.position[:, :2].copy(), fields, model.solid.size,
                 time.perf_counter() - started)
    if limit is not None:
        case["summary"]["load_control_stopped"] = True
        case["summary"]["stop_note"] = f"{limit} (the curve's last row is the last record before)"
    return case


def case_summary(scn, problem, label, table, xy, fields, points, wall) -> dict:
    """A case's result: its curve ``table``, the deformed positions ``xy`` and plastic shear
    strain of its contours, and its summary (the plates' peak, late-mean and capacity
    pressures, ``points``, ``wall_time_s`` [s])."""
    summary = {"case": label or "single", "points": int(points), "wall_time_s": wall}
    for plate in problem.of_type(cp.RigidPlate):
        force = table[f"{plate.body}_force_N"]
        area = plate_length(problem, plate, scn.discretization.thickness)
        peak = int(np.argmax(np.abs(force)))
        summary[f"peak_{plate.body}_force_N"] = float(force[peak])
        summary[f"peak_{plate.body}_pressure_Pa"] = float(abs(force[peak]) / area)
        summary[f"{plate.body}_displacement_at_peak_m"] = float(table[f"{plate.body}_displacement_m"][peak])
        # pushed into a perfectly plastic body the force plateaus; an explicit method's oscillates about
        # the plateau, so that its peak overstates the limit and the mean of the last quarter does not
        late = table["time_s"] >= 0.75 * float(table["time_s"][-1])
        summary[f"late_mean_{plate.body}_pressure_Pa"] = float(np.mean(np.abs(force[late])) / area)
        reach = scn.output.capacity_displacement
        if reach is not None:
            moved = np.abs(table[f"{plate.body}_displacement_m"])
            key = f"{plate.body}_pressure_at_capacity_displacement_Pa"
            if moved[-1] >= reach and np.all(np.diff(moved) >= 0):
                summary[key] = float(np.interp(reach, moved, np.abs(force)) / area)
            else:
                summary[key] = None
                summary[f"{key}_note"] = (f"the plate moved {moved.max():.4g} m, not output.capacity_displacement = "
                                          f"{reach:g} m, or not monotonically")
    return {"label": label, "curve": table, "xy": xy, "plastic_shear_strain": fields["plastic_shear_strain"], "summary": summary}
