"""A problem with seepage (:class:`~poromech.conditions.flow.Seepage`) as a coupled Biot
problem of correspondence peridynamics, stepped in time by :class:`CoupledProblemStepping`.

The skeleton is the assembled mechanical problem (:func:`poromech.peridynamics.setup.assemble`)
and must be linear elastic: the monolithic backward-Euler solver of
:mod:`poromech.peridynamics.poroelastic` factorises the linearised system once per step size.
The flow lives on the same points and, beyond each drained face, on a layer of the flow's own.
How each condition of the pore water becomes peridynamics:

* a symmetry plane mirrors the pressure (no flux across it): the mechanics' mirror ghosts are
  the flow's too; a symmetry plane that is also drained (a drained roller support) is an
  anti-mirror for the flow;
* :class:`~poromech.conditions.flow.Drained`: the flow's body reaches two horizons beyond the
  face (:func:`~poromech.peridynamics.flow.flow_body_beyond`) and those points are anti-mirror
  ghosts, ``p_ghost = 2 p_b - p_partner``, so that the pressure is ``p_b`` on the plane and the
  points next to the face have complete flow families; the skeleton never sees them;
* :class:`~poromech.conditions.flow.PorePressure`: the region's points hold the value;
* :class:`~poromech.conditions.flow.Flux`: a uniform source ``q / spacing`` [1/s] in the
  region's points (the face's layer, one spacing thick), so that the layer takes in ``q`` times
  the face's area;
* rigid bodies (plates, footings) are porous: their points hold the initial pressure (0, or
  -s0 unsaturated), as the porous stones of an oedometer; a face with no condition is
  impermeable.

Unsaturated (a seepage with a retention curve, passive air): Richards' flow with Bishop's
chi = S_r, solved with the skeleton by the fixed-stress split with modified Picard
(:class:`~poromech.peridynamics.coupling.FixedStressFlow`), from the uniform initial suction
s0 in equilibrium (the reference state carries its pore shift); a held suction s is the
pressure -s.

The pressures are excess pore pressures: gravity, the uniform initial stress and the
geostatic state are not coupled with the flow and are refused with seepage, as are laws with
internal variables. A load-controlled plate is solved exactly in each step
(:class:`CoupledProblemStepping`). Units SI; pore pressure positive in compression.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..conditions.flow import Drained, Flux, PorePressure, Seepage
from ..conditions.problem import Geostatic, Gravity, ProblemDefinition, RigidPlate, Symmetry
from ..materials.composite import CompositeLaw
from ..stepping.loop import Trial
from .flow import FlowSolver, flow_body_beyond, hold_ghosts_of_held, mirror_ghosts, over_body
from .poroelastic import CoupledState, CoupledStep, CoupledTimeStepping, PoroelasticSolver
from .setup import PDSetup


@dataclass
class CoupledSetup:
    """The mechanical problem, the flow on its points (and beyond its drained faces), their
    monolithic solver, and the time-dependent flow conditions; :meth:`at` sets a time."""

    mechanics: PDSetup
    flow: FlowSolver
    solver: PoroelasticSolver
    _held: list[tuple[np.ndarray, object]] = field(default_factory=list, repr=False)
    _drained: list[tuple[np.ndarray, object]] = field(default_factory=list, repr=False)
    _fluxes: list[tuple[np.ndarray, object]] = field(default_factory=list, repr=False)
    initial_pressure: np.ndarray | None = None  # over the flow's body [Pa]: -s0 where unsaturated

    def at(self, t: float) -> None:
        """Every condition at time ``t`` [s]: the mechanics' displacements and forces, the held
        pressures, the drained faces' pressures and the inflows (in place)."""
        self.mechanics.at(t)
        flow = self.flow
        for mask, f in self._held:
            flow.fixed_value[mask] = float(f(t))
        if self._drained:
            flow.offsets[...] = 0.0
            for ghosts, f in self._drained:
                flow.offsets[ghosts] = 2.0 * float(f(t))
        if self._fluxes:
            flow.source[...] = 0.0
            for pattern, f in self._fluxes:
                flow.source += float(f(t)) * pattern

    def pressure(self, p: np.ndarray) -> np.ndarray:
        """The pore pressure [Pa] at the bodies' own points (ghosts and the flow's own dropped)."""
        return self.flow.complete(p)[: self.mechanics.model.size][self.mechanics.real]


