"""Solvers for correspondence peridynamics: explicit dynamics and quasi-static load stepping.

* :class:`ExplicitSolver`: velocity Verlet with a stable step from the largest eigenvalue of the
  linearised force operator (power iteration), times a safety factor.
* :class:`QuasiStaticSolver`: adaptive dynamic relaxation (ADR, Kilic & Madenci 2010) for each
  load step, with a fictitious density from the same eigenvalue bound
  (``Lambda >= dt^2 lambda_max / 4``, dt = 1) and the damping
  ``c = 2 sqrt(u^T K_1 u / u^T u)`` from the local diagonal stiffness
  ``K_1,ii = -(f_i^n - f_i^(n-1)) / (Lambda u_dot_i^(n-1/2))``.

ADR needs nothing but the force evaluation that explicit dynamics uses, keeps the per-point
material update local and history-safe (every iteration restarts the return map from the
committed state), and parallelises like the explicit kernel. The implicit alternative with the
same interface (:class:`LoadStepSolver`) is :class:`poromech.peridynamics.newton.NewtonSolver`;
``benchmarks/newton.py`` compares the two.

A load step that does not reach the residual tolerance is reported to the caller, which cuts it;
NaN or runaway displacements raise :class:`poromech.errors.SolverError` naming the worst point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..errors import SolverError
from .model import CorrespondenceModel

if TYPE_CHECKING:
    from .damage import BondDamage


@dataclass
class Problem:
    """Boundary-value problem: constrained DOFs follow ``u = base + load * rate``; body forces
    (force density [N/m^3]) act on the free DOFs; ``pore_shift`` = B (psi_w p_w + psi_a p_a) [Pa]."""

    model: CorrespondenceModel
    constrained: np.ndarray  # (N, d) bool
    base: np.ndarray  # (N, d) prescribed displacement at load 0 [m]
    rate: np.ndarray  # (N, d) prescribed displacement per unit load [m]
    body_force: np.ndarray  # (N, d) [N/m^3]
    pore_shift: np.ndarray | None = None
    mirrors: list[tuple[np.ndarray, np.ndarray, int]] = field(default_factory=list)
    _source: np.ndarray | None = field(default=None, init=False, repr=False)  # see mirror_source

    def add_symmetry_plane(self, axis: int, coordinate: float, side: int = +1) -> None:
        """Mirror symmetry about the plane x[axis] = coordinate: the points beyond it (on the
        side ``side``, +1 above, -1 below) become ghosts whose displacement mirrors their
        partner's (u_n -> -u_n, tangential components kept). The ghost layer must be two horizons
        thick, so that the ghosts bonded to real points have complete families and carry the
        mirrored stress."""
        if side not in (-1, 1):
            raise ValueError(f"side must be +1 or -1, got {side!r}")
        pos = self.model.cloud.positions
        beyond = np.nonzero(side * (pos[:, axis] - coordinate) > 0)[0]
        if beyond.size == 0:
            raise ValueError("no points beyond the symmetry plane to act as ghosts")
        depth = float(np.max(side * (pos[beyond, axis] - coordinate))) + 0.5 * self.model.cloud.spacing
        if depth < 2.0 * self.model.families.horizon - 1e-9:
            raise ValueError(
                f"the ghost layer beyond the symmetry plane is {depth:.4g} m thick; it needs two horizons "
                f"({2.0 * self.model.families.horizon:.4g} m)"
            )
        from scipy.spatial import cKDTree

        mirrored = pos[beyond].copy()
        mirrored[:, axis] = 2.0 * coordinate - mirrored[:, axis]
        dist, partner = cKDTree(pos).query(mirrored)
        if np.max(dist) > 1e-6 * self.model.cloud.spacing:
            raise ValueError("the grid is not symmetric about the plane: ghost points have no mirror partner")
        self.constrained[beyond, :] = True
        self.mirrors.append((beyond, partner, axis))
        if self._source is None:
            self._source = np.arange(self.model.size)
        self._source[beyond] = self._source[partner]

    def prescribed(self, load: float) -> np.ndarray:
        """The displacements [m] the constrained points take at ``load``: base + load * rate."""
        return self.base + load * self.rate

    def enforce_mirrors(self, u: np.ndarray) -> np.ndarray:
        """``u`` with every mirror ghost set to its partner's displacement, mirrored in the plane's
        normal (in place; returned)."""
        for ghosts, partners, axis in self.mirrors:
            u[ghosts] = u[partners]
            u[ghosts, axis] = -u[partners, axis]
        return u

    def mirror_source(self) -> np.ndarray:
        """For each point, the real point whose pore shift it carries: itself, or for a mirror
        ghost its partner (in the order :meth:`enforce_mirrors` applies the planes). The
        mirrored body has the same pressure; a flow's anti-mirror ghosts, which hold a pressure
        on a plane, are a device of the flow, and seen by the mechanics they would load the
        layer next to a drained face with a pressure jump that is not there."""
        return np.arange(self.model.size) if self._source is None else self._source.copy()

    def apply(self, u: np.ndarray, load: float) -> np.ndarray:
        """A copy of ``u`` with the constrained points at their prescribed displacement for ``load``
        and the mirror ghosts enforced."""
        u = u.copy()
        u[self.constrained] = self.prescribed(load)[self.constrained]
        return self.enforce_mirrors(u)

    def residual(self, u: np.ndarray, state: np.ndarray):
        """The residual force density [N/m^3] (internal force of the force state plus body force, zero
        at constrained points) of ``u`` with the material ``state``, and the model's evaluation
        (stress, new state, statuses)."""
        shift = self.pore_shift
        if shift is not None and self._source is not None:
            shift = np.broadcast_to(shift, (self.model.size,))[self._source]
        ev = self.model.evaluate(u, state, shift)
        r = ev.force + self.body_force
        r[self.constrained] = 0.0
        return r, ev

    def reaction(self, force: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Force [N] that the supports exert on the points of ``mask``: minus their internal
        force (the body force there is zero)."""
        vol = self.model.cloud.volumes[mask][:, None]
        return -np.sum(force[mask] * vol, axis=0)


