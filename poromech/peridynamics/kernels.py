"""Numba kernels of state-based correspondence peridynamics (seed 000 Eqs. 100-112).

Notation: bond ``b`` joins point ``i`` to neighbour ``j``, ``xi = x_j - x_i`` (recomputed from
the positions rather than stored, which halves the memory traffic per bond), deformed bond
``Y = xi + u_j - u_i``; ``w_b = omega(|xi|) beta_b V_j`` folds the influence function, the
partial-volume factor and the neighbour's volume into one per-bond weight. Then

    K_i   = sum_b w_b xi (x) xi                       shape tensor            (101)
    F_i   = (sum_b w_b Y (x) xi) K_i^-1               deformation gradient    (102)
    T_ij  = omega P_i K_i^-1 xi                       force state             (110)
    f_i   = sum_j (T_ij - T_ji) V_j = sum_b w_b (A_i + A_j) xi,   A = P K^-1

so each point gathers from its own bonds: no atomics, and the pairwise form conserves linear
momentum exactly. Zero-energy modes are controlled by a penalty on the non-affine part of the
deformed bond, ``z = Y - F_i xi`` (after Silling 2017): ``T_s,ij = c_i omega z_ij`` with
``c_i = G_s M d / m_i``, ``M`` the P-wave modulus K + 4G/3, ``d`` the dimension and
``m_i = sum_b w_b |xi|^2 = tr K_i`` the weighted volume; the normalisation makes ``G_s``
dimensionless and independent of spacing, horizon and influence function. Folding it in,

    f_i = sum_b w_b [ (B_i + B_j) xi + (c_i + c_j) Y ],   B = A - c F

With ``stabilization_scaling = "secant"`` (:class:`~poromech.peridynamics.model.CorrespondenceModel`)
``c_i`` is scaled by the square of the smallest secant shear stiffness over the elastic one in
the point's family at the last committed step (:func:`secant_ratio`, :func:`secant_penalty`;
``CorrespondenceModel.commit_secant_ratio``), so that the penalty does not stiffen
plastic flow: a linear penalty resists the non-affine part of a band's deformation elastically
however far the material has yielded, and adds a hardening the law does not have (a strip
footing's limit load rises with G_s without it).

Stress positive in tension. Every kernel loops over points with ``prange``; a CUDA variant maps
that loop onto threads unchanged.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..materials.compiled import law_kernel, law_update
from ..materials.tensors import SQRT2


@njit(cache=True, error_model="numpy")
def invert_small(m, out):
    """Inverse of a 2x2 or 3x3 matrix into ``out``; returns the determinant."""
    d = m.shape[0]
    if d == 2:
        det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
        out[0, 0] = m[1, 1] / det
        out[0, 1] = -m[0, 1] / det
        out[1, 0] = -m[1, 0] / det
        out[1, 1] = m[0, 0] / det
        return det
    c00 = m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]
    c01 = m[1, 2] * m[2, 0] - m[1, 0] * m[2, 2]
    c02 = m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]
    det = m[0, 0] * c00 + m[0, 1] * c01 + m[0, 2] * c02
    out[0, 0] = c00 / det
    out[1, 0] = c01 / det
    out[2, 0] = c02 / det
    out[0, 1] = (m[0, 2] * m[2, 1] - m[0, 1] * m[2, 2]) / det
    out[1, 1] = (m[0, 0] * m[2, 2] - m[0, 2] * m[2, 0]) / det
    out[2, 1] = (m[0, 1] * m[2, 0] - m[0, 0] * m[2, 1]) / det
    out[0, 2] = (m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]) / det
    out[1, 2] = (m[0, 2] * m[1, 0] - m[0, 0] * m[1, 2]) / det
    out[2, 2] = (m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]) / det
    return det


@njit(parallel=True, cache=True, error_model="numpy")
def shape_tensors(offsets, neighbors, x, weights, k_out, kinv_out, det_out):
    """The shape tensors K_i = sum_b w_b xi (x) xi (seed 000 Eq. 13), their inverses and determinants,
    for the families in CSR form (``offsets``, ``neighbors``) with bond weights ``w_b = omega beta
    V_j``."""
    n = offsets.shape[0] - 1
    d = x.shape[1]
    for i in prange(n):
        for a in range(d):
            for c in range(d):
                k_out[i, a, c] = 0.0
        for b in range(offsets[i], offsets[i + 1]):
            j = neighbors[b]
            w = weights[b]
            for a in range(d):
                for c in range(d):
                    k_out[i, a, c] += w * (x[j, a] - x[i, a]) * (x[j, c] - x[i, c])
        det_out[i] = invert_small(k_out[i], kinv_out[i])


@njit(parallel=True, cache=True, error_model="numpy")
def deformation_gradients(offsets, neighbors, x, weights, kinv, u, f_out, reference):
    """The nonlocal deformation gradients F_i = (sum_b w_b (reference xi + eta) (x) xi) K_i^-1
    (seed 000 Eq. 14) of the displacement ``u`` [m], with eta = u_j - u_i; ``reference = 1``
    gives F, ``reference = 0`` the gradient dF of a displacement increment alone (the
    tangent's). ``reference`` has no default: a call that left it out would compile the
    kernel a second time, for that signature. The bond sums are
    scalar locals, which stay in registers (summed into an array they ran about 1.7 times
    slower)."""
    n = offsets.shape[0] - 1
    d = x.shape[1]
    for i in prange(n):
        acc = f_out[i]
        if d == 2:
            a00 = a01 = a10 = a11 = 0.0
            for b in range(offsets[i], offsets[i + 1]):
                j = neighbors[b]
                w = weights[b]
                x0 = x[j, 0] - x[i, 0]
                x1 = x[j, 1] - x[i, 1]
                y0 = w * (reference * x0 + u[j, 0] - u[i, 0])
                y1 = w * (reference * x1 + u[j, 1] - u[i, 1])
                a00 += y0 * x0
                a01 += y0 * x1
                a10 += y1 * x0
                a11 += y1 * x1
            for c in range(2):
                acc[0, c] = a00 * kinv[i, 0, c] + a01 * kinv[i, 1, c]
                acc[1, c] = a10 * kinv[i, 0, c] + a11 * kinv[i, 1, c]
        else:
            a00 = a01 = a02 = a10 = a11 = a12 = a20 = a21 = a22 = 0.0
            for b in range(offsets[i], offsets[i + 1]):
                j = neighbors[b]
                w = weights[b]
                x0 = x[j, 0] - x[i, 0]
                x1 = x[j, 1] - x[i, 1]
                x2 = x[j, 2] - x[i, 2]
                y0 = w * (reference * x0 + u[j, 0] - u[i, 0])
                y1 = w * (reference * x1 + u[j, 1] - u[i, 1])
                y2 = w * (reference * x2 + u[j, 2] - u[i, 2])
                a00 += y0 * x0
                a01 += y0 * x1
                a02 += y0 * x2
                a10 += y1 * x0
                a11 += y1 * x1
                a12 += y1 * x2
                a20 += y2 * x0
                a21 += y2 * x1
                a22 += y2 * x2
            for c in range(3):
                acc[0, c] = a00 * kinv[i, 0, c] + a01 * kinv[i, 1, c] + a02 * kinv[i, 2, c]
                acc[1, c] = a10 * kinv[i, 0, c] + a11 * kinv[i, 1, c] + a12 * kinv[i, 2, c]
                acc[2, c] = a20 * kinv[i, 0, c] + a21 * kinv[i, 1, c] + a22 * kinv[i, 2, c]


@njit(parallel=True, cache=True, error_model="numpy")
def force_density(offsets, neighbors, x, weights, b_mat, stab, u, f_out, reference):
    """f_i = sum_b w_b [(B_i + B_j) xi + (c_i + c_j) Y]  [N/m^3], Y = reference xi + u_j - u_i:
    ``reference = 1`` for the force, ``reference = 0`` for the penalty of a displacement
    increment alone (the tangent's); no default, as in :func:`deformation_gradients`."""
    n = offsets.shape[0] - 1
    d = x.shape[1]
    for i in prange(n):
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        ci = stab[i]
        if d == 2:
            for b in range(offsets[i], offsets[i + 1]):
                j = neighbors[b]
                w = weights[b]
                cij = ci + stab[j]
                x0 = x[j, 0] - x[i, 0]
                x1 = x[j, 1] - x[i, 1]
                f0 += w * ((b_mat[i, 0, 0] + b_mat[j, 0, 0]) * x0 + (b_mat[i, 0, 1] + b_mat[j, 0, 1]) * x1
                           + cij * (reference * x0 + u[j, 0] - u[i, 0]))
                f1 += w * ((b_mat[i, 1, 0] + b_mat[j, 1, 0]) * x0 + (b_mat[i, 1, 1] + b_mat[j, 1, 1]) * x1
                           + cij * (reference * x1 + u[j, 1] - u[i, 1]))
        else:
            for b in range(offsets[i], offsets[i + 1]):
                j = neighbors[b]
                w = weights[b]
                cij = ci + stab[j]
                x0 = x[j, 0] - x[i, 0]
                x1 = x[j, 1] - x[i, 1]
                x2 = x[j, 2] - x[i, 2]
                f0 += w * ((b_mat[i, 0, 0] + b_mat[j, 0, 0]) * x0 + (b_mat[i, 0, 1] + b_mat[j, 0, 1]) * x1
                           + (b_mat[i, 0, 2] + b_mat[j, 0, 2]) * x2 + cij * (reference * x0 + u[j, 0] - u[i, 0]))
                f1 += w * ((b_mat[i, 1, 0] + b_mat[j, 1, 0]) * x0 + (b_mat[i, 1, 1] + b_mat[j, 1, 1]) * x1
                           + (b_mat[i, 1, 2] + b_mat[j, 1, 2]) * x2 + cij * (reference * x1 + u[j, 1] - u[i, 1]))
                f2 += w * ((b_mat[i, 2, 0] + b_mat[j, 2, 0]) * x0 + (b_mat[i, 2, 1] + b_mat[j, 2, 1]) * x1
                           + (b_mat[i, 2, 2] + b_mat[j, 2, 2]) * x2 + cij * (reference * x2 + u[j, 2] - u[i, 2]))
        f_out[i, 0] = f0
        f_out[i, 1] = f1
        if d == 3:
            f_out[i, 2] = f2


@njit(cache=True, error_model="numpy")
def small_strain(f, out):
    """Mandel small strain sym(F) - I; a 2x2 F is plane strain (eps_zz = eps_xz = eps_yz = 0)."""
    d = f.shape[0]
    if d == 2:
        out[0] = f[0, 0] - 1.0
        out[1] = f[1, 1] - 1.0
        out[2] = 0.0
        out[3] = 0.0
        out[4] = 0.0
        out[5] = SQRT2 * 0.5 * (f[0, 1] + f[1, 0])
        return
    out[0] = f[0, 0] - 1.0
    out[1] = f[1, 1] - 1.0
    out[2] = f[2, 2] - 1.0
    out[3] = SQRT2 * 0.5 * (f[1, 2] + f[2, 1])
    out[4] = SQRT2 * 0.5 * (f[0, 2] + f[2, 0])
    out[5] = SQRT2 * 0.5 * (f[0, 1] + f[1, 0])


@njit(cache=True, error_model="numpy")
def _mandel_component(v, a, c):
    if a == c:
        return v[a]
    if a + c == 3:  # (1, 2)
        return v[3] / SQRT2
    if a + c == 2:  # (0, 2)
        return v[4] / SQRT2
    return v[5] / SQRT2  # (0, 1)


def _stress_loop(params, f_grad, kinv, stab, secant_shear, initial_strain, state_old, pore_shift, stress_out, state_new,
                 tangent, status, b_out, ratio_out):
    n = f_grad.shape[0]
    d = f_grad.shape[1]
    for i in prange(n):
        strain = np.empty(6)
        small_strain(f_grad[i], strain)
        for k in range(6):
            strain[k] += initial_strain[i, k]
        status[i] = law_update(params, strain, state_old[i], stress_out[i], state_new[i], tangent[i])
        # secant scaling: B = P K^-1 here, the penalty follows once every point's ratio is known
        penalty = stab[i]
        if secant_shear[i] > 0.0:
            ratio_out[i] = secant_ratio(strain, stress_out[i], secant_shear[i])
            penalty = 0.0
        finv = np.empty((d, d))
        jac = invert_small(f_grad[i], finv)
        p_mat = np.empty((d, d))
        for a in range(d):
            for c in range(d):
                s = 0.0
                for e in range(d):
                    sig = _mandel_component(stress_out[i], a, e)
                    if a == e:
                        sig -= pore_shift[i]
                    s += sig * finv[c, e]  # sigma F^-T
                p_mat[a, c] = jac * s
        for a in range(d):
            for c in range(d):
                s = 0.0
                for e in range(d):
                    s += p_mat[a, e] * kinv[i, e, c]
                b_out[i, a, c] = s - penalty * f_grad[i, a, c]


def stress_kernel(update):
    """The point loop, for the law ``update``: strain from F (plus the initial strain that
    carries the initial stress of the reference configuration), the law's update, total stress
    sigma = sigma_bar - (B p) 1, first Piola-Kirchhoff P = J sigma F^-T (seed 000 Eq. 111), and
    B = P K^-1 - c F for the force assembly. Compiled once per law and cached on disk
    (:mod:`poromech.materials.compiled`)."""
    return law_kernel(_stress_loop, parallel=True, error_model="numpy", law_update=update)


@njit(cache=True, error_model="numpy")
def secant_ratio(strain, stress, shear):
    """The secant shear stiffness over the elastic one, min(1, ``|dev sigma| / (2 G |dev eps|)``):
    1 while a point is elastic, falling as it flows plastically (Mandel vectors, so the norms
    are the tensors')."""
    e_mean = (strain[0] + strain[1] + strain[2]) / 3.0
    s_mean = (stress[0] + stress[1] + stress[2]) / 3.0
    e2 = 0.0
    s2 = 0.0
    for k in range(6):
        de = strain[k] - (e_mean if k < 3 else 0.0)
        ds = stress[k] - (s_mean if k < 3 else 0.0)
        e2 += de * de
        s2 += ds * ds
    if e2 <= 0.0:
        return 1.0
    ratio = np.sqrt(s2) / (2.0 * shear * np.sqrt(e2))
    return ratio if ratio < 1.0 else 1.0


@njit(parallel=True, cache=True, error_model="numpy")
def secant_penalty(offsets, neighbors, stab, ratio, f_grad, b_mat, stab_out):
    """The secant-scaled penalty ``c_i = stab_i r_i^2``, ``r_i`` the smallest ratio in i's family
    (itself included: a bond next to a yielding point is not held elastically by the other
    end's penalty), and ``B_i -= c_i F_i``. Squared, so that the penalty's stress on a flowing
    point, about ``c z ~ G_s M r^2 |eps|``, falls as its strain grows; with ``r`` itself it would
    stay near ``G_s M / (2 G)`` times the yield stress."""
    n = offsets.shape[0] - 1
    d = f_grad.shape[1]
    for i in prange(n):
        r = ratio[i]
        for b in range(offsets[i], offsets[i + 1]):
            if ratio[neighbors[b]] < r:
                r = ratio[neighbors[b]]
        c = stab[i] * r * r
        stab_out[i] = c
        for a in range(d):
            for e in range(d):
                b_mat[i, a, e] -= c * f_grad[i, a, e]
