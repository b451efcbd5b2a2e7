"""Numba kernels of the explicit two-phase (u-U) material point method (seed 001, Eqs. 1-3).

Signs: stress positive in tension (Mandel 6-vectors), pore pressure ``p`` positive in
compression, so the total stress is ``sigma = sigma'' - alpha p 1``.

Discrete equations at node I (seed 001 Eqs. 3a-3b; N_I, grad N_I evaluated at the solid points,
which are the integration points of the mixture; the fluid points carry the fluid mass and
momentum):

    m^s_I a^s_I = -sum_p V_p (sigma''_p - (alpha - n_p) p_p 1) grad N_Ip + f^s_ext + c_I (v^f_I - v^s_I)
    m^f_I a^f_I =  sum_p V_p n_p p_p grad N_Ip                           + f^f_ext - c_I (v^f_I - v^s_I)
    c_I = sum_p N_Ip V_p n_p^2 mu / k_p          (drag n^2 gamma_f / K_h = n^2 mu / k, Eq. 1a)

and the pore pressure at the solid points follows Eq. 1c,
``dp/dt = -Q [(alpha - n) div v^s + n div v^f]`` with ``1/Q = (alpha - n)/K_s + n/K_f`` (the
usual Biot modulus; seed 001 prints the two moduli swapped, which would make an incompressible
fluid compressible).

The drag is integrated implicitly at the nodes by default (a 2x2 solve per node and component),
which removes the explicit drag limit ``dt < 2 / (c (1/m^s + 1/m^f))`` that makes low
permeabilities expensive; ``explicit_drag`` keeps the textbook explicit form (and its limit, which
the driver then enforces).

Scheme: MUSL (Sulsky et al. 1995): after the particle velocities are updated, their momentum is
mapped back to the grid and the strain rate is computed from those nodal velocities; this avoids
the spurious strain rates of nodes with tiny masses that plague update-stress-last. Particle
velocities blend FLIP and PIC: ``v = a (v + sum N dv) + (1 - a) sum N v_new``.

Scatters (particle -> grid) run in parallel over as many particle chunks as there are threads,
each into a private copy of the nodal arrays, which are then summed: no atomics, deterministic
for a given thread count, and the per-particle body is what a CUDA kernel would run per thread.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

SQRT2 = math.sqrt(2.0)

# columns of the nodal array
M_S, P_S, F_S, F_F, DRAG, M_F, P_F = 0, 1, 4, 7, 10, 11, 12
NODE_FIELDS = 15
# the phase of a velocity field, whose constraints differ; as module constants (not literals at the
# call) they reach the kernels as one integer type, so each kernel compiles once for both phases
SOLID, FLUID = 0, 1

# plate table columns
PL_AXIS, PL_SIDE, PL_POSITION, PL_VELOCITY, PL_FRICTION, PL_IMPERMEABLE, PL_BAND, PL_TARGET_VELOCITY = range(8)
PL_LOWER, PL_UPPER = 8, 11  # the plate's extent across its axis: 3 lower, then 3 upper bounds [m] (+-inf: unbounded)
# load control: the force on the ground along the axis at PL_LOAD_TIME [N], its rate [N/s], the plate's mass
# [kg] (0: displacement control)
PL_LOAD, PL_LOAD_RATE, PL_LOAD_TIME, PL_MASS = 14, 15, 16, 17
PLATE_FIELDS = 18

# error codes returned by the stepping loop
ERR_NONE, ERR_OFF_GRID_SOLID, ERR_OFF_GRID_FLUID, ERR_RETURN_MAP, ERR_NOT_FINITE, ERR_TIME_STEP, ERR_POINT_TOO_LARGE = range(7)

_SMALL_MASS = 1e-300


@njit(inline="always")
def _chunk(c, n_chunks, n):
    return (c * n) // n_chunks, ((c + 1) * n) // n_chunks


@njit(parallel=True, cache=True)
def scatter_to_grid(n_chunks, s_node, s_weight, s_grad, s_mass, s_vel, s_vol, s_stress, s_pressure, s_porosity,
                    biot, s_mobility_inv, s_force, load_factor, gravity, two_phase,
                    f_node, f_weight, f_mass, f_vel, nodes):
    """Masses, momenta, internal + external forces and drag coefficients into ``nodes``
    (n_nodes, NODE_FIELDS). ``s_mobility_inv`` = mu / k [Pa s / m^2] per solid point."""
    n_nodes = nodes.shape[0]
    buf = np.zeros((n_chunks, n_nodes, NODE_FIELDS))
    n_s = s_mass.shape[0]
    n_f = f_mass.shape[0]
    support = s_node.shape[1]
    for c in prange(n_chunks):
        lo, hi = _chunk(c, n_chunks, n_s)
        for p in range(lo, hi):
            v = s_vol[p]
            s = s_stress[p]
            sxx, syy, szz = s[0], s[1], s[2]
            syz, sxz, sxy = s[3] / SQRT2, s[4] / SQRT2, s[5] / SQRT2
            n = s_porosity[p]
            pr = s_pressure[p]
            solid_shift = (biot - n) * pr if two_phase else 0.0
            drag = v * n * n * s_mobility_inv[p] if two_phase else 0.0
            m = s_mass[p]
            for k in range(support):
                w = s_weight[p, k]
                if w == 0.0 and s_grad[p, k, 0] == 0.0 and s_grad[p, k, 1] == 0.0 and s_grad[p, k, 2] == 0.0:
                    continue
                i = s_node[p, k]
                gx, gy, gz = s_grad[p, k, 0], s_grad[p, k, 1], s_grad[p, k, 2]
                b = buf[c, i]
                b[M_S] += w * m
                b[P_S] += w * m * s_vel[p, 0]
                b[P_S + 1] += w * m * s_vel[p, 1]
                b[P_S + 2] += w * m * s_vel[p, 2]
                b[F_S] += -v * (sxx * gx + sxy * gy + sxz * gz - solid_shift * gx) + w * (m * gravity[0] + load_factor * s_force[p, 0])
                b[F_S + 1] += -v * (sxy * gx + syy * gy + syz * gz - solid_shift * gy) + w * (m * gravity[1] + load_factor * s_force[p, 1])
                b[F_S + 2] += -v * (sxz * gx + syz * gy + szz * gz - solid_shift * gz) + w * (m * gravity[2] + load_factor * s_force[p, 2])
                if two_phase:
                    b[F_F] += v * n * pr * gx
                    b[F_F + 1] += v * n * pr * gy
                    b[F_F + 2] += v * n * pr * gz
                    b[DRAG] += w * drag
        lo, hi = _chunk(c, n_chunks, n_f)
        for p in range(lo, hi):
            m = f_mass[p]
            for k in range(f_node.shape[1]):
                w = f_weight[p, k]
                if w == 0.0:
                    continue
                b = buf[c, f_node[p, k]]
                b[M_F] += w * m
                for a in range(3):
                    b[P_F + a] += w * m * f_vel[p, a]
                    b[F_F + a] += w * m * gravity[a]
    for i in prange(n_nodes):
        for j in range(NODE_FIELDS):
            acc = 0.0
            for c in range(n_chunks):
                acc += buf[c, i, j]
            nodes[i, j] = acc


@njit(inline="always")
def _plate_of(plates, coord, mass_s):
    """Index of the first plate in contact with a node, or -1: a node with solid mass within one
    band (normally one cell) on the material side of the plate, or beyond it, and inside the
    plate's extent across its axis."""
    if mass_s <= _SMALL_MASS:
        return -1
    for q in range(plates.shape[0]):
        axis = int(plates[q, PL_AXIS])
        depth = plates[q, PL_SIDE] * (coord[axis] - plates[q, PL_POSITION])
        if depth < plates[q, PL_BAND] * (1.0 - 1e-9):
            inside = True
            for a in range(3):
                if a != axis and (coord[a] < plates[q, PL_LOWER + a] or coord[a] > plates[q, PL_UPPER + a]):
                    inside = False
            if inside:
                return q
    return -1


