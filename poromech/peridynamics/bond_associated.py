"""Bond-associated correspondence peridynamics: the law evaluated per bond, on a bond-level
deformation gradient that carries the bond's own deformation, so that no zero-energy mode is
left to penalise.

Bond-level deformation gradient (Breitzman & Dayal 2018, J. Mech. Phys. Solids 110, 192;
also Chen 2018, Mech. Res. Commun. 90, 34, whose form Peridigm's bond-associated model uses):
for the bond ``b`` from ``i`` to ``j``, with the point gradients F of
:mod:`poromech.peridynamics.kernels`::

    Fbar_b = (F_i + F_j) / 2,      F_b = Fbar_b + (Y - Fbar_b xi) (x) xi / |xi|^2,

so that ``F_b xi = Y`` exactly: a deformation that F cannot see (a zero-energy mode of the
point-wise model) still stretches the bonds and stores energy. ``F_b`` is the same seen from
either end.

Energy (Breitzman & Dayal's averaging): each point's energy density is the weighted mean of its
bonds' energy densities, ``W_i = sum_b (w_b / m_i) W(F_b)``, with ``w_b = omega beta V_j`` and
``m_i`` the sum of the intact family's weights, fixed at the start: a broken bond's share of the
energy goes with it, so breaking bonds releases energy even where the deformation is affine
(which a point-wise correspondence model does not; :mod:`poromech.peridynamics.damage`). Taking
the variation of ``sum_i V_i W_i`` with ``P_b`` the first Piola-Kirchhoff stress of bond b
(law stress at ``F_b``, less the pore shift, as in the point-wise model), and
``h_b = w_b (1/m_i + 1/m_j)`` the pair's share seen from i::

    f_i = sum_b [ w_b (A_i + A_j) xi + h_b P_b xi / |xi|^2 ],
    A_i = S_i K_i^-1,   S_i = 1/2 sum_b h_b P_b (I - n (x) n),   n = xi / |xi|

[N/m^3]: the first term has the point-wise model's form (the same assembly kernel), the second
acts along each bond. Under a uniform F every ``F_b = F`` and the body carries the uniform
stress, as the point-wise model does, and both are consistent with the local continuum.

The law's state lives on the pairs of bonded points (one row per pair i-j): ``material_state``
makes it from the points' states, ``point_state`` averages it back for output. The point stress reported
is ``sum_b (w_b / m_i) sigma_b``, the stress of the point's energy average (it falls with the
point's damage). Stress positive in tension, pore pressure positive in compression.

Cost: one law call per pair instead of per point. A first pass updates each pair once (from its
lower end) and keeps the parts of its P that the ends need; a second gathers them per point, so
that no two threads write to one point. No consistent tangent is provided yet: the
quasi-static solver is dynamic relaxation.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numba import njit, prange

from ..geometry.cloud import PointCloud
from ..geometry.families import Families
from ..materials.compiled import law_kernel, law_update
from ..materials.law import Law
from . import kernels
from .kernels import _mandel_component, invert_small, small_strain
from .damage import reverse_bonds
from .model import CorrespondenceModel, Evaluation, Influence


def _pair_stress_loop(params, pair_offsets, pair_bonds, neighbors, x, weights, f_grad, u, initial_strain, state_old,
                      pore_shift, sigma_out, state_new, status_out, q_out, g_out):
    n = pair_offsets.shape[0] - 1
    d = x.shape[1]
    for i in prange(n):
        strain = np.empty(6)
        law_tangent = np.empty((6, 6))
        xi = np.empty(d)
        gap = np.empty(d)
        f_bond = np.empty((d, d))
        f_inv = np.empty((d, d))
        p_mat = np.empty((d, d))
        for k in range(pair_offsets[i], pair_offsets[i + 1]):  # the pairs i < j, each once
            b = pair_bonds[k]
            if weights[b] == 0.0:  # a broken pair keeps its state and carries nothing
                for m in range(state_old.shape[1]):
                    state_new[k, m] = state_old[k, m]
                status_out[k] = 0
                continue
            j = neighbors[b]
            length2 = 0.0
            for a in range(d):
                xi[a] = x[j, a] - x[i, a]
                length2 += xi[a] * xi[a]
            for a in range(d):  # (Y - Fbar xi) / |xi|^2
                fbar_xi = 0.0
                for c in range(d):
                    fbar_xi += 0.5 * (f_grad[i, a, c] + f_grad[j, a, c]) * xi[c]
                gap[a] = (xi[a] + u[j, a] - u[i, a] - fbar_xi) / length2
            for a in range(d):
                for c in range(d):
                    f_bond[a, c] = 0.5 * (f_grad[i, a, c] + f_grad[j, a, c]) + gap[a] * xi[c]
            small_strain(f_bond, strain)
            for m in range(6):
                strain[m] += 0.5 * (initial_strain[i, m] + initial_strain[j, m])
            status_out[k] = law_update(params, strain, state_old[k], sigma_out[k], state_new[k], law_tangent)
            shift = 0.5 * (pore_shift[i] + pore_shift[j])
            jac = invert_small(f_bond, f_inv)
            for a in range(d):  # P = J (sigma - shift 1) F^-T
                for c in range(d):
                    s = 0.0
                    for e in range(d):
                        total = _mandel_component(sigma_out[k], a, e)
                        if a == e:
                            total -= shift
                        s += total * f_inv[c, e]
                    p_mat[a, c] = jac * s
            for a in range(d):  # P xi / |xi|^2 along the bond, P (I - n n) across it
                s = 0.0
                for c in range(d):
                    s += p_mat[a, c] * xi[c]
                g_out[k, a] = s / length2
                for c in range(d):
                    q_out[k, a, c] = p_mat[a, c] - s * xi[c] / length2


def pair_stress_kernel(update):
    """The pair loop, for the law ``update``: each pair's F_b, the law's update on it, and the
    parts of its P that the ends gather (:func:`gather_pairs`). Compiled once per law and cached
    on disk."""
    return law_kernel(_pair_stress_loop, parallel=True, error_model="numpy", law_update=update)


@njit(parallel=True, cache=True, error_model="numpy")
def gather_pairs(offsets, neighbors, weights, inverse_volume, pair_of_bond, bond_sign, kinv, sigma, pair_status, q, g,
                 stress_out, status_out, a_out, along_out):
    """Each point's share of its pairs: the point stress ``sum_b (w_b / m_i) sigma_b``,
    ``A_i = S_i K_i^-1`` with ``S_i = 1/2 sum_b h_b P_b (I - n n)``, the force along the bonds
    ``sum_b h_b P_b xi / |xi|^2`` (the sign of xi seen from i), and the worst law status."""
    n = offsets.shape[0] - 1
    d = kinv.shape[1]
    for i in prange(n):
        s_mat = np.zeros((d, d))
        along = np.zeros(d)
        for m in range(6):
            stress_out[i, m] = 0.0
        code = 0
        for b in range(offsets[i], offsets[i + 1]):
            w = weights[b]
            if w == 0.0:
                continue
            p = pair_of_bond[b]
            share = w * inverse_volume[i]
            h = w * (inverse_volume[i] + inverse_volume[neighbors[b]])
            for m in range(6):
                stress_out[i, m] += share * sigma[p, m]
            for a in range(d):
                along[a] += bond_sign[b] * h * g[p, a]
                for c in range(d):
                    s_mat[a, c] += 0.5 * h * q[p, a, c]
            st = pair_status[p]
            if st < 0 or (code >= 0 and st > code):
                code = st
        status_out[i] = code
        for a in range(d):
            along_out[i, a] = along[a]
            for c in range(d):
                s = 0.0
                for e in range(d):
                    s += s_mat[a, e] * kinv[i, e, c]
                a_out[i, a, c] = s


class BondAssociatedModel(CorrespondenceModel):
    """Correspondence peridynamics with bond-associated deformation gradients (see the module
    docstring): the same constructor, solvers (not Newton), damage and pore shift as
    :class:`~poromech.peridynamics.model.CorrespondenceModel`, without the zero-energy penalty
    (``stabilization`` is 0) and with the law's state on the pairs of bonded points. The coupled
    flow split, which writes each point's suction into its state, is not supported yet."""

    formulation = "bond-associated"

    def __init__(self, cloud: PointCloud, families: Families, law: Law, p_wave_modulus: float,
                 influence: Influence = "constant", initial_strain: np.ndarray | None = None) -> None:
        """``p_wave_modulus`` [Pa] sets the solvers' stiffness estimates (dynamic relaxation's
        density, the explicit step); ``initial_strain`` (N, 6) Mandel [-] as for the point-wise
        model."""
        super().__init__(cloud, families, law, p_wave_modulus, stabilization=0.0, influence=influence,
                         initial_strain=initial_strain)
        self._inverse_volume = 1.0 / np.add.reduceat(self.weights, families.offsets[:-1])
        # each pair i < j once (its bond from i, in CSR order, so grouped by i), and each bond's pair
        owners = families.owners()
        self._owners = owners
        upper = np.nonzero(families.neighbors > owners)[0]
        pairs = upper.size
        self._pair_bonds = upper.astype(np.int64)
        self._pair_offsets = np.concatenate([[0], np.cumsum(np.bincount(owners[upper], minlength=cloud.size))]).astype(np.int64)
        self._pair_of_bond = np.empty(families.size, dtype=np.int64)
        self._pair_of_bond[upper] = np.arange(pairs)
        self._pair_of_bond[reverse_bonds(families.offsets, families.neighbors)[upper]] = np.arange(pairs)
        self._bond_sign = np.where(families.neighbors > owners, 1.0, -1.0)
        self._pair_kernel = pair_stress_kernel(law.update)
        n, d = cloud.size, cloud.dim
        self._buffers.update(state=np.zeros((pairs, len(law.state_names))), along=np.zeros((n, d)),
                             pair_stress=np.zeros((pairs, 6)), pair_status=np.zeros(pairs, dtype=np.int64),
                             across=np.zeros((pairs, d, d)), lengthwise=np.zeros((pairs, d)))

    @property
    def pairs(self) -> int:
        """The number of bonded pairs (each i-j once), the rows of the law's state."""
        return self._pair_bonds.size

    def material_state(self, point_state: np.ndarray) -> np.ndarray:
        """The law's state on the pairs (pairs, n_state) from a state per point (N, n_state):
        each pair starts from the mean of its ends' states."""
        point_state = np.asarray(point_state, dtype=float)
        bonds = self._pair_bonds
        return 0.5 * (point_state[self._owners[bonds]] + point_state[self.families.neighbors[bonds]])

    def point_state(self, state: np.ndarray) -> np.ndarray:
        """The points' states (N, n_state): each the weighted mean of its intact bonds' pairs'
        (the energy's weights)."""
        offsets = self.families.offsets
        shares = self.weights * self._inverse_volume[self._owners]
        return np.add.reduceat(shares[:, None] * state[self._pair_of_bond], offsets[:-1], axis=0)

    def _bond_forces(self, law: Law, u, f_grad, initial_strain, state_old, shift, buf) -> None:
        """The pairs' law updates, each point's share of them, and the force density (into
        ``buf``'s ``stress``, ``state``, ``status``, ``b_mat``, ``along`` and ``force``)."""
        fam = self.families
        kernel = self._pair_kernel if law is self.law else pair_stress_kernel(law.update)
        kernel(law.params, self._pair_offsets, self._pair_bonds, self._neighbors, self._x, self.weights, f_grad, u,
               initial_strain, state_old, shift, buf["pair_stress"], buf["state"], buf["pair_status"], buf["across"],
               buf["lengthwise"])
        gather_pairs(fam.offsets, self._neighbors, self.weights, self._inverse_volume, self._pair_of_bond, self._bond_sign,
                     self.shape_tensor_inverse, buf["pair_stress"], buf["pair_status"], buf["across"], buf["lengthwise"],
                     buf["stress"], buf["status"], buf["b_mat"], buf["along"])
        # the point-wise assembly of A_i = S_i K_i^-1 (its penalty self.stab is 0 here), plus the force along the bonds
        kernels.force_density(fam.offsets, self._neighbors, self._x, self.weights, buf["b_mat"], self.stab, u, buf["force"],
                              1.0)
        buf["force"] += buf["along"]

    def evaluate(self, u: np.ndarray, state_old: np.ndarray, pore_shift: np.ndarray | None = None) -> Evaluation:
        """Internal force density [N/m^3] of displacement ``u`` [m] from the committed pair state
        ``state_old`` (pairs, n_state); ``pore_shift`` per point [Pa, compression positive], a
        pair taking the mean of its ends'. The returned arrays are buffers reused by the next
        call; the law's tangent per point is not formed (zeros)."""
        if state_old.shape[0] != self.pairs:
            raise ValueError(f"a bond-associated model keeps the law's state per bonded pair ({self.pairs} rows), "
                             f"got {state_old.shape[0]} rows: make it with material_state(point_state)")
        buf = self._buffers
        u, shift = self._gradients(u, pore_shift)  # a detached point's bonds are all broken: it gathers nothing
        self._bond_forces(self.law, u, buf["f_grad"], self.initial_strain, np.ascontiguousarray(state_old), shift, buf)
        return Evaluation(buf["force"], buf["f_grad"], buf["stress"], buf["state"], buf["status"], buf["tangent"],
                          self.stab, shift)

    def tangent(self, ev: Evaluation):
        raise NotImplementedError("the bond-associated model has no consistent tangent yet: solve it by dynamic "
                                  "relaxation (numerics.solver = 'adr') or explicit dynamics")

    def force_of_uniform_stress(self, total_stress: np.ndarray) -> np.ndarray:
        """Internal force density [N/m^3] of a uniform total stress (Mandel 6-vector, tension
        positive) carried by every bond of the undeformed body: zero in the interior, non-zero
        within a horizon of free surfaces (its negative applied there is the traction)."""
        from ..materials import elastic_law

        # E = 1, nu = 0 makes the stress equal to the strain: the stress as an initial strain
        unit = elastic_law(young_modulus=1.0, poisson_ratio=0.0)
        n, d = self.size, self.dim
        buf = {name: np.zeros_like(self._buffers[name]) for name in ("pair_stress", "pair_status", "across", "lengthwise",
                                                                      "stress", "status", "b_mat", "along", "force")}
        buf["state"] = np.zeros((self.pairs, len(unit.state_names)))
        self._bond_forces(unit, np.zeros((n, d)), np.broadcast_to(np.eye(d), (n, d, d)).copy(),
                          np.tile(np.asarray(total_stress, dtype=float), (n, 1)), buf["state"].copy(), np.zeros(n), buf)
        return buf["force"]


Formulation = Literal["point", "bond-associated"]


def correspondence_model(cloud: PointCloud, families: Families, law: Law, p_wave_modulus: float,
                         formulation: Formulation = "point", stabilization: float = 0.1, influence: Influence = "constant",
                         initial_strain: np.ndarray | None = None) -> CorrespondenceModel:
    """The correspondence model of ``formulation``: point-wise with the zero-energy penalty
    ``stabilization`` (:class:`~poromech.peridynamics.model.CorrespondenceModel`), or
    :class:`BondAssociatedModel` (no penalty: ``stabilization`` unused)."""
    if formulation == "bond-associated":
        return BondAssociatedModel(cloud, families, law, p_wave_modulus, influence, initial_strain)
    if formulation == "point":
        return CorrespondenceModel(cloud, families, law, p_wave_modulus, stabilization, influence, initial_strain)
    raise ValueError(f"formulation must be 'point' or 'bond-associated', got {formulation!r}")
