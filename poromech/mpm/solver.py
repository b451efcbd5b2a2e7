"""Explicit material point solver, single-phase or two-phase u-U (seed 001).

Build a :class:`MPMModel` from a :class:`~poromech.mpm.grid.Grid`, a
:class:`~poromech.materials.law.Law` and material points (:func:`block_points`); add boundary
conditions (:meth:`MPMModel.fix`, :meth:`MPMModel.symmetry_plane`, :meth:`MPMModel.add_plate`,
:meth:`MPMModel.add_traction`); then call :meth:`MPMModel.advance` repeatedly. Everything a run
needs to continue lives in the arrays of :class:`SolidPoints`, :class:`FluidPoints` and the plate
table, which :meth:`MPMModel.checkpoint_arrays` / :meth:`MPMModel.restore` save and load.

Units SI; stress positive in tension; pore pressure positive in compression.

Kinematics are small-strain per step: the strain passed to the law accumulates
``sym(L) dt`` (no objective rotation, adequate for the moderate rotations of the examples), while
positions, volumes (``V = J V_0``) and porosity (``n = 1 - (1 - n_0) / J``) follow the motion.

Decohesion (seed 001): with a Drucker-Prager law whose ``softening_on_localization`` is set, the
bifurcation check of :func:`poromech.materials.localization.localization_direction` runs every
``localization_interval`` steps on the plastic points not yet flagged; where the indicator is
<= 0 the point's decohesion flag is set, softening starts from its current plastic strain, and
the band normal's angle and the time are recorded. With strong decohesion, the flagged points
embed their discontinuities along bands chosen by :mod:`poromech.mpm.band_tracking` after
each check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
from numba import prange

from ..errors import SolverError
from ..materials import decohesion
from ..materials.batch import batch_update
from ..materials.compiled import law_kernel, law_update, placeholder
from ..materials.law import Law
from ..porous_media.storage import biot_modulus
from ..materials.localization import localization_direction
from . import band_tracking
from . import kernels as K
from .band_tracking import track_bands
from .grid import SHAPE_KINDS, Grid, shape_functions

SQRT2 = math.sqrt(2.0)

@dataclass
class SolidPoints:
    """Solid (or single-phase) material points; the integration points of the mixture."""

    position: np.ndarray  # (N, 3) [m]
    reference_position: np.ndarray  # (N, 3) at t = 0 [m] (displacement = position - reference)
    velocity: np.ndarray  # (N, 3) [m/s]
    mass: np.ndarray  # (N,) [kg] (per metre of thickness in 2-D)
    volume0: np.ndarray  # (N,) [m^3]
    volume: np.ndarray  # (N,) [m^3]
    deformation_gradient: np.ndarray  # (N, 3, 3)
    strain: np.ndarray  # (N, 6) Mandel, small-strain accumulation [-]
    stress: np.ndarray  # (N, 6) Mandel effective stress, tension positive [Pa]
    state: np.ndarray  # (N, n_state) the law's internal variables
    porosity0: np.ndarray  # (N,) [-]
    porosity: np.ndarray  # (N,) [-]
    pressure: np.ndarray  # (N,) pore pressure, compression positive [Pa]
    external_force: np.ndarray  # (N, 3) point force at full load [N]
    mobility_inverse: np.ndarray  # (N,) mu / k [Pa s / m^2]
    band_angle: np.ndarray  # (N,) band normal angle from x where decohesion started [rad]; NaN before
    decohesion_time: np.ndarray  # (N,) [s]; NaN before
    band_seed: np.ndarray  # (N,) the seed point of the decohesion band the point belongs to, or -1

    @property
    def size(self) -> int:
        """The number of solid points."""
        return self.mass.shape[0]


@dataclass
class FluidPoints:
    position: np.ndarray  # (N, 3) [m]
    velocity: np.ndarray  # (N, 3) [m/s]
    mass: np.ndarray  # (N,) [kg]


@dataclass(frozen=True)
class PoreFluid:
    """Constituents of a saturated two-phase medium (seed 001 notation)."""

    porosity: float  # n [-]
    solid_density: float  # rho_s, grain density [kg/m^3]
    fluid_density: float  # rho_f [kg/m^3]
    fluid_bulk_modulus: float  # K_f [Pa]
    permeability: float  # intrinsic k [m^2]
    fluid_viscosity: float = 1.0e-3  # mu [Pa s]
    grain_bulk_modulus: float = math.inf  # K_s [Pa]
    biot_coefficient: float = 1.0  # alpha [-]

    def __post_init__(self) -> None:
        if not 0.0 < self.porosity < 1.0:
            raise ValueError(f"porosity must lie in (0, 1), got {self.porosity!r}")
        for name in ("solid_density", "fluid_density", "fluid_bulk_modulus", "permeability", "fluid_viscosity", "grain_bulk_modulus"):
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"{name} must be positive, got {value!r}")
        if not self.porosity <= self.biot_coefficient <= 1.0:
            raise ValueError(f"biot_coefficient must lie in [porosity, 1], got {self.biot_coefficient!r}")

    def biot_modulus(self, porosity: float | None = None) -> float:
        """Q = [(alpha - n)/K_s + n/K_f]^-1 [Pa]."""
        n = self.porosity if porosity is None else porosity
        return biot_modulus(n, self.fluid_bulk_modulus, self.biot_coefficient, self.grain_bulk_modulus)

    @property
    def mixture_density(self) -> float:
        """rho = (1 - n) rho_s + n rho_f [kg/m^3] of the saturated mixture."""
        return (1.0 - self.porosity) * self.solid_density + self.porosity * self.fluid_density


def block_size(extent, spacing: float, points_per_cell: int, padding: int) -> tuple[int, int]:
    """(material points, grid nodes) of a block of ``extent`` [m] filled by :func:`block_points`
    on a grid ``Grid.covering`` it with ``padding``, counted without building anything."""
    cells = [max(int(math.ceil(e / spacing - 1e-9)), 1) for e in extent]
    return (math.prod(c * points_per_cell for c in cells),
            math.prod(c + 2 * padding + 1 for c in cells))


def block_points(lower, upper, spacing: float, points_per_cell: int) -> tuple[np.ndarray, np.ndarray]:
    """Points filling the box [lower, upper] regularly, ``points_per_cell`` per axis in each
    grid cell of size ``spacing``; returns positions (N, 3) and volumes (N,) (per metre in 2-D).
    The box must be a whole number of cells along each axis."""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    dim = lower.size
    cells = (upper - lower) / spacing
    if np.any(np.abs(cells - np.round(cells)) > 1e-6) or np.any(np.round(cells) < 1):
        raise ValueError(f"the block {lower.tolist()}..{upper.tolist()} is not a whole number of cells of {spacing} m")
    if points_per_cell < 1:
        raise ValueError("points_per_cell must be at least 1")
    d = spacing / points_per_cell
    axes = [lower[a] + d * (np.arange(int(round(cells[a])) * points_per_cell) + 0.5) for a in range(dim)]
    mesh = np.meshgrid(*axes, indexing="ij")
    pos = np.zeros((mesh[0].size, 3))
    for a in range(dim):
        pos[:, a] = mesh[a].ravel()
    return pos, np.full(pos.shape[0], d**dim)


def _solid_update(params, node, grad, vs_grid, vf_grid, dt, two_phase, biot, strain, stress, state, state_new,
                  tangent, status, deformation, volume0, volume, porosity0, porosity, rate,
                  check_localization, plane_strain, angles, decohesion_slots, time, band_angle, decohesion_time,
                  smooth_volume, div_bar):
    # the law's state slots of (accumulated plastic strain, bifurcation flag, strain at bifurcation); the
    # discontinuities are embedded after the check, along bands (band_tracking)
    i_strain, i_flag, i_onset = decohesion_slots[0], decohesion_slots[1], decohesion_slots[2]
    for p in prange(strain.shape[0]):
        # velocity gradient L = sum v_I (x) grad N_I, kept in scalars (no allocation per point)
        l00 = l01 = l02 = l10 = l11 = l12 = l20 = l21 = l22 = 0.0
        div_f = 0.0
        for k in range(node.shape[1]):
            i = node[p, k]
            g0, g1, g2 = grad[p, k, 0], grad[p, k, 1], grad[p, k, 2]
            v0, v1, v2 = vs_grid[i, 0], vs_grid[i, 1], vs_grid[i, 2]
            l00 += v0 * g0
            l01 += v0 * g1
            l02 += v0 * g2
            l10 += v1 * g0
            l11 += v1 * g1
            l12 += v1 * g2
            l20 += v2 * g0
            l21 += v2 * g1
            l22 += v2 * g2
            if two_phase:
                div_f += vf_grid[i, 0] * g0 + vf_grid[i, 1] * g1 + vf_grid[i, 2] * g2
        if smooth_volume:  # the volumetric rate from the nodal projection, the deviatoric from the point
            correction = (div_bar[p] - (l00 + l11 + l22)) / (2.0 if plane_strain else 3.0)
            l00 += correction
            l11 += correction
            if not plane_strain:
                l22 += correction
        e = strain[p]
        e[0] += l00 * dt
        e[1] += l11 * dt
        e[2] += l22 * dt
        e[3] += 0.5 * SQRT2 * (l12 + l21) * dt
        e[4] += 0.5 * SQRT2 * (l02 + l20) * dt
        e[5] += 0.5 * SQRT2 * (l01 + l10) * dt
        st = law_update(params, e, state[p], stress[p], state_new[p], tangent[p])
        for j in range(6):
            if not math.isfinite(stress[p, j]):
                st = -99
        status[p] = st
        if check_localization and st > 0 and state_new[p, i_flag] == 0.0:
            indicator, theta, _ = localization_direction(tangent[p], plane_strain, angles)
            if indicator <= 0.0:
                state_new[p, i_flag] = 1.0
                state_new[p, i_onset] = state_new[p, i_strain]
                band_angle[p] = theta
                decohesion_time[p] = time
        if st < 0:
            continue  # keeps the committed state and the strain it failed at, for the message
        for j in range(state.shape[1]):
            state[p, j] = state_new[p, j]
        # F <- (I + L dt) F, column by column
        f = deformation[p]
        for b in range(3):
            f0, f1, f2 = f[0, b], f[1, b], f[2, b]
            f[0, b] = f0 + dt * (l00 * f0 + l01 * f1 + l02 * f2)
            f[1, b] = f1 + dt * (l10 * f0 + l11 * f1 + l12 * f2)
            f[2, b] = f2 + dt * (l20 * f0 + l21 * f1 + l22 * f2)
        jac = (f[0, 0] * (f[1, 1] * f[2, 2] - f[1, 2] * f[2, 1]) - f[0, 1] * (f[1, 0] * f[2, 2] - f[1, 2] * f[2, 0])
               + f[0, 2] * (f[1, 0] * f[2, 1] - f[1, 1] * f[2, 0]))
        volume[p] = volume0[p] * jac
        if two_phase:
            n = 1.0 - (1.0 - porosity0[p]) / jac
            porosity[p] = n
            rate[p] = (biot - n) * (l00 + l11 + l22) + n * div_f


def _advance(n_steps, time, dt, n_chunks, origin, spacing, shape, dim, kind, half_width, coords,
             xs, vs, ms, vol0, vol, F, strain, stress, state, state_new, tangent, status, n0, porosity, pressure,
             s_force, mobility_inv, band_angle, decohesion_time, rate,
             xf, vf, mf, s_node, s_weight, s_grad, f_node, f_weight, f_grad,
             nodes, fix, fix_value, plates, vs_old, vs_new, vf_old, vf_new, vs_remap, vf_remap,
             node_reaction, node_plate, params, flip, explicit_drag, two_phase, damping, damping_end, project,
             pressure_diffusion, ramp_time, gravity,
             biot, inv_ks, inv_kf, rho_s, rho_f, drained_modulus,
             check_localization, localization_interval, plane_strain, angles, decohesion_slots,
             discontinuity_friction, reference, band_width, neighbour_start, neighbour_index, edge, band_seed,
             max_bands, queue, mark, smooth_volume, div_bar, reaction_sum, report):
    n_nodes = nodes.shape[0]
    plate_force = np.zeros(plates.shape[0])  # this step's force of each plate on the ground along its axis [N]
    report[0] = K.ERR_NONE
    report[1] = -1
    report[2] = 0
    for step in range(n_steps):
        out = shape_functions(xs, origin, spacing, shape, dim, kind, half_width, s_node, s_weight, s_grad)
        if out >= 0:
            report[0] = K.ERR_OFF_GRID_SOLID
            report[1] = out
            report[2] = step
            return time
        if two_phase:
            out = shape_functions(xf, origin, spacing, shape, dim, kind, half_width, f_node, f_weight, f_grad)
            if out >= 0:
                report[0] = K.ERR_OFF_GRID_FLUID
                report[1] = out
                report[2] = step
                return time
        ramp = min(time / ramp_time, 1.0) if ramp_time > 0.0 else 1.0
        for q in range(plates.shape[0]):
            if plates[q, K.PL_MASS] == 0.0:  # displacement control
                plates[q, K.PL_VELOCITY] = ramp * plates[q, K.PL_TARGET_VELOCITY]
            plate_force[q] = 0.0
        K.scatter_to_grid(n_chunks, s_node, s_weight, s_grad, ms, vs, vol, stress, pressure, porosity, biot,
                          mobility_inv, s_force, ramp, gravity, two_phase, f_node, f_weight, mf, vf, nodes)
        limit = K.critical_time_step(spacing, dim, vs, vf, porosity, rho_s, rho_f, drained_modulus, tangent,
                                     biot, inv_ks, inv_kf, two_phase)
        if explicit_drag and two_phase:
            limit = min(limit, K.explicit_drag_limit(nodes))
        if dt > limit:
            report[0] = K.ERR_TIME_STEP
            report[2] = step
            reaction_sum[0, 0] = limit
            return time
        K.grid_solve(nodes, coords, fix, fix_value, plates, dt, explicit_drag, two_phase,
                     damping if time < damping_end else 0.0,
                     vs_old, vs_new, vf_old, vf_new, node_reaction, node_plate)
        for i in range(n_nodes):
            q = node_plate[i]
            if q >= 0:
                for a in range(3):
                    reaction_sum[q, a] += node_reaction[i, a]
                plate_force[q] += node_reaction[i, int(plates[q, K.PL_AXIS])]
        K.update_points_and_remap(n_chunks, s_node, s_weight, ms, vs, xs, vs_new, vs_old, flip, dt,
                                  nodes, K.M_S, coords, fix, fix_value, plates, K.SOLID, vs_remap)
        if two_phase:
            K.update_points_and_remap(n_chunks, f_node, f_weight, mf, vf, xf, vf_new, vf_old, flip, dt,
                                      nodes, K.M_F, coords, fix, fix_value, plates, K.FLUID, vf_remap)
        check = check_localization and (step % localization_interval == 0)
        if smooth_volume:
            K.projected_volumetric_rate(n_chunks, s_node, s_weight, s_grad, vs_remap, vol, n_nodes, div_bar)
        solid_update(params, s_node, s_grad, vs_remap, vf_remap, dt, two_phase, biot, strain, stress, state,
                     state_new, tangent, status, F, vol0, vol, n0, porosity, rate,
                     check, plane_strain, angles, decohesion_slots, time, band_angle, decohesion_time,
                     smooth_volume, div_bar)
        if check and decohesion_slots[3] >= 0:
            track_bands(reference, band_width, neighbour_start, neighbour_index, edge, spacing.max(), stress, state,
                        state_new, band_angle, band_seed, decohesion_slots, discontinuity_friction, max_bands, queue,
                        mark)
        for p in range(status.shape[0]):
            if status[p] < 0:
                report[0] = K.ERR_NOT_FINITE if status[p] == -99 else (K.ERR_POINT_TOO_LARGE if status[p] == -2
                                                                       else K.ERR_RETURN_MAP)
                report[1] = p
                report[2] = step
                return time + dt
        if two_phase:
            K.update_pressure(n_chunks, s_node, s_weight, rate, vol, porosity, biot, inv_ks, inv_kf, dt, project,
                              n_nodes, pressure)
            if pressure_diffusion > 0.0:
                K.diffuse_pressure(n_chunks, s_node, s_weight, xs, vol, porosity, biot, inv_ks, inv_kf, mobility_inv,
                                   drained_modulus, tangent, dim, dt, pressure_diffusion, n_nodes, pressure)
        for q in range(plates.shape[0]):
            if plates[q, K.PL_MASS] > 0.0:  # load control: the plate's motion under the load and the ground's reaction
                load = plates[q, K.PL_LOAD] + plates[q, K.PL_LOAD_RATE] * (time - plates[q, K.PL_LOAD_TIME])
                net = load - plate_force[q]
                if damping > 0.0 and time < damping_end:  # Cundall's local damping, as the grid's
                    net -= damping * abs(net) * np.sign(plates[q, K.PL_VELOCITY])
                plates[q, K.PL_VELOCITY] += dt * net / plates[q, K.PL_MASS]
            plates[q, K.PL_POSITION] += dt * plates[q, K.PL_VELOCITY]
        time += dt
        report[2] = step + 1
    return time


# the solid points' update that _advance calls, bound per law by _stepper
solid_update = placeholder("solid_update")


def _stepper(update):
    """The explicit stepper for the law ``update``, compiled once per law and cached on disk
    (:mod:`poromech.materials.compiled`)."""
    return law_kernel(_advance, solid_update=law_kernel(_solid_update, parallel=True, law_update=update))


@dataclass
class StepReport:
    time: float
    steps: int
    reaction: np.ndarray  # (n_plates, 3) mean force the plates exerted on the body over the steps [N]


@dataclass
class MPMModel:
    """A material point model ready to step. ``fluid`` is None for a single-phase (dry or
    drained-effective) analysis; with a :class:`PoreFluid` every solid point gets a fluid point
    at the same place, with mass ``n rho_f V`` (solid ``(1 - n) rho_s V``). ``density`` may be
    given per point, and ``initial_state`` (N, n_state) with it, for a body of several
    materials (a :class:`~poromech.materials.composite.CompositeLaw`)."""

    grid: Grid
    law: Law
    positions: np.ndarray
    volumes: np.ndarray
    density: float | np.ndarray | None = None  # single phase [kg/m^3]
    fluid: PoreFluid | None = None
    shape: str = "gimp"
    points_per_cell: int = 2
    flip: float = 0.99
    pressure_projection: bool = True
    pressure_diffusion: float = 0.0  # numerical diffusion of the two-cell pressure mode, in units of c_v (diffuse_pressure)
    volumetric_smoothing: bool = False  # project the solid's volumetric strain rate (anti-locking of plastic flow)
    explicit_drag: bool = False
    damping: float = 0.0  # Cundall local damping of the mixture, for quasi-static problems [-]
    damping_end: float = math.inf  # time after which the damping is switched off [s]
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    localization_interval: int = 20
    localization_angles: int = 90
    threads: int | None = None  # None: one thread below 4,000 points (launch overhead wins), all above
    decohesion_bands: int = 1  # the most decohesion bands that may start (band_tracking)
    initial_state: np.ndarray | None = None  # per point (N, n_state); None: the law's initial state
    solid: SolidPoints = field(init=False)
    fluid_points: FluidPoints | None = field(init=False)
    time: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        if self.shape not in SHAPE_KINDS:
            raise ValueError(f"shape must be one of {', '.join(SHAPE_KINDS)}, got {self.shape!r}")
        if not 0.0 <= self.damping < 1.0:
            raise ValueError(f"damping must lie in [0, 1), got {self.damping!r}")
        if not 0.0 <= self.pressure_diffusion <= 1.0:
            raise ValueError(f"pressure_diffusion must lie in [0, 1], got {self.pressure_diffusion!r}")
        if not 0.0 <= self.flip <= 1.0:
            raise ValueError(f"flip must lie in [0, 1], got {self.flip!r}")
        if (self.fluid is None) == (self.density is None):
            raise ValueError("give either density (single phase) or fluid (two phase)")
        if self.density is not None and not np.all(np.asarray(self.density) > 0):
            raise ValueError(f"density must be positive, got {self.density!r}")
        n_pts = self.positions.shape[0]
        if not (np.all(np.isfinite(self.positions)) and np.all(np.isfinite(self.volumes)) and np.all(np.asarray(self.volumes) > 0)):
            raise ValueError("material point positions must be finite and volumes finite and positive")
        pos = np.zeros((n_pts, 3))
        pos[:, : self.positions.shape[1]] = self.positions[:, :3]
        if self.grid.dim == 2:
            pos[:, 2] = 0.0
        vol = np.asarray(self.volumes, dtype=float).copy()
        if self.fluid is None:
            mass = self.density * vol
            n0 = np.zeros(n_pts)
        else:
            n0 = np.full(n_pts, self.fluid.porosity)
            mass = (1.0 - n0) * self.fluid.solid_density * vol
        mobility = np.full(n_pts, self.fluid.fluid_viscosity / self.fluid.permeability if self.fluid else 0.0)
        self.solid = SolidPoints(
            position=pos, reference_position=pos.copy(), velocity=np.zeros((n_pts, 3)), mass=mass, volume0=vol.copy(), volume=vol,
            deformation_gradient=np.repeat(np.eye(3)[None], n_pts, axis=0), strain=np.zeros((n_pts, 6)),
            stress=np.zeros((n_pts, 6)), state=self._initial_states(n_pts),
            porosity0=n0.copy(), porosity=n0.copy(), pressure=np.zeros(n_pts), external_force=np.zeros((n_pts, 3)),
            mobility_inverse=mobility, band_angle=np.full(n_pts, np.nan), decohesion_time=np.full(n_pts, np.nan),
            band_seed=np.full(n_pts, -1, np.int64),
        )
        if self.fluid is not None:
            self.fluid_points = FluidPoints(pos.copy(), np.zeros((n_pts, 3)), self.fluid.porosity * self.fluid.fluid_density * vol)
        else:
            self.fluid_points = None
        nn = self.grid.node_count
        self.coords = self.grid.node_coordinates()
        self.fix_mask = np.zeros((nn, 6), dtype=np.bool_)
        self.fix_value = np.zeros((nn, 6))
        self.plates = np.zeros((0, K.PLATE_FIELDS))
        self.ramp_time = 0.0
        self._kind = SHAPE_KINDS[self.shape]
        self._half_width = 0.5 * self.grid.spacing / self.points_per_cell
        support = self.grid.support_size(self._kind)
        self._s_shape = (np.zeros((n_pts, support), np.int64), np.zeros((n_pts, support)), np.zeros((n_pts, support, 3)))
        nf = n_pts if self.fluid is not None else 0
        self._f_shape = (np.zeros((nf, support), np.int64), np.zeros((nf, support)), np.zeros((nf, support, 3)))
        self._nodes = np.zeros((nn, K.NODE_FIELDS))
        self._work = [np.zeros((nn, 3)) for _ in range(8)]
        self._node_plate = np.zeros(nn, np.int64)
        self._state_new = self.solid.state.copy()
        self._tangent = np.zeros((n_pts, 6, 6))
        self._status = np.zeros(n_pts, np.int64)
        self._rate = np.zeros(n_pts)
        self._div_bar = np.zeros(n_pts)
        self.drained_modulus = _p_wave_modulus(self.law)
        # tangent of the initial state: the stable-step check reads the stiffness from it
        # and its stress at zero strain is the initial stress (non-zero for pressure-dependent laws)
        self._initial_update()
        # a law that softens only once the bifurcation check fires: by strain softening, or by seed 001's
        # strong decohesion on a discontinuity the kernel embeds at bifurcation
        law = self.law
        trigger = law.param("softening_trigger") if law.has_param("softening_trigger") else 0.0
        self._decohesion = trigger > 0.0
        slots = ("accumulated_plastic_strain", "decohesion_active", "plastic_strain_at_decohesion")
        embedded = trigger > 1.5
        if embedded and self.grid.dim != 2:
            raise ValueError("the decohesion discontinuity is implemented in plane strain (2-D) only")
        self._decohesion_slots = np.array([law.state_index(n) for n in slots] + [law.state_index("band_normal_x") if embedded else -1]
                                          if self._decohesion else [0, 0, 0, -1], np.int64)
        self._discontinuity_friction = law.param("discontinuity_friction") if embedded else 0.0
        # the bands that embed discontinuities grow through neighbouring points (band_tracking)
        self._band_width = np.full(n_pts, band_tracking.BAND_WIDTH_CELLS * float(np.max(self.grid.spacing)))
        self._neighbours = (band_tracking.neighbours(self.solid.reference_position, np.sqrt(self.solid.volume0)) if embedded
                            else (np.zeros(n_pts + 1, np.int64), np.zeros(0, np.int64)))
        self._edge = band_tracking.edge_points(self._neighbours[0])
        self._queue = np.zeros(n_pts, np.int64)
        self._mark = np.zeros(n_pts, np.bool_)

    # -- set-up ------------------------------------------------------------------------------
    def _initial_states(self, n_pts: int) -> np.ndarray:
        if self.initial_state is None:
            return np.repeat(self.law.initial_state[None, :], n_pts, axis=0).copy()
        states = np.array(self.initial_state, dtype=float)
        if states.shape != (n_pts, self.law.initial_state.size):
            raise ValueError(f"initial_state must have shape ({n_pts}, {self.law.initial_state.size}), got {states.shape}")
        return states

    @property
    def lightest_density(self) -> float:
        """The smallest solid density [kg/m^3] (the stable step's: the fastest wave)."""
        return self.fluid.solid_density if self.fluid else float(np.min(self.density))

    def _initial_update(self) -> None:
        batch_update(self.law.update)(self.law.params, self.solid.strain, self.solid.state, self.solid.stress,
                                      self._state_new, self._tangent, self._status)

    def set_initial_strain(self, strain: np.ndarray) -> np.ndarray:
        """Start the solid points from ``strain`` (N, 6) Mandel: the law's stress there is their
        initial stress (e.g. a geostatic state). Returns the law's status per point (> 0 where the
        strain lies beyond the yield surface)."""
        self.solid.strain[...] = strain
        self._initial_update()
        return self._status.copy()

    @property
    def two_phase(self) -> bool:
        """Whether the model carries a pore fluid (the u-U formulation) or is single-phase."""
        return self.fluid is not None

    def fix(self, node_mask: np.ndarray, axis: int, phases=("solid", "fluid"), velocity: float = 0.0) -> None:
        """Prescribe velocity component ``axis`` [m/s] at the masked nodes for the given phases."""
        for phase in phases:
            col = {"solid": 0, "fluid": 3}[phase] + axis
            self.fix_mask[node_mask, col] = True
            self.fix_value[node_mask, col] = velocity

    def nodes_beyond(self, axis: int, coordinate: float, side: int) -> np.ndarray:
        """Nodes on or beyond the plane x[axis] = coordinate, on the side ``side`` (-1 below, +1 above)."""
        tol = 1e-9 * self.grid.spacing[axis]
        return side * (self.coords[:, axis] - coordinate) >= -tol

    def symmetry_plane(self, axis: int, coordinate: float, side: int = -1) -> None:
        """Mirror symmetry about x[axis] = coordinate (a grid line) with the material on the other
        side of ``side``: zero normal velocity of both phases (no flow across) at the plane's nodes
        and beyond."""
        self.fix(self.nodes_beyond(axis, coordinate, side), axis)
        # a decohesion band that ends here continues as its mirror image (band_tracking)
        near = np.abs(self.solid.reference_position[:, axis] - coordinate) < np.sqrt(self.solid.volume0)
        self._edge[near & (self._edge > 0)] = band_tracking.EDGE_SYMMETRY

    def fixed_face(self, axis: int, coordinate: float, side: int = -1, phases=("solid", "fluid"), rough: bool = True) -> None:
        """A fixed rigid face: normal velocity zero (and tangential, if ``rough``) at the plane's
        nodes and beyond; include "fluid" in ``phases`` for an impermeable face."""
        mask = self.nodes_beyond(axis, coordinate, side)
        for a in range(self.grid.dim):
            if a == axis or rough:
                self.fix(mask, a, [p for p in phases if p == "solid" or a == axis])

    def add_plate(self, axis: int, position: float, velocity: float, side: int = -1, friction: float = np.inf,
                  impermeable: bool = True, band: float | None = None, lower=None, upper=None, mass: float = 0.0) -> int:
        """A rigid plate normal to ``axis`` at ``position`` moving at ``velocity`` [m/s] along the
        axis, with the material on side ``side`` of it (-1: the material lies below). Nodes with
        solid mass within ``band`` (default half a cell) of the plate, or beyond it, move with
        the plate in the normal direction (the fluid too if ``impermeable``); tangentially the
        solid sticks (``friction = inf``, rough), slides freely (0, smooth) or slides under
        Coulomb friction with that coefficient. The reaction is the force these nodes need beyond
        their internal and external forces. Half a cell keeps at least one node row under the
        points next to the plate at every position; the material within the band moves rigidly
        with the plate, so a specimen of height L compresses as if it were about band / 2 shorter
        (0.25 % of the seed panel's quarter height at dx = 2.5 cm). ``lower`` and ``upper`` (3
        coordinates [m], +-inf by default) bound the plate across its axis: a footing of finite
        width touches only the nodes within them. A plate of ``mass`` [kg] > 0 is load-controlled
        (:meth:`load_plate`): it moves as a rigid body under its load and the ground's reaction,
        damped as the grid is. Returns the plate's index into the reaction forces."""
        if not friction >= 0:
            raise ValueError(f"friction must be non-negative (inf for a rough plate), got {friction!r}")
        if not mass >= 0:
            raise ValueError(f"a plate's mass must be non-negative, got {mass!r}")
        row = np.zeros(K.PLATE_FIELDS)
        row[K.PL_AXIS] = axis
        row[K.PL_SIDE] = side
        row[K.PL_POSITION] = position
        row[K.PL_TARGET_VELOCITY] = velocity
        row[K.PL_FRICTION] = friction
        row[K.PL_IMPERMEABLE] = 1.0 if (impermeable and self.two_phase) else 0.0
        row[K.PL_BAND] = 0.5 * self.grid.spacing[axis] if band is None else band
        tol = 1e-9 * float(np.max(self.grid.spacing))  # nodes on the plate's edge belong to it
        for column, bound, unbounded, slack in ((K.PL_LOWER, lower, -np.inf, -tol), (K.PL_UPPER, upper, np.inf, tol)):
            values = np.full(3, unbounded)
            if bound is not None:
                values[: len(bound)] = np.asarray(bound, float) + slack
            row[column: column + 3] = values
        row[K.PL_MASS] = mass
        self.plates = np.vstack([self.plates, row])
        return self.plates.shape[0] - 1

    def load_plate(self, index: int, force: float, rate: float = 0.0) -> None:
        """The load of the load-controlled plate ``index`` from now on: the force it exerts on
        the ground along its axis, ``force`` [N] now and changing at ``rate`` [N/s]."""
        if not self.plates[index, K.PL_MASS] > 0.0:
            raise ValueError(f"plate {index} is displacement-controlled: give it a mass to load it")
        self.plates[index, K.PL_LOAD], self.plates[index, K.PL_LOAD_RATE] = force, rate
        self.plates[index, K.PL_LOAD_TIME] = self.time

    def add_traction(self, point_mask: np.ndarray, traction, area: float) -> None:
        """A surface traction [Pa] (vector, tension-positive frame) carried by the masked points,
        each standing for ``area`` [m^2] (m per metre in 2-D) of the loaded face; applied to the
        solid (a drained face: the fluid sees p = 0 there)."""
        t = np.zeros(3)
        t[: len(traction)] = traction
        self.solid.external_force[point_mask] += t * area

    # -- stepping ----------------------------------------------------------------------------
    def critical_time_step(self) -> float:
        """The Courant limit of the current state (and the explicit drag limit, if used) [s]."""
        fl = self.fluid
        vf = self.fluid_points.velocity if self.fluid_points is not None else np.zeros((0, 3))
        limit = K.critical_time_step(
            self.grid.spacing, self.grid.dim, self.solid.velocity, vf, self.solid.porosity,
            self.lightest_density, fl.fluid_density if fl else 1.0, self.drained_modulus,
            self._tangent, fl.biot_coefficient if fl else 1.0, 1.0 / fl.grain_bulk_modulus if fl else 0.0,
            1.0 / fl.fluid_bulk_modulus if fl else 0.0, self.two_phase,
        )
        if self.explicit_drag and self.two_phase:
            self._scatter_only()
            limit = min(limit, K.explicit_drag_limit(self._nodes))
        return float(limit)

    def _scatter_only(self) -> None:
        s, f = self.solid, self.fluid_points
        shape_functions(s.position, self.grid.origin, self.grid.spacing, np.array(self.grid.shape), self.grid.dim,
                        self._kind, self._half_width, *self._s_shape)
        shape_functions(f.position, self.grid.origin, self.grid.spacing, np.array(self.grid.shape), self.grid.dim,
                        self._kind, self._half_width, *self._f_shape)
        K.scatter_to_grid(numba.get_num_threads(), *self._s_shape, s.mass, s.velocity, s.volume, s.stress, s.pressure,
                          s.porosity, self.fluid.biot_coefficient, s.mobility_inverse, s.external_force, 0.0,
                          np.asarray(self.gravity, float), True, self._f_shape[0], self._f_shape[1], f.mass, f.velocity,
                          self._nodes)

    def advance(self, steps: int, dt: float) -> StepReport:
        """Take ``steps`` explicit steps of ``dt`` [s]. Raises :class:`SolverError` (with the
        step, the time and the point) if a point leaves the grid, a return map fails, a field
        becomes non-finite or ``dt`` exceeds the stable step. The failing point keeps its last
        committed internal state and holds the strain it failed at."""
        s = self.solid
        reaction_sum = np.zeros((max(self.plates.shape[0], 1), 3))
        report = np.zeros(3, np.int64)
        advance = _stepper(self.law.update)
        start = self.time
        threads_before = numba.get_num_threads()
        threads = self.threads or (1 if s.size < 4000 else numba.config.NUMBA_NUM_THREADS)
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        try:
            self.time = self._call(advance, steps, dt, reaction_sum, report)
        finally:
            numba.set_num_threads(threads_before)
        code, point, done = (int(v) for v in report)
        if code != K.ERR_NONE:
            raise SolverError(self._failure_message(code, point, done, start, dt, reaction_sum[0, 0]))
        return StepReport(self.time, done, reaction_sum[: self.plates.shape[0]] / max(done, 1))

    def _call(self, advance, steps, dt, reaction_sum, report) -> float:
        s = self.solid
        fl = self.fluid
        f = self.fluid_points or FluidPoints(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
        w = self._work
        return advance(
            steps, self.time, dt, numba.get_num_threads(), self.grid.origin, self.grid.spacing, np.array(self.grid.shape),
            self.grid.dim, self._kind, self._half_width, self.coords,
            s.position, s.velocity, s.mass, s.volume0, s.volume, s.deformation_gradient, s.strain, s.stress, s.state,
            self._state_new, self._tangent, self._status, s.porosity0, s.porosity, s.pressure, s.external_force,
            s.mobility_inverse, s.band_angle, s.decohesion_time, self._rate,
            f.position, f.velocity, f.mass, *self._s_shape, *self._f_shape,
            self._nodes, self.fix_mask, self.fix_value, self.plates, w[0], w[1], w[2], w[3], w[4], w[5],
            w[6], self._node_plate, self.law.params, self.flip, self.explicit_drag, self.two_phase, self.damping, self.damping_end,
            self.pressure_projection, self.pressure_diffusion, self.ramp_time, np.asarray(self.gravity, float),
            fl.biot_coefficient if fl else 1.0, 1.0 / fl.grain_bulk_modulus if fl else 0.0,
            1.0 / fl.fluid_bulk_modulus if fl else 0.0, self.lightest_density,
            fl.fluid_density if fl else 1.0, self.drained_modulus,
            self._decohesion, max(1, self.localization_interval), self.grid.dim == 2, self.localization_angles,
            self._decohesion_slots, self._discontinuity_friction, s.reference_position, self._band_width,
            *self._neighbours, self._edge, s.band_seed, self.decohesion_bands, self._queue, self._mark,
            self.volumetric_smoothing, self._div_bar, reaction_sum, report,
        )

    def _failure_message(self, code: int, point: int, done: int, start: float, dt: float, limit: float) -> str:
        when = f"at step {done + 1} of this call (t = {start + done * dt:.6g} s)"
        if code == K.ERR_TIME_STEP:
            return f"MPM: time step {dt:.4g} s exceeds the stable step {limit:.4g} s {when}; reduce dt"
        where = ""
        if point >= 0:
            pos = (self.solid.position if code != K.ERR_OFF_GRID_FLUID else self.fluid_points.position)[point]
            where = f" at point {point} (x = {np.array2string(pos[: self.grid.dim], precision=4)} m)"
        reason = {
            K.ERR_OFF_GRID_SOLID: "a solid point left the grid (enlarge the grid's padding)",
            K.ERR_OFF_GRID_FLUID: "a fluid point left the grid (enlarge the grid's padding)",
            K.ERR_RETURN_MAP: "the constitutive return map failed",
            K.ERR_NOT_FINITE: "the stress became non-finite (the run diverged)",
            K.ERR_POINT_TOO_LARGE: ("a decohesion discontinuity softens faster than its point's bulk unloads (the point is "
                                    "larger than 2 G G_f / c^2 allows: refine the grid or raise fracture_energy)"),
        }[code]
        return f"MPM: {reason}{where} {when}"

    # -- output helpers ----------------------------------------------------------------------
    @property
    def last_status(self) -> np.ndarray:
        """Return-map status of every point in the last step (0 elastic, > 0 plastic)."""
        return self._status

    def discontinuity_dissipation(self) -> float:
        """The energy the decohesion discontinuities have dissipated in softening [J, per metre of
        thickness]: sum of V_p / L_p G_f (1 - g^2) over the points (0 without decohesion)."""
        first = int(self._decohesion_slots[3])
        if first < 0:
            return 0.0
        states = self.solid.state
        length = states[:, first + decohesion.LENGTH]
        per_area = decohesion.cohesive_dissipation(states, first, self.law.param("fracture_energy"))
        embedded = length > 0
        return float(np.sum(self.solid.volume0[embedded] / length[embedded] * per_area[embedded]))

    def band_normals(self) -> np.ndarray:
        """The angle from x of each decohesion band's normal [rad], one per band (its seed's), in
        the order the seeds are numbered; empty without bands."""
        first = int(self._decohesion_slots[3])
        seeds = np.flatnonzero(self.solid.band_seed == np.arange(self.solid.size))
        if first < 0 or seeds.size == 0:
            return np.zeros(0)
        state = self.solid.state[seeds]
        return np.arctan2(state[:, first + decohesion.NORMAL_Y], state[:, first + decohesion.NORMAL_X])

    def discontinuity_jumps(self) -> np.ndarray | None:
        """``|[u]|`` of each point's discontinuity [m], or None without decohesion."""
        first = int(self._decohesion_slots[3])
        return None if first < 0 else decohesion.jump_magnitude(self.solid.state, first)

    def total_mass(self) -> tuple[float, float]:
        """The solid's and the fluid's total mass [kg, per metre of thickness in 2-D]."""
        return float(self.solid.mass.sum()), float(self.fluid_points.mass.sum()) if self.fluid_points else 0.0

    def momentum(self) -> np.ndarray:
        """The total momentum of both phases [kg m/s]."""
        mom = (self.solid.mass[:, None] * self.solid.velocity).sum(axis=0)
        if self.fluid_points is not None:
            mom += (self.fluid_points.mass[:, None] * self.fluid_points.velocity).sum(axis=0)
        return mom

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        """The model's state (points of both phases, plates, time) as named arrays for a checkpoint."""
        arrays = {f"solid_{k}": v for k, v in vars(self.solid).items()}
        if self.fluid_points is not None:
            arrays.update({f"fluid_{k}": v for k, v in vars(self.fluid_points).items()})
        arrays["plates"] = self.plates
        arrays["time"] = np.array(self.time)
        return arrays

    def restore(self, arrays) -> None:
        """The state of a checkpoint written from :meth:`checkpoint_arrays`."""
        for k in vars(self.solid):
            getattr(self.solid, k)[...] = arrays[f"solid_{k}"]
        if self.fluid_points is not None:
            for k in vars(self.fluid_points):
                getattr(self.fluid_points, k)[...] = arrays[f"fluid_{k}"]
        self.plates = np.array(arrays["plates"], dtype=float)
        self.time = float(arrays["time"])


def _p_wave_modulus(law: Law) -> float:
    """Elastic K + 4G/3 of a law with constant elasticity, the floor of the stable-step check,
    which otherwise reads the points' current tangents (so that a plastic, softer tangent cannot
    hide the elastic unloading stiffness); 0 for pressure-dependent elasticity."""
    return float(law.p_wave_modulus) if law.has_constant_elasticity else 0.0


def explicit_stepping(model: MPMModel, dt: float, chunk, stops: int):
    """``model`` advanced by steps of ``dt`` [s] in chunks between stops, as an integrator of the
    stepping loop (:class:`poromech.stepping.ExplicitChunks`); the chunk's report is the
    model's :class:`StepReport` and the checkpoint carries the model's points and plates."""
    from ..stepping.chunks import ExplicitChunks

    def advance(n: int):
        report = model.advance(n, dt)
        return report.steps, report

    return ExplicitChunks(advance, chunk, stops, model.checkpoint_arrays, model.restore)
