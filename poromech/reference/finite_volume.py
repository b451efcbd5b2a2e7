"""Reference solution of Richards' equation in a column, horizontal (no gravity) or vertical, by
finite volumes: the independent check of the peridynamic unsaturated flow.

Equation (rigid skeleton, passive air at p_a = 0, water pressure p_w = -s)::

    n dS_r/dt + S_s dp_w/dt = d/dx ( k k_r(S_e) / mu  d(p_w + rho_w g x)/dx ),   0 < x < L

(a vertical column, x upward, with ``unit_weight`` rho_w g > 0; horizontal without it)

with van Genuchten retention and Mualem relative permeability (``poromech.porous_media.retention``),
``S_s`` a small storage of the water and skeleton that keeps the saturated zone parabolic.
Boundary conditions: the suction ``boundary_suction`` held at x = 0 from t = 0+, no flux at
x = L; initial suction uniform.

Discretisation: ``cells`` equal cells, unknowns at their centres, face conductivities the
arithmetic mean of the two cells' (at x = 0, of the cell and the boundary value half a cell
away), backward Euler with the modified Picard iteration of Celia, Bouloutas & Zarba (1990,
Water Resour. Res. 26: 1483-1496) -- the saturation is linearised about the last iterate,
``S^{m+1} ~ S^m + C^m (p^{m+1} - p^m)``, which conserves mass exactly at convergence -- and a
tridiagonal solve per iteration. Time steps grow geometrically from ``time_step_start`` and
are halved when the iteration does not converge.
Second order in space, first order in time; its own convergence under refinement is tested.
"""

from __future__ import annotations


import numpy as np
import scipy.sparse as sp
from scipy.linalg import solve_banded

from ..porous_media.retention import VanGenuchtenSoil
from ..porous_media.pore_air import PoreAir, two_phase_storage


def picard_step(soil: VanGenuchtenSoil, p_old: np.ndarray, dt: float, apply_operator, tol: float, max_iterations: int):
    """One backward-Euler step of ``n dS/dt + S_s dp/dt + A(c) p = 0`` by modified Picard;
    ``apply_operator(conductivity, diag, rhs)`` solves ``(diag + A(conductivity)) p = rhs`` with
    the boundary conditions. The reference's own iteration: the peridynamic solver it checks has
    its own (:class:`poromech.peridynamics.flow.UnsaturatedFlowSolver`).
    Returns (p_new, iterations); raises RuntimeError without convergence."""
    sat_old = soil.saturation(-p_old)
    p = p_old.copy()
    scale = max(float(np.max(np.abs(p_old))), 1.0)
    for iteration in range(1, max_iterations + 1):
        s = -p
        cap = soil.capacity(s)
        # (C + S_s)/dt p^{m+1} + A p^{m+1} = C/dt p^m - n (S^m - S^n)/dt + S_s/dt p^n
        diag = (cap + soil.storage) / dt
        rhs = cap / dt * p - soil.porosity * (soil.saturation(s) - sat_old) / dt + soil.storage / dt * p_old
        p_new = apply_operator(soil.conductivity(s), diag, rhs)
        change = float(np.max(np.abs(p_new - p)))
        p = p_new
        if change <= tol * scale:
            return p, iteration
    raise RuntimeError(f"Picard iteration did not converge in {max_iterations} iterations (last change {change:.3g} Pa)")


def cut_until_converged(soil, p, dt, solve, tol, max_iterations, cuts: int = 30):
    """picard_step, halving the step until it converges; returns (p_new, step taken)."""
    for _ in range(cuts):
        try:
            return picard_step(soil, p, dt, solve, tol, max_iterations)[0], dt
        except RuntimeError:
            dt *= 0.5
    raise RuntimeError(f"Picard iteration did not converge even with a step of {dt:.3g} s")


def _column_diagonals(conductivity, k_boundary, h):
    """(off, main, a_b): the diagonals of :func:`_column_operator`'s A (``-off`` above and below
    ``main``) and its boundary coefficient."""
    k_face = 0.5 * (conductivity[1:] + conductivity[:-1]) / h**2  # interior faces
    k_bnd = 0.5 * (conductivity[0] + k_boundary) / (0.5 * h * h)
    main = np.zeros(len(conductivity))
    main[:-1] += k_face
    main[1:] += k_face
    main[0] += k_bnd
    return k_face, main, k_bnd


