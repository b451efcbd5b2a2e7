"""Hydro-mechanical coupling strategies of peridynamic bodies: the flow halves of a
fixed-stress split (one interface, :class:`FlowSplit`, for saturated, unsaturated passive-air
and active-air bodies) and :class:`FixedStressSplit`, the split iterated with Aitken's
relaxation around a nonlinear (ADR) mechanics solver. The monolithic strategy and the plain
fixed-stress iteration of a linear skeleton are :class:`poromech.peridynamics.poroelastic.PoroelasticSolver`'s;
it takes its flow half from here too.

Pressures are positive in compression, stresses positive in tension (seed 000).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .flow import FlowSolver, volumetric_operator


class FlowSplit(Protocol):
    """The flow half of a fixed-stress split: what the mechanics and the split loop ask of it.
    ``p`` is the pressure state: (N,) water pressures, or (N, 2) (p_w, p_a) with active air."""

    soil: object | None  # the unsaturated soil, or None when saturated
    air: object | None  # the active pore air, or None when passive

    def volumetric_strain(self, u: np.ndarray) -> np.ndarray:
        """The nonlocal volumetric strain tr(F) - d [-] of the displacement ``u`` [m] at the
        flow's points (zero at points the skeleton does not have)."""
        ...

    def complete(self, p: np.ndarray) -> np.ndarray:
        """``p`` with its held values set (drained faces, ghosts) [Pa]."""
        ...

    def at_suction(self, suction: float) -> np.ndarray:
        """The pressure state of a uniform matric suction s = p_a - p_w [Pa]."""
        ...

    @property
    def drained_pressure(self):
        """The pressure state held on drained faces [Pa]: p_w, or (p_w, p_a) with active air."""
        ...

    def water(self, p: np.ndarray) -> np.ndarray:
        """The pore-water pressure p_w of the state ``p`` [Pa, compression positive]."""
        ...

    def suction(self, p: np.ndarray) -> np.ndarray:
        """The matric suction s = p_a - p_w of the state ``p`` [Pa]."""
        ...

    def saturation(self, p: np.ndarray) -> np.ndarray:
        """The degree of saturation S_r of the state ``p`` [-] (1 saturated)."""
        ...

    def pore_shift(self, p: np.ndarray) -> np.ndarray:
        """The isotropic stress the pore fluids add to the force state [Pa]: alpha times the
        mean pore pressure S_r p_w + (1 - S_r) p_a (seed 000 Eq. 78; p_a = 0 with passive air)."""
        ...

    def solve(self, p_old: np.ndarray, p_iter: np.ndarray, eps_old: np.ndarray, eps_iter: np.ndarray, dt: float) -> np.ndarray:
        """The pressure at the end of a backward-Euler step of ``dt`` [s] from ``p_old`` with
        the skeleton's volumetric strain going from ``eps_old`` to the iterate ``eps_iter``, the
        fixed-stress term lagged at ``p_iter``."""
        ...


class FixedStressFlow(FlowSplit):
    """The flow half of a fixed-stress split around a mechanics solver (the ADR solver of
    ``poromech.peridynamics.solvers``, or the linear one of :class:`PoroelasticSolver`): given
    the committed pressure and volumetric strain, and the current iterate of both, the next
    pore-water pressure at the free points.

    Saturated (``soil=None``), with ``beta = alpha^2 / K_dr``::

        (S + beta) p^{k+1} + dt L p^{k+1} = S p^n + beta p^k - alpha (eps_v^k - eps_v^n)

    Unsaturated with passive air (``soil`` a :class:`poromech.porous_media.retention.VanGenuchtenSoil`,
    its ``storage`` S_s the water's and grains' compressibility, p = p_w = -s): the water balance
    ``n dS_r/dt + S_s dp/dt + alpha S_r d(eps_v)/dt + div q = 0`` (seed 000 Eq. 43 with the
    retention curve's ``(1 - phi^s) dpsi/dt`` and Bishop's chi = S_r, Eq. 78) with
    ``q = -(k k_r(S_e) / mu) grad p`` (Eq. 118), linearised about the iterate as in modified
    Picard (``S_r^{k+1} ~ S_r^k + dS_r/dp (p^{k+1} - p^k)``, which conserves water at
    convergence), with ``alpha_k = alpha S_r(p^k)`` and ``beta = alpha_k^2 / K_dr``::

        (C_k + S_s + beta) p^{k+1} + dt L(c_k) p^{k+1}
            = (C_k + beta) p^k + S_s p^n - n (S_r^k - S_r^n) - alpha_k (eps_v^k - eps_v^n)

    ``C_k = n dS_r/dp`` and ``c_k = k k_r / mu`` at p^k (each bond's the mean over the pressures
    between its ends, :meth:`FlowSolver.bond_conductivity`). At convergence (p^{k+1} = p^k) either
    form is the backward-Euler water balance of the coupled step. The mechanics sees the pore
    shift :meth:`pore_shift` (``alpha S_r p_w``, passive air; ``alpha p`` when saturated)."""

    air = None  # the pore air is passive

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
        lap = flow.laplacian_at(p_k, soil.conductivity)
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