def largest_stiffness_eigenvalue(problem: Problem, state: np.ndarray, u0: np.ndarray, iterations: int = 30, seed: int = 0) -> float:
    """Largest eigenvalue of d(force density)/du on the free DOFs [N/m^4], by power iteration
    with finite-difference directional derivatives about ``u0``."""
    rng = np.random.default_rng(seed)
    free = ~problem.constrained
    v = rng.standard_normal(u0.shape) * free
    base_r, _ = problem.residual(u0, state)
    base_r = base_r.copy()
    scale = max(problem.model.cloud.spacing * 1e-7, 1e-12)
    lam = 0.0
    for _ in range(iterations):
        v /= np.linalg.norm(v)
        r, _ = problem.residual(problem.enforce_mirrors(u0 + scale * v), state)
        w = -(r - base_r) / scale
        w[~free] = 0.0
        lam_new = float(np.vdot(v, w))
        v = w
        if lam > 0 and abs(lam_new - lam) <= 1e-3 * lam:
            lam = lam_new
            break
        lam = lam_new
    return abs(lam) * 1.05  # the Rayleigh quotient approaches from below


def check_finite(u: np.ndarray, r: np.ndarray, where: str, model: CorrespondenceModel) -> None:
    """Stop on NaN/inf, or on a runaway displacement larger than the body itself."""
    pos = model.cloud.positions
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(r))):
        bad = np.nonzero(~np.all(np.isfinite(u), axis=1) | ~np.all(np.isfinite(r), axis=1))[0]
        raise SolverError(f"{where}: NaN or infinite displacement or force at {bad.size} points, first at x = {pos[bad[0]]}")
    size = float(np.max(np.ptp(pos, axis=0)))
    worst = int(np.argmax(np.max(np.abs(u), axis=1)))
    if np.max(np.abs(u[worst])) > size:
        raise SolverError(f"{where}: runaway displacement {np.max(np.abs(u[worst])):.3g} m (body size {size:.3g} m) at x = {pos[worst]}")


def force_floor(problem: Problem) -> float:
    """The force [N] of a strain of 1e-8 across the body: far below any load, far above the
    force evaluation's round-off (the floor of :func:`reference_force`)."""
    cloud = problem.model.cloud
    return 1e-8 * problem.model.p_wave_modulus * float(cloud.volumes.sum()) / float(np.ptp(cloud.positions, axis=0).max())


def reference_force(problem: Problem, force: np.ndarray, vol: np.ndarray, floor: float) -> float:
    """The force [N] a step's residual is measured against: the larger of the support
    reactions and the body forces, and at least ``floor`` (:func:`force_floor`), so that an
    unloaded body is in equilibrium at once instead of chasing round-off."""
    reactions = np.linalg.norm((force * vol)[problem.constrained])
    return max(reactions, np.linalg.norm(problem.body_force * vol), floor)


