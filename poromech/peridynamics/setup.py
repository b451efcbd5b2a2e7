"""A :class:`~poromech.conditions.problem.ProblemDefinition` as a correspondence peridynamic
problem, stepped in time by :class:`ProblemLoading`.

How each condition becomes peridynamics:

* the bodies' clouds join one cloud, bonded across their interfaces (bodies of different
  materials are glued where they touch); each point follows its body's law (several laws
  run as one :class:`~poromech.materials.composite.CompositeLaw`, each point's penalty
  scaled by its own material's moduli). A **rigid** body (a plate, a footing) is a
  fictitious layer, as seed 000's platens: its points carry the law of the nearest
  deformable body, the ground, so that the bonds across the interface see a continuous
  body, and all their displacements are prescribed (rough; smooth: only along the plate's axis, one point pinned
  across it). Give it at least one horizon of thickness, so that the ground's points under it
  have complete families.
* :class:`~poromech.conditions.problem.Displacement`: the region's points are constrained in
  those components and follow the time functions.
* :class:`~poromech.conditions.problem.Traction`: the peridynamic force of the uniform stress
  ``sigma = t (x) n + n (x) t - (t . n) n (x) n`` (so that ``sigma n = t``), with its sign
  reversed, acts as a body force on the points within two horizons of the region (that force is
  non-zero that far from a surface: a point's force gathers its neighbours' P K^-1, whose shape
  tensors are cut within one horizon) — the treatment of the confining pressure of
  :mod:`poromech.peridynamics.specimen`. A bar loaded so carries the uniform stress exactly,
  and the layer's forces add up to the traction times the face's area.
* :class:`~poromech.conditions.problem.Gravity`: the body force ``rho g`` [N/m^3].
  :class:`~poromech.conditions.problem.Geostatic` adds the K0 stress in equilibrium with it as
  the points' initial strain (mirror ghosts take their partners' depth).
* :class:`~poromech.conditions.problem.Symmetry`: the points within two horizons of the plane
  are mirrored into ghosts that follow their partners (``Problem.add_symmetry_plane``).
* :class:`~poromech.conditions.problem.RigidPlate`: the plate's bonds reach only the ground
  under its footprint (see :func:`_footprint_bonds`). Under load control its displacement is
  found by :class:`~poromech.peridynamics.plates.ForceControl` in each step; a step the body
  cannot carry (no secant stiffness left, or a solve that runs away) is reported as not
  converged, so that the step control cuts it and the run ends at the last load carried.
* :class:`InitialStress`: a uniform initial stress held by a surcharge on every free face (the
  force of the uniform total stress, reversed, on every point) and a constant pore shift.

Stress positive in tension; forces [N] per the plane-strain thickness in 2-D.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..conditions.problem import (Displacement, Geostatic, Gravity, ProblemDefinition, RigidPlate, Symmetry, Traction,
                                  geostatic_strain)
from ..errors import SolverError
from ..geometry.cloud import PointCloud
from ..geometry.families import build_families
from ..materials.composite import CompositeLaw, point_moduli
from ..materials.tensors import to_mandel
from ..stepping.loop import Integrator, Trial
from .loading import EqualSteps, LoadingState
from .model import CorrespondenceModel, Influence, stress_fields
from .plates import ForceControl
from .solvers import LoadStepSolver, Problem


@dataclass(frozen=True)
class InitialStress:
    """A uniform initial state: the effective stress carried by the elastic ``strain`` (Mandel,
    6) with the law's ``state``, the total stress ``total_stress`` [Pa, Mandel, tension
    positive] that a surcharge on every free face holds in equilibrium, and the pore shift
    B (psi_w p_w + psi_a p_a) [Pa] (passive air at a suction s: -B S_r s)."""

    strain: np.ndarray
    state: np.ndarray
    total_stress: np.ndarray
    pore_shift: float = 0.0


@dataclass
class PDSetup:
    """The assembled problem: the model and its :class:`Problem` over the bodies' points and
    the mirror ghosts (``real`` marks the bodies' own points, first and in body order);
    :meth:`at` sets the prescribed displacements and body forces of a time."""

    definition: ProblemDefinition
    model: CorrespondenceModel
    problem: Problem
    real: np.ndarray
    deformable: np.ndarray
    plates: list[tuple[RigidPlate, np.ndarray]]
    initial_state: np.ndarray | None = None  # the law's state per point at the start
    _displacements: list[tuple[np.ndarray, int, object]] = field(default_factory=list, repr=False)
    _forces: list[tuple[object, np.ndarray]] = field(default_factory=list, repr=False)
    _constant_force: np.ndarray | None = field(default=None, repr=False)

    @property
    def size(self) -> int:
        """The bodies' points (without the ghosts)."""
        return int(self.real.sum())

    def mask(self, region: str) -> np.ndarray:
        """A region over all points of the model (ghosts excluded)."""
        return _pad(self.definition.masks(region), self.model.size)

    def at(self, t: float) -> None:
        """The prescribed displacements and the body forces at time ``t`` [s] (in place)."""
        prob = self.problem
        for mask, axis, f in self._displacements:
            prob.base[mask, axis] = float(f(t))
        prob.body_force[...] = self._constant_force
        for f, pattern in self._forces:
            prob.body_force += float(f(t)) * pattern

    def force_control(self, solver: LoadStepSolver, tolerance: float = 1e-4) -> ForceControl | None:
        """The load control of the load-controlled plate, or None."""
        for plate, mask in self.plates:
            if plate.load_controlled:
                return ForceControl(solver, mask, plate.axis, tolerance)
        return None

    def plate_force(self, force: np.ndarray, plate: RigidPlate, mask: np.ndarray) -> float:
        """The force the plate exerts on the rest along its axis [N], from a solve's force density."""
        return float(self.problem.reaction(force, mask)[plate.axis])

    def fields(self, u: np.ndarray, stress: np.ndarray, state: np.ndarray) -> dict[str, np.ndarray]:
        """The bodies' point fields (ghosts dropped): displacement, stress components, mean
        effective stress p' (compression positive), q, the plastic shear strain, the body's index
        and, with several materials, each point's material index."""
        real = self.real
        out = stress_fields(self.model.law, u[real], stress[real], state[real])
        out["body"] = np.concatenate([np.full(b.body.cloud.size, float(k)) for k, b in enumerate(self.definition.bodies)])
        if isinstance(self.model.law, CompositeLaw):
            out["material"] = self.model.law.material_of(state[real]).astype(float)
        return out


def _pad(values: np.ndarray, size: int) -> np.ndarray:
    """``values`` over the bodies' points extended to all ``size`` points (the ghosts: zero or False)."""
    out = np.zeros(size, dtype=values.dtype)
    out[: values.size] = values
    return out


def _with_ghosts(cloud: PointCloud, planes: list[Symmetry], horizon: float) -> tuple[PointCloud, np.ndarray]:
    """The cloud with the mirror images of its points within two horizons of each plane, and
    the body point each point stands for."""
    pos, vol, source = cloud.positions, cloud.volumes, np.arange(cloud.size)
    for plane in planes:
        signed = plane.side * (pos[:, plane.axis] - plane.coordinate)
        if np.any(signed < -1e-9 * cloud.spacing):
            raise ValueError(f"points lie beyond the symmetry plane x[{plane.axis}] = {plane.coordinate:g} m "
                             f"on the side {-plane.side:+d}: the body must lie on its side {plane.side:+d}")
        near = signed < 2.0 * horizon + 0.5 * cloud.spacing
        mirrored = pos[near].copy()
        mirrored[:, plane.axis] = 2.0 * plane.coordinate - mirrored[:, plane.axis]
        pos, vol, source = np.concatenate([pos, mirrored]), np.concatenate([vol, vol[near]]), np.concatenate([source, source[near]])
    return PointCloud(pos, vol, cloud.spacing, cloud.thickness), source


def _footprint_bonds(definition: ProblemDefinition, cloud: PointCloud, source: np.ndarray, families):
    """The families without the bonds from a plate's points to points outside its footprint
    (beyond its extent across its axis, and its mirror images'): a plate of finite width, a
    footing, pushes the ground under it only; bonded to the ground beside it, it would drag
    that ground along and act about a horizon wider than it is."""
    owner, neighbour = families.owners(), families.neighbors
    cut = np.zeros(families.size, bool)
    for plate in definition.of_type(RigidPlate):
        on_plate = definition.body_mask(plate.body)[source]  # mirror ghosts of the plate belong to it
        boxes = [definition.footprint(plate.body)]
        for plane in definition.of_type(Symmetry):  # the mirror images' footprints
            a, c = plane.axis, plane.coordinate
            for low, high in list(boxes):
                low_m, high_m = low.copy(), high.copy()
                low_m[a], high_m[a] = 2.0 * c - high[a], 2.0 * c - low[a]
                boxes.append((low_m, high_m))
        across = [a for a in range(cloud.dim) if a != plate.axis]
        slack = 1e-9 * cloud.spacing
        inside = np.zeros(cloud.size, bool)
        for low, high in boxes:
            x = cloud.positions[:, across]
            inside |= np.all((x >= low[across] - slack) & (x <= high[across] + slack), axis=1)
        cut |= (on_plate[owner] & ~inside[neighbour]) | (on_plate[neighbour] & ~inside[owner])
    return families.without(cut) if cut.any() else families


def _traction_patterns(model: CorrespondenceModel, layer: np.ndarray, traction: Traction) -> list[tuple[object, np.ndarray]]:
    """Per traction component: its time function and the body force of a unit component."""
    d = model.dim
    n = np.zeros(3)
    n[: len(traction.normal)] = traction.normal
    out = []
    for axis, f in traction.components.items():
        t = np.zeros(3)
        t[axis] = 1.0
        sigma = np.outer(t, n) + np.outer(n, t) - n[axis] * np.outer(n, n)
        pattern = -model.force_of_uniform_stress(to_mandel(sigma))
        pattern[~layer] = 0.0
        out.append((f, pattern[:, :d].copy()))
    return out


def assemble(definition: ProblemDefinition, horizon: float, stabilization: float = 0.1,
             influence: Influence = "constant", stabilization_scaling: str = "secant",
             initial: InitialStress | None = None) -> PDSetup:
    """The peridynamic problem of ``definition`` with the ``horizon`` [m]; the zero-energy
    penalty scaled by the points' secant stiffness by default (see
    :mod:`poromech.peridynamics.kernels`). With ``initial`` the bodies start in a uniform
    stress, in equilibrium with a surcharge on every free face: the peridynamic force of the
    uniform total stress, reversed, acts on every point (as the compression specimen's
    confining pressure)."""
    joined = definition.joined_cloud()
    if not horizon > joined.spacing:
        raise ValueError(f"the horizon ({horizon:g} m) must exceed the spacing ({joined.spacing:g} m); usually 3 spacings")
    n_real = joined.size
    cloud, source = _with_ghosts(joined, definition.of_type(Symmetry), horizon)
    law, states = definition.point_law()
    states = states[source]
    families = _footprint_bonds(definition, cloud, source, build_families(cloud, horizon))
    n, d = cloud.size, cloud.dim
    density = definition.point_density()[source]
    geostatic = definition.of_type(Geostatic)
    if geostatic and initial is not None:
        raise ValueError("give a geostatic condition or a uniform initial stress, not both")
    if initial is not None and isinstance(law, CompositeLaw):
        raise ValueError("a uniform initial stress needs one material (the strain that carries it depends on the law)")
    strain0 = None if initial is None else np.tile(initial.strain, (n, 1))
    if geostatic:  # ghosts take their partners' depth and density: a mirror plane is vertical
        strain0 = geostatic_strain(geostatic[0], law, cloud.positions, density, states)
    p_wave, shear = point_moduli(law, states)
    model = CorrespondenceModel(cloud, families, law, p_wave, stabilization, influence, strain0,
                                stabilization_scaling=stabilization_scaling, shear_modulus=shear)
    problem = Problem(model, np.zeros((n, d), bool), np.zeros((n, d)), np.zeros((n, d)), np.zeros((n, d)),
                      None if initial is None else np.full(n, initial.pore_shift))
    real = _pad(np.ones(n_real, bool), n)
    deformable = _pad(definition.deformable_mask(), n)
    setup = PDSetup(definition, model, problem, real, deformable, [], states if initial is None
                    else np.tile(initial.state, (n, 1)))
    for b in definition.bodies:
        if b.rigid:  # fixed unless a plate moves it
            problem.constrained[setup_body(setup, b.name)] = True
    for plate in definition.of_type(RigidPlate):
        if not isinstance(plate.friction, str):
            raise ValueError(f"the plate {plate.body!r} has a Coulomb coefficient: a peridynamic plate is bonded to the "
                             "ground, 'rough' or 'smooth' (use the material point method for Coulomb friction)")
        mask = setup_body(setup, plate.body)
        if plate.friction == "smooth":
            problem.constrained[mask] = False
            problem.constrained[mask, plate.axis] = True
            first = np.flatnonzero(mask)[0]
            problem.constrained[first] = True
        if plate.load_controlled:
            problem.rate[mask, plate.axis] = 1.0
        else:
            setup._displacements.append((mask, plate.axis, plate.displacement))
        setup.plates.append((plate, mask))
    for cond in definition.of_type(Displacement):
        mask = setup.mask(cond.region)
        for axis, f in cond.components.items():
            problem.constrained[mask, axis] = True
            setup._displacements.append((mask, axis, f))
    constant = np.zeros((n, d)) if initial is None else -model.force_of_uniform_stress(initial.total_stress)
    for gravity in definition.of_type(Gravity) + geostatic:
        g = np.zeros(d)
        g[: min(d, len(gravity.acceleration))] = gravity.acceleration[:d]
        constant += density[:, None] * g[None, :]
    setup._constant_force = constant
    tree = cKDTree(cloud.positions)
    for traction in definition.of_type(Traction):
        face = setup.mask(traction.region)
        layer = np.zeros(n, bool)
        for found in tree.query_ball_point(cloud.positions[face], 2.0 * horizon + 0.5 * cloud.spacing):
            layer[found] = True
        setup._forces += _traction_patterns(model, layer & deformable, traction)
    for plane in definition.of_type(Symmetry):
        problem.add_symmetry_plane(plane.axis, plane.coordinate, side=-plane.side)
    setup.at(0.0)
    return setup


def setup_body(setup: PDSetup, name: str) -> np.ndarray:
    """The points of body ``name`` over all points of the model."""
    return _pad(setup.definition.body_mask(name), setup.model.size)


class ProblemLoading(EqualSteps, Integrator[LoadingState]):
    """``steps`` equal time steps to ``duration`` [s] of an assembled problem, each solved by
    adaptive dynamic relaxation (under load control, by the plate's force control around it);
    ``load`` in the state is the time. A step that does not converge is reported to the control
    (:class:`poromech.stepping.CutOnFailure` halves it)."""

    def __init__(self, setup: PDSetup, solver: LoadStepSolver, duration: float, steps: int) -> None:
        self.setup, self.solver = setup, solver
        self.duration, self.stops = duration, steps
        self.increment = duration / steps
        self.initial_state = setup.initial_state
        self.control = setup.force_control(solver)

    def init(self) -> LoadingState:
        model = self.setup.model
        u = np.zeros((model.size, model.dim))
        self.setup.at(0.0)
        ev = model.evaluate(u, self.initial_state, self.setup.problem.pore_shift)
        return LoadingState(0, 0.0, u, u.copy(), self.initial_state.copy(), ev.stress.copy(), ev.force.copy(),
                            ev.deformation_gradient.copy())

    def attempt(self, state: LoadingState, size: float) -> Trial[LoadingState]:
        t = state.load + size
        self.setup.at(t)
        guess = self.guess(state, size)
        where = f"step {state.stop + 1} of {self.stops} (t = {t:.6g} s)"
        if self.control is not None:
            plate = next(p for p, _ in self.setup.plates if p.load_controlled)
            try:
                res = self.control.solve(guess, state.material, float(plate.force(t)), where)
            except SolverError as exc:  # the plate pushed on past what the body carries: it runs away
                self.control.at_limit = True
                return Trial(state, False, f"{exc} (after {{cuts}} cuts of the load step)")
        else:
            res = self.solver.solve(guess, state.material, 0.0, where)
        if not res.converged:
            worst = self.setup.model.cloud.positions[res.worst_point]
            return Trial(state, False, f"{where} did not converge in {res.iterations} iterations after {{cuts}} cuts "
                                       f"(residual {res.residual:.2e}; worst point at x = {np.round(worst, 5)} m)")
        self.setup.model.commit_secant_ratio()  # the last evaluation was the converged one
        target = self.target(state)
        reached = abs(t - target) <= 1e-12 * self.duration
        return Trial(LoadingState(state.stop + 1 if reached else state.stop, target if reached else t, res.u, state.u,
                                  res.state, res.stress, res.force, res.deformation_gradient, res.iterations,
                                  state.total_iterations + res.iterations))

    def arrays(self, state: LoadingState) -> dict:
        return {"stop": state.stop, "load": state.load, "u": state.u, "u_prev": state.u_prev, "material": state.material,
                "iterations": state.iterations, "total_iterations": state.total_iterations,
                "secant_ratio": self.setup.model.secant_ratio, **self.solver.checkpoint_arrays()}

    def restore(self, arrays) -> LoadingState:
        self.solver.restore_arrays(arrays)
        self.setup.model.secant_ratio[...] = arrays["secant_ratio"]
        state = LoadingState(int(arrays["stop"]), float(arrays["load"]), arrays["u"], arrays["u_prev"], arrays["material"],
                             iterations=int(arrays["iterations"]), total_iterations=int(arrays["total_iterations"]))
        self.setup.at(state.load)
        ev = self.setup.problem.residual(state.u, state.material)[1]
        state.stress, state.force = ev.stress.copy(), ev.force.copy()
        return state