class TwoPhaseFixedStressFlow(FlowSplit):
    """The flow half of the fixed-stress split for an unsaturated body with active air: the
    pore-water pressure p_w and the pore-air pressure p_a [Pa, gauge, compression positive] are
    both unknowns, ``p`` an (N, 2) array of (p_w, p_a); the suction is ``s = p_a - p_w``. The
    balances per unit volume (seed 000 Eq. 43 for each fluid, with Eqs. 118-123 for the fluxes)::

        d/dt (n S_r + S_s p_w)     + alpha S_r d(eps_v)/dt          + div q_w = 0
        d/dt (n (1 - S_r) rho)     + alpha (1 - S_r) rho d(eps_v)/dt  + div(rho q_a) = 0

    ``rho`` the air density over its atmospheric value (ideal gas, Boyle: divided by rho, the air
    balance is seed 000 Eq. 43 with the isothermal K_a = p_a + p_atm), ``q_w = -(k k_rw/mu_w)
    grad p_w`` and ``q_a = -(k k_ra/mu_a) grad p_a`` (Mualem-van Genuchten relative
    permeabilities, :class:`poromech.porous_media.pore_air.PoreAir`). The force state gets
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
        from ..porous_media.pore_air import two_phase_storage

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
        from ..porous_media.pore_air import two_phase_storage

        flow, air_flow, soil = self.flow, self.air_flow, self.soil
        n = flow.model.size
        p_k, p_n = self.complete(p_iter), self.complete(p_old)
        water, gas, dw_dpw, dw_dpa, da_dpw, da_dpa = two_phase_storage(soil, self.air, p_k[:, 0], p_k[:, 1])
        water_n, gas_n, *_ = two_phase_storage(soil, self.air, p_n[:, 0], p_n[:, 1])
        sat = self.saturation(p_k)
        rho = self.air.density_ratio(p_k[:, 1])
        weight_w, weight_a = self.biot * sat, self.biot * (1.0 - sat) * rho  # of d(eps_v) in each balance
        d_eps = np.zeros(n)  # the skeleton's points come first; the flow's own ghosts have no strain
        d_eps[: np.size(eps_iter)] = eps_iter - eps_old
        # fixed stress: d eps_v ~ (alpha / K_dr) (S_r dp_w + (1 - S_r) dp_a)
        stress = self.biot / self.drained_bulk_modulus
        j_ww = dw_dpw + weight_w * stress * sat
        j_wa = dw_dpa + weight_w * stress * (1.0 - sat)
        j_aw = da_dpw + weight_a * stress * sat
        j_aa = da_dpa + weight_a * stress * (1.0 - sat)
        c_w, c_a = self._conductivities(p_k)
        lap_w, lap_a = flow.laplacian_of(c_w), air_flow.laplacian_of(c_a)
        system = (_diagonal_blocks(dt * lap_w, dt * lap_a)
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


def _diagonal_blocks(upper: sp.csr_matrix, lower: sp.csr_matrix) -> sp.csr_matrix:
    """[[upper, 0], [0, lower]] of two CSR matrices, from their arrays (``sp.block_diag`` goes
    through COO and took a quarter of a two-phase flow solve)."""
    upper, lower = upper.tocsr(), lower.tocsr()
    indptr = np.concatenate([upper.indptr, lower.indptr[1:] + upper.indptr[-1]])
    indices = np.concatenate([upper.indices, lower.indices + upper.shape[1]])
    shape = (upper.shape[0] + lower.shape[0], upper.shape[1] + lower.shape[1])
    return sp.csr_matrix((np.concatenate([upper.data, lower.data]), indices, indptr), shape=shape)


class FixedStressIteration(Protocol):
    """The fixed-stress family: one coupled step iterated between a mechanics solve and a flow
    solve of a :class:`FlowSplit`. ``mechanics(p)`` solves the skeleton with the pressure state
    ``p`` in its force state and returns ``(result, eps_v)`` (``result`` None when it did not
    converge); ``flow(p_k, eps_k)`` is the flow half's next pressure from the iterate. Returns
    ``(result, p, eps_v, iterations)``, ``p`` None when the mechanics failed."""

    tolerance: float
    max_iterations: int

    def iterate(self, mechanics, flow, p_old: np.ndarray, eps_old: np.ndarray, drained_pressure):
        """One coupled step from the pressure ``p_old`` and volumetric strain ``eps_old``
        (see the class docstring for the arguments and what it returns)."""
        ...


class PlainFixedStress(FixedStressIteration):
    """Flow first, then mechanics, until the pressure changes by less than ``tolerance``
    relative to itself (at least two passes: the first flow solve has not seen the step's
    mechanics). Converges at the fixed-stress rate on an elastic skeleton (Mikelic & Wheeler
    2013); the linear column's strategy."""

    def __init__(self, tolerance: float, max_iterations: int) -> None:
        self.tolerance, self.max_iterations = tolerance, max_iterations

    def iterate(self, mechanics, flow, p_old, eps_old, drained_pressure=None):
        p_k, eps_k, result = p_old.copy(), eps_old, None
        for iteration in range(1, self.max_iterations + 1):
            p_next = flow(p_k, eps_k)
            result, eps_k = mechanics(p_next)
            if result is None:
                return None, None, eps_k, iteration
            change = np.linalg.norm(p_next - p_k) / max(np.linalg.norm(p_next), 1e-300)
            p_k = p_next
            if change < self.tolerance and iteration > 1:
                break
        return result, p_k, eps_k, iteration