def _linear(law) -> bool:
    parts = law.parts if isinstance(law, CompositeLaw) else (law,)
    return all(not part.state_names for part in parts)


def check_seepage(definition: ProblemDefinition) -> None:
    """Refuses, before any work, what the coupled solver cannot carry (see the module docstring)."""
    for body in definition.bodies:
        if not (body.rigid or _linear(body.law)):
            raise ValueError(f"a problem with seepage needs a linear elastic skeleton (body {body.name!r}: law "
                             f"{body.law.name!r} has internal variables): the coupled solver is linear")
    for kind, why in ((Gravity, "gravity"), (Geostatic, "a geostatic state")):
        if definition.of_type(kind):
            raise ValueError(f"a problem with seepage solves for the excess pore pressure without {why}")
    if definition.seepage is not None and definition.seepage.unsaturated and any(
            plate.load_controlled for plate in definition.of_type(RigidPlate)):
        raise ValueError("an unsaturated seepage is nonlinear: its plates move by displacement histories (load the "
                         "ground by a traction instead)")


def assemble_seepage(setup: PDSetup, seepage: Seepage, bond_fraction: float = 0.3, tolerance: float = 1e-8,
                     max_iterations: int = 200) -> CoupledSetup:
    """The coupled problem of the assembled mechanics ``setup`` with ``seepage``; see the
    module docstring for how each condition is applied. ``tolerance`` and ``max_iterations``:
    the fixed-stress split of an unsaturated seepage (the relative pressure change)."""
    definition, model = setup.definition, setup.model
    check_seepage(definition)
    if setup.problem.pore_shift is not None:
        raise ValueError("a problem with seepage starts unstressed: give no uniform initial stress")
    drained = definition.of_type(Drained)
    body = flow_body_beyond(model, [(d.axis, d.coordinate) for d in drained]) if drained else model
    n, size = model.size, body.size

    def drains(plane: Symmetry) -> bool:  # a symmetry plane that drains: a drained roller support
        return any(d.axis == plane.axis and np.isclose(d.coordinate, plane.coordinate) for d in drained)

    planes = [(s.axis, s.coordinate, 1) for s in definition.of_type(Symmetry) if not drains(s)]
    planes += [(d.axis, d.coordinate, -1) for d in drained]
    ghosts, partners, signs = mirror_ghosts(body.cloud.positions, over_body(setup.real, body), planes, model.cloud.spacing)
    held = over_body(setup.real & ~setup.deformable, body)  # porous plates, at the initial pressure
    conditions = []
    for cond in definition.of_type(PorePressure):
        mask = over_body(setup.mask(cond.region), body)
        mask[ghosts[mask[partners]]] = True  # the mirror images of held points hold the value too
        held |= mask
        conditions.append((mask, cond.value))
    held, ghosts, partners, signs = hold_ghosts_of_held(held, ghosts, partners, signs)
    conductivity = np.full(size, seepage.conductivity)
    initial = np.full(size, -seepage.initial_suction)
    flow = FlowSolver(body, conductivity, np.full(size, seepage.storage), held, initial.copy(), ghosts, partners, signs,
                      bond_fraction, np.zeros(len(ghosts)), np.zeros(size))
    coupled = CoupledSetup(setup, flow, None, conditions)  # type: ignore[arg-type]
    positions = body.cloud.positions
    centre = positions[:n][setup.real].mean(axis=0)
    for d in drained:  # the anti-mirror ghosts beyond this face
        outward = 1.0 if d.coordinate > centre[d.axis] else -1.0
        beyond = (positions[ghosts, d.axis] - d.coordinate) * outward > 0
        coupled._drained.append((np.flatnonzero(beyond & (signs < 0)), d.pressure))
    spacing = model.cloud.spacing
    for cond in definition.of_type(Flux):
        layer = over_body(setup.mask(cond.region) & setup.deformable, body)
        coupled._fluxes.append((np.where(layer, 1.0 / spacing, 0.0), cond.value))
    if seepage.unsaturated:  # Richards' flow: the fixed-stress split with modified Picard
        coupled.solver = PoroelasticSolver(setup.problem, flow, setup.initial_state, seepage.biot, strategy="fixed-stress",
                                           drained_bulk_modulus=float(model.law.bulk_modulus), tolerance=tolerance,
                                           max_iterations=max_iterations, soil=seepage.soil, initial_pressure=initial)
    else:
        coupled.solver = PoroelasticSolver(setup.problem, flow, setup.initial_state, seepage.biot)
    coupled.initial_pressure = initial
    coupled.at(0.0)
    return coupled


