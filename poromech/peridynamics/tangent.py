"""The consistent tangent of the correspondence force (:mod:`poromech.peridynamics.kernels`),
applied without assembling it: ``K v = d f / d u [v]`` for Newton's method
(:mod:`poromech.peridynamics.newton`).

Differentiating ``f_i = sum_b w_b [(B_i + B_j) xi + (c_i + c_j) Y]`` with ``B = P K^-1 - c F``
and the penalty ``c`` held for the step (as the force state holds it) gives

    dF_i  = (sum_b w_b (v_j - v_i) (x) xi) K_i^-1
    dB_i  = (dP/dF)_i : dF_i  K_i^-1 - c_i dF_i
    df_i  = sum_b w_b [(dB_i + dB_j) xi + (c_i + c_j) (v_j - v_i)]

and, for ``P = J sigma_t F^-T`` with the total stress ``sigma_t = sigma - s 1`` (``s`` the
pore shift, held for the step) and ``sigma`` from the law of the small strain sym(F) - I,

    dP = J [ (D : sym dF) F^-T + tr(F^-1 dF) sigma_t F^-T - sigma_t F^-T dF^T F^-T ]

with ``D`` the law's consistent tangent (Mandel, as every law returns it). The 4th-order
``dB/dF`` of each point is formed once per Newton iteration (:func:`point_moduli`); each product
is then two passes over the bonds, like a force evaluation but without the law. The stencil of
``K`` reaches two horizons, so an assembled matrix would hold about eight times the bonds'
entries in 3-D: applied, it costs about 0.85 of a force evaluation (seed specimen,
``benchmarks/newton.py``) and stores one small tensor per point. Plane strain in 2-D: the strain's out-of-plane components are zero, as in the force.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from . import kernels
from .kernels import _mandel_component, invert_small


@njit(parallel=True, cache=True, error_model="numpy")
def point_moduli(f_grad, kinv, stress, law_tangent, shift, penalty, out):
    """``out[i, a, c, e, g] = d B_ac / d F_eg`` at each point (see the module docstring), from
    the deformation gradient, the shape tensor's inverse, the effective stress (Mandel), the
    law's consistent tangent, the pore shift [Pa] and the penalty ``c_i``."""
    n = f_grad.shape[0]
    d = f_grad.shape[1]
    half_root2 = 0.5 * np.sqrt(2.0)
    for i in prange(n):
        finv = np.empty((d, d))
        jac = invert_small(f_grad[i], finv)
        sig = np.empty((d, d))
        for a in range(d):
            for c in range(d):
                sig[a, c] = _mandel_component(stress[i], a, c) - (shift[i] if a == c else 0.0)
        sig_finvt = np.zeros((d, d))  # sigma_t F^-T
        for a in range(d):
            for c in range(d):
                for e in range(d):
                    sig_finvt[a, c] += sig[a, e] * finv[c, e]
        d_eps = np.empty(6)
        d_sig6 = np.empty(6)
        d_sig = np.empty((d, d))
        d_p = np.empty((d, d))
        for e in range(d):
            for g in range(d):
                # the unit increment dF = E_eg: its Mandel strain sym(dF)
                for k in range(6):
                    d_eps[k] = 0.0
                if e == g:
                    d_eps[e] = 1.0
                elif e + g == 3:
                    d_eps[3] = half_root2
                elif e + g == 2:
                    d_eps[4] = half_root2
                else:
                    d_eps[5] = half_root2
                for k in range(6):
                    s = 0.0
                    for m in range(6):
                        s += law_tangent[i, k, m] * d_eps[m]
                    d_sig6[k] = s
                for a in range(d):
                    for c in range(d):
                        d_sig[a, c] = _mandel_component(d_sig6, a, c)
                trace = finv[g, e]  # tr(F^-1 E_eg)
                for a in range(d):
                    for c in range(d):
                        s = 0.0
                        for h in range(d):
                            s += d_sig[a, h] * finv[c, h]
                        # sigma_t F^-T E_eg^T F^-T: (sigma_t F^-T)_{a g} (F^-T)_{e c}
                        d_p[a, c] = jac * (s + trace * sig_finvt[a, c] - sig_finvt[a, g] * finv[c, e])
                for a in range(d):
                    for c in range(d):
                        s = 0.0
                        for h in range(d):
                            s += d_p[a, h] * kinv[i, h, c]
                        if a == e and c == g:
                            s -= penalty[i]
                        out[i, a, c, e, g] = s


@njit(parallel=True, cache=True, error_model="numpy")
def stress_increment(moduli, d_f, db_out):
    """``dB_i = (dB/dF)_i : dF_i`` at each point, ``dF`` the increment's deformation gradient
    (:func:`~poromech.peridynamics.kernels.deformation_gradients` with ``reference = 0``)."""
    n = d_f.shape[0]
    d = d_f.shape[1]
    for i in prange(n):
        for a in range(d):
            for c in range(d):
                s = 0.0
                for e in range(d):
                    for g in range(d):
                        s += moduli[i, a, c, e, g] * d_f[i, e, g]
                db_out[i, a, c] = s


class TangentOperator:
    """``K v = d f / d u [v]`` [N/m^4 times m] of a correspondence model at one evaluation: the
    derivative of the internal force density with respect to the displacement, with the law's
    state, the pore shift and the penalty held (as within a load step). Built by
    :meth:`poromech.peridynamics.model.CorrespondenceModel.tangent`."""

    def __init__(self, model, f_grad: np.ndarray, stress: np.ndarray, law_tangent: np.ndarray, shift: np.ndarray,
                 penalty: np.ndarray) -> None:
        n, d = model.size, model.dim
        self.model = model
        self.penalty = np.ascontiguousarray(penalty, dtype=float)
        self.moduli = np.empty((n, d, d, d, d))
        point_moduli(f_grad, model.shape_tensor_inverse, stress, law_tangent,
                     np.ascontiguousarray(np.broadcast_to(shift, (n,)), dtype=float), self.penalty, self.moduli)
        self._db = np.empty((n, d, d))
        self._d_f = np.empty((n, d, d))

    def apply(self, v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """d f / d u applied to the displacement increment ``v`` (N, d) [m]: (N, d) [N/m^3]."""
        m = self.model
        fam = m.families
        v = np.ascontiguousarray(v, dtype=float)
        out = np.empty_like(v) if out is None else out
        kernels.deformation_gradients(fam.offsets, m._neighbors, m._x, m.weights, m.shape_tensor_inverse, v, self._d_f, 0.0)
        stress_increment(self.moduli, self._d_f, self._db)
        kernels.force_density(fam.offsets, m._neighbors, m._x, m.weights, self._db, self.penalty, v, out, 0.0)
        return out