@njit(inline="always")
def _constraint(q, plates, fix, fix_value, i, a, phase):
    """(constrained, value) of velocity component ``a`` of ``phase`` (0 solid, 1 fluid) at node i."""
    if q >= 0:
        axis = int(plates[q, PL_AXIS])
        if a == axis and (phase == 0 or plates[q, PL_IMPERMEABLE] > 0.0):
            return True, plates[q, PL_VELOCITY]
        if a != axis and phase == 0 and plates[q, PL_FRICTION] == np.inf:  # rough: no slip
            return True, 0.0
    if fix[i, 3 * phase + a]:
        return True, fix_value[i, 3 * phase + a]
    return False, 0.0


@njit(parallel=True, cache=True)
def grid_solve(nodes, coords, fix, fix_value, plates, dt, explicit_drag, two_phase, damping,
               vs_old, vs_new, vf_old, vf_new, node_reaction, node_plate):
    """Nodal velocities at t + dt with the constraints; the force each plate exerts on its
    contact nodes goes to ``node_reaction`` (summed per plate by the caller via ``node_plate``).

    ``damping`` (0 <= alpha < 1) is Cundall's local damping of the mixture, the force
    ``-alpha |f| sign(v)`` from the mixture's unbalanced force ``f = f^s + f^f`` (the drag
    cancels in it) and velocity, applied through the solid. It vanishes at quasi-static
    equilibrium, so it removes the undrained elastic waves of a suddenly loaded column without
    slowing its consolidation (a mass-proportional damping would)."""
    n_nodes = nodes.shape[0]
    for i in prange(n_nodes):
        b = nodes[i]
        ms = b[M_S]
        mf = b[M_F] if two_phase else 0.0
        c = b[DRAG] if two_phase else 0.0
        q = _plate_of(plates, coords[i], ms)
        node_plate[i] = q
        for a in range(3):
            node_reaction[i, a] = 0.0
            v0s = b[P_S + a] / ms if ms > _SMALL_MASS else 0.0
            v0f = b[P_F + a] / mf if mf > _SMALL_MASS else 0.0
            vs_old[i, a] = v0s
            vf_old[i, a] = v0f
            if ms <= _SMALL_MASS and mf <= _SMALL_MASS:
                vs_new[i, a] = 0.0
                vf_new[i, a] = 0.0
                continue
            ai = ms / dt
            bi = mf / dt
            cs, vals = _constraint(q, plates, fix, fix_value, i, a, 0)
            cf, valf = _constraint(q, plates, fix, fix_value, i, a, 1)
            f_damp = 0.0
            if damping > 0.0 and not cs:  # a constrained component carries a reaction, not damping
                f_mix = b[F_S + a] + (b[F_F + a] if two_phase else 0.0)
                p_mix = b[P_S + a] + (b[P_F + a] if two_phase else 0.0)
                if p_mix != 0.0:
                    f_damp = -damping * abs(f_mix) * (1.0 if p_mix > 0.0 else -1.0)
            rs = ai * v0s + b[F_S + a] + f_damp
            rf = bi * v0f + b[F_F + a] if two_phase else 0.0
            if explicit_drag and two_phase:
                d = c * (v0f - v0s)
                rs += d
                rf -= d
                c_imp = 0.0
            else:
                c_imp = c
            if cs and cf:
                vs, vf = vals, valf
            elif cs:
                vs = vals
                vf = (rf + c_imp * vs) / (bi + c_imp) if bi + c_imp > 0.0 else 0.0
            elif cf:
                vf = valf
                vs = (rs + c_imp * vf) / (ai + c_imp) if ai + c_imp > 0.0 else 0.0
            else:
                det = ai * bi + c_imp * (ai + bi)
                if det > 0.0:
                    vs = ((bi + c_imp) * rs + c_imp * rf) / det
                    vf = (c_imp * rs + (ai + c_imp) * rf) / det
                elif ai > 0.0:
                    vs = rs / ai
                    vf = 0.0
                else:
                    vs = 0.0
                    vf = rf / bi
            if not two_phase:
                vf = 0.0
            vs_new[i, a] = vs
            vf_new[i, a] = vf
            if q >= 0:
                # momentum change minus the forces it did not come from = the plate's force
                drag = 0.0 if explicit_drag else c_imp * (vf - vs)
                r = ai * (vs - v0s) - b[F_S + a] - f_damp - drag
                if two_phase and cf:
                    r += bi * (vf - v0f) - b[F_F + a] + drag
                node_reaction[i, a] = r
        mu = plates[q, PL_FRICTION] if q >= 0 else 0.0
        if q >= 0 and 0.0 < mu < np.inf and ms > _SMALL_MASS:
            # Coulomb friction: the tangential force that would stop the solid's slip, capped at
            # mu times the compressive normal reaction (the drag's share of it is neglected)
            axis = int(plates[q, PL_AXIS])
            normal = node_reaction[i, axis] * plates[q, PL_SIDE]  # > 0 when the plate pushes
            stick = 0.0
            for a in range(3):
                if a != axis:
                    stick += (ms * vs_new[i, a] / dt) ** 2
            stick = math.sqrt(stick)
            cap = mu * max(normal, 0.0)
            scale = 1.0 if stick <= cap else (cap / stick if stick > 0.0 else 0.0)
            for a in range(3):
                if a != axis:
                    force = -scale * ms * vs_new[i, a] / dt
                    vs_new[i, a] += force * dt / ms
                    node_reaction[i, a] = force