@dataclass
class StepResult:
    u: np.ndarray
    state: np.ndarray
    stress: np.ndarray
    force: np.ndarray
    deformation_gradient: np.ndarray
    iterations: int
    residual: float
    converged: bool
    worst_point: int = -1


class LoadStepSolver(Protocol):
    """What the load stepping needs of a quasi-static solver: equilibrium at a load from the
    committed state, and what of itself a checkpoint must hold. :class:`QuasiStaticSolver`
    (ADR) and :class:`poromech.peridynamics.newton.NewtonSolver` provide it."""

    problem: Problem

    def solve(self, u_guess: np.ndarray, state: np.ndarray, load: float, where: str = "") -> StepResult:
        """Equilibrium at ``load`` from the committed material ``state`` (not modified); a
        result that did not converge is returned, not raised (the caller cuts the step)."""

    def checkpoint_arrays(self) -> dict:
        """The solver's own arrays a checkpoint must hold (may be empty)."""

    def restore_arrays(self, arrays) -> None:
        """Set the solver from a checkpoint's arrays (those of :meth:`checkpoint_arrays`)."""

    def bonds_changed(self, state: np.ndarray, u: np.ndarray) -> None:
        """The body's bonds broke at ``u`` (material ``state``): re-derive what rests on its
        stiffness."""


@dataclass
class QuasiStaticSolver:
    problem: Problem
    tolerance: float = 1e-4  # residual norm relative to the reaction and body-force norms
    max_iterations: int = 20_000
    density_safety: float = 1.5
    fictitious_density: float = field(default=0.0)
    _force_floor: float | None = field(default=None, init=False, repr=False)

    def prepare(self, state: np.ndarray, u0: np.ndarray) -> None:
        """Sets the fictitious density of ADR from the largest eigenvalue of the stiffness at ``u0``
        (power iteration) times a safety factor, so that the unit pseudo-time step is stable."""
        lam = largest_stiffness_eigenvalue(self.problem, state, u0)
        self.fictitious_density = 0.25 * lam * self.density_safety

    def checkpoint_arrays(self) -> dict:
        """What a checkpoint must hold for this solver: the fictitious density."""
        return {"fictitious_density": self.fictitious_density}

    def restore_arrays(self, arrays) -> None:
        """The fictitious density from a checkpoint's arrays (0, set again on the next solve,
        when it has none)."""
        self.fictitious_density = float(arrays["fictitious_density"]) if "fictitious_density" in arrays else 0.0

    def bonds_changed(self, state: np.ndarray, u: np.ndarray) -> None:
        """Bonds broke: the fictitious density is estimated again at ``u`` and kept if larger.
        A point that loses bonds stiffens the ones left (its shape tensor shrinks, K^-1 grows),
        so the largest eigenvalue can rise above the intact body's; a density set for the
        intact body then lets ADR diverge."""
        if self.fictitious_density > 0.0:
            previous = self.fictitious_density
            self.prepare(state, u)
            self.fictitious_density = max(previous, self.fictitious_density)

    def _force_scale(self, force: np.ndarray, vol: np.ndarray) -> float:
        if self._force_floor is None:  # the body's, fixed: computed once
            self._force_floor = force_floor(self.problem)
        return reference_force(self.problem, force, vol, self._force_floor)

    def solve(self, u_guess: np.ndarray, state: np.ndarray, load: float, where: str = "") -> StepResult:
        """Equilibrium at ``load`` from the committed material ``state`` (not modified)."""
        prob = self.problem
        if self.fictitious_density <= 0.0:
            self.prepare(state, prob.apply(u_guess, load))
        lam = self.fictitious_density
        u = prob.apply(u_guess, load)
        u_start = u.copy()
        r, ev = prob.residual(u, state)
        vol = prob.model.cloud.volumes[:, None]
        scale = self._force_scale(ev.force, vol)
        v = 0.5 * r / lam
        r_old = r.copy()
        norm = np.linalg.norm(r * vol)
        it = 0
        while it < self.max_iterations:
            if norm <= self.tolerance * scale:
                break
            u += v
            if prob.mirrors:
                prob.enforce_mirrors(u)
            r, ev = prob.residual(u, state)
            it += 1
            if it % 200 == 0:
                check_finite(u, r, where, prob.model)
            du = u - u_start
            denom = float(np.vdot(du, du))
            k_local = np.zeros_like(v)
            moving = np.abs(v) > 0
            k_local[moving] = -(r[moving] - r_old[moving]) / (lam * v[moving])
            num = float(np.vdot(du, k_local * du))
            c = 2.0 * np.sqrt(num / denom) if num > 0 and denom > 0 else 0.0
            c = min(c, 1.9)
            v = ((2.0 - c) * v + 2.0 * r / lam) / (2.0 + c)
            r_old[...] = r
            norm = np.linalg.norm(r * vol)
            if it % 50 == 0:
                scale = self._force_scale(ev.force, vol)
        check_finite(u, r, where, prob.model)
        converged = norm <= self.tolerance * scale
        worst = int(np.argmax(np.linalg.norm(r, axis=1)))
        return StepResult(u, ev.state.copy(), ev.stress.copy(), ev.force.copy(), ev.deformation_gradient.copy(),
                          it, norm / scale, converged, worst)


