"""Granular element method (GEM) in 2-D: contact forces from measured particle strains.

After Andrade & Avila (2012) and Hurley et al. (2014, JMPS). Unknowns: the force vector at each
known contact (on particle a by b; wall contacts act on a only). Equations, per particle i:

* force balance        sum_c f_c = 0                                  (2)
* moment balance       sum_c (x_c - x_i) x f_c = 0                    (1)
* particle stress      (1/V_i) sum_c sym(f_c (x) (x_c - x_i)) = C_i : eps_i   (3; seed 002 Eq. 12
  without the pressure term), ``eps_i`` the measured average strain (e.g. from DIC) and ``C_i`` the
  particle's elasticity (plane stress or plane strain).

Each contact force is written in its normal/tangential frame as ``f = (a + b) n_out + mu (a - b) t``
with ``a, b >= 0`` (``n_out`` the normal pushing a away from b): every force with a, b >= 0 then
satisfies f_n >= 0 and the Coulomb cone ``|f_t| <= mu f_n``, so the constrained least-squares problem

    min || W (A z - r) ||^2 + lambda^2 || z ||^2,   z = (a, b) >= 0

is a non-negative least-squares problem (Lawson-Hanson, SciPy ``nnls``), whose solution is unique
for lambda > 0. The equations are scaled (forces by a reference force, the stress rows by the
particle volume) so that lambda is dimensionless; it is chosen automatically at the corner of the
L-curve (largest curvature of (log residual, log solution norm)). The uncertainty estimate is the
spread of the forces over re-solutions with the strains perturbed by the stated strain noise
(parametric bootstrap).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from .contact_stress import Contacts


def plane_elasticity(young: float, poisson: float, plane: str = "strain") -> np.ndarray:
    """3x3 matrix mapping (eps_xx, eps_yy, eps_xy) to (sigma_xx, sigma_yy, sigma_xy) [Pa]
    (tensor shear strain; plane strain or plane stress)."""
    if plane == "strain":
        lam = young * poisson / ((1 + poisson) * (1 - 2 * poisson))
    elif plane == "stress":
        lam = young * poisson / (1 - poisson**2)
    else:
        raise ValueError("plane must be 'strain' or 'stress'")
    mu = young / (2 * (1 + poisson))
    return np.array([[lam + 2 * mu, lam, 0.0], [lam, lam + 2 * mu, 0.0], [0.0, 0.0, 2 * mu]])


@dataclass(frozen=True)
class GEMProblem:
    centroids: np.ndarray  # (N, 2)
    volumes: np.ndarray  # (N,) [m^3] (area x length in 2-D)
    elasticity: np.ndarray  # (N, 3, 3)
    contacts: Contacts  # geometry only: particle ids, centroids, points (forces unused)
    friction: float


@dataclass(frozen=True)
class GEMResult:
    forces: np.ndarray  # (C, 2) on a by b [N]
    regularization: float
    residual: float  # relative residual of the scaled equations
    force_std: np.ndarray | None  # (C, 2) spread over the noise re-solutions [N]
    force_samples: np.ndarray | None = None  # (S, C, 2) the re-solutions themselves [N]


def _system(problem: GEMProblem, strains: np.ndarray):
    """Matrix A (rows: per particle fx, fy, moment, sxx, syy, sxy; columns: a_c, b_c) and r."""
    c = problem.contacts
    n = len(problem.volumes)
    m = c.size
    branch = c.centroid_b - c.centroid_a
    normal_out = -branch / np.linalg.norm(branch, axis=1)[:, None]  # pushes a away from b
    tangent = np.column_stack([-normal_out[:, 1], normal_out[:, 0]])
    mu = problem.friction
    # force of contact k as a linear function of (a_k, b_k)
    da = normal_out + mu * tangent
    db = normal_out - mu * tangent
    a_mat = np.zeros((6 * n, 2 * m))
    for particles, sign in ((c.particle_a, 1.0), (c.particle_b, -1.0)):
        for k in range(m):
            i = particles[k]
            if i < 0:
                continue
            lever = c.point[k] - problem.centroids[i]
            for col, d in ((2 * k, da[k]), (2 * k + 1, db[k])):
                f = sign * d
                a_mat[6 * i + 0, col] += f[0]
                a_mat[6 * i + 1, col] += f[1]
                a_mat[6 * i + 2, col] += lever[0] * f[1] - lever[1] * f[0]
                a_mat[6 * i + 3, col] += f[0] * lever[0] / problem.volumes[i]
                a_mat[6 * i + 4, col] += f[1] * lever[1] / problem.volumes[i]
                a_mat[6 * i + 5, col] += 0.5 * (f[0] * lever[1] + f[1] * lever[0]) / problem.volumes[i]
    return a_mat, _rhs(problem, strains), da, db


def _rhs(problem: GEMProblem, strains: np.ndarray) -> np.ndarray:
    """The right-hand side: zero for the balances, the particle stress C_i : eps_i for the rest."""
    rhs = np.zeros(6 * len(problem.volumes))
    stress = np.einsum("nij,nj->ni", problem.elasticity, strains)
    rhs[3::6], rhs[4::6], rhs[5::6] = stress[:, 0], stress[:, 1], stress[:, 2]
    return rhs


def _scales(problem: GEMProblem, strains: np.ndarray, unknown: np.ndarray | None = None):
    """Row weights that make every equation dimensionless: forces by F_ref, moments by F_ref R,
    stresses by F_ref / (V / R); a particle whose strain is unknown keeps only its balance rows."""
    stress = np.einsum("nij,nj->ni", problem.elasticity, strains)
    radius = np.sqrt(problem.volumes.mean() / np.pi)
    sigma_ref = max(np.abs(stress).max(), 1e-300)
    f_ref = sigma_ref * problem.volumes.mean() / radius
    w = np.zeros(6 * len(problem.volumes))
    w[0::6] = w[1::6] = 1.0 / f_ref
    w[2::6] = 1.0 / (f_ref * radius)
    w[3::6] = w[4::6] = w[5::6] = 1.0 / sigma_ref
    if unknown is not None:
        for row in (3, 4, 5):
            w[row::6][unknown] = 0.0
    return w, f_ref


def _solve(a_mat, rhs, weights, lam, f_ref):
    a_w = a_mat * weights[:, None] * f_ref  # unknowns in units of f_ref
    r_w = rhs * weights
    m = a_mat.shape[1]
    stacked = np.vstack([a_w, lam * np.eye(m)])
    target = np.concatenate([r_w, np.zeros(m)])
    z, _ = nnls(stacked, target, maxiter=50 * m)
    res = np.linalg.norm(a_w @ z - r_w)
    return z * f_ref, res, np.linalg.norm(z)


def _forces(z, da, db):
    return z[0::2, None] * da + z[1::2, None] * db


def solve(problem: GEMProblem, strains: np.ndarray, regularization: float | None = None,
          strain_noise: float | np.ndarray = 0.0, samples: int = 0, seed: int = 0) -> GEMResult:
    """Contact forces from particle strains (N, 3: eps_xx, eps_yy, eps_xy, tensor shear).

    A particle whose strain row is NaN (e.g. a grain the image correlation could not follow)
    keeps its force and moment balance but no stress equation. ``regularization`` None picks
    lambda at the L-curve corner. With ``samples`` > 0 the strains are perturbed ``samples``
    times by Gaussian noise of ``strain_noise`` (absolute; a scalar, or per particle and
    component (N, 3)) to estimate the spread of the recovered forces."""
    strains = np.asarray(strains, dtype=float)
    if strains.shape != (len(problem.volumes), 3):
        raise ValueError("strains must have shape (N, 3)")
    unknown = ~np.all(np.isfinite(strains), axis=1)
    if unknown.all():
        raise ValueError("no particle has a finite strain: GEM has nothing to solve")
    strains = np.where(unknown[:, None], 0.0, strains)
    noise = np.where(unknown[:, None], 0.0, np.broadcast_to(np.nan_to_num(np.asarray(strain_noise, dtype=float)), strains.shape))
    a_mat, rhs, da, db = _system(problem, strains)
    weights, f_ref = _scales(problem, strains, unknown if unknown.any() else None)
    norm_rhs = max(np.linalg.norm(rhs * weights), 1e-300)
    if regularization is None:
        lams = np.geomspace(1e-6, 1e2, 33)
        points = np.array([_solve(a_mat, rhs, weights, lam, f_ref)[1:] for lam in lams])
        x, y = np.log(points[:, 0] + 1e-300), np.log(points[:, 1] + 1e-300)
        dx, dy = np.gradient(x), np.gradient(y)
        ddx, ddy = np.gradient(dx), np.gradient(dy)
        curvature = np.abs(dx * ddy - dy * ddx) / np.maximum((dx**2 + dy**2) ** 1.5, 1e-300)
        regularization = float(lams[1 + int(np.argmax(curvature[1:-1]))])
    z, res, _ = _solve(a_mat, rhs, weights, regularization, f_ref)
    forces = _forces(z, da, db)
    std = None
    if samples > 0:
        rng = np.random.default_rng(seed)
        runs = []
        for _ in range(samples):
            noisy = strains + rng.normal(0.0, 1.0, strains.shape) * noise
            runs.append(_forces(_solve(a_mat, _rhs(problem, noisy), weights, regularization, f_ref)[0], da, db))
        std = np.std(np.array(runs), axis=0)
    return GEMResult(forces, regularization, float(res / norm_rhs), std, np.array(runs) if samples > 0 else None)


def particle_strains(problem: GEMProblem, forces: np.ndarray) -> np.ndarray:
    """The strains the particles would show under ``forces``: eps_i = C_i^-1 sigma_i with the
    particle stress of Eq. 12 (for closed-loop tests of GEM on DEM forces)."""
    c = problem.contacts
    stress = np.zeros((len(problem.volumes), 3))
    for particles, sign in ((c.particle_a, 1.0), (c.particle_b, -1.0)):
        for k in range(c.size):
            i = particles[k]
            if i < 0:
                continue
            lever = c.point[k] - problem.centroids[i]
            f = sign * forces[k]
            stress[i] += np.array([f[0] * lever[0], f[1] * lever[1], 0.5 * (f[0] * lever[1] + f[1] * lever[0])]) / problem.volumes[i]
    return np.einsum("nij,nj->ni", np.linalg.inv(problem.elasticity), stress)
