"""Strong decohesion: a softening discontinuity embedded in a material point after bifurcation
(seed 001's coupling of Drucker-Prager plasticity and a decohesion model through the
bifurcation analysis).

After Schreyer, Sulsky & Zhou (2002, CMAME 191, "Modeling delamination as a strong
discontinuity with the material point method") and the decohesion model of Chen & Schreyer it
builds on: once a point's acoustic tensor is singular (:mod:`poromech.materials.localization`),
a discontinuity of normal ``n`` (the band normal the analysis found) is embedded in the point;
the point's strain is the bulk's plus the jump's, smeared over a length ``L``::

    eps = eps_bulk + sym([u] (x) n) / L,     [u] = d_n n + d_t m,   m = n rotated by +90 deg

and the traction of the bulk on the discontinuity, t = sigma' . n, obeys a traction-jump law
there. The softening acts on the discontinuity only: :func:`update` returns the jump with the
bulk elastic, and the law that embeds it (``drucker_prager.update``) then returns the bulk to
its own cone, at the cohesion of bifurcation, wherever it still lies outside. Plane strain:
``n`` lies in the x-y plane.

**Traction-jump law** (the form of the decohesion surfaces of the papers above, with linear
softening and Coulomb friction; what is implemented, not a transcription)::

    shear     f_s = |t_t| - c_d g(kappa) - mu <-t_n>  <= 0
    opening   f_n =  t_n  - T_d g(kappa)              <= 0
    g(kappa) = max(1 - kappa, 0),   d kappa = sqrt((d d_n / d_nc)^2 + (d d_t / d_tc)^2)
    d_tc = 2 G_f / c_d,   d_nc = 2 G_f / T_d

The jump grows only on an active surface (a rigid-softening-plastic discontinuity): kappa is
the jump's path length in units of the critical jumps, so that pure opening or pure slip to
complete decohesion dissipates G_f per unit area, and a mixed path dissipates G_f when its
modes soften together (mode-mixity rule: one damage variable, the same G_f in both modes).
After complete decohesion the discontinuity carries friction only. Unloading leaves the jump
as it is; an open discontinuity under compression closes at zero traction (no dissipation)
before it carries compression again. The strengths come from the traction at bifurcation, so
that the surfaces pass through it and the stress is continuous at the switch (as in the papers
above, where the failure surface is fixed at bifurcation)::

    t_n <= 0:  c_d = max(|t_t| - mu |t_n|, c_min),   T_d = c_d / mu  (c_d when mu = 0)
    t_n > 0:   T_d = t_n,                        c_d = max(|t_t|, mu T_d, c_min)

(a Coulomb line through the tensile strength when the point bifurcates in tension).

**Length scale.** A square of size ``h`` (in the grid's frame) is crossed by a line of normal
``n`` over ``h / max(|n_x|, |n_y|)``, the discontinuity's area per unit thickness ``A``; with
``L = V / A = h max(|n_x|, |n_y|)`` (:func:`band_length`) the volume ``V = h^2`` dissipates
``V / L * integral(t . d[u]) = A G_f``, whatever its size: the mesh objectivity the model exists
for. ``h`` is a single point's size when one point carries the discontinuity (the tests here);
in the MPM a band of several points' width carries it (:mod:`poromech.mpm.band_tracking`), ``h``
is the band's width and every point of the band takes the same ``L``, so that the points'
areas ``V_p / L`` add up to the band's length.

**Pore pressure.** The law works on effective stress (the MPM solver adds -alpha p 1 to it,
seed 001 Eq. 1), so the traction here is the effective traction: the discontinuity's friction
and cohesion act on sigma' . n, and the pore pressure crosses it unchanged.

Stress positive in tension; t_n > 0 opens the discontinuity.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .tensors import SQRT2, fill_isotropic_tangent

# offsets of the discontinuity's state from its first slot
NORMAL_X, NORMAL_Y, LENGTH, JUMP_N, JUMP_T, KAPPA, COHESION, TENSILE = range(8)
STATE_NAMES = ("band_normal_x", "band_normal_y", "band_length", "jump_normal", "jump_tangential",
               "decohesion_kappa", "discontinuity_cohesion", "discontinuity_tensile_strength")
STATUS_ELASTIC, STATUS_SHEAR, STATUS_OPENING, STATUS_BOTH = 0, 5, 6, 7
STATUS_TOO_LARGE = -2  # the point is larger than its fracture energy allows (see max_length)
_C_MIN = 1e-9  # [Pa] the smallest cohesion kept (a point bifurcating at zero cohesive traction)


@njit(cache=True)
def band_length(size, nx, ny):
    """``L = h max(|n_x|, |n_y|)`` [m]: a square's volume over the discontinuity's area across it,
    for a square of size ``h`` (a point, or a band's width; see the module docstring)."""
    return size * max(abs(nx), abs(ny))


def max_length(modulus: float, fracture_energy: float, strength: float) -> float:
    """The largest length L [m] of a point whose discontinuity softens no faster than its bulk
    unloads, L < 2 E G_f / s^2, with E the bulk's traction stiffness for the mode (M = K + 4G/3
    opening, G slip) [Pa], G_f [J/m^2] and the strength s [Pa]: beyond it the point's response
    snaps back and no jump is found (status -2)."""
    return 2.0 * modulus * fracture_energy / strength**2


def cohesive_dissipation(states: np.ndarray, first: int, fracture_energy: float) -> np.ndarray:
    """The energy each point's discontinuity has dissipated in softening, per unit area [J/m^2]:
    G_f (1 - g(kappa)^2), exact for linear softening along a pure mode (the friction's work
    comes on top); zero where no discontinuity is embedded."""
    kappa = states[:, first + KAPPA]
    embedded = states[:, first + LENGTH] > 0.0
    return np.where(embedded, fracture_energy * (1.0 - np.maximum(1.0 - kappa, 0.0) ** 2), 0.0)


def jump_magnitude(states: np.ndarray, first: int) -> np.ndarray:
    """``|[u]| = sqrt(d_n^2 + d_t^2)`` of each point's discontinuity [m] (zero where none)."""
    return np.hypot(states[:, first + JUMP_N], states[:, first + JUMP_T])


@njit(cache=True)
def tractions(stress, nx, ny):
    """(t_n, t_t) [Pa] of a Mandel stress on the plane of in-plane normal n; t_t along
    m = (-n_y, n_x)."""
    sxx, syy, sxy = stress[0], stress[1], stress[5] / SQRT2
    tx = sxx * nx + sxy * ny
    ty = sxy * nx + syy * ny
    return tx * nx + ty * ny, -tx * ny + ty * nx


@njit(cache=True)
def onset(stress, nx, ny, length, friction, state, first):
    """Embeds the discontinuity at bifurcation: writes its normal, length [m], zero jumps and its
    strengths from the effective ``stress`` (Mandel) into ``state[first:first + 8]``."""
    t_n, t_t = tractions(stress, nx, ny)
    if t_n > 0.0:  # opening first: the Coulomb line through the tensile strength gives the cohesion
        tensile = t_n
        cohesion = max(abs(t_t), friction * t_n, _C_MIN)
    else:
        cohesion = max(abs(t_t) - friction * max(-t_n, 0.0), _C_MIN)
        tensile = cohesion / friction if friction > 0.0 else cohesion
    state[first + NORMAL_X] = nx
    state[first + NORMAL_Y] = ny
    state[first + LENGTH] = length
    state[first + JUMP_N] = 0.0
    state[first + JUMP_T] = 0.0
    state[first + KAPPA] = 0.0
    state[first + COHESION] = cohesion
    state[first + TENSILE] = tensile


@njit(cache=True)
def jump_strain(d_n, d_t, nx, ny, length, out):
    """sym([u] (x) n) / L as a Mandel vector (plane strain), [u] = d_n n + d_t m."""
    ux = d_n * nx - d_t * ny
    uy = d_n * ny + d_t * nx
    for k in range(6):
        out[k] = 0.0
    out[0] = ux * nx / length
    out[1] = uy * ny / length
    out[5] = SQRT2 * 0.5 * (ux * ny + uy * nx) / length


@njit(cache=True)
def _softening(kappa):
    return max(1.0 - kappa, 0.0)


@njit(cache=True)
def _kappa_increment(a, b, tensile, cohesion, gf):
    """d kappa of jump increments (a, b) = (normal, tangential): their length in units of the
    critical jumps d_nc = 2 G_f / T_d, d_tc = 2 G_f / c_d."""
    return math.sqrt((a * tensile / (2.0 * gf)) ** 2 + (b * cohesion / (2.0 * gf)) ** 2)


@njit(cache=True)
def _bulk_stress(strain, plastic, d_n, d_t, nx, ny, length, lam, shear, out):
    """The bulk's stress [Pa]: isotropic elasticity of the strain minus the plastic strain
    (``plastic[0:6]``) minus the jump's strain."""
    jump = np.empty(6)
    jump_strain(d_n, d_t, nx, ny, length, jump)
    ev = 0.0
    for k in range(3):
        ev += strain[k] - plastic[k] - jump[k]
    for k in range(6):
        out[k] = 2.0 * shear * (strain[k] - plastic[k] - jump[k]) + (lam * ev if k < 3 else 0.0)


@njit(cache=True)
def _return(t_n, t_t, kappa, cohesion, tensile, friction, gf, stiff_n, stiff_t, shear_on, open_on):
    """(a, b): the jump increments (normal, tangential) that bring the trial tractions back to the
    active surfaces, by Newton on ``shear_on``/``open_on``; ``stiff_n = M / L`` and ``stiff_t
    = G / L`` [Pa/m] are the bulk's traction per unit jump."""
    d_tc = 2.0 * gf / cohesion
    d_nc = 2.0 * gf / tensile
    sign = 1.0 if t_t >= 0.0 else -1.0
    a = 0.0
    b = 0.0
    for _ in range(60):
        r = _kappa_increment(a, b, tensile, cohesion, gf)
        k = kappa + r
        g = _softening(k)
        dg = -1.0 if k < 1.0 else 0.0  # dg/dkappa
        dk_da = a / (d_nc * d_nc * r) if r > 0.0 else (1.0 / d_nc if open_on else 0.0)
        dk_db = b / (d_tc * d_tc * r) if r > 0.0 else (1.0 / d_tc if shear_on else 0.0)
        tn = t_n - stiff_n * a
        # residuals and Jacobian of the active equations (the inactive unknown stays zero)
        f1 = tn - tensile * g if open_on else 0.0
        f2 = abs(t_t) - stiff_t * b - cohesion * g - friction * max(-tn, 0.0) if shear_on else 0.0
        j11 = -stiff_n - tensile * dg * dk_da
        j12 = -tensile * dg * dk_db
        j21 = -cohesion * dg * dk_da + (-friction * stiff_n if tn < 0.0 else 0.0)
        j22 = -stiff_t - cohesion * dg * dk_db
        if open_on and shear_on:
            det = j11 * j22 - j12 * j21
            da = (-f1 * j22 + f2 * j12) / det
            db = (-f2 * j11 + f1 * j21) / det
        elif open_on:
            da, db = -f1 / j11, 0.0
        else:
            da, db = 0.0, -f2 / j22
        a = max(a + da, 0.0)
        b = max(b + db, 0.0)
        if abs(da) <= 1e-14 * (abs(a) + d_nc) and abs(db) <= 1e-14 * (abs(b) + d_tc):
            break
    return a, sign * b


@njit(cache=True)
def update(bulk, shear, friction, gf, strain, state_old, stress, state_new, tangent, first):
    """The point with its discontinuity: the bulk's elastic trial (strain minus the bulk's plastic
    strain in state slots 0-5, held in this pass, minus the jump's strain), the return of its
    tractions to the traction-jump law, the stress [Pa] and the new jumps; the tangent is the
    bulk's elastic one (what the explicit solvers read, for the stable step). Returns 0 when the
    jump did not grow, else 5 (slip), 6 (opening) or 7 (both), and -2 when the point is too large
    for its fracture energy (:func:`max_length`)."""
    for k in range(state_old.shape[0]):
        state_new[k] = state_old[k]
    nx, ny, length = state_old[first + NORMAL_X], state_old[first + NORMAL_Y], state_old[first + LENGTH]
    d_n, d_t, kappa = state_old[first + JUMP_N], state_old[first + JUMP_T], state_old[first + KAPPA]
    cohesion, tensile = state_old[first + COHESION], state_old[first + TENSILE]
    lam = bulk - 2.0 * shear / 3.0
    stiff_n = (lam + 2.0 * shear) / length
    stiff_t = shear / length

    _bulk_stress(strain, state_old, d_n, d_t, nx, ny, length, lam, shear, stress)  # the trial
    t_n, t_t = tractions(stress, nx, ny)

    # an open discontinuity under compression closes first, at zero traction
    a_close = 0.0
    if d_n > 0.0 and t_n < 0.0:
        a_close = max(t_n / stiff_n, -d_n)
        t_n -= stiff_n * a_close
    g = _softening(kappa)
    open_on = t_n - tensile * g > 1e-12 * tensile
    shear_on = abs(t_t) - cohesion * g - friction * max(-t_n, 0.0) > 1e-12 * cohesion
    a = 0.0
    b = 0.0
    status = STATUS_ELASTIC
    if kappa < 1.0 and ((open_on and stiff_n * 2.0 * gf <= tensile * tensile) or
                        (shear_on and stiff_t * 2.0 * gf <= cohesion * cohesion)):
        return STATUS_TOO_LARGE  # the jump would soften faster than the bulk unloads (snap-back in the point)
    if open_on or shear_on:
        a, b = _return(t_n, t_t, kappa, cohesion, tensile, friction, gf, stiff_n, stiff_t, shear_on, open_on)
        # a surface that was inactive may be violated after the other's return: solve both
        tn, tt = t_n - stiff_n * a, t_t - stiff_t * b
        g_new = _softening(kappa + _kappa_increment(a, b, tensile, cohesion, gf))
        if (not open_on and tn - tensile * g_new > 1e-9 * tensile) or \
                (not shear_on and abs(tt) - cohesion * g_new - friction * max(-tn, 0.0) > 1e-9 * cohesion):
            open_on = shear_on = True
            a, b = _return(t_n, t_t, kappa, cohesion, tensile, friction, gf, stiff_n, stiff_t, True, True)
        status = STATUS_BOTH if (open_on and shear_on) else (STATUS_OPENING if open_on else STATUS_SHEAR)
        kappa += _kappa_increment(a, b, tensile, cohesion, gf)
    d_n += a_close + a
    d_t += b
    _bulk_stress(strain, state_old, d_n, d_t, nx, ny, length, lam, shear, stress)
    state_new[first + JUMP_N] = d_n
    state_new[first + JUMP_T] = d_t
    state_new[first + KAPPA] = kappa
    fill_isotropic_tangent(bulk, shear, tangent)
    return status
