"""Bond damage of correspondence peridynamics: bonds that break, irreversibly, at a critical
stretch, and the load-step solver that re-equilibrates a body after they break.

A broken bond leaves the body entirely: its weight ``w_b`` (:mod:`poromech.peridynamics.kernels`)
becomes 0 from both ends, so it drops out of the shape tensors K_i, the deformation gradients,
the force state, the zero-energy penalty and every flow operator built from the model's
weights. The kernels are the same with damage on or off; only the weights change.

**Criterion.** A bond breaks when its stretch ``s = |Y| / |xi| - 1`` exceeds the critical
stretch ``s_c`` (:func:`critical_stretch`). ``s_c`` comes from the fracture energy G_c as in
Silling & Askari (2005, Comput. Struct. 83, 1526): G_c is the energy of the bonds that cross a
unit area of crack surface, each at its breaking point. A correspondence bond has no energy of
its own, so the energy of a pair at stretch ``s`` is taken as that of the isotropic stretch
``s`` of the material, W(s), shared among each end's bonds in proportion to their share of the
weighted volume, ``omega |xi|^2 / m`` (the split that the correspondence force itself uses). The
crossing integral then gives

* 3-D: ``G_c = (9/4) K s_c^2 R_5 / R_4``;
* 2-D, plane strain: ``G_c = (4/pi) (lambda + mu) s_c^2 R_4 / R_3``,

with ``R_k = int_0^delta omega(xi) xi^k d xi``; for a constant influence function these are
``(15/8) K s_c^2 delta`` and ``(16/(5 pi)) (lambda + mu) s_c^2 delta``. A bond-associated
model (:mod:`poromech.peridynamics.bond_associated`) has energies of its own on the bonds,
each end's weighted mean of them with the shares ``omega beta V_j / m_0``; the same integral
gives ``R_3 / R_2`` in 3-D and ``R_2 / R_1`` in 2-D in place of the ratios above (constant
influence: ``(27/16) K s_c^2 delta`` and ``(8/(3 pi)) (lambda + mu) s_c^2 delta``).

**Detachment.** A point whose remaining bonds can no longer carry a shape tensor is cut loose
rather than left to make K singular: when its damage reaches ``max_damage`` or the smallest
eigenvalue of its K falls below ``min_shape_ratio`` of the intact one (a family that is
left on one line or in one thin sliver). All its bonds then break, it carries no stress and
exerts no force (:meth:`CorrespondenceModel.set_bond_weights`); the rule is applied again to
its neighbours until no point qualifies.

**Flow.** The matrix's Darcy flow runs through the intact bonds only: a flow operator built on
the damaged model (:mod:`poromech.peridynamics.flow`) sees the crack as a discontinuity. An
open crack carries flow of its own by the cubic law (:class:`CrackFlow`): each broken bond
conducts as much as a parallel-plate crack of its opening.

**Damage** of a point: ``phi_i = 1 - (sum of beta V_j over intact bonds) / (sum over all)``,
between 0 (intact) and 1 (every bond broken); it never decreases.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import njit, prange
from scipy.integrate import quad

from .model import CorrespondenceModel, Influence, influence_function
from .solvers import LoadStepSolver, StepResult


def critical_stretch(fracture_energy: float, bulk_modulus: float, shear_modulus: float, horizon: float, dim: int,
                     influence: Influence = "constant", formulation: str = "point") -> float:
    """The critical stretch [-] of a bond for the fracture energy G_c [J/m^2] of a material with
    bulk and shear moduli K, G [Pa], at the horizon delta [m], in ``dim`` = 3 or 2 (plane
    strain) dimensions, for the point-wise (``"point"``) or the ``"bond-associated"``
    correspondence model (its energy shares ``omega / m_0``); see the module docstring for the
    relation and its source."""
    if not fracture_energy > 0:
        raise ValueError(f"the fracture energy must be positive, got {fracture_energy!r} J/m^2")
    if not (bulk_modulus > 0 and shear_modulus > 0 and horizon > 0):
        raise ValueError("the moduli and the horizon must be positive")

    def moment(k: int) -> float:
        return quad(lambda xi: float(influence_function(np.array([xi]), horizon, influence)[0]) * xi ** k, 0.0, horizon)[0]

    if formulation not in ("point", "bond-associated"):
        raise ValueError(f"formulation must be 'point' or 'bond-associated', got {formulation!r}")
    shift = 0 if formulation == "point" else 2  # a share omega |xi|^2 / m against omega / m_0
    if dim == 3:
        coefficient = 2.25 * bulk_modulus * moment(5 - shift) / moment(4 - shift)
    elif dim == 2:
        coefficient = 4.0 / np.pi * (bulk_modulus + shear_modulus / 3.0) * moment(4 - shift) / moment(3 - shift)
    else:
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    return float(np.sqrt(fracture_energy / coefficient))


def reverse_bonds(offsets: np.ndarray, neighbors: np.ndarray) -> np.ndarray:
    """For each bond i -> j (CSR families) the index of its partner j -> i."""
    n = offsets.size - 1
    owners = np.repeat(np.arange(n, dtype=np.int64), np.diff(offsets))
    keys = owners * n + neighbors
    order = np.argsort(keys, kind="stable")
    partner = np.searchsorted(keys[order], neighbors.astype(np.int64) * n + owners)
    reverse = order[partner]
    if not np.array_equal(owners[reverse], neighbors):
        raise ValueError("the families are not symmetric: some bond i -> j has no j -> i")
    return reverse


def bonds_crossing(positions: np.ndarray, offsets: np.ndarray, neighbors: np.ndarray, corner, edges) -> np.ndarray:
    """The bonds (B,) bool whose segment x_i -- x_j crosses a crack: in 2-D the segment from
    ``corner`` along the one vector in ``edges``, in 3-D the parallelogram spanned at ``corner``
    by the two vectors in ``edges`` [m]. A notch is made by breaking these bonds. A bond that
    crosses on the crack's edge counts, at every edge alike: on a grid such ties are common (a
    crack ending on a line of cell faces), and round-off would otherwise cut them at one end of
    the crack and keep them at the other."""
    corner = np.asarray(corner, dtype=float)
    edges = np.atleast_2d(np.asarray(edges, dtype=float))
    d = positions.shape[1]
    if corner.shape != (d,) or edges.shape != (d - 1, d):
        raise ValueError(f"a crack in {d}-D takes a corner of {d} coordinates and {d - 1} edge vector(s)")
    if d == 2:
        normal = np.array([-edges[0, 1], edges[0, 0]])
    else:
        normal = np.cross(edges[0], edges[1])
    if not np.linalg.norm(normal) > 0:
        raise ValueError("the crack's edges are degenerate")
    owners = np.repeat(np.arange(offsets.size - 1), np.diff(offsets))
    xi, xj = positions[owners], positions[neighbors]
    side_i, side_j = (xi - corner) @ normal, (xj - corner) @ normal
    crossing = side_i * side_j < 0.0
    t = np.where(crossing, side_i / np.where(crossing, side_i - side_j, 1.0), 0.0)
    hit = xi + t[:, None] * (xj - xi) - corner
    # the hit's coordinates along the edges (least squares: the edges span the crack's plane)
    local = np.linalg.lstsq(edges.T, hit.T, rcond=None)[0].T
    tie = 1e-9  # of the edge's length: round-off, far below a bond's share of it
    inside = np.all((local >= -tie) & (local <= 1.0 + tie), axis=1)
    return crossing & inside


@njit(parallel=True, cache=True, error_model="numpy")
def stretch_ratios(offsets, neighbors, x, u, weights, critical, free_strain, out):
    """Each intact bond's stretch beyond its free strain over its critical stretch,
    ``(|Y| / |xi| - 1 - e_f) / s_c`` (0 for a broken bond), into ``out`` (B,)."""
    n = offsets.shape[0] - 1
    d = x.shape[1]
    for i in prange(n):
        for b in range(offsets[i], offsets[i + 1]):
            if weights[b] == 0.0:
                out[b] = 0.0
                continue
            j = neighbors[b]
            ref = 0.0
            cur = 0.0
            for a in range(d):
                xi = x[j, a] - x[i, a]
                y = xi + u[j, a] - u[i, a]
                ref += xi * xi
                cur += y * y
            out[b] = (np.sqrt(cur / ref) - 1.0 - free_strain[b]) / critical[b]


@njit(inline="always", cache=True)
def _longer_than(y, i, j, limit_sq):
    """Whether |y_j - y_i|^2 exceeds ``limit_sq``: the test both overstretch passes make."""
    s = 0.0
    for a in range(y.shape[1]):
        dy = y[j, a] - y[i, a]
        s += dy * dy
    return s > limit_sq


@njit(parallel=True, cache=True)
def _overstretched_counts(offsets, neighbors, y, limit_sq, counts):
    """counts[i]: the bonds of i whose current length squared |y_j - y_i|^2 exceeds ``limit_sq``
    (each bond's breaking length squared, infinite once broken). Called on one bond of each
    pair (a pair's stretch is the same from both ends), it reads 12 bytes a pair besides the
    positions and writes nothing per bond, so that the check every explicit step costs a
    fraction of the force evaluation."""
    n = offsets.shape[0] - 1
    for i in prange(n):
        c = 0
        for b in range(offsets[i], offsets[i + 1]):
            if _longer_than(y, i, neighbors[b], limit_sq[b]):
                c += 1
        counts[i] = c


@njit(parallel=True, cache=True)
def _overstretched_bonds(offsets, neighbors, y, limit_sq, starts, out):
    """The indices of the bonds :func:`_overstretched_counts` counted, point i's from ``starts[i]``."""
    n = offsets.shape[0] - 1
    for i in prange(n):
        k = starts[i]
        for b in range(offsets[i], offsets[i + 1]):
            if _longer_than(y, i, neighbors[b], limit_sq[b]):
                out[k] = b
                k += 1


class BondDamage:
    """The intact and broken bonds of ``model``, which it updates in place.

    ``critical_stretch`` [-] is one value or one per point (a bond takes the mean of its ends');
    ``max_damage`` and ``min_shape_ratio`` set the detachment rule (module docstring)."""

    def __init__(self, model: CorrespondenceModel, critical_stretch: float | np.ndarray, max_damage: float = 0.9,
                 min_shape_ratio: float = 0.05) -> None:
        s_c = np.broadcast_to(np.asarray(critical_stretch, dtype=float), (model.size,))
        if not np.all(s_c > 0):
            raise ValueError("the critical stretch must be positive")
        if not (0 < max_damage <= 1 and 0 <= min_shape_ratio < 1):
            raise ValueError("max_damage must lie in (0, 1] and min_shape_ratio in [0, 1)")
        fam = model.families
        self.model = model
        self.max_damage, self.min_shape_ratio = max_damage, min_shape_ratio
        owners = fam.owners()
        self._owners = owners
        self.critical = 0.5 * (s_c[owners] + s_c[fam.neighbors])
        self.reverse = reverse_bonds(fam.offsets, fam.neighbors)
        self.intact = model.weights > 0.0
        self._initial_weights = model.weights.copy()
        self._bond_volume = fam.volume_fraction * model.cloud.volumes[fam.neighbors]
        self._family_volume = np.bincount(owners, self._bond_volume, minlength=model.size)
        self._intact_shape_eigenvalue = np.linalg.eigvalsh(model.shape_tensor)[:, 0].copy()
        self._shape_ratio = np.ones(model.size)
        self._ratios = np.zeros(fam.size)
        # the check runs over one bond of each pair (i -> j with j > i), in CSR order
        upper = np.nonzero(fam.neighbors > owners)[0]
        self._upper = upper
        self._upper_offsets = np.concatenate([[0], np.cumsum(np.bincount(owners[upper], minlength=model.size))]).astype(np.int64)
        self._upper_neighbors = fam.neighbors[upper].astype(np.int32)
        self._upper_lengths = np.linalg.norm(fam.bonds[upper], axis=1)
        self._protected = np.zeros(upper.size, dtype=bool)
        self._free_strain = np.zeros(upper.size)
        self._bond_free_strain = np.zeros(fam.size)
        self._set_breaking_lengths()
        self._counts = np.zeros(model.size, dtype=np.int64)

    @property
    def broken_pairs(self) -> int:
        """The number of broken bonds (each pair counted once)."""
        return int(np.count_nonzero(~self.intact)) // 2

    def damage(self) -> np.ndarray:
        """phi_i (N,) [-]: the share of each point's family volume whose bonds are broken."""
        intact = np.bincount(self._owners, self._bond_volume * self.intact, minlength=self.model.size)
        return 1.0 - intact / self._family_volume

    def stretch_ratios(self, u: np.ndarray) -> np.ndarray:
        """Each bond's stretch beyond its free strain over its critical stretch at ``u`` [m] (0 when
        broken); a buffer that the next call reuses."""
        m = self.model
        stretch_ratios(m.families.offsets, m._neighbors, m._x, np.ascontiguousarray(u, dtype=float), m.weights,
                       self.critical, self._bond_free_strain, self._ratios)
        return self._ratios

    def protect(self, points: np.ndarray) -> None:
        """The bonds of ``points`` (bool (N,) or indices) no longer break by stretch (a no-fail
        zone, e.g. where a load is applied: a bond there would fail from the loading's own
        concentration rather than from a crack). :meth:`break_bonds` still breaks them."""
        mask = np.zeros(self.model.size, dtype=bool)
        mask[points] = True
        owners, neighbors = self._owners[self._upper], self.model.families.neighbors[self._upper]
        self._protected |= mask[owners] | mask[neighbors]
        self._set_breaking_lengths()

    def set_free_strain(self, strain: np.ndarray) -> None:
        """A free (stress-free) strain per point [-], e.g. a drying soil's shrinkage: a bond then
        breaks when its stretch exceeds the mean of its ends' free strains by its critical
        stretch, i.e. at the stretch that stress, not the free strain, causes."""
        strain = np.broadcast_to(np.asarray(strain, dtype=float), (self.model.size,))
        self._bond_free_strain = 0.5 * (strain[self._owners] + strain[self.model.families.neighbors])
        self._free_strain = self._bond_free_strain[self._upper]
        self._set_breaking_lengths()

    def _set_breaking_lengths(self) -> None:
        length = self._upper_lengths * (1.0 + self._free_strain + self.critical[self._upper])
        self._breaking_length_sq = np.where(self._protected, np.inf, length ** 2)
        self._limit_sq = np.where(self.intact[self._upper], self._breaking_length_sq, np.inf)

    def overstretched(self, u: np.ndarray) -> np.ndarray:
        """The intact bonds stretched beyond their critical stretch at ``u`` [m], one index per
        pair (the bond i -> j with j > i; :meth:`break_bonds` breaks both)."""
        y = self.model._x + np.asarray(u, dtype=float)
        _overstretched_counts(self._upper_offsets, self._upper_neighbors, y, self._limit_sq, self._counts)
        total = int(self._counts.sum())
        if total == 0:
            return np.zeros(0, dtype=np.int64)
        starts = np.concatenate([[0], np.cumsum(self._counts)[:-1]]).astype(np.int64)
        out = np.empty(total, dtype=np.int64)
        _overstretched_bonds(self._upper_offsets, self._upper_neighbors, y, self._limit_sq, starts, out)
        return self._upper[out]

    def break_bonds(self, bonds: np.ndarray) -> int:
        """Break ``bonds`` (bool (B,) or indices) from both ends, cut loose the points that then
        fail the detachment rule, and update the model. Returns the number of pairs newly broken."""
        before = self.broken_pairs
        cut = np.zeros(self.intact.size, dtype=bool)
        cut[bonds] = True
        cut |= cut[self.reverse]
        self.intact &= ~cut
        detached = self.model.detached.copy()
        while True:
            self._apply(detached)
            newly = self._failing() & ~detached
            if not newly.any():
                break
            detached |= newly
            at_detached = detached[self._owners] | detached[self.model.families.neighbors]
            self.intact &= ~at_detached
        return self.broken_pairs - before

    def _apply(self, detached: np.ndarray) -> None:
        self.model.set_bond_weights(self._initial_weights * self.intact, detached)
        self._limit_sq = np.where(self.intact[self._upper], self._breaking_length_sq, np.inf)

    def _failing(self) -> np.ndarray:
        self._shape_ratio = np.linalg.eigvalsh(self.model.shape_tensor)[:, 0] / self._intact_shape_eigenvalue
        return (self.damage() >= self.max_damage - 1e-12) | (self._shape_ratio < self.min_shape_ratio)

    def smallest_shape_ratio(self) -> float:
        """The smallest eigenvalue of a remaining point's shape tensor over its intact one's (1
        while intact, at least ``min_shape_ratio``). A point's stiffness grows about as its
        inverse (its K^-1 enters both F and P K^-1), so an explicit step stable for the intact
        body is stable after the bonds broke when scaled by its square root."""
        remaining = ~self.model.detached
        return float(self._shape_ratio[remaining].min()) if remaining.any() else 1.0

    def break_overstretched(self, u: np.ndarray, limit: int | None = None) -> int:
        """Break the intact bonds stretched beyond their critical stretch at ``u`` [m]: all of
        them, or with ``limit`` only the ``limit`` pairs stretched most. Returns the number of
        pairs newly broken (detachments included)."""
        over = self.overstretched(u)
        if over.size == 0:
            return 0
        if limit is not None and over.size > limit:
            ratios = self.stretch_ratios(u)
            over = over[np.argsort(ratios[over])[::-1][:limit]]
        return self.break_bonds(over)

    def restore(self, intact: np.ndarray, detached: np.ndarray) -> None:
        """Set the intact bonds and the detached points back (a checkpoint, or a load step that
        is cut after its bonds broke)."""
        self.intact = np.asarray(intact, dtype=bool).copy()
        self._apply(np.asarray(detached, dtype=bool))

    def checkpoint_arrays(self) -> dict:
        """The arrays a checkpoint must hold: the intact bonds and the detached points."""
        return {"intact_bonds": self.intact.copy(), "detached_points": self.model.detached.copy()}


@dataclass
class FractureSolver:
    """A load-step solver with bond breaking (:class:`LoadStepSolver`): ``solver`` brings the
    body to equilibrium at the load, then the bonds overstretched there break (at most
    ``breaks_per_pass`` pairs, the most stretched first; all with None) and the body is brought
    to equilibrium again at the same load, until no bond is overstretched. A crack therefore
    runs as far as the load drives it within one step, through a sequence of equilibria, and the
    load-displacement curve follows the unloading that it causes. A step that does not reach
    equilibrium (or needs more than ``max_passes`` passes) gets its broken bonds back before it
    is reported, so that the caller can cut it from the committed damage."""

    solver: LoadStepSolver
    damage: BondDamage
    breaks_per_pass: int | None = None
    max_passes: int = 500
    passes: int = 0  # re-equilibrations of the last step

    @property
    def problem(self):
        """The problem of the inner solver."""
        return self.solver.problem

    def solve(self, u_guess: np.ndarray, state: np.ndarray, load: float, where: str = "") -> StepResult:
        """Equilibrium at ``load`` with every overstretched bond broken; see the class docstring."""
        committed = self.damage.checkpoint_arrays()
        result = self.solver.solve(u_guess, state, load, where)
        iterations = result.iterations
        self.passes = 0
        while result.converged:
            if self.damage.break_overstretched(result.u, self.breaks_per_pass) == 0:
                break
            self.passes += 1
            if self.passes > self.max_passes:
                result.converged = False
                break
            self.solver.bonds_changed(state, result.u)
            result = self.solver.solve(result.u, state, load, where)
            iterations += result.iterations
        result.iterations = iterations
        if not result.converged:
            self.damage.restore(committed["intact_bonds"], committed["detached_points"])
        return result

    def checkpoint_arrays(self) -> dict:
        """The inner solver's arrays and the damage's."""
        return {**self.solver.checkpoint_arrays(), **self.damage.checkpoint_arrays()}

    def bonds_changed(self, state: np.ndarray, u: np.ndarray) -> None:
        """Passed on to the inner solver."""
        self.solver.bonds_changed(state, u)

    def restore_arrays(self, arrays) -> None:
        """Set the inner solver and the damage from a checkpoint's arrays."""
        self.solver.restore_arrays(arrays)
        if "intact_bonds" in arrays:
            self.damage.restore(arrays["intact_bonds"], arrays["detached_points"])


def _influence_moment(horizon: float, influence: Influence, k: int) -> float:
    """R_k = int_0^delta omega(r) r^k dr."""
    return quad(lambda r: float(influence_function(np.array([r]), horizon, influence)[0]) * r ** k, 0.0, horizon)[0]


class CrackFlow:
    """Flow through the cracks of a damaged body by the cubic law: a crack of aperture w carries
    the volume flux ``w^3 / (12 mu) * (-grad p)`` per unit width along its plane (Witherspoon
    et al. 1980, Water Resour. Res. 16, 1016), ``mu`` the fluid's viscosity [Pa s].

    Each broken bond b = (i, j) conducts in the bond-based form ``V_i w_b kappa_b (p_j - p_i)``
    (w_b its intact weight omega beta V_j, so that the pair's flow is symmetric and mass is
    conserved pairwise), with ``kappa_b = a_b^3 / (12 mu J)``: ``a_b`` the bond's opening, the
    length of the relative displacement of its ends (0 if the bond is shorter than it was: a
    closed crack carries nothing), and J the integral that the bonds crossing a unit area of a
    plane crack give to a flux along it,

    * 3-D: ``J = (pi / 4) R_5``,   2-D: ``J = (2 / 3) T R_4`` (T the thickness),

    ``R_k = int_0^delta omega(r) r^k dr``. A straight crack of uniform opening a therefore
    carries a^3 / (12 mu) times the gradient along it (tested on a lattice). It adds to the
    matrix's flow: :meth:`laplacian` goes into a flow solver's operator
    (:meth:`poromech.peridynamics.flow.FlowSolver.add_conductance`)."""

    def __init__(self, damage: BondDamage, viscosity: float) -> None:
        if not viscosity > 0:
            raise ValueError(f"the viscosity must be positive, got {viscosity!r} Pa s")
        model = damage.model
        horizon = model.families.horizon
        if model.dim == 3:
            integral = np.pi / 4 * _influence_moment(horizon, model.influence, 5)
        else:
            integral = 2.0 / 3.0 * model.cloud.thickness * _influence_moment(horizon, model.influence, 4)
        self.damage, self.viscosity = damage, viscosity
        self._scale = 1.0 / (12.0 * viscosity * integral)

    def openings(self, u: np.ndarray) -> np.ndarray:
        """Each broken bond's opening a_b [m] at the displacement ``u`` [m], in the order of
        ``np.nonzero(~damage.intact)``."""
        fam = self.damage.model.families
        broken = np.nonzero(~self.damage.intact)[0]
        i, j = self.damage._owners[broken], fam.neighbors[broken]
        relative = u[j] - u[i]
        longer = np.linalg.norm(fam.bonds[broken] + relative, axis=1) > fam.lengths[broken]
        return np.where(longer, np.linalg.norm(relative, axis=1), 0.0)

    def bond_coefficients(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(owner, neighbour, w_b kappa_b [1/(Pa s)]) of every broken bond at ``u``."""
        broken = np.nonzero(~self.damage.intact)[0]
        coefficient = self.damage._initial_weights[broken] * self._scale * self.openings(u) ** 3
        return self.damage._owners[broken], self.damage.model.families.neighbors[broken], coefficient

    def laplacian(self, u: np.ndarray) -> sp.csr_matrix:
        """L_c with ``(L_c p)_i = sum_b w_b kappa_b (p_i - p_j)`` over i's broken bonds [1/(Pa s)]:
        the cracks' share of -div q (N, N)."""
        n = self.damage.model.size
        owner, neighbour, coefficient = self.bond_coefficients(u)
        off = sp.coo_matrix((-coefficient, (owner, neighbour)), shape=(n, n))
        return (off + sp.diags(np.bincount(owner, coefficient, minlength=n))).tocsr()

    def flow_across(self, u: np.ndarray, p: np.ndarray, region: np.ndarray) -> float:
        """The fluid volume per unit time [m^3/s] leaving ``region`` (N,) bool along the broken
        bonds that cross its boundary, summed pair by pair."""
        owner, neighbour, coefficient = self.bond_coefficients(u)
        leaving = region[owner] & ~region[neighbour]
        volumes = self.damage.model.cloud.volumes
        return float(np.sum(volumes[owner[leaving]] * coefficient[leaving] * (p[owner[leaving]] - p[neighbour[leaving]])))