def _column_operator(conductivity, k_boundary, h):
    """(A, a_b): the finite-volume ``-d/dx(c dp/dx)`` on a column of cells of size ``h`` as a
    sparse matrix, face conductivities the arithmetic means, the face x = 0 half a cell from the
    first centre at a held pressure p_b (its conductivity the mean of the first cell's and
    ``k_boundary``: A p - a_b p_b e_0 is the operator), no flux at the far end."""
    k_face, main, k_bnd = _column_diagonals(conductivity, k_boundary, h)
    return sp.diags([-k_face, main, -k_face], [-1, 0, 1], format="csr"), k_bnd


def _apply_column(off, main, p):
    """A p of the diagonals of :func:`_column_diagonals`."""
    out = main * p
    out[:-1] -= off * p[1:]
    out[1:] -= off * p[:-1]
    return out


def _column_solve(conductivity, k_boundary, h, diag, rhs, p_b, head=None):
    """Solve ``(diag + A(c)) p = rhs`` with the pressure ``p_b`` held on the face x = 0 (see
    :func:`_column_operator`); with ``head`` (the elevation head rho_w g x at the cell centres,
    zero on the face x = 0) the operator acts on the potential p + head."""
    operator, k_bnd = _column_operator(conductivity, k_boundary, h)
    b = rhs.copy() if head is None else rhs - operator @ head
    b[0] += k_bnd * p_b
    banded = np.zeros((3, len(diag)))
    banded[0, 1:] = operator.diagonal(1)
    banded[1] = diag + operator.diagonal()
    banded[2, :-1] = operator.diagonal(-1)
    return solve_banded((1, 1), banded, b)


def richards_column(soil: VanGenuchtenSoil, length: float, cells: int, initial_suction: float, boundary_suction: float,
                    times, time_step_start: float = 1e-3, growth: float = 1.1, time_step_max: float | None = None,
                    tol: float = 1e-9, max_iterations: int = 60, unit_weight: float = 0.0) -> dict[float, np.ndarray]:
    """Suction profiles [Pa] at the cell centres ``(np.arange(cells) + 0.5) * length / cells``
    for each requested time [s]. ``unit_weight`` rho_w g [N/m^3] > 0 makes the column vertical,
    x the height above the held face (the flux then follows the potential p_w + rho_w g x)."""
    if cells < 2 or length <= 0:
        raise ValueError("need at least two cells and a positive length")
    h = length / cells
    p = np.full(cells, -float(initial_suction))
    p_b = -float(boundary_suction)
    out: dict[float, np.ndarray] = {}
    t = 0.0
    dt = time_step_start
    dt_max = time_step_max if time_step_max is not None else np.inf

    k_boundary = soil.conductivity(np.array([boundary_suction]))[0]
    head = unit_weight * (np.arange(cells) + 0.5) * h if unit_weight else None

    def solve(conductivity, diag, rhs):
        return _column_solve(conductivity, k_boundary, h, diag, rhs, p_b, head)

    for target in sorted(times):
        while t < target * (1 - 1e-12):
            step = min(dt, target - t)
            p, step = cut_until_converged(soil, p, step, solve, tol, max_iterations)
            t += step
            dt = min(step * growth, dt_max)
        out[float(target)] = -p.copy()
    return out


def _consolidation_column(height: float, cells: int, modulus: float, step_times, measured_at: float | None):
    """Checked inputs of the consolidation references: (step times, cell size, the share of each
    cell below the measured height, so that the settlement there is sum(eps * share) h)."""
    if cells < 2 or height <= 0 or modulus <= 0:
        raise ValueError("need at least two cells, a positive height and a positive modulus")
    step_times = np.asarray(step_times, dtype=float)
    if np.any(np.diff(np.concatenate([[0.0], step_times])) <= 0):
        raise ValueError("step_times must be positive and increasing")
    h = height / cells
    below = np.clip((height if measured_at is None else measured_at) / h - np.arange(cells), 0.0, 1.0)
    return step_times, h, below


