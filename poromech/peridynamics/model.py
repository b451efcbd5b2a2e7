"""The correspondence peridynamic body: point cloud, families, a constitutive law, and the fluid
pressures that turn the effective force state into the total one.

Effective force state and its split (seed 000 Eqs. 73-78, 111-115): the total force state is
``T = T_bar + B T_a + B psi_w T_suct``; through the correspondence principle this is the force
state of the total stress ``sigma = sigma_bar - B (psi_w p_w + psi_a p_a) 1``. With passive air
(p_a = 0) at a constant suction s (seed 000 Eq. 124, Section 5), ``sigma = sigma_bar + B S_r s 1``;
saturated (Eq. 82), ``sigma = sigma_bar - B p 1``. :meth:`CorrespondenceModel.evaluate` takes the
per-point shift ``B (psi_w p_w + psi_a p_a)`` [Pa, compression positive] so the coupled flow
solver can supply current pore pressures.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..geometry.cloud import PointCloud
from ..geometry.families import Families
from ..materials.law import Law
from ..materials.tensors import mean_stress_and_q
from . import kernels
from .tangent import TangentOperator

Influence = Literal["constant", "inverse", "gaussian"]


def pore_shift(water_pressure, air_pressure=0.0, saturation=1.0, biot=1.0) -> np.ndarray:
    """B (psi_w p_w + psi_a p_a) [Pa, compression positive]: the isotropic part that the fluid
    force states add to the effective one, T = T_bar + B T_a + B psi_w T_suct (Eqs. 73-78).
    Passive air at constant suction s: ``pore_shift(-s, 0, S_r)`` = -B S_r s."""
    from ..porous_media.effective_stress import mean_pore_pressure

    return biot * np.asarray(mean_pore_pressure(water_pressure, air_pressure, saturation), dtype=float)


def stress_fields(law: Law, u: np.ndarray, stress: np.ndarray, state: np.ndarray) -> dict[str, np.ndarray]:
    """The point fields every peridynamic output shares, in the papers' names: displacement
    (padded to 3 components in 2-D) [m], p' (compression positive) and q [Pa], the stress
    components (tension positive) [Pa] and the law's plastic shear strain [-]."""
    p, q = mean_stress_and_q(stress)
    return {"displacement_m": np.column_stack([u, np.zeros(len(u))]) if u.shape[1] == 2 else u,
            "p_eff_Pa": -p, "q_Pa": q, "stress_xx_Pa": stress[:, 0], "stress_yy_Pa": stress[:, 1],
            "stress_xy_Pa": stress[:, 5] / np.sqrt(2.0),
            "plastic_shear_strain": law.report(state, "plastic_shear_strain")}


def influence_function(lengths: np.ndarray, horizon: float, kind: Influence) -> np.ndarray:
    """omega(``|xi|``): ``constant`` 1; ``inverse`` ``delta/|xi|``; ``gaussian`` ``exp(-(|xi| / (delta/2))^2)``."""
    if kind == "constant":
        return np.ones_like(lengths)
    if kind == "inverse":
        return horizon / lengths
    if kind == "gaussian":
        return np.exp(-((2.0 * lengths / horizon) ** 2))
    raise ValueError(f"influence must be 'constant', 'inverse' or 'gaussian', got {kind!r}")


@dataclass
class Evaluation:
    force: np.ndarray  # (N, d) internal force density [N/m^3]
    deformation_gradient: np.ndarray  # (N, d, d)
    stress: np.ndarray  # (N, 6) effective stress (Mandel, tension positive) [Pa]
    state: np.ndarray  # (N, n_state) trial material state
    status: np.ndarray  # (N,) law status codes
    law_tangent: np.ndarray  # (N, 6, 6) the law's consistent tangent d sigma / d eps (Mandel) [Pa]
    penalty: np.ndarray  # (N,) the zero-energy penalty c_i the force used [Pa/m^5]
    pore_shift: np.ndarray  # (N,) the pore shift the force used [Pa]