@njit(parallel=True, cache=True)
def scatter_values(n_chunks, node, weight, values, n_nodes):
    """sum_p N_Ip values_p for every node: (n_nodes, k) from per-point rows (N, k)."""
    k_cols = values.shape[1]
    buf = np.zeros((n_chunks, n_nodes, k_cols))
    n = values.shape[0]
    for c in prange(n_chunks):
        lo, hi = _chunk(c, n_chunks, n)
        for p in range(lo, hi):
            for k in range(node.shape[1]):
                w = weight[p, k]
                if w == 0.0:
                    continue
                i = node[p, k]
                for a in range(k_cols):
                    buf[c, i, a] += w * values[p, a]
    out = np.zeros((n_nodes, k_cols))
    for i in prange(n_nodes):
        for a in range(k_cols):
            acc = 0.0
            for c in range(n_chunks):
                acc += buf[c, i, a]
            out[i, a] = acc
    return out


@njit(parallel=True, cache=True)
def update_points_and_remap(n_chunks, node, weight, mass, velocity, position, v_new, v_old, flip, dt,
                            nodes, mass_column, coords, fix, fix_value, plates, phase, v_out):
    """Particle velocities (FLIP/PIC blend) and positions from the nodal velocities, then MUSL:
    their momenta mapped back to the nodes (with the same, start-of-step shape functions) give
    the nodal velocities ``v_out`` of the strain rate, constraints re-applied. One pass over
    the points does both: a point's update reads only nodal values."""
    n_nodes = nodes.shape[0]
    n = mass.shape[0]
    buf = np.zeros((n_chunks, n_nodes, 3))
    for c in prange(n_chunks):
        lo, hi = _chunk(c, n_chunks, n)
        for p in range(lo, hi):
            vg0 = vg1 = vg2 = 0.0
            dv0 = dv1 = dv2 = 0.0
            for k in range(node.shape[1]):
                w = weight[p, k]
                if w == 0.0:
                    continue
                i = node[p, k]
                vg0 += w * v_new[i, 0]
                vg1 += w * v_new[i, 1]
                vg2 += w * v_new[i, 2]
                dv0 += w * (v_new[i, 0] - v_old[i, 0])
                dv1 += w * (v_new[i, 1] - v_old[i, 1])
                dv2 += w * (v_new[i, 2] - v_old[i, 2])
            v0 = flip * (velocity[p, 0] + dv0) + (1.0 - flip) * vg0
            v1 = flip * (velocity[p, 1] + dv1) + (1.0 - flip) * vg1
            v2 = flip * (velocity[p, 2] + dv2) + (1.0 - flip) * vg2
            velocity[p, 0] = v0
            velocity[p, 1] = v1
            velocity[p, 2] = v2
            position[p, 0] += dt * vg0
            position[p, 1] += dt * vg1
            position[p, 2] += dt * vg2
            m = mass[p]
            for k in range(node.shape[1]):
                w = weight[p, k]
                if w == 0.0:
                    continue
                b = buf[c, node[p, k]]
                b[0] += w * m * v0
                b[1] += w * m * v1
                b[2] += w * m * v2
    for i in prange(n_nodes):
        m = nodes[i, mass_column]
        q = _plate_of(plates, coords[i], nodes[i, M_S])
        for a in range(3):
            acc = 0.0
            for c in range(n_chunks):
                acc += buf[c, i, a]
            v = acc / m if m > _SMALL_MASS else 0.0
            fixed, value = _constraint(q, plates, fix, fix_value, i, a, phase)
            v_out[i, a] = value if fixed else v