def unsaturated_consolidation_column(soil: VanGenuchtenSoil, modulus: float, biot: float, height: float, cells: int,
                                     initial_suction: float, load: float, step_times, measured_at: float | None = None,
                                     tol: float = 1e-10, max_iterations: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Reference for the coupled unsaturated column: 1-D consolidation (oedometric, no gravity)
    of an unsaturated soil with passive air, loaded at t = 0 by the total stress ``load``
    (compression positive) on its impermeable top and drained at its base, which holds the
    initial suction. Finite volumes in y, backward Euler; the mechanics is eliminated exactly:
    with the pore shift ``phi(p) = alpha S_r(p) p`` (Bishop, chi = S_r) and the constrained
    modulus M, equilibrium of the column gives per cell

        M eps = -load + phi(p) - phi(p0)            (eps: vertical = volumetric strain)

    and the water balance ``n dS_r/dt + S_s dp/dt + alpha S_r d(eps)/dt = d/dy(k k_r/mu dp/dy)``
    is solved for p by a Picard iteration linearised in S_r and eps. The load enters as one
    step of zero length (undrained) from the unloaded state, then one backward-Euler step ends
    at each of ``step_times`` [s] (increasing, > 0): given the simulation's own step times, the
    comparison isolates the spatial discretisation.

    Returns (p_w [Pa] at the cell centres ``y = (i + 1/2) height / cells``, shape
    (1 + len(step_times), cells), the first row the undrained state; settlement [m], positive
    down, per row, of the height ``measured_at`` (default the top))."""
    step_times, h, below = _consolidation_column(height, cells, modulus, step_times, measured_at)
    p0 = -float(initial_suction)
    k_boundary = soil.conductivity(np.array([initial_suction]))[0]

    def shift(p):
        return biot * soil.saturation(-p) * p

    def strain(p):
        return (-load + shift(p) - shift(p0)) / modulus

    def step(p_old, eps_old, dt):
        sat_old = soil.saturation(-p_old)
        p = p_old.copy()
        for _ in range(max_iterations):
            sat = soil.saturation(-p)
            cap = soil.capacity(-p)  # n dS_r/dp
            eps = strain(p)
            dshift = biot * (sat + cap / soil.porosity * p)  # d phi / dp
            residual = soil.porosity * (sat - sat_old) + soil.storage * (p - p_old) + biot * sat * (eps - eps_old)
            diag = cap + soil.storage + biot * sat * dshift / modulus
            if dt > 0:
                rhs = diag * p - residual
                p_new = _column_solve(dt * soil.conductivity(-p), dt * k_boundary, h, diag, rhs, p0)
            else:
                p_new = p - residual / diag
            change = float(np.max(np.abs(p_new - p)))
            p = p_new
            if change <= tol * max(abs(p0), 1.0):
                return p, strain(p)
        raise RuntimeError(f"unsaturated consolidation reference: Picard did not converge in {max_iterations} iterations")

    p, eps = step(np.full(cells, p0), np.zeros(cells), 0.0)
    profiles, settlement = [p], [-np.sum(eps * below) * h]
    t = 0.0
    for t_next in step_times:
        p, eps = step(p, eps, t_next - t)
        t = t_next
        profiles.append(p)
        settlement.append(-np.sum(eps * below) * h)
    return np.array(profiles), np.array(settlement)


def two_phase_consolidation_column(soil: VanGenuchtenSoil, air: PoreAir, modulus: float, biot: float, height: float,
                                   cells: int, initial_suction: float, load: float, step_times,
                                   measured_at: float | None = None, tol: float = 1e-10,
                                   max_iterations: int = 100) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference for the coupled unsaturated column with active air: as
    :func:`unsaturated_consolidation_column`, with the pore air a second unknown. The column
    starts at ``p_w = -s_0``, ``p_a = 0`` (atmospheric); its base holds both (water and air
    drain there), its loaded top is sealed. Per cell, with ``S_r = S_r(p_a - p_w)``, the mean
    pore pressure ``pbar = S_r p_w + (1 - S_r) p_a`` (Bishop, chi = S_r) and
    ``M eps = -load + alpha (pbar - pbar_0)``:

        d/dt (n S_r + S_s p_w)           + alpha S_r d(eps)/dt         = d/dy(k k_rw/mu_w dp_w/dy)
        d/dt (n (1 - S_r) rho)           + alpha (1 - S_r) rho d(eps)/dt = d/dy(rho k k_ra/mu_a dp_a/dy)

    (``rho`` the air density over its atmospheric value). Backward Euler; each step by Newton on
    the cells' storage terms with the conductivities of the last iterate (a Picard iteration in
    them), one sparse solve of both phases per iteration. The load enters as one undrained step,
    then one step ends at each of ``step_times``.

    Returns (p_w, p_a) at the cell centres, each of shape (1 + len(step_times), cells), and the
    settlement [m] per row of the height ``measured_at`` (default the top)."""
    step_times, h, below = _consolidation_column(height, cells, modulus, step_times, measured_at)
    pw0, pa0 = -float(initial_suction), 0.0
    k_water = soil.conductivity(np.array([initial_suction]))[0]
    k_air = air.conductivity(soil, np.array([initial_suction]))[0]  # rho = 1 at the base

    def mean_pressure(pw, pa):
        sat = soil.saturation(pa - pw)
        return sat * pw + (1.0 - sat) * pa

    pbar0 = mean_pressure(np.array([pw0]), np.array([pa0]))[0]

    def strain(pw, pa):
        return (-load + biot * (mean_pressure(pw, pa) - pbar0)) / modulus

    def local(pw, pa, old):
        """The storage part of both residuals per cell (water, air)."""
        water, gas, *_ = two_phase_storage(soil, air, pw, pa)
        sat = soil.saturation(pa - pw)
        rho = air.density_ratio(pa)
        d_eps = strain(pw, pa) - old[2]
        return (water - old[0] + biot * sat * d_eps, gas - old[1] + biot * (1.0 - sat) * rho * d_eps)

    def step(pw, pa, eps_old, dt):
        water, gas, *_ = two_phase_storage(soil, air, pw, pa)
        old = (water, gas, eps_old)
        scale = max(abs(pw0), abs(load), 1.0)  # the pressures reach the order of the load
        for _ in range(max_iterations):
            r_w, r_a = local(pw, pa, old)
            # Jacobian of the storage terms, cell by cell, by central differences (1 Pa)
            dp = 1.0
            jac = []
            for which in (0, 1):
                plus = local(pw + dp * (which == 0), pa + dp * (which == 1), old)
                minus = local(pw - dp * (which == 0), pa - dp * (which == 1), old)
                jac.append(((plus[0] - minus[0]) / (2 * dp), (plus[1] - minus[1]) / (2 * dp)))
            (jww, jaw), (jwa, jaa) = jac  # jac[column][row]
            # the unknowns interleaved (p_w, p_a) cell by cell: a banded system, two off each side
            banded = np.zeros((5, 2 * cells))
            banded[2, 0::2], banded[2, 1::2] = jww, jaa
            banded[1, 1::2], banded[3, 0::2] = jwa, jaw
            if dt > 0:
                off_w, main_w, b_w = _column_diagonals(dt * soil.conductivity(pa - pw), dt * k_water, h)
                off_a, main_a, b_a = _column_diagonals(dt * air.density_ratio(pa) * air.conductivity(soil, pa - pw),
                                                       dt * k_air, h)
                r_w = r_w + _apply_column(off_w, main_w, pw)
                r_a = r_a + _apply_column(off_a, main_a, pa)
                r_w[0] -= b_w * pw0
                r_a[0] -= b_a * pa0
                banded[2, 0::2] += main_w
                banded[2, 1::2] += main_a
                banded[0, 2::2], banded[0, 3::2] = -off_w, -off_a  # a cell's coupling to the next, each phase
                banded[4, 0:-2:2], banded[4, 1:-2:2] = -off_w, -off_a
            residual = np.empty(2 * cells)
            residual[0::2], residual[1::2] = r_w, r_a
            delta = solve_banded((2, 2), banded, -residual)
            pw, pa = pw + delta[0::2], pa + delta[1::2]
            if float(np.max(np.abs(delta))) <= tol * scale:
                return pw, pa
        raise RuntimeError(f"two-phase consolidation reference: no convergence in {max_iterations} iterations")

    pw, pa = step(np.full(cells, pw0), np.full(cells, pa0), np.zeros(cells), 0.0)
    water_p, air_p, settlement = [pw], [pa], [-np.sum(strain(pw, pa) * below) * h]
    t = 0.0
    for t_next in step_times:
        pw, pa = step(pw, pa, strain(pw, pa), t_next - t)
        t = t_next
        water_p.append(pw)
        air_p.append(pa)
        settlement.append(-np.sum(strain(pw, pa) * below) * h)
    return np.array(water_p), np.array(air_p), np.array(settlement)
