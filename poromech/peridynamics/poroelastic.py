"""Coupled flow and deformation of a saturated (Biot) or unsaturated (passive or active air)
peridynamic body, backward Euler in time.

Unknowns per point: the displacement ``u`` [m] and the pore pressure ``p`` [Pa, compression
positive]. With the correspondence force of the total stress ``sigma' - alpha p 1`` (seed 000
Eq. 78 with B = alpha, psi_w = 1) and the peridynamic water balance (Eqs. 43, 123):

    mechanics   f(u, p) + b = 0,        f = -K u + alpha C p      (force density, N/m^3)
    flow        S dp/dt + alpha d(eps_v)/dt + L p = 0,  eps_v = V u = tr(grad u)

``K`` (the force's stiffness about the reference state) and ``C`` (its response to the pore
shift) are assembled from the force kernel itself by coloured central differences (points of
one colour are four bond lengths apart, so their perturbations never meet), which keeps them
consistent with every detail of the force state (stabilisation, plane strain, fictitious
layers); ``V`` is the trace of the nonlocal deformation gradient, ``L`` the blended Darcy
operator of :class:`poromech.peridynamics.flow.FlowSolver` and ``S = (alpha - n)/K_s + n/K_f``
the storage. The mechanics is linear here (elastic skeleton, small strain); unsaturated, the
pore shift is ``alpha S_r p_w`` (Bishop's chi = S_r) and the flow is Richards' equation with the
coupling term ``alpha S_r d(eps_v)/dt`` (see :class:`FixedStressFlow`); with active air the pore
air is a second unknown and the shift is ``alpha (S_r p_w + (1 - S_r) p_a)``
(:class:`TwoPhaseFixedStressFlow`).

Two strategies, chosen by the caller:

* ``monolithic``: one sparse LU per step size of the 2x2 block system. It is the default: the
  linear system is small and sparse, the factorisation is reused across equal steps, and it is
  unconditionally stable and exact per step.
* ``fixed-stress``: the flow is solved with the stabilisation ``beta = alpha^2 / K_dr`` times the
  pressure change between iterations, then the mechanics with the new pressure, until the
  pressure changes by less than ``tolerance`` (relative); it converges to the monolithic answer
  (tested) and is what a nonlinear mechanics solver would be coupled with. It is also the
  strategy for unsaturated bodies (``soil`` given, passive air): the water balance is then
  nonlinear (retention curve, relative permeability, Bishop's chi = S_r) and each flow solve is
  a modified-Picard linearisation about the iterate (:class:`FixedStressFlow`); with active air
  (``air`` and ``air_flow`` given) both balances are solved together
  (:class:`TwoPhaseFixedStressFlow`).

Boundary conditions: constrained displacement DOFs and symmetry mirrors of
:class:`poromech.peridynamics.solvers.Problem`; pressures held at a value (drained points),
mirror ghosts of the flow solver (no flux, or a pressure held on a plane) and prescribed fluxes
(:meth:`FlowSolver.set_face_flux`). No flux by default. A drained face that is free for the
mechanics gets its anti-mirror ghosts from a flow body that extends the mechanics' one beyond
it (:func:`poromech.peridynamics.flow.flow_body_beyond`): the ghosts there complete the flow's
families but are not part of the skeleton (holding the face's own points at the drained
pressure instead leaves their neighbours with families cut by the face, and the first steps
of a fast load oscillate from point to point by up to twice the undrained pressure). The
mechanics' mirror ghosts take the pore shift of their partners (a mirrored body has the same
pressure), whatever the flow's ghosts hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree

from .coupling import FixedStressFlow, PlainFixedStress, TwoPhaseFixedStressFlow
from .flow import FlowSolver, volumetric_operator
from ..stepping.loop import Integrator, Trial
from .solvers import Problem


def colouring(positions: np.ndarray, separation: float) -> list[np.ndarray]:
    """Greedy colouring: points of one colour are more than ``separation`` apart."""
    tree = cKDTree(positions)
    near = tree.query_ball_point(positions, separation)
    colour = -np.ones(len(positions), dtype=np.int64)
    for i in range(len(positions)):
        used = {colour[j] for j in near[i] if colour[j] >= 0}
        c = 0
        while c in used:
            c += 1
        colour[i] = c
    return [np.nonzero(colour == c)[0] for c in range(colour.max() + 1)]


def linearise(problem: Problem, state: np.ndarray, step: float | None = None) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """(K, C): ``-d f / d u`` (N d x N d) and ``d f / d shift`` (N d x N) at u = 0, shift = 0,
    by forward differences of steps ``step`` [m] (default 1e-7 spacing) and 1 Pa, one force
    evaluation per colour and component. The force is linear in the shift, and in u up to
    geometric terms whose relative share is of the order of the step's strain (1e-7): far below
    what the solves resolve, at half the evaluations of central differences."""
    model = problem.model
    n, d = model.size, model.dim
    pos = model.cloud.positions
    bond = float(np.max(model.families.lengths))  # the horizon plus partial-volume neighbours
    h = step if step is not None else 1e-7 * model.cloud.spacing
    reach = cKDTree(pos).query_ball_point(pos, 2.0 * bond * (1 + 1e-9))
    colours = colouring(pos, 4.0 * bond * (1 + 1e-9))
    zero_u, zero_p = np.zeros((n, d)), np.zeros(n)

    def force(u, shift):
        return model.evaluate(u, state, shift).force.copy()

    at_rest = force(zero_u, zero_p)

    # per colour: the points each member's perturbation reaches, and that member
    reached = [np.concatenate([np.asarray(reach[j], dtype=np.int64) for j in members]) for members in colours]
    owners = [np.repeat(members, [len(reach[j]) for j in members]) for members in colours]

    def columns(perturb, count):
        rows, cols, vals = [], [], []
        for members, near, owner in zip(colours, reached, owners):
            for a in range(count):
                block = ((force(*perturb(members, a, h)) - at_rest) / h)[near]  # (m, d)
                keep = block != 0.0
                rows.append((d * near[:, None] + np.arange(d))[keep])
                cols.append(np.broadcast_to((count * owner + a)[:, None], block.shape)[keep])
                vals.append(block[keep])
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)

    def perturb_u(members, a, eps):
        u = zero_u.copy()
        u[members, a] = eps
        return u, zero_p

    def perturb_p(members, a, eps):
        p = zero_p.copy()
        p[members] = eps / h  # 1 Pa
        return zero_u, p

    r, c, v = columns(perturb_u, d)
    stiffness = -sp.csr_matrix((v, (r, c)), shape=(n * d, n * d))
    r, c, v = columns(perturb_p, 1)
    coupling = sp.csr_matrix((v * h, (r, c)), shape=(n * d, n))
    return stiffness, coupling


@dataclass
class CoupledStep:
    u: np.ndarray  # (N, d) [m]
    p: np.ndarray  # (N,) [Pa]
    iterations: int  # fixed-stress iterations (1 for monolithic)


class PoroelasticSolver:
    """Backward-Euler Biot consolidation on a peridynamic body; see the module docstring.

    ``problem`` carries the mechanics (constraints, mirrors, body force at full load),
    ``flow`` the Darcy operator, the storage S [1/Pa] and the pressure conditions. ``biot`` is
    alpha [-], ``drained_bulk_modulus`` K_dr [Pa] sets the fixed-stress stabilisation."""

    def __init__(self, problem: Problem, flow: FlowSolver, state: np.ndarray | None = None, biot: float = 1.0,
                 strategy: str = "monolithic", drained_bulk_modulus: float | None = None,
                 tolerance: float = 1e-10, max_iterations: int = 200, soil=None,
                 initial_pressure: np.ndarray | None = None, air=None, air_flow: FlowSolver | None = None,
                 iteration=None) -> None:
        if strategy not in ("monolithic", "fixed-stress"):
            raise ValueError(f"strategy must be 'monolithic' or 'fixed-stress', got {strategy!r}")
        if (air is None) != (air_flow is None) or (air is not None and soil is None):
            raise ValueError("active air needs the soil, the air (PoreAir) and the air's FlowSolver")
        if soil is not None and strategy != "fixed-stress":
            raise ValueError("an unsaturated body is solved by the fixed-stress split (strategy='fixed-stress')")
        if strategy == "fixed-stress" and not (drained_bulk_modulus and drained_bulk_modulus > 0):
            raise ValueError("the fixed-stress split needs a positive drained_bulk_modulus")
        if not 0.0 < biot <= 1.0:
            raise ValueError(f"biot must lie in (0, 1], got {biot!r}")
        if flow.elevation_head is not None or (air_flow is not None and air_flow.elevation_head is not None):
            raise ValueError("the coupled solver neglects gravity in the flow: give the FlowSolver no elevation_head")
        if flow.model is not problem.model:
            shared = problem.model.size
            if (flow.model.size < shared or flow.model.dim != problem.model.dim
                    or not np.allclose(flow.model.cloud.positions[:shared], problem.model.cloud.positions)):
                raise ValueError("the flow's body must be the mechanics' body (or extend it: the same points first, "
                                 "in the same order)")
            if np.any(flow._free >= shared):
                raise ValueError("the flow's own points beyond the mechanics' body must be ghosts or held points")
        self.problem, self.flow, self.biot, self.strategy = problem, flow, biot, strategy
        if state is None:  # the law's initial state at every point
            state = np.tile(problem.model.law.initial_state, (problem.model.size, 1))
        self.tolerance, self.max_iterations = tolerance, max_iterations
        # a member of the fixed-stress family (poromech.peridynamics.coupling); plain by default
        self.iteration = iteration or PlainFixedStress(tolerance, max_iterations)
        model = problem.model
        n, d = model.size, model.dim
        self.n, self.d = n, d
        self.stiffness, self.coupling = linearise(problem, state)
        # displacement expansion: u_full = E_u u_free + u_prescribed (mirror ghosts follow partners)
        constrained = problem.constrained.ravel()
        ghost_of = {}
        for ghosts, partners, axis in problem.mirrors:
            for g, q in zip(ghosts, partners):
                for a in range(d):
                    ghost_of[d * g + a] = (d * q + a, -1.0 if a == axis else 1.0)
        self.u_free = np.nonzero(~constrained)[0]
        index = -np.ones(n * d, dtype=np.int64)
        index[self.u_free] = np.arange(self.u_free.size)
        rows, cols, vals = list(self.u_free), list(range(self.u_free.size)), [1.0] * self.u_free.size
        prescribed_ghosts = []
        for g, (q, sign) in ghost_of.items():
            for _ in range(8):  # a corner ghost's partner may itself be a ghost of another plane
                if q not in ghost_of or index[q] >= 0:
                    break
                q, extra = ghost_of[q]
                sign *= extra
            if index[q] >= 0:
                rows.append(g)
                cols.append(index[q])
                vals.append(sign)
            else:  # the ghost of a prescribed DOF (a plate's mirror image) takes its prescribed value
                prescribed_ghosts.append((g, q, sign))
        self.expand_u = sp.csr_matrix((vals, (rows, cols)), shape=(n * d, self.u_free.size))
        self._prescribed_ghosts = (np.array([g for g, _, _ in prescribed_ghosts], np.int64),
                                   np.array([q for _, q, _ in prescribed_ghosts], np.int64),
                                   np.array([sgn for _, _, sgn in prescribed_ghosts]))
        self.p_free = flow._free
        self.expand_p = flow._expand
        # the mechanics' mirror ghosts carry their partner's pore shift (Problem.mirror_source)
        self._shift_source = problem.mirror_source()
        # a flow body that extends the mechanics' (its own points beyond a drained free face)
        # shares the first n points; the mechanics' strain comes from the mechanics' families
        self.volumetric = volumetric_operator(problem.model, flow.gradient if flow.model is model else None)
        if strategy != "fixed-stress":
            self.split = None
        elif air is not None:
            self.split = TwoPhaseFixedStressFlow(flow, air_flow, biot, drained_bulk_modulus, soil, air, self.volumetric)
        else:
            self.split = FixedStressFlow(flow, biot, drained_bulk_modulus, soil, self.volumetric)
        # the reference state (u = 0) is in equilibrium with the initial pore shift
        self.reference_shift = (self._pore_shift(self.split.complete(initial_pressure)) if initial_pressure is not None
                                else np.zeros(n))
        self._lu = None
        self._lu_mech = None
        self._dt = None

    # -- pieces --------------------------------------------------------------------------------
    def _u_full(self, u_free: np.ndarray, load: float) -> np.ndarray:
        base = np.zeros(self.n * self.d)
        prescribed = self.problem.prescribed(load).ravel()
        mask = self.problem.constrained.ravel()
        base[mask] = prescribed[mask]
        for ghosts, partners, axis in self.problem.mirrors:  # ghosts of free partners come from E_u
            for a in range(self.d):
                base[self.d * ghosts + a] = 0.0
        ghost, partner, sign = self._prescribed_ghosts
        base[ghost] = sign * base[partner]
        return self.expand_u @ u_free + base

    def _p_full(self, p_free: np.ndarray) -> np.ndarray:
        return self.expand_p @ p_free + self.flow.constant_part()

    def _pore_shift(self, p_full: np.ndarray) -> np.ndarray:
        shift = self.split.pore_shift(p_full) if self.split is not None else self.biot * p_full
        return shift[self._shift_source]

    def _mechanics_rhs(self, load: float, p_full: np.ndarray | None) -> np.ndarray:
        """Right-hand side of K_ff u_free = b_f - K_fc u_c (+ alpha C p)."""
        body = (load * self.problem.body_force).ravel()
        prescribed_part = self._u_full(np.zeros(self.u_free.size), load)
        rhs = body - self.stiffness @ prescribed_part
        if p_full is not None:
            rhs = rhs + self.coupling @ (self._pore_shift(p_full) - self.reference_shift)
        return rhs[self.u_free]

    # -- steps ---------------------------------------------------------------------------------
    def equilibrium(self, p: np.ndarray, load: float) -> CoupledStep:
        """Displacements in equilibrium with the pore pressures ``p`` under ``load``: e.g. the
        classical start of a consolidation analysis, p = p0 with the skeleton carrying the rest."""
        free_u = self.u_free
        kuu = (self.stiffness[free_u] @ self.expand_u).tocsc()
        p_full = self.split.complete(p) if self.split is not None else self.flow.complete(p)
        u = self._u_full(splu(kuu).solve(self._mechanics_rhs(load, p_full)), load)
        return CoupledStep(u.reshape(self.n, self.d), p_full, 1)

    def undrained_start(self, load: float, p: np.ndarray | None = None) -> CoupledStep:
        """The instantaneous (undrained) response to ``load``: one step of zero length, in which
        the fluid cannot flow, from the unloaded state (pore pressure ``p``, default 0). The
        equal-order pair's checkerboard pressure modes are not excited by it (they have zero
        nonlocal gradient: they neither load the skeleton nor follow from its strain); next to
        drained faces what matters is that their flow families are complete (mirror or
        :func:`~poromech.peridynamics.flow.flow_body_beyond` ghosts, not held face points)."""
        return self.step(np.zeros((self.n, self.d)), np.zeros(self.flow.model.size) if p is None else p, 0.0, load)

    def step(self, u: np.ndarray, p: np.ndarray, dt: float, load: float) -> CoupledStep:
        """(u, p) at t + dt (dt = 0: undrained) under the load factor ``load`` (body force and
        prescribed displacements scale with it)."""
        if self.strategy == "monolithic":
            return self._monolithic(u, p, dt, load)
        return self._fixed_stress(u, p, dt, load)

    def _flow_blocks(self, dt: float):
        free = self.p_free
        s = self.flow.storage[free]
        lap = self.flow.laplacian[free] @ self.expand_p
        return s, lap

    def _monolithic(self, u, p, dt, load) -> CoupledStep:
        free_u, free_p = self.u_free, self.p_free
        s, lap = self._flow_blocks(dt)
        vol = self.volumetric[free_p]
        if self._dt != dt or self._lu is None:
            kuu = self.stiffness[free_u] @ self.expand_u
            kup = -self.biot * (self.coupling[free_u] @ self.expand_p[self._shift_source])
            kpu = self.biot * (vol @ self.expand_u)
            kpp = sp.diags(s) + dt * lap
            # the blocks differ by ~20 orders of magnitude (force densities against storage
            # rates); scaling the water rows and the pressure unknowns to the stiffness block
            # keeps the LU's round-off at the level of the split's (without it the water
            # balance of the step closed to only 2e-4 at G_s = 0.1)
            k_scale = abs(kuu).max()
            self._row_scale = k_scale / max(abs(kpu).max(), 1e-300)
            self._p_scale = k_scale / max(abs(kup).max(), 1e-300)
            system = sp.bmat([[kuu, kup * self._p_scale], [kpu * self._row_scale, kpp * (self._row_scale * self._p_scale)]],
                             format="csc")
            self._lu = splu(system)
            self._dt = dt
        u_old = u.ravel()
        p_old = self.flow.complete(p)
        fixed_p = self.flow.constant_part()
        rhs_u = self._mechanics_rhs(load, fixed_p)
        prescribed = self._u_full(np.zeros(free_u.size), load)
        rhs_p = (s * p_old[free_p] + self.biot * (vol @ u_old) - self.biot * (vol @ prescribed)
                 - dt * (self.flow.laplacian[free_p] @ fixed_p) + dt * self.flow.source_part()[free_p])
        sol = self._lu.solve(np.concatenate([rhs_u, rhs_p * self._row_scale]))
        u_new = self._u_full(sol[: free_u.size], load).reshape(self.n, self.d)
        p_new = self.flow.complete(self._p_full(sol[free_u.size:] * self._p_scale))
        return CoupledStep(u_new, p_new, 1)

    def _fixed_stress(self, u, p, dt, load) -> CoupledStep:
        if self._lu_mech is None:
            self._lu_mech = splu((self.stiffness[self.u_free] @ self.expand_u).tocsc())
        split = self.split
        p_old = split.complete(p)
        eps_old = split.volumetric_strain(u)

        def mechanics(p_k):
            u_k = self._u_full(self._lu_mech.solve(self._mechanics_rhs(load, p_k)), load)
            return u_k, split.volumetric_strain(u_k)

        u_k, p_k, _, iterations = self.iteration.iterate(
            mechanics, lambda p_k, eps_k: split.solve(p_old, p_k, eps_old, eps_k, dt), p_old, eps_old, split.drained_pressure)
        return CoupledStep(u_k.reshape(self.n, self.d), p_k, iterations)

    # -- diagnostics ----------------------------------------------------------------------------
    def reaction(self, step: CoupledStep, mask: np.ndarray) -> np.ndarray:
        """The total force [N] the supports exert on the points of ``mask`` in ``step``: minus
        their force density of the linearised system the step solved (the skeleton's and the
        pore shift's), times their volumes."""
        shift = self._pore_shift(self.flow.complete(step.p)) - self.reference_shift
        force = -(self.stiffness @ step.u.ravel()) + self.coupling @ shift
        return self.problem.reaction(force.reshape(self.n, self.d), mask)

    def volumetric_strain(self, u: np.ndarray) -> np.ndarray:
        """The nonlocal volumetric strain tr(F) - d [-] of the displacement ``u`` [m] at the flow's points."""
        return self.volumetric @ u.ravel()


@dataclass
class CoupledState:
    """A committed coupled time step: ``stop`` output times reached, the time ``t`` [s], the
    displacement ``u`` [m] and the pressure state ``p`` [Pa]."""

    stop: int
    t: float
    u: np.ndarray
    p: np.ndarray


class CoupledTimeStepping(Integrator[CoupledState]):
    """:class:`PoroelasticSolver` as an integrator of the stepping loop: backward-Euler steps at
    the full load from ``start()`` (the initial :class:`CoupledStep`, e.g. the undrained
    response), landing on each of ``stop_times`` [s] (increasing). ``iterations`` counts the
    split iterations of every attempted step, rejected ones included."""

    def __init__(self, solver: PoroelasticSolver, stop_times, start) -> None:
        self.solver, self.stop_times, self.start = solver, [float(t) for t in stop_times], start
        self.stops = len(self.stop_times)
        self.iterations = 0

    def init(self) -> CoupledState:
        first = self.start()
        return CoupledState(0, 0.0, first.u, first.p)

    def remaining(self, state: CoupledState) -> float:
        return self.stop_times[state.stop] - state.t

    def _reached(self, t: float, stop: int) -> bool:
        return not t < self.stop_times[stop] * (1 - 1e-12)

    def attempt(self, state: CoupledState, size: float) -> Trial[CoupledState]:
        if self._reached(state.t, state.stop):
            return Trial(CoupledState(state.stop + 1, state.t, state.u, state.p), empty=True)
        result = self.solver.step(state.u, state.p, size, 1.0)
        self.iterations += result.iterations
        t = state.t + size
        return Trial(CoupledState(state.stop + 1 if self._reached(t, state.stop) else state.stop, t, result.u, result.p))

    def arrays(self, state: CoupledState) -> dict:
        return dict(stop=state.stop, t=state.t, u=state.u, p=state.p, iterations=self.iterations)

    def restore(self, arrays) -> CoupledState:
        self.iterations = int(arrays["iterations"])
        return CoupledState(int(arrays["stop"]), float(arrays["t"]), arrays["u"], arrays["p"])
