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
(:meth:`FlowSolver.set_face_flux`). No flux by default. The mechanics' mirror ghosts take the
pore shift of their partners (a mirrored body has the same pressure), whatever the flow's
ghosts hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree

from .flow import FlowSolver, gradient_operator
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
    by central differences of steps ``step`` [m] (default 1e-7 spacing) and 1 Pa."""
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

    def columns(perturb, count):
        rows, cols, vals = [], [], []
        for members in colours:
            for a in range(count):
                plus, minus = perturb(members, a, h), perturb(members, a, -h)
                df = (force(*plus) - force(*minus)) / (2.0 * h)
                for j in members:
                    near = np.asarray(reach[j])
                    block = df[near]  # (m, d)
                    keep = block != 0.0
                    r = (d * near[:, None] + np.arange(d))[keep]
                    rows.append(r)
                    cols.append(np.full(r.size, count * j + a if count > 1 else j))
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


def volumetric_operator(model, gradient: sp.csr_matrix | None = None) -> sp.csr_matrix:
    """V with (V u)_i = tr(grad u)_i = sum_a (G u_a)_a, for u flattened point-major (N d);
    ``gradient`` is the model's G if already built."""
    n, d = model.size, model.dim
    grad = (gradient_operator(model) if gradient is None else gradient).tocoo()  # rows d*i + b, cols j: (grad_i p)_b
    point, comp = np.divmod(grad.row, d)
    # (grad u_a)_a at i picks row d*i + a of G applied to component a
    return sp.csr_matrix((grad.data, (point, d * grad.col + comp)), shape=(n, n * d))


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

    def __init__(self, problem: Problem, flow: FlowSolver, state: np.ndarray, biot: float = 1.0,
                 strategy: str = "monolithic", drained_bulk_modulus: float | None = None,
                 tolerance: float = 1e-10, max_iterations: int = 200, soil=None,
                 initial_pressure: np.ndarray | None = None, air=None, air_flow: FlowSolver | None = None) -> None:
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
        self.problem, self.flow, self.biot, self.strategy = problem, flow, biot, strategy
        self.tolerance, self.max_iterations = tolerance, max_iterations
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
        for g, (q, sign) in ghost_of.items():
            for _ in range(8):  # a corner ghost's partner may itself be a ghost of another plane
                if q not in ghost_of or index[q] >= 0:
                    break
                q, extra = ghost_of[q]
                sign *= extra
            if index[q] >= 0:  # ghosts of prescribed DOFs keep the prescribed value
                rows.append(g)
                cols.append(index[q])
                vals.append(sign)
        self.expand_u = sp.csr_matrix((vals, (rows, cols)), shape=(n * d, self.u_free.size))
        self.p_free = flow._free
        self.expand_p = flow._expand
        # the mechanics' mirror ghosts carry their partner's pore shift (Problem.mirror_source)
        self._shift_source = problem.mirror_source()
        self.volumetric = volumetric_operator(problem.model, flow.gradient)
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
        the fluid cannot flow, from the unloaded state (pore pressure ``p``, default 0). With a
        nearly incompressible fluid this equal-order u-p system is not inf-sup stable and the
        pressure checkerboards; prefer :meth:`equilibrium` with the known undrained pressure
        there (an unsaturated soil's large storage keeps the step well posed)."""
        return self.step(np.zeros((self.n, self.d)), np.zeros(self.n) if p is None else p, 0.0, load)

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
        u_k, p_k, eps_k = u.ravel(), p_old.copy(), eps_old
        for iteration in range(1, self.max_iterations + 1):
            p_next = split.solve(p_old, p_k, eps_old, eps_k, dt)
            u_k = self._u_full(self._lu_mech.solve(self._mechanics_rhs(load, p_next)), load)
            eps_k = split.volumetric_strain(u_k)
            change = np.linalg.norm(p_next - p_k) / max(np.linalg.norm(p_next), 1e-300)
            p_k = p_next
            if change < self.tolerance and iteration > 1:  # the first flow solve has not seen this step's mechanics
                break
        return CoupledStep(u_k.reshape(self.n, self.d), p_k, iteration)

    # -- diagnostics ----------------------------------------------------------------------------
    def volumetric_strain(self, u: np.ndarray) -> np.ndarray:
        return self.volumetric @ u.ravel()


class FixedStressFlow:
    """The flow half of a fixed-stress split around a mechanics solver (the ADR solver of
    ``poromech.peridynamics.solvers``, or the linear one of :class:`PoroelasticSolver`): given
    the committed pressure and volumetric strain, and the current iterate of both, the next
    pore-water pressure at the free points.

    Saturated (``soil=None``), with ``beta = alpha^2 / K_dr``::

        (S + beta) p^{k+1} + dt L p^{k+1} = S p^n + beta p^k - alpha (eps_v^k - eps_v^n)

    Unsaturated with passive air (``soil`` a :class:`poromech.analytic.richards.VanGenuchtenSoil`,
    its ``storage`` S_s the water's and grains' compressibility, p = p_w = -s): the water balance
    ``n dS_r/dt + S_s dp/dt + alpha S_r d(eps_v)/dt + div q = 0`` (seed 000 Eq. 43 with the
    retention curve's ``(1 - phi^s) dpsi/dt`` and Bishop's chi = S_r, Eq. 78) with
    ``q = -(k k_r(S_e) / mu) grad p`` (Eq. 118), linearised about the iterate as in modified
    Picard (``S_r^{k+1} ~ S_r^k + dS_r/dp (p^{k+1} - p^k)``, which conserves water at
    convergence), with ``alpha_k = alpha S_r(p^k)`` and ``beta = alpha_k^2 / K_dr``::

        (C_k + S_s + beta) p^{k+1} + dt L(c_k) p^{k+1}
            = (C_k + beta) p^k + S_s p^n - n (S_r^k - S_r^n) - alpha_k (eps_v^k - eps_v^n)

    ``C_k = n dS_r/dp`` and ``c_k = k k_r / mu`` at p^k. At convergence (p^{k+1} = p^k) either
    form is the backward-Euler water balance of the coupled step. The mechanics sees the pore
    shift :meth:`pore_shift` (``alpha S_r p_w``, passive air; ``alpha p`` when saturated)."""

    def __init__(self, flow: FlowSolver, biot: float, drained_bulk_modulus: float, soil=None,
                 volumetric: sp.csr_matrix | None = None) -> None:
        if not drained_bulk_modulus > 0:
            raise ValueError("the fixed-stress split needs a positive drained bulk modulus")
        if flow.elevation_head is not None:
            raise ValueError("the fixed-stress flow neglects gravity: give the FlowSolver no elevation_head")
        self.flow = flow
        self.biot = biot
        self.drained_bulk_modulus = drained_bulk_modulus
        self.soil = soil
        self.beta = biot * biot / drained_bulk_modulus
        # eps_v = V u, the correspondence trace (a caller that has built it passes it in)
        self.volumetric = volumetric_operator(flow.model, flow.gradient) if volumetric is None else volumetric
        self._dt = None
        self._lu = None

    def volumetric_strain(self, u: np.ndarray) -> np.ndarray:
        return self.volumetric @ np.ascontiguousarray(u).ravel()

    def complete(self, p: np.ndarray) -> np.ndarray:
        return self.flow.complete(p)

    def at_suction(self, suction: float) -> np.ndarray:
        """The completed state at a uniform suction (p_w = -s)."""
        return self.flow.complete(np.full(self.flow.model.size, -float(suction)))

    @property
    def drained_pressure(self) -> float:
        """The pressure held at the drained points [Pa]."""
        return self.flow.fixed_value

    def water(self, p: np.ndarray) -> np.ndarray:
        """The pore-water pressure of a state [Pa]."""
        return p

    def suction(self, p: np.ndarray) -> np.ndarray:
        """The matric suction of a state, p_a - p_w with p_a = 0 [Pa]."""
        return -p

    def saturation(self, p: np.ndarray) -> np.ndarray:
        """Degree of saturation S_r at the water pressure p (1 where saturated)."""
        if self.soil is None:
            return np.ones_like(p, dtype=float)
        return self.soil.saturation(-np.asarray(p, dtype=float))

    def pore_shift(self, p: np.ndarray) -> np.ndarray:
        """The isotropic stress the pore water adds to the force state, alpha S_r p [Pa]
        (seed 000 Eq. 78 with passive air at p_a = 0)."""
        return self.biot * self.saturation(p) * p

    def solve(self, p_old: np.ndarray, p_iter: np.ndarray, eps_old: np.ndarray, eps_iter: np.ndarray, dt: float) -> np.ndarray:
        if self.soil is not None:
            return self._solve_unsaturated(p_old, p_iter, eps_old, eps_iter, dt)
        flow = self.flow
        free = flow._free
        s = flow.storage[free]
        if self._dt != dt or self._lu is None:
            system = sp.diags(s + self.beta) + dt * (flow.laplacian[free] @ flow._expand)
            self._lu = splu(system.tocsc())
            self._dt = dt
        rhs = (s * p_old[free] + self.beta * p_iter[free] - self.biot * (eps_iter - eps_old)[free]
               - dt * (flow.laplacian[free] @ flow.constant_part()) + dt * flow.source_part()[free])
        p = np.zeros(flow.model.size)
        p[free] = self._lu.solve(rhs)
        return flow.complete(p)

    def _solve_unsaturated(self, p_old, p_iter, eps_old, eps_iter, dt):
        flow, soil = self.flow, self.soil
        free = flow._free
        p_k = flow.complete(p_iter)
        suction = -p_k
        saturation = self.saturation(p_k)
        alpha = self.biot * saturation[free]
        beta = alpha * alpha / self.drained_bulk_modulus
        capacity = soil.capacity(suction)[free]
        conductivity = flow.boundary_conductivity(soil.conductivity(suction), soil.conductivity)
        lap = flow.laplacian_of(conductivity)
        system = sp.diags(capacity + soil.storage + beta) + dt * (lap[free] @ flow._expand)
        sat_change = (saturation - self.saturation(p_old))[free]
        rhs = ((capacity + beta) * p_k[free] + soil.storage * p_old[free] - soil.porosity * sat_change
               - alpha * (eps_iter - eps_old)[free] - dt * (lap[free] @ flow.constant_part()) + dt * flow.source_part()[free])
        p = np.zeros(flow.model.size)
        p[free] = splu(system.tocsc()).solve(rhs)
        return flow.complete(p)


def air_flow_like(water: FlowSolver, soil, air, suction: float) -> FlowSolver:
    """The air's :class:`FlowSolver` for :class:`TwoPhaseFixedStressFlow`: the water's body, held
    points and mirror ghosts (no-flux mirrors stay no-flux; held points and anti-mirror planes
    hold the air at atmospheric pressure, p_a = 0) and bond fraction. Its conductivity and
    storage, at the uniform ``suction``, only satisfy the constructor: the two-phase solve builds
    both from the state."""
    n = water.model.size
    conductivity = np.full(n, float(air.conductivity(soil, suction)))
    storage = np.full(n, soil.porosity * (1.0 - float(soil.saturation(suction))) / air.atmospheric_pressure)
    return FlowSolver(water.model, conductivity, storage, water.fixed, 0.0, water.ghosts, water.partners, water.signs,
                      water.bond_fraction)


class TwoPhaseFixedStressFlow:
    """The flow half of the fixed-stress split for an unsaturated body with active air: the
    pore-water pressure p_w and the pore-air pressure p_a [Pa, gauge, compression positive] are
    both unknowns, ``p`` an (N, 2) array of (p_w, p_a); the suction is ``s = p_a - p_w``. The
    balances per unit volume (seed 000 Eq. 43 for each fluid, with Eqs. 118-123 for the fluxes)::

        d/dt (n S_r + S_s p_w)     + alpha S_r d(eps_v)/dt          + div q_w = 0
        d/dt (n (1 - S_r) rho)     + alpha (1 - S_r) rho d(eps_v)/dt  + div(rho q_a) = 0

    ``rho`` the air density over its atmospheric value (ideal gas, Boyle: divided by rho, the air
    balance is seed 000 Eq. 43 with the isothermal K_a = p_a + p_atm), ``q_w = -(k k_rw/mu_w)
    grad p_w`` and ``q_a = -(k k_ra/mu_a) grad p_a`` (Mualem-van Genuchten relative
    permeabilities, :class:`poromech.analytic.richards.PoreAir`). The force state gets
    Bishop's mean pore pressure (chi = S_r, Eq. 78), ``pore_shift = alpha (S_r p_w + (1 - S_r) p_a)``.

    Each solve linearises the storage terms about the iterate (Newton in them, which
    conserves both fluids at convergence) with the conductivities of the iterate, and adds the
    fixed-stress term: the mechanics answers a change of the mean pressure by
    ``d eps_v ~ alpha d pbar / K_dr``, so each balance carries its coupling weight times
    ``alpha / K_dr (S_r dp_w + (1 - S_r) dp_a)``. Both phases in one sparse solve.

    ``water`` and ``air_flow`` are :class:`FlowSolver` objects on the same body (and the same
    mirror ghosts) with each phase's held points, held values and ghost offsets; their own
    conductivities and storages are not used (the solve builds both from the state)."""

    def __init__(self, water: FlowSolver, air_flow: FlowSolver, biot: float, drained_bulk_modulus: float, soil, air,
                 volumetric: sp.csr_matrix | None = None) -> None:
        if not drained_bulk_modulus > 0:
            raise ValueError("the fixed-stress split needs a positive drained bulk modulus")
        if water.elevation_head is not None or air_flow.elevation_head is not None:
            raise ValueError("the fixed-stress flow neglects gravity: give the FlowSolvers no elevation_head")

        def same(a, b) -> bool:
            return (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))

        if not (same(water.ghosts, air_flow.ghosts) and same(water.partners, air_flow.partners)):
            raise ValueError("the water and air flows must share their mirror ghosts")
        self.flow, self.air_flow = water, air_flow
        self.biot, self.drained_bulk_modulus, self.soil, self.air = biot, drained_bulk_modulus, soil, air
        self.volumetric = volumetric_operator(water.model, water.gradient) if volumetric is None else volumetric
        n = water.model.size
        # one vector (p_w of all points, then p_a): the free unknowns of both phases
        self._expand = sp.block_diag([water._expand, air_flow._expand], format="csr")
        self._free_rows = np.concatenate([water._free, n + air_flow._free])
        self._constant = np.concatenate([water.constant_part(), air_flow.constant_part()])

    def volumetric_strain(self, u: np.ndarray) -> np.ndarray:
        return self.volumetric @ np.ascontiguousarray(u).ravel()

    def complete(self, p: np.ndarray) -> np.ndarray:
        """(N, 2) pressures with each phase's held values and ghosts filled in."""
        p = np.asarray(p, dtype=float)
        return np.column_stack([self.flow.complete(p[:, 0]), self.air_flow.complete(p[:, 1])])

    def at_suction(self, suction: float) -> np.ndarray:
        """The completed state at a uniform suction with the air at atmospheric pressure."""
        n = self.flow.model.size
        return self.complete(np.column_stack([np.full(n, -float(suction)), np.zeros(n)]))

    @property
    def drained_pressure(self) -> np.ndarray:
        """(p_w, p_a) held at the drained points [Pa]."""
        return np.array([self.flow.fixed_value, self.air_flow.fixed_value])

    def water(self, p: np.ndarray) -> np.ndarray:
        return p[:, 0]

    def suction(self, p: np.ndarray) -> np.ndarray:
        return p[:, 1] - p[:, 0]

    def saturation(self, p: np.ndarray) -> np.ndarray:
        return self.soil.saturation(self.suction(p))

    def mean_pressure(self, p: np.ndarray) -> np.ndarray:
        """Bishop's mean pore pressure S_r p_w + (1 - S_r) p_a [Pa]."""
        sat = self.saturation(p)
        return sat * p[:, 0] + (1.0 - sat) * p[:, 1]

    def pore_shift(self, p: np.ndarray) -> np.ndarray:
        return self.biot * self.mean_pressure(p)

    def contents(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(water, air) held per unit volume: n S_r + S_s p_w, n (1 - S_r) rho [-]."""
        from ..analytic.richards import two_phase_storage

        water, gas, *_ = two_phase_storage(self.soil, self.air, p[:, 0], p[:, 1])
        return water, gas

    def _conductivities(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """k k_rw/mu_w and rho k k_ra/mu_a per point; a mirror ghost carries the value of the
        state on its plane where either phase is held there (its extrapolated pressures would
        choke or flood the boundary), else its partner's."""
        soil, air = self.soil, self.air
        suction = self.suction(p)
        c_w = soil.conductivity(suction)
        c_a = air.density_ratio(p[:, 1]) * air.conductivity(soil, suction)
        ghosts = self.flow.ghosts
        if ghosts is not None:
            partners = self.flow.partners
            plane = p[partners].copy()
            held = np.zeros(len(ghosts), bool)
            for phase, flow in enumerate((self.flow, self.air_flow)):
                on_plane = flow.signs < 0 if flow.signs is not None else np.zeros(len(ghosts), bool)
                value = 0.5 * flow.offsets[on_plane] if flow.offsets is not None else 0.0
                plane[on_plane, phase] = value
                held |= on_plane
            s_plane = plane[:, 1] - plane[:, 0]
            c_w[ghosts] = np.where(held, soil.conductivity(s_plane), c_w[partners])
            c_a[ghosts] = np.where(held, air.density_ratio(plane[:, 1]) * air.conductivity(soil, s_plane), c_a[partners])
        return c_w, c_a

    def solve(self, p_old: np.ndarray, p_iter: np.ndarray, eps_old: np.ndarray, eps_iter: np.ndarray, dt: float) -> np.ndarray:
        from ..analytic.richards import two_phase_storage

        flow, air_flow, soil = self.flow, self.air_flow, self.soil
        n = flow.model.size
        p_k, p_n = self.complete(p_iter), self.complete(p_old)
        water, gas, dw_dpw, dw_dpa, da_dpw, da_dpa = two_phase_storage(soil, self.air, p_k[:, 0], p_k[:, 1])
        water_n, gas_n, *_ = two_phase_storage(soil, self.air, p_n[:, 0], p_n[:, 1])
        sat = self.saturation(p_k)
        rho = self.air.density_ratio(p_k[:, 1])
        weight_w, weight_a = self.biot * sat, self.biot * (1.0 - sat) * rho  # of d(eps_v) in each balance
        d_eps = eps_iter - eps_old
        # fixed stress: d eps_v ~ (alpha / K_dr) (S_r dp_w + (1 - S_r) dp_a)
        stress = self.biot / self.drained_bulk_modulus
        j_ww = dw_dpw + weight_w * stress * sat
        j_wa = dw_dpa + weight_w * stress * (1.0 - sat)
        j_aw = da_dpw + weight_a * stress * sat
        j_aa = da_dpa + weight_a * stress * (1.0 - sat)
        c_w, c_a = self._conductivities(p_k)
        lap_w, lap_a = flow.laplacian_of(c_w), air_flow.laplacian_of(c_a)
        system = (sp.block_diag([dt * lap_w, dt * lap_a], format="csr")
                  + sp.diags([np.concatenate([j_ww, j_aa]), j_wa, j_aw], [0, n, -n], format="csr"))
        pw, pa = p_k[:, 0], p_k[:, 1]
        local = np.concatenate([water - water_n + weight_w * d_eps, gas - gas_n + weight_a * d_eps])
        source = np.concatenate([flow.source_part(), air_flow.source_part()])
        # (J + B + dt L) p^{k+1} = (J + B) p^k - (storage residual at p^k) + dt source
        rhs = (np.concatenate([j_ww * pw + j_wa * pa, j_aw * pw + j_aa * pa]) - local + dt * source)[self._free_rows]
        rows = system[self._free_rows]
        x_free = splu((rows @ self._expand).tocsc()).solve(rhs - rows @ self._constant)
        x = self._expand @ x_free + self._constant
        return self.complete(np.column_stack([x[:n], x[n:]]))