@njit(inline="always")
def _inverse_biot_modulus(biot, porosity, inv_grain_modulus, inv_fluid_modulus):
    """1/Q = (alpha - n)/K_s + n/K_f [1/Pa] (module docstring)."""
    return (biot - porosity) * inv_grain_modulus + porosity * inv_fluid_modulus


@njit(inline="always")
def _skeleton_modulus(drained_modulus, tangent, p):
    """The skeleton's compression modulus at point ``p`` [Pa]: the largest normal diagonal entry
    of its tangent, not below ``drained_modulus`` (a plastic, softer tangent would hide the
    elastic unloading stiffness)."""
    return max(drained_modulus, tangent[p, 0, 0], tangent[p, 1, 1], tangent[p, 2, 2])


@njit(parallel=True, cache=True)
def update_pressure(n_chunks, node, weight, rate, volume, porosity, biot, inv_grain_modulus, inv_fluid_modulus,
                    dt, project, n_nodes, pressure):
    """Eq. 1c at the solid points: p += -Q rate dt, ``rate = (alpha - n) div v^s + n div v^f``.

    With ``project`` the rate is first projected onto the nodes (volume-weighted) and
    interpolated back, a nodal mixed approximation of the volumetric rate that removes the
    checkerboard pressure oscillations (and the volumetric locking they come with) of nearly
    incompressible undrained response with one pressure per point."""
    nodal = np.zeros(n_nodes)
    if project:
        weighted = np.empty((rate.shape[0], 2))
        for p in prange(rate.shape[0]):
            weighted[p, 0] = volume[p] * rate[p]
            weighted[p, 1] = volume[p]
        sums = scatter_values(n_chunks, node, weight, weighted, n_nodes)
        for i in prange(n_nodes):
            nodal[i] = sums[i, 0] / sums[i, 1] if sums[i, 1] > 0.0 else 0.0
    for p in prange(pressure.shape[0]):
        r = rate[p]
        if project:
            r = 0.0
            for k in range(node.shape[1]):
                w = weight[p, k]
                if w != 0.0:
                    r += w * nodal[node[p, k]]
        pressure[p] -= r * dt / _inverse_biot_modulus(biot, porosity[p], inv_grain_modulus, inv_fluid_modulus)