@dataclass
class ExplicitSolver:
    """Velocity Verlet for ``rho u_tt = f_int + b`` with constrained DOFs moving at
    ``rate * load_rate`` (load = load_rate * t). With ``damage``
    (:class:`poromech.peridynamics.damage.BondDamage`) every bond beyond its critical stretch
    at the end of a step breaks before the next step's force: a crack then runs at
    the speed the dynamics give it. A point that loses bonds stiffens the ones it keeps, so the
    step then shrinks to the stable step of :meth:`prepare` times the square root of
    :meth:`~poromech.peridynamics.damage.BondDamage.smallest_shape_ratio` over its value at
    :meth:`prepare` (a notch cut before then is in the estimate already)."""

    problem: Problem
    density: np.ndarray | float  # [kg/m^3]
    safety: float = 0.8
    time_step: float = 0.0
    damage: "BondDamage | None" = None
    prepared_time_step: float = 0.0  # the step of prepare [s]
    _prepared_ratio: float = field(default=1.0, init=False, repr=False)  # the smallest shape ratio then

    def prepare(self, state: np.ndarray, u0: np.ndarray) -> float:
        """Sets and returns the stable explicit time step [s] from the largest stiffness eigenvalue and
        the smallest density (times ``safety``)."""
        lam = largest_stiffness_eigenvalue(self.problem, state, u0)
        rho_min = float(np.min(self.density))
        self.time_step = self.prepared_time_step = self.safety * 2.0 / np.sqrt(lam / rho_min)
        if self.damage is not None:
            self._prepared_ratio = self.damage.smallest_shape_ratio()
        return self.time_step

    def run(self, u: np.ndarray, v: np.ndarray, state: np.ndarray, load_rate: float, steps: int, load0: float = 0.0, callback=None):
        """Advance ``steps`` steps; the material state is committed every step (dynamics)."""
        prob = self.problem
        if self.time_step <= 0:
            self.prepare(state, u)
        dt = self.time_step
        rho = np.broadcast_to(np.asarray(self.density, dtype=float), (prob.model.size,))[:, None]
        r, ev = prob.residual(u, state)
        state = ev.state.copy()
        a = r / rho
        load, t = load0, 0.0
        intact_step = self.prepared_time_step if self.prepared_time_step > 0 else dt
        broken_then = -1
        for step in range(steps):
            if self.damage is not None and self.damage.broken_pairs != broken_then:
                ratio = self.damage.smallest_shape_ratio() / self._prepared_ratio
                dt = self.time_step = min(dt, intact_step * np.sqrt(min(ratio, 1.0)))
                broken_then = self.damage.broken_pairs
            v = v + 0.5 * dt * a
            t += dt
            load = load0 + t * load_rate
            u = u + dt * v
            u[prob.constrained] = prob.prescribed(load)[prob.constrained]
            v[prob.constrained] = (prob.rate * load_rate)[prob.constrained]
            r, ev = prob.residual(u, state)
            if self.damage is not None:  # at the force just evaluated; the next step's force goes without them
                self.damage.break_overstretched(u)
            state = ev.state.copy()
            a = r / rho
            v = v + 0.5 * dt * a
            v[prob.constrained] = (prob.rate * load_rate)[prob.constrained]
            if step % 100 == 0:
                check_finite(u, r, f"explicit step {step} (t = {t:.4g} s)", prob.model)
            if callback is not None:
                callback(step, t, u, v, ev)
        return u, v, state, load