class CoupledProblemStepping(CoupledTimeStepping):
    """``steps`` equal time steps to ``duration`` [s], from the undrained response to the
    conditions at t = 0; each step sets the conditions of its end time and takes one
    backward-Euler step of the monolithic solver.

    A load-controlled plate's displacement d is found exactly in each step, the step being
    linear: the state is that of the step with the plate held at d = 0 plus d times the
    response to a unit plate displacement from rest with every other load and flow condition
    at zero (one more solve of the same factorisation, once per step size), and d makes the
    plate's force the load."""

    def __init__(self, coupled: CoupledSetup, duration: float, steps: int) -> None:
        self.coupled = coupled
        self.plate = next(((p, m) for p, m in coupled.mechanics.plates if p.load_controlled), None)
        self._unit: tuple[float, CoupledStep, float] | None = None  # (step size, unit response, its plate force)
        super().__init__(coupled.solver, np.linspace(duration / steps, duration, steps), self._start)

    def _start(self) -> CoupledStep:
        self.coupled.at(0.0)
        return self._step(None, self.coupled.initial_pressure.copy(), 0.0, 0.0)

    def _step(self, u, p, size: float, t: float) -> CoupledStep:
        solver = self.solver
        n, size_p = solver.n, solver.flow.model.size
        u = np.zeros((n, solver.d)) if u is None else u
        p = np.zeros(size_p) if p is None else p
        if self.plate is None:
            return solver.step(u, p, size, 1.0)
        plate, mask = self.plate
        rate = solver.problem.rate
        rate[mask, plate.axis] = 0.0
        try:
            held = solver.step(u, p, size, 1.0)  # the plate at d = 0
        finally:
            rate[mask, plate.axis] = 1.0
        unit, unit_force = self._unit_response(size)
        force = float(solver.reaction(held, mask)[plate.axis])
        d = (float(plate.force(t)) - force) / unit_force
        return CoupledStep(held.u + d * unit.u, held.p + d * unit.p, held.iterations + 1)

    def _unit_response(self, size: float) -> tuple[CoupledStep, float]:
        if self._unit is None or self._unit[0] != size:
            problem, flow = self.solver.problem, self.solver.flow
            saved = [(obj, name, getattr(obj, name).copy()) for obj, name in
                     ((problem, "base"), (problem, "body_force"), (flow, "fixed_value"), (flow, "offsets"), (flow, "source"))]
            try:
                for obj, name, _ in saved:
                    getattr(obj, name)[...] = 0.0
                unit = self.solver.step(np.zeros((self.solver.n, self.solver.d)), np.zeros(flow.model.size), size, 1.0)
            finally:
                for obj, name, value in saved:
                    getattr(obj, name)[...] = value
            plate, mask = self.plate
            force = float(self.solver.reaction(unit, mask)[plate.axis])
            if not abs(force) > 0.0:
                raise ValueError(f"the load-controlled plate {plate.body!r} meets no stiffness: it touches no ground")
            self._unit = (size, unit, force)
        return self._unit[1], self._unit[2]

    def attempt(self, state: CoupledState, size: float) -> Trial[CoupledState]:
        if self._reached(state.t, state.stop):
            return Trial(CoupledState(state.stop + 1, state.t, state.u, state.p), empty=True)
        t = state.t + size
        self.coupled.at(t)
        result = self._step(state.u, state.p, size, t)
        self.iterations += result.iterations
        return Trial(CoupledState(state.stop + 1 if self._reached(t, state.stop) else state.stop, t, result.u, result.p))

    def restore(self, arrays) -> CoupledState:
        state = super().restore(arrays)
        self.coupled.at(state.t)
        return state
