"""Load control of a rigid plate on a peridynamic body: the plate's points move together along
one axis, by the displacement for which the force they exert on the body equals a target
(:class:`ForceControl` around the quasi-static solver; :class:`CoupledForceControl` around a
linear consolidation step).

The plate is part of the :class:`~poromech.peridynamics.solvers.Problem`: its points are
constrained along ``axis`` with ``rate = 1`` there, so that the problem's load parameter is the
plate's displacement ``d`` [m] (constrained in the other directions too for a rough plate, free
for a frictionless one). :class:`ForceControl` finds ``d`` by secant iterations on the reaction
``R(d)``, each an equilibrium solve of the displacement-controlled problem (adaptive dynamic
relaxation from the previous iterate's displacements), so that every law and every guard of
the quasi-static solver applies unchanged. A linear body needs one correction after the first
solve; a yielding one a few more, with the secant stiffness carried to the next load step.
Forces [N] (per the plane-strain thickness in 2-D), positive along ``+axis``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .poroelastic import CoupledStep, PoroelasticSolver
from .solvers import LoadStepSolver, StepResult

_LIMIT_STIFFNESS = 1e-3  # a secant stiffness below this fraction of the first one: the limit load


@dataclass
class ForceControl:
    """A rigid plate under load control: ``plate`` (N,) bool marks its points in ``solver``'s
    problem, which must constrain them along ``axis`` with unit rate. :meth:`solve` returns the
    equilibrium whose plate reaction (the force the plate exerts on the body along ``axis``)
    matches the target to ``tolerance`` of its magnitude."""

    solver: LoadStepSolver
    plate: np.ndarray
    axis: int
    tolerance: float = 1e-4
    max_iterations: int = 25
    stiffness: float | None = None  # secant dR/dd [N/m], kept between load steps
    displacement: float = 0.0  # the plate's displacement at the last converged solve [m]
    iterations: int = 0  # equilibrium solves of the last call
    history: list[tuple[float, float]] = field(default_factory=list)  # (d, R) of the last call
    at_limit: bool = False  # the last call stopped because the reaction no longer grew: the limit load
    _initial_stiffness: float = field(default=0.0, repr=False)

    def __post_init__(self) -> None:
        prob = self.problem
        plate = np.asarray(self.plate, dtype=bool)
        if plate.shape != (prob.model.size,) or not plate.any():
            raise ValueError("the plate needs a non-empty mask over the body's points")
        if not (np.all(prob.constrained[plate, self.axis]) and np.allclose(prob.rate[plate, self.axis], 1.0)):
            raise ValueError("the plate's points must be constrained along its axis with rate 1 (the load is its displacement)")
        self.plate = plate

    @property
    def problem(self):
        """The displacement-controlled problem the plate belongs to."""
        return self.solver.problem

    def checkpoint_arrays(self) -> dict:
        """The inner solver's (saved in checkpoints by the loading)."""
        return self.solver.checkpoint_arrays()

    def restore_arrays(self, arrays) -> None:
        """The inner solver's, from a checkpoint."""
        self.solver.restore_arrays(arrays)

    def bonds_changed(self, state: np.ndarray, u: np.ndarray) -> None:
        """Passed on to the inner solver."""
        self.solver.bonds_changed(state, u)

    def reaction(self, result: StepResult) -> float:
        """The force the plate exerts on the body along its axis [N]."""
        return float(self.problem.reaction(result.force, self.plate)[self.axis])

    def solve(self, u_guess: np.ndarray, state: np.ndarray, force: float, where: str = "") -> StepResult:
        """Equilibrium with the plate's reaction at ``force`` [N] from the committed ``state``;
        ``converged`` is False when the equilibrium solves or the secant iterations do not
        converge (the caller cuts the step), e.g. beyond the body's limit load."""
        self.history = []
        self.at_limit = False
        d = float(np.mean(u_guess[self.plate, self.axis]))  # the guess's plate displacement (extrapolated by the loading)
        result = self.solver.solve(u_guess, state, d, where)
        reaction = self.reaction(result)
        self.history.append((d, reaction))
        scale = max(abs(force), 1e-30)
        for k in range(1, self.max_iterations + 1):
            self.iterations = k
            if not result.converged:
                return result
            if abs(reaction - force) <= self.tolerance * scale:
                self.displacement = d
                return result
            if self.stiffness is None or not np.isfinite(self.stiffness) or self.stiffness <= 0.0:
                self.stiffness = self._probe_stiffness(result, state, d, reaction, where)
                self._initial_stiffness = self._initial_stiffness or self.stiffness
            if not self.stiffness > _LIMIT_STIFFNESS * self._initial_stiffness:
                self.at_limit = True  # the reaction no longer grows with the displacement: the body's limit load
                break
            # at most 1 % of the body's extent per iteration, so that a near-limit secant cannot throw the plate off
            largest = 0.01 * self._extent()
            d_next = d + float(np.clip((force - reaction) / self.stiffness, -largest, largest))
            next_result = self.solver.solve(result.u, state, d_next, where)
            next_reaction = self.reaction(next_result)
            self.history.append((d_next, next_reaction))
            if d_next != d and next_reaction != reaction:
                self.stiffness = (next_reaction - reaction) / (d_next - d)
            d, result, reaction = d_next, next_result, next_reaction
        result.converged = False
        return result

    def _extent(self) -> float:
        """The body's extent along the plate's axis [m]."""
        return float(np.ptp(self.problem.model.cloud.positions[:, self.axis]))

    def _probe_stiffness(self, result: StepResult, state: np.ndarray, d: float, reaction: float, where: str) -> float:
        """dR/dd from a small extra displacement of the plate (the first step only)."""
        step = 1e-4 * self._extent()
        probe = self.solver.solve(result.u, state, d - step, where)
        return (self.reaction(probe) - reaction) / -step


@dataclass
class CoupledForceControl:
    """A rigid plate under load control in linear consolidation
    (:class:`~poromech.peridynamics.poroelastic.PoroelasticSolver`, monolithic): its step is
    affine in the load factor (the plate's prescribed displacement scales with it), so two steps
    from the same state, at the last factor and one more, give the factor whose plate reaction
    (along ``axis``, total: skeleton and pore pressure) is the target, and the step at it is
    their linear combination; ``load`` is that factor after each step."""

    solver: PoroelasticSolver
    plate: np.ndarray
    axis: int
    load: float = 0.0

    def reaction(self, step: CoupledStep) -> float:
        """The force the plate exerts on the body along its axis [N]."""
        return float(self.solver.reaction(step, self.plate)[self.axis])

    def step(self, u: np.ndarray, p: np.ndarray, dt: float, force: float) -> CoupledStep:
        """(u, p) at t + dt (dt = 0: undrained) with the plate's reaction at ``force`` [N]."""
        a, b = self.load, self.load + 1.0
        at_a, at_b = self.solver.step(u, p, dt, a), self.solver.step(u, p, dt, b)
        r_a, r_b = self.reaction(at_a), self.reaction(at_b)
        if not abs(r_b - r_a) > 0:
            raise ValueError("the plate's reaction does not change with its displacement: is it constrained along its axis?")
        theta = (force - r_a) / (r_b - r_a)
        self.load = a + theta * (b - a)
        return CoupledStep(at_a.u + theta * (at_b.u - at_a.u), at_a.p + theta * (at_b.p - at_a.p), 2)
