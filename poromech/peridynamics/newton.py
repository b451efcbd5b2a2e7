"""Newton-Krylov for quasi-static load steps of a correspondence body: the implicit alternative
to adaptive dynamic relaxation (:class:`poromech.peridynamics.solvers.QuasiStaticSolver`), with
the same interface, so that a scenario picks either (``numerics.solver = "adr" | "newton"``).

Each Newton iteration solves ``K du = -r`` on the free degrees of freedom, ``r`` the residual
force density and ``K = dr/du`` the analytic consistent tangent
(:class:`~poromech.peridynamics.tangent.TangentOperator`), by GMRES (the tangent of a
non-associated law, and the geometric terms of ``P = J sigma F^-T``, are not symmetric) to the
Eisenstat-Walker forcing tolerance (choice 2: ``eta_k = 0.9 (|r_k| / |r_k-1|)^2``, so that early
iterations are solved loosely and the last ones tightly enough for Newton's quadratic rate).

Why matrix-free: the tangent's stencil reaches two horizons, so assembled it would hold about
eight times as many entries as the body has bonds (3-D, horizon 3 dx), and one product with it
would move more bytes than a force evaluation does. Applied, it costs two passes over the bonds.

Preconditioning: none by default, because none that was tried paid for itself. The tangent's
spectrum is narrow for a discretised elliptic operator (the nonlocal stencil bounds its largest
eigenvalue by about M / delta^2 instead of M / h^2: a condition number of about 500 on the
coarse seed specimen), but half of it is a cluster near 1 % of the largest eigenvalue: the
zero-energy modes, held only by the small penalty (G_s = 0.005 in the seed). The option
``preconditioning = "bond-amg"`` is the stiffness of a bond-based body on the same families,
each bond a spring ``w_b (kappa n (x) n + (c_i + c_j) 1)`` along its direction ``n``
(``kappa`` giving the P-wave modulus of the stiffest point), symmetric positive definite, one
horizon wide, built once and factored by smoothed-aggregation multigrid (pyamg) with the
translations as near null space. It halves the GMRES iterations at the elastic state but its
V-cycle costs about three tangent products: its springs are stiff exactly on the zero-energy
modes that the tangent leaves soft. ``benchmarks/newton.py`` measures both.

Line search: the full step is cut by halves while the residual norm does not fall (Armijo,
1e-4). Newton on an elastic-plastic body can stall: the residual is only piecewise smooth
where points cross the yield surface, and a softening, dilating specimen (the coupled example
at OCR 8) had a tangent exact to 4e-9 and still crept from 1e-2 to 9e-3 of the reactions over
four iterations, until the line search found no lower residual. A step whose line search
cannot lower the residual, or that reaches ``max_iterations``, is handed to ``fallback`` from
Newton's last iterate (ADR in the scenarios: it only needs the force, and relaxes through
such states). Handing a crawling step over earlier, after four iterations that each gained
less than 10 %, gained nothing (0.61 against 0.62 times the speed of ADR in the same command
on the coupled example). Without a fallback the step is reported as not converged, and the
load stepping cuts it as it does for ADR. Every iteration restarts the law's return map from the
committed state, so the history is safe.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, gmres

from .solvers import LoadStepSolver, Problem, QuasiStaticSolver, StepResult, check_finite, force_floor, reference_force


def _free_dof_map(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """For each of the body's DOFs (N, d): the free DOF whose value it takes (-1 for a
    prescribed one) and the sign (a mirror ghost's normal component is its partner's negated)."""
    free = ~problem.constrained
    index = np.zeros(problem.constrained.shape)
    index[free] = np.arange(1, int(free.sum()) + 1)
    problem.enforce_mirrors(index)  # linear: a ghost takes its partner's (signed) index
    return np.abs(index).astype(np.int64) - 1, np.sign(index)


def bond_preconditioner(problem: Problem) -> sp.csr_matrix:
    """The bond-based stiffness on the free DOFs (see the module docstring), symmetric positive
    definite [N/m^4]; a neighbour that is prescribed holds its end fixed, a mirror ghost moves
    with its partner."""
    model = problem.model
    fam, d = model.families, model.dim
    owners = fam.owners()
    nbrs = fam.neighbors
    unit = fam.bonds / fam.lengths[:, None]
    weighted_volume = np.trace(model.shape_tensor, axis1=1, axis2=2)
    # kappa: a bond-based body whose P-wave modulus is M has kappa = M d (d + 2) / (3 m)
    kappa = model.p_wave_modulus * d * (d + 2) / 3.0 / weighted_volume
    k_pair = 0.5 * (kappa[owners] + kappa[nbrs])
    c_pair = model.stab[owners] + model.stab[nbrs]
    blocks = model.weights[:, None, None] * (k_pair[:, None, None] * unit[:, :, None] * unit[:, None, :]
                                             + c_pair[:, None, None] * np.eye(d))
    dof, sign = _free_dof_map(problem)
    n_free = int((~problem.constrained).sum())
    row_dof = np.where(problem.constrained, -1, dof)  # a ghost's equations are not equations
    rows, cols, vals = [], [], []
    for a in range(d):
        row = row_dof[owners, a]
        for e in range(d):
            k = blocks[:, a, e]
            own = (row >= 0) & (row_dof[owners, e] >= 0)  # + k for the owner's own v_i
            rows.append(row[own])
            cols.append(row_dof[owners[own], e])
            vals.append(k[own])
            col = dof[nbrs, e]  # - k for the neighbour's v_j, through the free DOF it follows
            other = (row >= 0) & (col >= 0)
            rows.append(row[other])
            cols.append(col[other])
            vals.append(-k[other] * sign[nbrs[other], e])
    vol = model.cloud.volumes
    matrix = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_free, n_free)).tocsr()
    # a symmetric matrix for the multigrid: the force density times the owner's volume
    free_points = np.nonzero(~problem.constrained)[0]
    matrix = sp.diags(vol[free_points]) @ matrix
    return (0.5 * (matrix + matrix.T)).tocsr()


@dataclass
class NewtonSolver:
    """Newton-Krylov for one load step; the interface of
    :class:`~poromech.peridynamics.solvers.QuasiStaticSolver` (``solve``, ``checkpoint_arrays``,
    ``restore_arrays``). ``tolerance`` is the residual norm relative to the reactions and body
    forces (the ADR's measure); ``max_iterations`` Newton iterations per step; GMRES runs at most
    ``max_krylov`` iterations per Newton iteration; ``fallback`` solves a step on which Newton
    stalls (see the module docstring)."""

    problem: Problem
    tolerance: float = 1e-4
    max_iterations: int = 30
    max_krylov: int = 150
    krylov_tolerance: float = 0.1  # the first forcing term, and the loosest
    preconditioning: Literal["none", "bond-amg"] = "none"  # see the module docstring
    fallback: LoadStepSolver | None = None
    linear_iterations: int = field(default=0, init=False)  # GMRES iterations of the last solve
    fallback_steps: int = field(default=0, init=False)  # solves handed to the fallback, all told
    residual_history: list[float] = field(default_factory=list, init=False)  # of the last solve, relative
    _preconditioner: LinearOperator | None = field(default=None, init=False, repr=False)
    _floor: float | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.preconditioning not in ("none", "bond-amg"):
            raise ValueError(f"preconditioning must be 'none' or 'bond-amg', got {self.preconditioning!r}")
        if not (0.0 < self.krylov_tolerance < 1.0):
            raise ValueError(f"krylov_tolerance must lie in (0, 1), got {self.krylov_tolerance!r}")

    def checkpoint_arrays(self) -> dict:
        """What a checkpoint must hold for this solver: its fallback's (the preconditioner is
        rebuilt)."""
        return self.fallback.checkpoint_arrays() if self.fallback is not None else {}

    def restore_arrays(self, arrays) -> None:
        """The fallback's arrays (see :meth:`checkpoint_arrays`)."""
        if self.fallback is not None:
            self.fallback.restore_arrays(arrays)

    def bonds_changed(self, state: np.ndarray, u: np.ndarray) -> None:
        """Bonds broke: the preconditioner is rebuilt on its next use, and the fallback told."""
        self._preconditioner = None
        if self.fallback is not None:
            self.fallback.bonds_changed(state, u)

    def preconditioner(self) -> LinearOperator:
        """The multigrid V-cycle of :func:`bond_preconditioner`, built on first use."""
        if self.preconditioning == "none":
            return None
        if self._preconditioner is None:
            try:
                import pyamg
            except ImportError as exc:
                raise ImportError("the bond-amg preconditioner needs pyamg: pip install 'poromech[amg]'") from exc

            matrix = bond_preconditioner(self.problem)
            d = self.problem.model.dim
            components = np.nonzero(~self.problem.constrained)[1]
            near_null = np.stack([(components == a).astype(float) for a in range(d) if np.any(components == a)], axis=1)
            hierarchy = pyamg.smoothed_aggregation_solver(matrix, B=near_null, max_coarse=500)
            self._preconditioner = hierarchy.aspreconditioner(cycle="V")
        return self._preconditioner

    def solve(self, u_guess: np.ndarray, state: np.ndarray, load: float, where: str = "") -> StepResult:
        """Equilibrium at ``load`` from the committed material ``state`` (not modified)."""
        prob = self.problem
        model = prob.model
        free = ~prob.constrained
        vol = model.cloud.volumes[:, None]
        weight = np.broadcast_to(vol, free.shape)[free]  # residual in forces [N]: the ADR's norm
        if self._floor is None:
            self._floor = force_floor(prob)
        precondition = self.preconditioner()
        u = prob.apply(u_guess, load)
        density = getattr(self.fallback, "fictitious_density", None)
        if density is not None and density <= 0.0:
            # ADR's density from the first solve's (elastic) state, as ADR alone sets it (and a
            # checkpoint keeps it): from a yielded state its stiffness bound is too low, and ADR
            # diverges once points unload
            self.fallback.prepare(state, u)
        r, ev = prob.residual(u, state)
        norm = np.linalg.norm(r * vol)
        scale = reference_force(prob, ev.force, vol, self._floor)
        self.linear_iterations = 0
        self.residual_history = [norm / scale]
        eta = self.krylov_tolerance
        norm_prev = None
        it, failed = 0, False
        while it < self.max_iterations and norm > self.tolerance * scale:
            tangent = model.tangent(ev)
            full = np.zeros_like(u)

            def stiffness(x, tangent=tangent, full=full):
                full[free] = x
                prob.enforce_mirrors(full)
                return -(tangent.apply(full)[free] * weight)

            operator = LinearOperator((weight.size, weight.size), matvec=stiffness, dtype=float)
            if norm_prev is not None:  # Eisenstat-Walker choice 2, safeguarded
                eta = min(self.krylov_tolerance, max(0.9 * (norm / norm_prev) ** 2, 0.9 * eta * eta, 1e-6))
            counts = [0]
            step, _ = gmres(operator, r[free] * weight, rtol=eta, atol=0.0, restart=self.max_krylov, maxiter=1,
                            M=precondition, callback=lambda _: counts.__setitem__(0, counts[0] + 1),
                            callback_type="pr_norm")
            self.linear_iterations += counts[0]
            du = np.zeros_like(u)
            du[free] = step
            prob.enforce_mirrors(du)
            alpha, best = 1.0, None
            for _ in range(8):
                trial = u + alpha * du
                r_trial, ev = prob.residual(trial, state)
                norm_trial = np.linalg.norm(r_trial * vol)
                if np.isfinite(norm_trial) and (best is None or norm_trial < best[0]):
                    best = (norm_trial, alpha)
                if norm_trial <= (1.0 - 1e-4 * alpha) * norm:
                    break
                alpha *= 0.5
            it += 1
            if best is None or best[0] >= norm:
                failed = True
                break
            if best[1] != alpha:  # the last trial was not the best one: evaluate that again
                r_trial, ev = prob.residual(u + best[1] * du, state)
                norm_trial = best[0]
                alpha = best[1]
            u = u + alpha * du
            r = r_trial
            norm_prev, norm = norm, norm_trial
            scale = reference_force(prob, ev.force, vol, self._floor)
            self.residual_history.append(norm / scale)
        if failed:  # the state of ev is the last trial's: evaluate the iterate that stands
            r, ev = prob.residual(u, state)
        check_finite(u, r, where, model)
        converged = bool(norm <= self.tolerance * scale)
        if not converged and self.fallback is not None:
            self.fallback_steps += 1
            result = self.fallback.solve(u, state, load, where)
            result.iterations += it
            return result
        worst = int(np.argmax(np.linalg.norm(r, axis=1)))
        return StepResult(u, ev.state.copy(), ev.stress.copy(), ev.force.copy(), ev.deformation_gradient.copy(),
                          it, norm / scale, converged, worst)


def load_step_solver(problem: Problem, method: Literal["adr", "newton"], tolerance: float, adr_iterations: int,
                     newton_iterations: int) -> LoadStepSolver:
    """The load-step solver ``method`` names for ``problem``: ADR, or Newton with ADR as the
    fallback for a step on which it stalls; both to the residual ``tolerance`` relative to the
    reactions, within their iteration limits."""
    adr = QuasiStaticSolver(problem, tolerance, adr_iterations)
    if method == "adr":
        return adr
    if method == "newton":
        return NewtonSolver(problem, tolerance, newton_iterations, fallback=adr)
    raise ValueError(f"the load-step solver must be 'adr' or 'newton', got {method!r}")