class AitkenFixedStress(FixedStressIteration):
    """Mechanics first, then flow, with Aitken's dynamic relaxation of the pressure update
    (Irons & Tuck 1969; Kuettler & Wall 2008), until the update is below ``tolerance``
    relative to the excess over the drained pressure (pressures under ``floor`` [Pa] count as
    settled). Plastic states soften the skeleton and the plain iteration then crawls; the
    nonlinear specimen's strategy."""

    floor = 1.0  # [Pa]

    def __init__(self, tolerance: float, max_iterations: int) -> None:
        self.tolerance, self.max_iterations = tolerance, max_iterations

    def iterate(self, mechanics, flow, p_old, eps_old, drained_pressure):
        p_k = p_old.copy()
        omega, r_prev = 1.0, None
        for iteration in range(1, self.max_iterations + 1):
            result, eps_k = mechanics(p_k)
            if result is None:
                return None, None, eps_k, iteration
            r = flow(p_k, eps_k) - p_k
            # relative to the excess over the drained pressure (the suction itself can be far larger)
            change = np.linalg.norm(r) / max(np.linalg.norm(p_k + r - drained_pressure), self.floor * np.sqrt(r.size))
            if change < self.tolerance:
                p_k = p_k + r
                break
            if r_prev is not None:
                dr = r - r_prev
                omega = float(np.clip(-omega * np.vdot(r_prev, dr) / max(np.vdot(dr, dr), 1e-300), 0.05, 2.0))
            p_k = p_k + omega * r
            r_prev = r
        return result, p_k, eps_k, iteration


class FixedStressSplit:
    """A coupled load step of a nonlinear peridynamic body: the ADR mechanics
    (:class:`poromech.peridynamics.solvers.QuasiStaticSolver`) with the current pore pressure in
    the force state (and, for a law that reads the suction, the current suction and degree of
    saturation in each point's state), and the flow half ``flow`` (:class:`FlowSplit`),
    iterated by a member of the fixed-stress family (default :class:`AitkenFixedStress` with
    ``tolerance`` and ``max_iterations``)."""

    def __init__(self, flow: FlowSplit, law, tolerance: float, max_iterations: int,
                 iteration: FixedStressIteration | None = None) -> None:
        self.flow, self.law = flow, law
        self.iteration = iteration or AitkenFixedStress(tolerance, max_iterations)
        self.hydraulic_state = law.reads_suction and flow.soil is not None

    def solve(self, solver, problem, guess, state, load, where, p_old, eps_old, dt):
        """One coupled step to ``load`` over ``dt`` [s] from the committed pressure ``p_old`` and
        volumetric strain ``eps_old``: (mechanics result, (p, eps_v, split iterations)), the
        second None when the mechanics did not converge. Leaves ``problem.pore_shift`` at the
        final pressure."""
        split, law = self.flow, self.law
        last = {"result": None}

        points = problem.model.size  # the flow's body may reach beyond the skeleton (its own ghosts)

        def mechanics(p):
            problem.pore_shift = split.pore_shift(p)[:points]
            state_k = state
            if self.hydraulic_state:
                state_k = state.copy()
                state_k[:, law.suction_index] = np.maximum(split.suction(p)[:points], 0.0)
                state_k[:, law.saturation_index] = split.saturation(p)[:points]
            previous = last["result"]
            result = solver.solve(guess if previous is None else previous.u, state_k, load, where)
            last["result"] = result
            if not result.converged:
                return None, None
            return result, split.volumetric_strain(result.u)

        result, p, eps, iterations = self.iteration.iterate(
            mechanics, lambda p_k, eps_k: split.solve(p_old, p_k, eps_old, eps_k, dt), p_old, eps_old, split.drained_pressure)
        if p is None:
            return last["result"], None
        problem.pore_shift = split.pore_shift(p)[:points]
        return result, (p, eps, iterations)
