"""Quasi-static load stepping of a peridynamic body, as an integrator of the stepping loop
(:mod:`poromech.stepping`): each load step is solved by adaptive dynamic relaxation
(:class:`poromech.peridynamics.solvers.QuasiStaticSolver`) or Newton-Krylov
(:class:`poromech.peridynamics.newton.NewtonSolver`), or, coupled, by the fixed-stress split
around either (:class:`poromech.peridynamics.coupling.FixedStressSplit`) with the flow
advanced over the step's time ``increment / load_rate``.

The load is the parameter of :class:`~poromech.peridynamics.solvers.Problem` (prescribed
displacements ``base + load * rate``, e.g. a platen displacement [m]); it grows by
``final_load / steps`` per stop. A step that does not converge is reported to the control
(:class:`poromech.stepping.CutOnFailure` halves it).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
import numpy as np

from ..stepping.loop import Integrator, Trial
from .coupling import FixedStressSplit
from .solvers import LoadStepSolver, Problem


@dataclass
class LoadingState:
    """A committed load step: ``stop`` load steps done, at ``load``; the displacement ``u`` [m]
    and that of the step before (for the next guess), the material state; the stress [Pa],
    force density [N/m^3] and deformation gradient of the last solve; coupled, the pressure
    state [Pa] and the committed volumetric strain."""

    stop: int
    load: float
    u: np.ndarray
    u_prev: np.ndarray
    material: np.ndarray
    stress: np.ndarray | None = None
    force: np.ndarray | None = None
    deformation_gradient: np.ndarray | None = None
    iterations: int = 0  # the solver's iterations (ADR or Newton) of the last step
    total_iterations: int = 0
    pressure: np.ndarray | None = None
    volumetric_strain: np.ndarray | None = None
    split_iterations: int = 0


_TRANSIENT = ("stress", "force", "deformation_gradient")  # recomputed by the next solve, not checkpointed


def extrapolated(u: np.ndarray, u_before: np.ndarray, previous_step: float, step: float) -> np.ndarray:
    """The guess [m] for a load step of ``step`` beyond the equilibrium ``u``: the straight line
    through ``u_before`` and ``u``, which lay ``previous_step`` apart (a copy of ``u`` while
    there is no step before, ``previous_step = 0``)."""
    return u + (u - u_before) * (step / previous_step) if previous_step > 0 else u.copy()


class EqualSteps:
    """Stops at whole multiples of ``increment`` of a :class:`LoadingState`'s ``load`` (a load
    or a time): the part of the stepping protocol the quasi-static integrators share."""

    increment: float

    def target(self, state: LoadingState) -> float:
        """The load (or time) at the end of the step after ``state``."""
        return (state.stop + 1) * self.increment

    def remaining(self, state: LoadingState) -> float:
        """What is left to the next stop."""
        return self.target(state) - state.load

    def guess(self, state: LoadingState, size: float) -> np.ndarray:
        """The displacement guess [m] for a step of ``size`` after ``state``
        (:func:`extrapolated`, the steps before taken as whole increments)."""
        return extrapolated(state.u, state.u_prev, self.increment if state.stop > 0 else 0.0, size)


class QuasiStaticLoading(EqualSteps, Integrator[LoadingState]):
    """``steps`` load steps to ``final_load`` of ``problem`` from ``initial_state`` (material
    state per point); ``split`` (with ``initial_pressure`` and ``load_rate`` [load units per
    s]) couples the flow. With the specimen's ``length`` [m] messages name a step by its axial
    strain (load / length)."""

    def __init__(self, problem: Problem, solver: LoadStepSolver, initial_state: np.ndarray, final_load: float,
                 steps: int, split: FixedStressSplit | None = None, initial_pressure: np.ndarray | None = None,
                 load_rate: float | None = None, length: float | None = None) -> None:
        if split is not None and (initial_pressure is None or not load_rate):
            raise ValueError("a coupled loading needs the initial pressure and a positive load rate")
        self.problem, self.solver, self.split = problem, solver, split
        self.initial_state, self.initial_pressure = initial_state, initial_pressure
        self.final_load, self.stops, self.load_rate = final_load, steps, load_rate
        self.increment = final_load / steps
        self.length = length

    def init(self) -> LoadingState:
        prob = self.problem
        u = np.zeros((prob.model.size, prob.model.dim))
        material = self.initial_state.copy()
        ev = prob.model.evaluate(u, material, prob.pore_shift)
        coupled = self.split is not None
        return LoadingState(0, 0.0, u, u.copy(), material, ev.stress, ev.force, ev.deformation_gradient,
                            pressure=self.initial_pressure if coupled else None,
                            volumetric_strain=np.zeros(prob.model.size) if coupled else None)

    def attempt(self, state: LoadingState, size: float) -> Trial[LoadingState]:
        trial = state.load + size
        guess = self.guess(state, size)
        where = f"load step {state.stop + 1} of {self.stops} " + (
            f"(axial strain {trial / self.length:.4%})" if self.length else f"(load {trial:.6g})")
        flow_step = None
        if self.split is not None:
            res, flow_step = self.split.solve(self.solver, self.problem, guess, state.material, trial, where,
                                              state.pressure, state.volumetric_strain, size / self.load_rate)
        else:
            res = self.solver.solve(guess, state.material, trial, where)
        if not res.converged:
            worst = self.problem.model.cloud.positions[res.worst_point]
            return Trial(state, False, f"{where} did not converge in {res.iterations} iterations after {{cuts}} cuts "
                                       f"(residual {res.residual:.2e} of the reactions; worst point at x = {np.round(worst, 5)} m)")
        target = self.target(state)
        reached = abs(trial - target) <= 1e-12 * abs(self.final_load)  # a load may be negative (a force along -axis)
        new = LoadingState(state.stop + 1 if reached else state.stop, target if reached else trial, res.u, state.u, res.state,
                           res.stress, res.force, res.deformation_gradient, res.iterations,
                           state.total_iterations + res.iterations)
        if flow_step is not None:
            new.pressure, new.volumetric_strain, new.split_iterations = flow_step
        return Trial(new)

    def arrays(self, state: LoadingState) -> dict:
        out = {f.name: getattr(state, f.name) for f in fields(state) if f.name not in _TRANSIENT}
        out = {k: v for k, v in out.items() if v is not None}
        out.update(self.solver.checkpoint_arrays())
        return out

    def restore(self, arrays) -> LoadingState:
        self.solver.restore_arrays(arrays)
        get = lambda k: arrays[k] if k in arrays else None  # noqa: E731
        return LoadingState(int(arrays["stop"]), float(arrays["load"]), arrays["u"], arrays["u_prev"], arrays["material"],
                            iterations=int(arrays["iterations"]), total_iterations=int(arrays["total_iterations"]),
                            pressure=get("pressure"), volumetric_strain=get("volumetric_strain"),
                            split_iterations=int(arrays["split_iterations"]))
