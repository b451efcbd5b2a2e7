"""Peridynamic Darcy flow through the correspondence principle (seed 000 Eqs. 105, 118-123).

Operators on a body's families (``poromech.peridynamics.model.CorrespondenceModel``), as sparse
matrices (SciPy CSR), with the per-bond weight ``w_b = omega beta V_j`` and shape tensor ``K``::

    grad_i Phi = sum_b w_b (Phi_j - Phi_i) K_i^-1 xi          nonlocal potential gradient (105)
    q_i        = -(k_r k / mu)_i grad_i Phi                   Darcy flux (118)
    div_i q    = sum_b w_b (K_i^-1 q_i + K_j^-1 q_j) . xi       from the mass flow state
                                                              Q = omega rho q K^-1 xi (122-123)

``div`` is pairwise antisymmetric, so sum_i V_i div_i q = 0 for every q: fluid mass is conserved
to round-off. The gradient is exact for linear fields at points with complete families, and so
is the divergence of a constant flux (zero).

``FlowSolver`` integrates the saturated, rigid-skeleton storage equation
``S dp/dt = -div q + source`` by backward Euler (sparse LU, factorised once per step size). Boundary
conditions act through fictitious layers two horizons thick: points held at a prescribed
pressure, or mirror ghosts whose pressure copies (no flux, ``sign = +1``) or negates (p = 0 on
the plane, ``sign = -1``) that of their mirror image inside. The coupled hydro-mechanical solver
builds on these operators.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.sparse.linalg import splu

from ..stepping.loop import Integrator, Trial
from .model import CorrespondenceModel


def gradient_operator(model: CorrespondenceModel) -> sp.csr_matrix:
    """G with (G p)[d * i + a] = (grad_i p)_a; shape (N d, N)."""
    fam = model.families
    n, d = model.size, model.dim
    owner = np.repeat(np.arange(n), np.diff(fam.offsets))
    kinv_xi = np.einsum("bac,bc->ba", model.shape_tensor_inverse[owner], fam.bonds)  # K_i^-1 xi
    coeff = model.weights[:, None] * kinv_xi  # (B, d)
    rows = (d * owner[:, None] + np.arange(d)).ravel()
    cols_j = np.repeat(fam.neighbors, d)
    cols_i = np.repeat(owner, d)
    data = coeff.ravel()
    mat = sp.coo_matrix((np.concatenate([data, -data]), (np.concatenate([rows, rows]), np.concatenate([cols_j, cols_i]))), shape=(n * d, n))
    return mat.tocsr()


def divergence_operator(model: CorrespondenceModel) -> sp.csr_matrix:
    """D with (D q)[i] = sum_b w_b (K_i^-1 q_i + K_j^-1 q_j) . xi; shape (N, N d)."""
    fam = model.families
    n, d = model.size, model.dim
    owner = np.repeat(np.arange(n), np.diff(fam.offsets))
    # (K^-1 q) . xi = q . (K^-T xi); K is symmetric
    kinv = model.shape_tensor_inverse
    vec_i = model.weights[:, None] * np.einsum("bac,bc->ba", kinv[owner], fam.bonds)
    vec_j = model.weights[:, None] * np.einsum("bac,bc->ba", kinv[fam.neighbors], fam.bonds)
    rows = np.repeat(owner, d)
    cols_i = (d * owner[:, None] + np.arange(d)).ravel()
    cols_j = (d * fam.neighbors[:, None] + np.arange(d)).ravel()
    mat = sp.coo_matrix((np.concatenate([vec_i.ravel(), vec_j.ravel()]), (np.concatenate([rows, rows]), np.concatenate([cols_i, cols_j]))), shape=(n, n * d))
    return mat.tocsr()


def volumetric_operator(model, gradient: sp.csr_matrix | None = None) -> sp.csr_matrix:
    """V with (V u)_i = tr(grad u)_i = sum_a (G u_a)_a, for u flattened point-major (N d);
    ``gradient`` is the model's G if already built."""
    n, d = model.size, model.dim
    grad = (gradient_operator(model) if gradient is None else gradient).tocoo()  # rows d*i + b, cols j: (grad_i p)_b
    point, comp = np.divmod(grad.row, d)
    # (grad u_a)_a at i picks row d*i + a of G applied to component a
    return sp.csr_matrix((grad.data, (point, d * grad.col + comp)), shape=(n, n * d))


def _bond_pairs(model: CorrespondenceModel):
    """(owner, neighbour, coefficient 2 d w_b / m_ij) of every bond: the bond-based operator is
    this coefficient times the pair mean of the conductivity."""
    fam = model.families
    owner = np.repeat(np.arange(model.size), np.diff(fam.offsets))
    m = np.trace(model.shape_tensor, axis1=1, axis2=2)
    return owner, fam.neighbors, 2.0 * model.dim * model.weights / (0.5 * (m[owner] + m[fam.neighbors]))