@njit(parallel=True, cache=True)
def diffuse_pressure(n_chunks, node, weight, position, volume, porosity, biot, inv_grain_modulus, inv_fluid_modulus,
                     mobility_inverse, drained_modulus, tangent, dim, dt, fraction, n_nodes, pressure):
    """Relaxes each point's pore pressure towards its projection through the nodes,
    ``p <- p + theta (P p - p)``, ``P p = sum_I N_Ip p_I`` with ``p_I`` the volume-weighted nodal
    mean of the points' pressures, at the rate that makes the relaxation a diffusion of
    ``fraction`` times the pore fluid's own consolidation coefficient
    ``c = (k / mu) / (1 / Q + alpha^2 / M)`` (M the skeleton's constrained modulus).

    Why: a pressure alternating from node to node (wavelength two cells) exerts no nodal force
    (its points' gradients cancel), so Darcy flow never sees it and nothing in the u-U equations
    removes it (on seed 001's finest panel it grew after the peak from where the band meets its
    mirror images, to MPa). Physically such a mode would drain at once: its diffusion rate
    c (pi / h)^2 is the fastest of the mesh. The projection keeps constant and linear fields,
    removes most of the two-cell mode in one application, and acts on a smooth field as
    ``P p - p = s_p laplacian(p)``; ``s_p`` is measured at each point by projecting ``|x - x_p|^2``
    (whose Laplacian is ``2 dim``) through the same nodes, so ``theta = fraction c dt / s_p``
    gives a numerical diffusivity of ``fraction c`` at every mesh size and shape function.
    ``position`` may be this step's moved positions: they differ from those of the weights by
    v dt, a small fraction of a cell."""
    n = pressure.shape[0]
    rows = np.empty((n, 3 + dim))
    for p in prange(n):
        v = volume[p]
        rows[p, 0] = v
        rows[p, 1] = v * pressure[p]
        sq = 0.0
        for a in range(dim):
            rows[p, 3 + a] = v * position[p, a]
            sq += position[p, a] ** 2
        rows[p, 2] = v * sq
    sums = scatter_values(n_chunks, node, weight, rows, n_nodes)
    for p in prange(n):
        projected = 0.0
        moment = 0.0  # the projection of |x - x_p|^2 at x_p
        sq = 0.0
        for a in range(dim):
            sq += position[p, a] ** 2
        for k in range(node.shape[1]):
            w = weight[p, k]
            i = node[p, k]
            if w == 0.0 or sums[i, 0] <= 0.0:
                continue
            m0 = sums[i, 0]
            projected += w * sums[i, 1] / m0
            cross = 0.0
            for a in range(dim):
                cross += position[p, a] * sums[i, 3 + a]
            moment += w * (sums[i, 2] - 2.0 * cross + sq * m0) / m0
        if moment <= 0.0:
            continue
        m_d = _skeleton_modulus(drained_modulus, tangent, p)
        compliance = (_inverse_biot_modulus(biot, porosity[p], inv_grain_modulus, inv_fluid_modulus)
                      + (biot * biot / m_d if m_d > 0.0 else np.inf))
        consolidation = 1.0 / (mobility_inverse[p] * compliance)
        theta = min(1.0, fraction * consolidation * dt * 2.0 * dim / moment)
        pressure[p] += theta * (projected - pressure[p])