class CorrespondenceModel:
    """Correspondence peridynamics with stabilisation; see ``poromech.peridynamics.kernels``."""

    formulation = "point"  # the law at each point, on its nonlocal F (bond_associated has the other)

    def __init__(
        self,
        cloud: PointCloud,
        families: Families,
        law: Law,
        p_wave_modulus: float,
        stabilization: float = 0.1,
        influence: Influence = "constant",
        initial_strain: np.ndarray | None = None,
        stabilization_scaling: Literal["elastic", "secant"] = "elastic",
        shear_modulus: float | np.ndarray | None = None,
    ) -> None:
        """``initial_strain`` (N, 6) Mandel [-] is added to sym(F) - I before the law is called,
        so that the reference configuration can carry an initial stress (e.g. the confining
        pressure) without a displacement. ``stabilization_scaling = "secant"`` scales the
        zero-energy penalty by each point's secant shear stiffness over the elastic one (a law
        with constant elasticity; see :mod:`poromech.peridynamics.kernels`). ``p_wave_modulus``
        [Pa] (it sets the penalty) and ``shear_modulus`` [Pa] (the secant scaling's reference;
        by default the law's) may be given per point, for a body of several materials."""
        if stabilization < 0:
            raise ValueError("stabilization must be non-negative")
        if stabilization_scaling not in ("elastic", "secant"):
            raise ValueError(f"stabilization_scaling must be 'elastic' or 'secant', got {stabilization_scaling!r}")
        shear_modulus = law.shear_modulus if shear_modulus is None else shear_modulus
        if stabilization_scaling == "secant" and shear_modulus is None:
            raise ValueError(f"a secant-scaled stabilisation needs a law with a constant shear modulus ({law.name!r} has none)")
        self.cloud = cloud
        self.families = families
        self.law = law
        self.dim = cloud.dim
        self.influence = influence
        omega = influence_function(families.lengths, families.horizon, influence)
        self.weights = omega * families.volume_fraction * cloud.volumes[families.neighbors]
        n, d = cloud.size, cloud.dim
        self.shape_tensor = np.zeros((n, d, d))
        self.shape_tensor_inverse = np.zeros((n, d, d))
        det = np.zeros(n)
        self._x = np.ascontiguousarray(cloud.positions)
        self._neighbors = families.neighbors.astype(np.int32)
        kernels.shape_tensors(families.offsets, self._neighbors, self._x, self.weights,
                              self.shape_tensor, self.shape_tensor_inverse, det)
        bad = np.nonzero(~(det > 0))[0]
        if bad.size:
            raise ValueError(
                f"{bad.size} points have a singular shape tensor (first at {cloud.positions[bad[0]]}); "
                "their families are too small or flat: increase the horizon"
            )
        weighted_volume = np.trace(self.shape_tensor, axis1=1, axis2=2)
        self.stabilization = stabilization
        self.p_wave_modulus = float(np.max(p_wave_modulus))  # the stiffest point's, for the relaxation's density
        self._penalty_modulus = np.broadcast_to(stabilization * np.asarray(p_wave_modulus, dtype=float) * d, (n,)).copy()
        self.stab = self._penalty_modulus / weighted_volume
        self.detached = np.zeros(n, dtype=bool)  # points that broken bonds have cut loose (no stress, no force)
        self.stabilization_scaling = stabilization_scaling
        self._secant = stabilization_scaling == "secant"
        self._secant_shear = (np.broadcast_to(np.asarray(shear_modulus, dtype=float), (n,)).copy() if self._secant
                              else np.zeros(n))
        self.secant_ratio = np.ones(cloud.size)  # the ratios the penalty uses: those of the last committed step
        self._stress_kernel = kernels.stress_kernel(law.update)
        self._no_shift = np.zeros(cloud.size)
        self.initial_strain = np.zeros((n, 6)) if initial_strain is None else np.ascontiguousarray(initial_strain, dtype=float)
        if self.initial_strain.shape != (n, 6):
            raise ValueError("initial_strain must have shape (N, 6)")
        n_state = len(law.state_names)
        self._buffers = dict(
            f_grad=np.zeros((n, d, d)), stress=np.zeros((n, 6)), state=np.zeros((n, n_state)),
            tangent=np.zeros((n, 6, 6)), status=np.zeros(n, dtype=np.int64), b_mat=np.zeros((n, d, d)),
            force=np.zeros((n, d)), stab=np.zeros(n), ratio=np.ones(n),
        )

    @property
    def size(self) -> int:
        """The number of points."""
        return self.cloud.size

    def set_bond_weights(self, weights: np.ndarray, detached: np.ndarray) -> None:
        """Replace the bond weights (a broken bond's is 0, from both ends) and recompute what they
        set: the shape tensors, their inverses and the zero-energy penalty. The points of
        ``detached`` (N,) bool, whose remaining bonds no longer span a shape tensor that can be
        inverted, carry no stress and exert no force; every bond of theirs must be broken
        (:class:`poromech.peridynamics.damage.BondDamage` keeps both rules)."""
        fam = self.families
        self.weights = np.ascontiguousarray(weights, dtype=float)
        self.detached = np.asarray(detached, dtype=bool).copy()
        det = np.zeros(self.size)
        kernels.shape_tensors(fam.offsets, self._neighbors, self._x, self.weights,
                              self.shape_tensor, self.shape_tensor_inverse, det)
        weighted_volume = np.trace(self.shape_tensor, axis1=1, axis2=2)
        self.shape_tensor_inverse[self.detached] = 0.0  # F is then 0; evaluate sets it to I
        with np.errstate(divide="ignore", invalid="ignore"):  # a detached point's 0 (or 0/0 with no penalty)
            self.stab = np.where(self.detached, 0.0, self._penalty_modulus / weighted_volume)

    def material_state(self, point_state: np.ndarray) -> np.ndarray:
        """The law's state in the layout :meth:`evaluate` takes, from a state per point (N,
        n_state): here the same array (a bond-associated model keeps it per bonded pair)."""
        return point_state

    def point_state(self, state: np.ndarray) -> np.ndarray:
        """The state per point (N, n_state) of a state in :meth:`evaluate`'s layout, for output."""
        return state

    def deformation_gradient(self, u: np.ndarray) -> np.ndarray:
        """The nonlocal deformation gradient F (N, d, d) of the displacement ``u`` [m] (seed 000 Eq. 14)."""
        out = np.zeros((self.size, self.dim, self.dim))
        fam = self.families
        kernels.deformation_gradients(fam.offsets, self._neighbors, self._x, self.weights, self.shape_tensor_inverse,
                                      np.ascontiguousarray(u, dtype=float), out, 1.0)
        return out

    def _gradients(self, u: np.ndarray, pore_shift: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """``u`` as a contiguous array, its F into the buffer (I at a detached point, whose F
        would be 0), and the pore shift per point."""
        u = np.ascontiguousarray(u, dtype=float)
        kernels.deformation_gradients(self.families.offsets, self._neighbors, self._x, self.weights,
                                      self.shape_tensor_inverse, u, self._buffers["f_grad"], 1.0)
        if self.detached.any():
            self._buffers["f_grad"][self.detached] = np.eye(self.dim)
        if pore_shift is None:
            return u, self._no_shift
        # a writable copy whatever was passed: a read-only array (a broadcast view) would compile
        # the law's loop a second time, for that signature
        return u, np.array(np.broadcast_to(pore_shift, (self.size,)), dtype=float)

    def evaluate(self, u: np.ndarray, state_old: np.ndarray, pore_shift: np.ndarray | None = None) -> Evaluation:
        """Internal force density of displacement ``u`` from the committed state ``state_old``.

        ``pore_shift`` = B (psi_w p_w + psi_a p_a) per point [Pa, compression positive]. The
        returned arrays are buffers reused by the next call: copy what must be kept."""
        fam = self.families
        buf = self._buffers
        u, shift = self._gradients(u, pore_shift)
        cut_loose = self.detached.any()  # below: a detached point carries neither stress nor force
        self._stress_kernel(self.law.params, buf["f_grad"], self.shape_tensor_inverse, self.stab, self._secant_shear,
                            self.initial_strain, state_old, shift, buf["stress"], buf["state"], buf["tangent"], buf["status"],
                            buf["b_mat"], buf["ratio"])
        if cut_loose:
            for name in ("b_mat", "stress", "tangent"):
                buf[name][self.detached] = 0.0
            buf["ratio"][self.detached] = 1.0
        stab = self.stab
        if self._secant:
            kernels.secant_penalty(fam.offsets, self._neighbors, self.stab, self.secant_ratio, buf["f_grad"], buf["b_mat"],
                                   buf["stab"])
            stab = buf["stab"]
        kernels.force_density(fam.offsets, self._neighbors, self._x, self.weights, buf["b_mat"], stab, u, buf["force"], 1.0)
        return Evaluation(buf["force"], buf["f_grad"], buf["stress"], buf["state"], buf["status"], buf["tangent"], stab, shift)

    def tangent(self, ev: Evaluation) -> TangentOperator:
        """The consistent tangent d f / d u at the evaluation ``ev`` (the last one: its buffers
        are reused by the next), with the law's committed state, the pore shift and the penalty
        held, as within a load step (:class:`~poromech.peridynamics.tangent.TangentOperator`)."""
        return TangentOperator(self, ev.deformation_gradient, ev.stress, ev.law_tangent, ev.pore_shift, ev.penalty)

    def commit_secant_ratio(self) -> None:
        """Freeze the secant ratios of the last evaluation (a converged step) for the next steps'
        penalty: within a step the penalty is then linear in the displacement, as dynamic
        relaxation needs (a penalty that followed each iterate would be no force of an energy)."""
        if self._secant:
            self.secant_ratio[...] = self._buffers["ratio"]

    def force_of_uniform_stress(self, total_stress: np.ndarray) -> np.ndarray:
        """Internal force density of a uniform total stress (Mandel 6-vector) in the undeformed
        body: zero in the interior, non-zero within a horizon of free surfaces. Its negative,
        applied as a body force there, is the peridynamic equivalent of the traction sigma . n."""
        d = self.dim
        sigma = np.zeros((d, d))
        from ..materials.tensors import from_mandel

        sigma[:, :] = from_mandel(np.asarray(total_stress, dtype=float))[:d, :d]
        a_mat = np.einsum("ab,ibc->iac", sigma, self.shape_tensor_inverse)
        out = np.zeros((self.size, d))
        fam = self.families
        kernels.force_density(fam.offsets, self._neighbors, self._x, self.weights, np.ascontiguousarray(a_mat),
                              np.zeros(self.size), np.zeros((self.size, d)), out, 1.0)
        return out