def bond_operator(model: CorrespondenceModel, conductivity: np.ndarray) -> sp.csr_matrix:
    """(B p)_i = -2 d sum_b w_b c_ij (p_j - p_i) / m_ij, c_ij and m_ij the pair means of the
    conductivity and the weighted volume m = tr K: a bond-based approximation of -div(c grad p)
    that conserves mass pairwise (w_b V_i = omega beta V_i V_j is symmetric)."""
    n = model.size
    owner, neighbour, base = _bond_pairs(model)
    coeff = base * 0.5 * (conductivity[owner] + conductivity[neighbour])
    off = sp.coo_matrix((-coeff, (owner, neighbour)), shape=(n, n))
    return (off + sp.diags(np.bincount(owner, coeff, minlength=n))).tocsr()


def _point_blocks(matrix: sp.csr_matrix, dim: int, by_rows: bool):
    """A CSR operator between point values and vector fields (components ``dim``, point-major)
    as point pairs, each with its ``dim`` coefficients: for the divergence (N x N d, by columns)
    the pairs (i, j) with D[i, (j, a)], for the gradient (N d x N, by rows) the pairs (j, k)
    with G[(j, a), k]. Returns (indptr over the first point, second point, (pairs, dim) values)."""
    coo = matrix.tocoo()
    rows, cols = coo.row.astype(np.int64), coo.col.astype(np.int64)
    if by_rows:
        first, second, component = rows // dim, cols, rows % dim
        n = matrix.shape[0] // dim
    else:
        first, second, component = rows, cols // dim, cols % dim
        n = matrix.shape[0]
    keys, pair = np.unique(first * n + second, return_inverse=True)
    values = np.zeros((keys.size, dim))
    np.add.at(values, (pair, component), coo.data)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(keys // n, minlength=n))]).astype(np.int64)
    return indptr, (keys % n).astype(np.int64), values


def _structure(matrix: sp.csr_matrix) -> sp.csr_matrix:
    """The matrix with every stored entry, zeros included, set to 1."""
    ones = matrix.tocsr(copy=True)
    ones.data = np.ones_like(ones.data)
    return ones


@njit(cache=True)
def _correspondence_data(indptr, indices, d_indptr, d_point, d_values, g_indptr, g_point, g_values, conductivity, scale,
                         out):
    """Adds ``scale * (D diag(c) G)`` into ``out``, the data of a CSR pattern (indptr, indices)
    that holds every entry of the product; D and G as point pairs (:func:`_point_blocks`), so
    that each (i, j, k) finds its place in the row once for all components; c per point."""
    n = indptr.size - 1
    dim = d_values.shape[1]
    where = np.empty(n, np.int64)  # column -> position in the current row
    weight = np.empty(dim)
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            where[indices[p]] = p
        for q in range(d_indptr[i], d_indptr[i + 1]):
            j = d_point[q]
            for a in range(dim):
                weight[a] = scale * d_values[q, a] * conductivity[j]
            for t in range(g_indptr[j], g_indptr[j + 1]):
                s = 0.0
                for a in range(dim):
                    s += weight[a] * g_values[t, a]
                out[where[g_point[t]]] += s


class ConductivityLaplacian:
    """L(c) p ~ -div(c grad p) for any per-point conductivity c on one body: the convex blend
    of the correspondence operator with the bond-based one. The correspondence operator
    div(c grad p) alone has zero-energy modes (the hourglass pattern has zero nonlocal
    gradient), so a jump in p would never diffuse away; the bond-based operator
    -2d sum_b w_b c_ij (p_j - p_i) / m_ij approximates the same -div(c grad p) (since
    sum_b w_b (p_j - p_i) -> K : grad grad p / 2 and K = m/d 1) and has no such modes, so the
    blend removes them without losing consistency.

    The sparsity pattern is found once; each call fills it (a Numba kernel for the
    correspondence part, pair means for the bond part), which is what a flow solver that
    rebuilds L at every iteration (Richards, the unsaturated split) needs."""

    def __init__(self, model: CorrespondenceModel, bond_fraction: float, gradient: sp.csr_matrix | None = None,
                 divergence: sp.csr_matrix | None = None) -> None:
        n = model.size
        self.n, self.dim, self.bond_fraction = n, model.dim, bond_fraction
        grad = (gradient_operator(model) if gradient is None else gradient).tocsr()
        div = (divergence_operator(model) if divergence is None else divergence).tocsr()
        self._operands = (*_point_blocks(div, self.dim, by_rows=False), *_point_blocks(grad, self.dim, by_rows=True))
        self._owner, self._neighbour, self._base = _bond_pairs(model)
        bonds = sp.coo_matrix((np.ones(self._owner.size), (self._owner, self._neighbour)), shape=(n, n))
        # the pattern from the operators' structure, not their values: a broken bond's entries
        # are zeros that the product would drop, yet the kernel visits them
        pattern = (_structure(div) @ _structure(grad) + bonds + sp.identity(n)).tocsr()
        pattern.sort_indices()
        self._indptr, self._indices = pattern.indptr.astype(np.int64), pattern.indices.astype(np.int64)
        keys = np.repeat(np.arange(n, dtype=np.int64), np.diff(self._indptr)) * n + self._indices
        self._at_pair = np.searchsorted(keys, self._owner.astype(np.int64) * n + self._neighbour)
        self._at_owner = np.searchsorted(keys, self._owner.astype(np.int64) * (n + 1))

    def __call__(self, conductivity: np.ndarray, bond_conductivity: np.ndarray | None = None) -> sp.csr_matrix:
        """L(c) for the per-point ``conductivity``; ``bond_conductivity`` (one value per bond, in
        the families' order) replaces the pair means c_ij of the bond-based part."""
        conductivity = np.ascontiguousarray(conductivity, dtype=float)
        data = np.zeros(self._indices.size)
        f = self.bond_fraction
        if f < 1.0:  # -(1 - f) div(c grad p)
            _correspondence_data(self._indptr, self._indices, *self._operands, conductivity, -(1.0 - f), data)
        if f > 0.0:
            pair = (0.5 * (conductivity[self._owner] + conductivity[self._neighbour]) if bond_conductivity is None
                    else bond_conductivity)
            coeff = f * self._base * pair
            data -= np.bincount(self._at_pair, coeff, minlength=data.size)
            data += np.bincount(self._at_owner, coeff, minlength=data.size)
        return sp.csr_matrix((data, self._indices, self._indptr), shape=(self.n, self.n))


def blended_laplacian(model: CorrespondenceModel, conductivity: np.ndarray, bond_fraction: float,
                      gradient: sp.csr_matrix | None = None, divergence: sp.csr_matrix | None = None) -> sp.csr_matrix:
    """L(c) of :class:`ConductivityLaplacian`, once (for many conductivities, keep the object)."""
    return ConductivityLaplacian(model, bond_fraction, gradient, divergence)(conductivity)


_GAUSS_POINTS, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(4)


def path_mean(conductivity_of_pressure, p_a: np.ndarray, p_b: np.ndarray) -> np.ndarray:
    """The mean of c(p) over the pressures between ``p_a`` and ``p_b``,
    ``int_0^1 c(p_a + t (p_b - p_a)) dt`` (four-point Gauss-Legendre): the Kirchhoff mean
    ``(Phi(p_b) - Phi(p_a)) / (p_b - p_a)`` with ``Phi = int c dp``, and c at the common
    pressure where the two meet."""
    p_a, p_b = np.broadcast_arrays(np.asarray(p_a, dtype=float), np.asarray(p_b, dtype=float))
    t = 0.5 * (_GAUSS_POINTS[:, None] + 1.0)
    values = conductivity_of_pressure((p_a.ravel() + t * (p_b - p_a).ravel()).ravel()).reshape(t.size, -1)
    return (0.5 * _GAUSS_WEIGHTS @ values).reshape(p_a.shape)


@dataclass
class FlowSolver:
    """Backward Euler for S dp/dt = div((k/mu) grad p) with Dirichlet points.

    ``conductivity`` k k_r / mu per point [m^2/(Pa s)], ``storage`` S per point [1/Pa],
    ``fixed`` a mask of points whose pressure is held at ``fixed_value`` [Pa] (a value, or an
    array over the points).

    ``elevation_head`` (optional, [Pa] per point, rho_w g z) makes the flow act on the fluid
    potential Phi = p + rho_w g z (seed 000 Eqs. 103-105) instead of p: the flux is
    -c grad Phi, and a no-flux mirror copies Phi (its ghosts then get the offset
    rho_w g (z_partner - z_ghost) in p); an anti-mirror holding p_b on a plane is unchanged."""

    model: CorrespondenceModel
    conductivity: np.ndarray
    storage: np.ndarray
    fixed: np.ndarray
    fixed_value: float | np.ndarray = 0.0  # one value, or one per point
    ghosts: np.ndarray | None = None  # indices of mirror ghost points
    partners: np.ndarray | None = None  # their mirror images (free points)
    signs: np.ndarray | None = None  # +1: no-flux plane; -1: p = 0 on the plane
    bond_fraction: float = 0.3  # share of the bond-based operator in the blend (see ConductivityLaplacian)
    offsets: np.ndarray | None = None  # p_ghost = sign p_partner + offset (2 p_b: p = p_b on the plane)
    source: np.ndarray | None = None  # fluid volume injected per unit volume and time [1/s] (prescribed flux)
    elevation_head: np.ndarray | None = None  # rho_w g z per point [Pa]: the flow acts on p + rho_w g z

    def __post_init__(self) -> None:
        if np.any(self.conductivity < 0) or np.any(self.storage <= 0):
            raise ValueError("conductivity must be non-negative and storage positive")
        if not 0.0 <= self.bond_fraction <= 1.0:
            raise ValueError("bond_fraction must lie in [0, 1]")
        d = self.model.dim
        self.gradient = gradient_operator(self.model)
        self.divergence = divergence_operator(self.model)
        self.flux_operator = -sp.diags(np.repeat(self.conductivity, d)) @ self.gradient  # q = F p
        self._assembler = ConductivityLaplacian(self.model, self.bond_fraction, self.gradient, self.divergence)
        self.laplacian = self._assembler(self.conductivity)
        n = self.model.size
        ghost = np.zeros(n, dtype=bool)
        if self.ghosts is not None:
            ghost[self.ghosts] = True
            if np.any(ghost[self.partners]) or np.any(self.fixed[self.partners]):
                raise ValueError("mirror partners must be free points")
        self._ghost_mask = ghost
        self._free = np.nonzero(~self.fixed & ~ghost)[0]
        # p_full = E p_free + p_fixed: ghosts follow their partners
        index = -np.ones(n, dtype=np.int64)
        index[self._free] = np.arange(self._free.size)
        rows = list(self._free)
        cols = list(range(self._free.size))
        vals = [1.0] * self._free.size
        if self.ghosts is not None:
            rows += list(self.ghosts)
            cols += list(index[self.partners])
            vals += list(self.signs if self.signs is not None else np.ones(len(self.ghosts)))
        self._expand = sp.csr_matrix((vals, (rows, cols)), shape=(n, self._free.size))
        if self.elevation_head is not None:
            self.elevation_head = np.asarray(self.elevation_head, dtype=float)
            if self.ghosts is not None:  # a no-flux mirror copies the potential, not the pressure
                signs = self.signs if self.signs is not None else np.ones(len(self.ghosts))
                shift = np.where(signs > 0, self.elevation_head[self.partners] - self.elevation_head[self.ghosts], 0.0)
                self.offsets = shift if self.offsets is None else self.offsets + shift
        self._dt = None
        self._lu = None
        self._bond_ends = None  # of bond_conductivity, found on its first call

    def add_conductance(self, operator: sp.csr_matrix) -> None:
        """Add a conductance operator (N, N) [1/(Pa s)] to the body's L p, e.g. the flow along
        its cracks (:meth:`poromech.peridynamics.damage.CrackFlow.laplacian`); the next step
        factorises the system again."""
        self.laplacian = (self.laplacian + operator).tocsr()
        self._dt = None

    def laplacian_of(self, conductivity: np.ndarray, bond_conductivity: np.ndarray | None = None) -> sp.csr_matrix:
        """The blended operator L(c) of this body for another conductivity per point (e.g. the
        unsaturated k k_r / mu of the current state) [m^2/(Pa s) per m^2]; ``bond_conductivity``
        (per bond, :meth:`bond_conductivity`) replaces the pair means in its bond-based part."""
        return self._assembler(conductivity, bond_conductivity)

    def laplacian_at(self, p: np.ndarray, conductivity_of_suction, path_mean: bool = True) -> sp.csr_matrix:
        """L(c) at the completed pressures ``p`` [Pa] for a conductivity of the suction s = -p
        (passive air): per point with the ghosts' values of :meth:`boundary_conductivity` and,
        with ``path_mean``, per bond (:meth:`bond_conductivity`)."""
        conductivity = self.boundary_conductivity(conductivity_of_suction(-p), conductivity_of_suction)
        bonds = self.bond_conductivity(p, lambda pressure: conductivity_of_suction(-pressure)) if path_mean else None
        return self.laplacian_of(conductivity, bonds)

    def bond_conductivity(self, p: np.ndarray, conductivity_of_pressure) -> np.ndarray:
        """Each bond's conductivity for a pressure-dependent c(p) [m^2/(Pa s)]: the mean of c over
        the pressures between its two ends (:func:`path_mean`), so that the bond's flux
        c_ij (p_j - p_i) is the difference of the Kirchhoff potential Phi = int c dp between
        them. The bond-based operator then is the unit-conductivity one acting on Phi: exact
        in c for steady one-dimensional flow whatever the bond's length, and as consistent as
        the unit operator where Phi is smooth (c_ij = c((p_i + p_j)/2) + O((p_j - p_i)^2)). A
        pair mean of the ends instead carries the wet end's conductivity across a drying
        front a horizon wide, and the front runs ahead.

        ``p`` the pressures of the points (completed, :meth:`complete`). A bond reaching a
        ghost that holds p_b on its plane (an anti-mirror, p_g = 2 p_b - p_k) gets the
        Kirchhoff potential mirrored the same way, Phi_g = 2 Phi(p_b) - Phi(p_k): its mean is
        the pressure-weighted blend of the means from each end to the plane (clipped to
        their range when the two ends lie on either side of p_b)."""
        owner, neighbour = self._assembler._owner, self._assembler._neighbour
        p = np.asarray(p, dtype=float)
        if self._bond_ends is None:
            self._bond_ends = self._balance_bonds()
        pairs, reverse, crossing, inner, ghost, partner, plane = self._bond_ends
        conductivity_at_ends = conductivity_of_pressure(p)
        mean = 0.5 * (conductivity_at_ends[owner] + conductivity_at_ends[neighbour])  # bonds no balance reads
        mean[pairs] = path_mean(conductivity_of_pressure, p[owner[pairs]], p[neighbour[pairs]])
        mean[reverse] = mean[pairs]
        if crossing.size:
            drop_i, drop_k = plane - p[inner], plane - p[partner]
            mean_i, mean_k = path_mean(conductivity_of_pressure, p[inner], plane), path_mean(conductivity_of_pressure, p[partner], plane)
            total, scale = drop_i + drop_k, np.abs(drop_i) + np.abs(drop_k)
            blend = np.where(np.abs(total) > 1e-9 * scale, (mean_i * drop_i + mean_k * drop_k) / np.where(total == 0, 1.0, total),
                             0.5 * (mean_i + mean_k))
            mean[crossing] = np.clip(blend, np.minimum(mean_i, mean_k), np.maximum(mean_i, mean_k))
        return mean

    def _balance_bonds(self):
        """The bonds :meth:`bond_conductivity` evaluates, once: each pair with a free end (one
        direction, and the reverse bond's index), and the bonds from a free point to a ghost
        that holds a pressure on its plane (with the free end, the ghost's partner and the
        plane's pressure)."""
        owner, neighbour = self._assembler._owner, self._assembler._neighbour
        n = self.model.size
        free = np.zeros(n, bool)
        free[self._free] = True
        pairs = np.nonzero((owner < neighbour) & (free[owner] | free[neighbour]))[0]
        key = owner.astype(np.int64) * n + neighbour
        order = np.argsort(key)
        reverse = order[np.searchsorted(key, neighbour.astype(np.int64)[pairs] * n + owner[pairs], sorter=order)]
        partner, plane = np.full(n, -1), np.zeros(n)
        if self.ghosts is not None and self.signs is not None:
            held = self.signs < 0
            partner[self.ghosts[held]] = self.partners[held]
            if self.offsets is not None:
                plane[self.ghosts[held]] = 0.5 * self.offsets[held]
        ghost_end = np.where(partner[neighbour] >= 0, neighbour, owner)
        inner_end = np.where(partner[neighbour] >= 0, owner, neighbour)
        crossing = np.nonzero((partner[ghost_end] >= 0) & free[inner_end])[0]
        ghost = ghost_end[crossing]
        return pairs, reverse, crossing, inner_end[crossing], ghost, partner[ghost], plane[ghost]

    def potential(self, p: np.ndarray) -> np.ndarray:
        """The fluid potential the flow acts on: p, or p + rho_w g z with an elevation head [Pa]."""
        return p if self.elevation_head is None else p + self.elevation_head

    def gravity_part(self, laplacian: sp.csr_matrix) -> np.ndarray:
        """``laplacian @ (rho_w g z)``: what the elevation head adds to L p (zeros without one)."""
        return np.zeros(self.model.size) if self.elevation_head is None else laplacian @ self.elevation_head

    def flux(self, p: np.ndarray) -> np.ndarray:
        """Darcy flux q = -(k/mu) grad Phi per point, (N, d) [m/s]."""
        return (self.flux_operator @ self.potential(p)).reshape(self.model.size, self.model.dim)

    def complete(self, p: np.ndarray) -> np.ndarray:
        """Pressures with the fixed values and the mirror ghosts filled in."""
        p = np.asarray(p, dtype=float).copy()
        p[self.fixed] = np.broadcast_to(self.fixed_value, p.shape)[self.fixed]
        if self.ghosts is not None:
            p[self.ghosts] = (self.signs if self.signs is not None else 1.0) * p[self.partners]
            if self.offsets is not None:
                p[self.ghosts] += self.offsets
        return p

    def set_face_flux(self, layer: np.ndarray, flux: float, area: float) -> None:
        """Prescribe an inflow ``flux`` [m/s] (volume per unit area and time; negative draws
        fluid out) through a face of ``area`` [m^2]: it enters as a uniform source in the points
        of ``layer``, the layer of points next to the face (the peridynamic counterpart of a flux
        condition, which has no boundary integral to carry it)."""
        volume = float(np.sum(self.model.cloud.volumes[layer]))
        if not volume > 0:
            raise ValueError("the flux layer holds no points")
        if self.source is None:
            self.source = np.zeros(self.model.size)
        self.source[layer] += flux * area / volume

    def source_part(self) -> np.ndarray:
        """The source term per point [1/s] (zeros without a prescribed flux)."""
        return np.zeros(self.model.size) if self.source is None else self.source

    def constant_part(self) -> np.ndarray:
        """The part of the completed pressure that does not depend on the free pressures
        (fixed values and ghost offsets): p_full = E p_free + constant_part."""
        c = np.where(self.fixed, self.fixed_value, 0.0)
        if self.ghosts is not None and self.offsets is not None:
            c[self.ghosts] += self.offsets
        return c

    def step(self, p: np.ndarray, dt: float) -> np.ndarray:
        """p at t + dt from p at t."""
        free = self._free
        if self._dt != dt:
            system = sp.diags(self.storage[free]) / dt + (self.laplacian[free] @ self._expand)
            self._lu = splu(system.tocsc())
            self._dt = dt
        p = self.complete(p)
        rhs = (self.storage[free] / dt * p[free] - self.laplacian[free] @ self.constant_part() + self.source_part()[free]
               - self.gravity_part(self.laplacian)[free])
        p[free] = self._lu.solve(rhs)
        return self.complete(p)

    def outflow_across(self, p: np.ndarray, region: np.ndarray) -> float:
        """Fluid volume per unit time leaving ``region`` through the bonds that cross its
        boundary [m^3/s], summed bond by bond (independently of the assembled matrix)."""
        fam = self.model.families
        p = self.complete(p)
        owner = np.repeat(np.arange(self.model.size), np.diff(fam.offsets))
        crossing = region[owner] & ~region[fam.neighbors]
        i, j, xi, w = owner[crossing], fam.neighbors[crossing], fam.bonds[crossing], self.model.weights[crossing]
        q = self.flux(p)
        kinv = self.model.shape_tensor_inverse
        corr = w * (np.einsum("bac,bc,ba->b", kinv[i], xi, q[i]) + np.einsum("bac,bc,ba->b", kinv[j], xi, q[j]))
        d = self.model.dim
        m = np.trace(self.model.shape_tensor, axis1=1, axis2=2)
        coeff = 2.0 * d * w * 0.5 * (self.conductivity[i] + self.conductivity[j]) / (0.5 * (m[i] + m[j]))
        phi = self.potential(p)
        bond = coeff * (phi[i] - phi[j])
        volumes = self.model.cloud.volumes[i]
        return float(np.sum(volumes * ((1.0 - self.bond_fraction) * corr + self.bond_fraction * bond)))

    def boundary_conductivity(self, conductivity: np.ndarray, of_suction) -> np.ndarray:
        """``conductivity`` with its ghost entries filled in for a pressure-dependent
        conductivity ``of_suction(s)``: a no-flux mirror ghost carries its partner's value; a ghost
        holding a prescribed pressure on its plane carries the value at that pressure (its own
        extrapolated pressure would choke or flood the boundary)."""
        conductivity = conductivity.copy()
        if self.ghosts is not None:
            conductivity[self.ghosts] = conductivity[self.partners]
            held = self.signs < 0 if self.signs is not None else np.zeros(len(self.ghosts), bool)
            held_pressure = 0.5 * self.offsets[held] if self.offsets is not None else np.zeros(int(held.sum()))
            conductivity[self.ghosts[held]] = of_suction(-held_pressure)
        return conductivity

    def fluid_volume_rate(self, p: np.ndarray) -> np.ndarray:
        """-V_i div_i q [m^3/s]: the rate at which each point gains fluid volume."""
        return -self.model.cloud.volumes * (self.divergence @ (self.flux_operator @ self.potential(self.complete(p))))


def over_body(mask: np.ndarray, body: CorrespondenceModel) -> np.ndarray:
    """A mask of the skeleton's points over a flow body that may reach beyond them
    (:func:`flow_body_beyond`: the skeleton's points come first), False on the flow's own points."""
    out = np.zeros(body.size, bool)
    out[: mask.size] = mask
    return out


def hold_ghosts_of_held(held: np.ndarray, ghosts: np.ndarray, partners: np.ndarray, signs: np.ndarray):
    """Mirror ghosts whose partner is held (a :class:`FlowSolver` wants free partners) hold the
    pressure themselves: returns (held, ghosts, partners, signs) with those moved from the ghosts
    to the held points."""
    keep = ~held[partners]
    held = held.copy()
    held[ghosts[~keep]] = True
    return held, ghosts[keep], partners[keep], signs[keep]


def flow_body_beyond(model: CorrespondenceModel, planes: list[tuple[int, float]]) -> CorrespondenceModel:
    """The body of a flow that reaches beyond the mechanics' ``model`` across the ``planes``
    [(axis, coordinate)] (faces that drain but are free for the skeleton): the model's points,
    first and in their order, then the mirror images across each plane of its points within two
    horizons of it on the inside (their volumes copied; a corner beyond two planes is reached
    from the images of the first). Their families are built on the whole body, so that
    :func:`mirror_ghosts` with sign -1 on these planes gives the points next to the face complete
    families, as at a drained symmetry plane; the skeleton never sees them."""
    from scipy.spatial import cKDTree

    from ..geometry.cloud import PointCloud
    from ..geometry.families import build_families

    cloud, horizon = model.cloud, model.families.horizon
    positions, volumes = cloud.positions.copy(), cloud.volumes.copy()
    centre = positions.mean(axis=0)
    for axis, coordinate in planes:
        outward = 1.0 if coordinate > centre[axis] else -1.0
        near = np.nonzero((outward * (coordinate - positions[:, axis]) > 0)
                          & (outward * (coordinate - positions[:, axis]) < 2.0 * horizon))[0]
        images = positions[near].copy()
        images[:, axis] = 2.0 * coordinate - images[:, axis]
        distance, _ = cKDTree(positions).query(images)
        new = distance > 1e-6 * cloud.spacing  # a point already there (the model's own layers) stays
        positions = np.vstack([positions, images[new]])
        volumes = np.concatenate([volumes, volumes[near[new]]])
    body = PointCloud(positions, volumes, cloud.spacing, cloud.thickness)
    return CorrespondenceModel(body, build_families(body, horizon), model.law, 1.0, 0.0, model.influence)


def mirror_ghosts(positions: np.ndarray, inside: np.ndarray, planes: list[tuple[int, float, int]], spacing: float):
    """Ghost points outside the region ``inside`` and their mirror images across ``planes``
    [(axis, coordinate, sign)]: a point beyond several planes is reflected across each, and its
    sign is the product of theirs. Returns (ghosts, partners, signs)."""
    from scipy.spatial import cKDTree

    tree = cKDTree(positions[inside])
    inside_index = np.nonzero(inside)[0]
    centre = positions[inside].mean(axis=0)
    outward = {(axis, coordinate): (1.0 if coordinate > centre[axis] else -1.0) for axis, coordinate, _ in planes}
    ghosts, partners, signs = [], [], []
    for g in np.nonzero(~inside)[0]:
        x = positions[g].copy()
        sign = 1.0
        crossed = False
        for _ in range(8):  # a thin region may need several reflections
            moved = False
            for axis, coordinate, plane_sign in planes:
                if (x[axis] - coordinate) * outward[(axis, coordinate)] > 0:
                    x[axis] = 2.0 * coordinate - x[axis]
                    sign *= plane_sign
                    moved = crossed = True
            if not moved:
                break
        if not crossed:
            continue
        dist, k = tree.query(x)
        if dist > 1e-6 * spacing:
            raise ValueError(f"ghost at {positions[g]} has no mirror image inside")
        ghosts.append(g)
        partners.append(inside_index[k])
        signs.append(sign)
    return np.array(ghosts, dtype=np.int64), np.array(partners, dtype=np.int64), np.array(signs)


@dataclass
class UnsaturatedFlowSolver:
    """Richards' equation on a rigid peridynamic body (passive air; gravity through the flow's
    elevation head, if it has one):
    ``n dS_r/dt + S_s dp_w/dt = div(k k_r(S_e)/mu grad p_w)`` (seed 000 Eqs. 43, 118-123 with the
    retention curve's ``(1 - phi^s) dpsi/dt``), backward Euler with the modified Picard
    iteration of Celia, Bouloutas & Zarba (1990) on the peridynamic operator rebuilt with the
    current conductivity (the saturation linearised about the last iterate, which conserves
    water at convergence); a step whose iteration does not converge is halved. Each bond's
    conductivity is the mean of k k_r / mu over the pressures between its ends
    (``conductivity_mean = "path"``, :meth:`FlowSolver.bond_conductivity`: fronts keep their
    speed) or, for comparison, the mean of its ends' values (``"arithmetic"``). ``flow``
    supplies the body, the ghosts and their offsets (a prescribed suction s_b on a plane is an
    anti-mirror with offset -2 s_b)."""

    flow: FlowSolver
    soil: object  # poromech.porous_media.retention.VanGenuchtenSoil
    tolerance: float = 1e-9
    max_iterations: int = 60
    max_cuts: int = 30
    conductivity_mean: str = "path"  # of each bond: "path" (FlowSolver.bond_conductivity) or "arithmetic" (of its ends)

    def __post_init__(self) -> None:
        if self.conductivity_mean not in ("path", "arithmetic"):
            raise ValueError(f"conductivity_mean must be 'path' or 'arithmetic', not {self.conductivity_mean!r}")

    def _solve(self, p_free, diag, rhs):
        """Solves ``(diag + L(c(p))) p' = rhs`` at the free points, c at the iterate ``p_free``."""
        flow = self.flow
        free = flow._free
        lap = flow.laplacian_at(flow.complete(self._p_free_to_full(p_free)), self.soil.conductivity,
                                self.conductivity_mean == "path")
        system = sp.diags(diag) + lap[free] @ flow._expand
        b = rhs - lap[free] @ flow.constant_part() + flow.source_part()[free] - flow.gravity_part(lap)[free]
        return splu(system.tocsc()).solve(b)

    def _p_free_to_full(self, p_free):
        p = np.zeros(self.flow.model.size)
        p[self.flow._free] = p_free
        return p

    def step(self, p: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
        """(p_w at t + dt', dt') with dt' <= dt (halved until the iteration converges) [Pa]."""
        p_free = self.flow.complete(p)[self.flow._free]
        for _ in range(self.max_cuts):
            try:
                new_free = self._picard(p_free, dt)
                return self.flow.complete(self._p_free_to_full(new_free)), dt
            except RuntimeError:
                dt *= 0.5
        raise RuntimeError(f"Picard iteration did not converge even with a step of {dt:.3g} s")

    def _picard(self, p_old: np.ndarray, dt: float) -> np.ndarray:
        """One backward-Euler step of ``n dS/dt + S_s dp/dt + L(c) p = 0`` at the free points."""
        soil = self.soil
        sat_old = soil.saturation(-p_old)
        p = p_old.copy()
        scale = max(float(np.max(np.abs(p_old))), 1.0)
        for _ in range(self.max_iterations):
            s = -p
            cap = soil.capacity(s)
            # (C + S_s)/dt p^{m+1} + L p^{m+1} = C/dt p^m - n (S^m - S^n)/dt + S_s/dt p^n
            diag = (cap + soil.storage) / dt
            rhs = cap / dt * p - soil.porosity * (soil.saturation(s) - sat_old) / dt + soil.storage / dt * p_old
            p_new = self._solve(p, diag, rhs)
            change = float(np.max(np.abs(p_new - p)))
            p = p_new
            if change <= self.tolerance * scale:
                return p
        raise RuntimeError(f"Picard iteration did not converge in {self.max_iterations} iterations (last change {change:.3g} Pa)")


@dataclass
class FlowState:
    stop: int  # output times reached
    t: float  # [s]
    p: np.ndarray  # pore-water pressure [Pa, compression positive]


class FlowStepping(Integrator[FlowState]):
    """A flow solver with ``step(p, dt) -> (p, dt taken)`` (:class:`UnsaturatedFlowSolver`) as
    an integrator of the stepping loop, from ``p0`` to each of ``stop_times`` [s]."""

    def __init__(self, solver, stop_times, p0: np.ndarray) -> None:
        self.solver, self.stop_times, self.p0 = solver, [float(t) for t in stop_times], p0
        self.stops = len(self.stop_times)

    def init(self) -> FlowState:
        return FlowState(0, 0.0, self.p0)

    def remaining(self, state: FlowState) -> float:
        return self.stop_times[state.stop] - state.t

    def attempt(self, state: FlowState, size: float):
        target = self.stop_times[state.stop]
        if not state.t < target * (1 - 1e-12):
            return Trial(FlowState(state.stop + 1, state.t, state.p), empty=True)
        p, taken = self.solver.step(state.p, size)
        t = state.t + taken
        return Trial(FlowState(state.stop + (0 if t < target * (1 - 1e-12) else 1), t, p), size_taken=taken)

    def arrays(self, state: FlowState) -> dict:
        return dict(stop=state.stop, t=state.t, p=state.p)

    def restore(self, arrays) -> FlowState:
        return FlowState(int(arrays["stop"]), float(arrays["t"]), arrays["p"])