@njit(parallel=True, cache=True)
def projected_volumetric_rate(n_chunks, node, weight, grad, v_grid, volume, n_nodes, out):
    """The solid's volumetric strain rate ``div v`` at each point projected onto the nodes
    (volume-weighted) and interpolated back: a nodal mixed approximation that frees nearly
    incompressible (plastic) flow of the volumetric locking of one rate per point."""
    weighted = np.empty((volume.shape[0], 2))
    for p in prange(volume.shape[0]):
        div = 0.0
        for k in range(node.shape[1]):
            i = node[p, k]
            div += v_grid[i, 0] * grad[p, k, 0] + v_grid[i, 1] * grad[p, k, 1] + v_grid[i, 2] * grad[p, k, 2]
        weighted[p, 0] = volume[p] * div
        weighted[p, 1] = volume[p]
    sums = scatter_values(n_chunks, node, weight, weighted, n_nodes)
    nodal = np.zeros(n_nodes)
    for i in prange(n_nodes):
        nodal[i] = sums[i, 0] / sums[i, 1] if sums[i, 1] > 0.0 else 0.0
    for p in prange(volume.shape[0]):
        r = 0.0
        for k in range(node.shape[1]):
            w = weight[p, k]
            if w != 0.0:
                r += w * nodal[node[p, k]]
        out[p] = r


@njit(parallel=True, cache=True)
def critical_time_step(spacing, dim, s_velocity, f_velocity, porosity, solid_density, fluid_density,
                       drained_modulus, tangent, biot, inv_grain_modulus, inv_fluid_modulus, two_phase):
    """Courant limit ``min_p h / (c_p + |v_p|)`` with c_p the fastest compression wave: the undrained
    mixture wave, the solid skeleton wave with the (alpha - n)^2 Q term, and the fluid wave
    sqrt(n Q / rho_f) (the last two bound the fast Biot wave of the u-U equations), with the
    skeleton's modulus of :func:`_skeleton_modulus`."""
    h = spacing[0]
    for a in range(1, dim):
        h = min(h, spacing[a])
    best = np.inf
    for p in prange(s_velocity.shape[0]):
        vs = math.sqrt(s_velocity[p, 0] ** 2 + s_velocity[p, 1] ** 2 + s_velocity[p, 2] ** 2)
        m_d = _skeleton_modulus(drained_modulus, tangent, p)
        if two_phase:
            n = porosity[p]
            q = 1.0 / _inverse_biot_modulus(biot, n, inv_grain_modulus, inv_fluid_modulus)
            rho_s = (1.0 - n) * solid_density
            rho_f = n * fluid_density
            c2 = (m_d + biot * biot * q) / (rho_s + rho_f)
            c2 = max(c2, (m_d + (biot - n) ** 2 * q) / rho_s)
            c2 = max(c2, n * q / fluid_density)
            vf = math.sqrt(f_velocity[p, 0] ** 2 + f_velocity[p, 1] ** 2 + f_velocity[p, 2] ** 2)
            vs = max(vs, vf)
        else:
            c2 = m_d / solid_density
        best = min(best, h / (math.sqrt(c2) + vs))
    return best


@njit(cache=True)
def explicit_drag_limit(nodes):
    """dt < 2 / (c (1/m^s + 1/m^f)) over the nodes carrying both phases."""
    best = np.inf
    for i in range(nodes.shape[0]):
        ms, mf, c = nodes[i, M_S], nodes[i, M_F], nodes[i, DRAG]
        if ms > _SMALL_MASS and mf > _SMALL_MASS and c > 0.0:
            best = min(best, 2.0 / (c * (1.0 / ms + 1.0 / mf)))
    return best
