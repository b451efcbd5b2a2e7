"""Desiccation cracking of a soil layer: peridynamic Richards flow dries a layer from its top,
the suction raises the effective stress (seed 000 Eq. 78, passive air: the total stress is
sigma' + S_r s 1, tension positive), and the layer's bonded base restrains the shrinkage
that follows, so that the total stress in the layer turns tensile until bonds break.

Set-up (plane strain, a cross-section of a long layer): the layer ``length`` along x and
``thickness`` along y, saturated and stress-free at the start, on a rigid rough base (a band
of fixed points one horizon deep below y = 0 whose bonds to the layer do not break, so that
the layer neither slides nor peels off). Its ends are mould walls: no flux, and no movement
along x. From t = 0+ water evaporates from its top face at the rate ``evaporation_rate`` [m/s]
(a uniform sink in the top row of points, the peridynamic flux condition); the base and the
walls hold no flux. A layer that conducts well dries almost uniformly through its thickness,
as a laboratory layer does, so that the base's restraint, not a suction gradient, loads it.

**Coupling.** One way: the flow runs on the intact layer (rigid skeleton), and after each flow
step the mechanics is brought to equilibrium at the new pore shift ``-S_r s`` with the bonds
that the step overstretched broken (:class:`~poromech.peridynamics.damage.FractureSolver`
around ADR). Cracks do not yet speed up the drying (their faces are not drying surfaces);
that two-way coupling is left for later.

**Criterion.** Drying shrinks a free element by the strain ``e_f = -S_r s / (d K_d)`` (K_d = K
in 3-D, lambda + mu in plane strain: sigma' = -S_r s 1 at zero total stress). A bond breaks
when its stretch beyond that free shrinkage exceeds the critical stretch of G_c
(:meth:`~poromech.peridynamics.damage.BondDamage.set_free_strain`): the stretch that the
total stress, not the effective stress, causes. Without the offset a fully restrained layer
would never crack, since its bonds along x do not stretch at all.

**Sequence.** The bonds break a few pairs at a time, the most overstretched first, with the
layer brought back to equilibrium in between (``breaks_per_pass``), so that a crack relieves
the stress around it before the next one starts, as in a drying layer: breaking every
overstretched bond at once would start a crack wherever the uniform tension first exceeds
the strength, and the number of cracks would follow the time step. The critical stretch
scatters from point to point (``strength_scatter``, uniform, seeded), since a perfectly
uniform layer under uniform tension has no place to crack first.

Crack spacing: the cracks are the runs of points along the top row whose damage exceeds a
threshold; the spacing is the layer's length over their number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry.cloud import grid_with_layers
from ..geometry.families import build_families
from ..materials import elastic_law
from ..materials.elastic import moduli_from_young
from ..porous_media.retention import VanGenuchtenSoil
from .damage import BondDamage, FractureSolver, critical_stretch
from .flow import FlowSolver, UnsaturatedFlowSolver, mirror_ghosts
from .model import CorrespondenceModel, pore_shift
from .solvers import Problem, QuasiStaticSolver


@dataclass
class DryingLayer:
    """A soil layer on a rough base, drying from its top (module docstring): the flow (on the
    layer and its mirror ghosts), the mechanics (the layer and the base), the damage, and the
    map ``layer_points`` from the flow's layer points (``flow_layer``) to the mechanics' points."""

    flow: UnsaturatedFlowSolver
    flow_layer: np.ndarray  # (N_flow,) bool: the flow points that are the layer's
    problem: Problem
    damage: BondDamage
    layer_points: np.ndarray  # indices in the mechanics of the flow's layer points, in their order
    base: np.ndarray  # (N_mech,) bool: the fixed base
    length: float
    thickness: float
    shrinkage_modulus: float  # d K_d [Pa]: the free shrinkage strain is -S_r s / this

    @property
    def soil(self) -> VanGenuchtenSoil:
        """The soil of the flow."""
        return self.flow.soil

    def top_row(self) -> np.ndarray:
        """The mechanics' points of the layer's top row, in order along x."""
        pos = self.problem.model.cloud.positions
        top = np.isclose(pos[:, 1], pos[~self.base, 1].max())
        return np.nonzero(top)[0][np.argsort(pos[top, 0])]

    def surface_cracks(self, threshold: float = 0.4) -> np.ndarray:
        """The x [m] of each crack that reaches the top face: the centres of the runs of top-row
        points whose damage exceeds ``threshold``."""
        row = self.top_row()
        cracked = self.damage.damage()[row] > threshold
        x = self.problem.model.cloud.positions[row, 0]
        edges = np.diff(np.concatenate([[0], cracked.astype(np.int8), [0]]))
        starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
        return np.array([0.5 * (x[a] + x[b - 1]) for a, b in zip(starts, stops)])


def drying_layer(length: float, thickness: float, spacing: float, soil: VanGenuchtenSoil, evaporation_rate: float,
                 young_modulus: float, poisson_ratio: float, fracture_energy: float, horizon_factor: float = 3.0,
                 stabilization: float = 1.0, strength_scatter: float = 0.02, seed: int = 0,
                 bond_fraction: float = 1.0) -> DryingLayer:
    """The layer of the module docstring: ``length`` x ``thickness`` [m], grid ``spacing`` [m],
    the ``soil`` of the flow, the evaporation rate from the top [m/s], an elastic skeleton
    (E [Pa], nu) of fracture energy G_c [J/m^2] whose critical stretch scatters uniformly by
    +-``strength_scatter`` [-] from point to point (``seed``)."""
    if not evaporation_rate > 0:
        raise ValueError(f"the evaporation rate must be positive, got {evaporation_rate!r} m/s")
    if not 0 <= strength_scatter < 1:
        raise ValueError(f"the strength scatter must lie in [0, 1), got {strength_scatter!r}")
    dx, horizon = spacing, horizon_factor * spacing
    layers = int(math.ceil(2.0 * horizon_factor - 1e-9))
    cloud = grid_with_layers([length, thickness], dx, (layers,) * 4, 1.0)
    x, y = cloud.positions.T
    inside = (x > 0) & (x < length) & (y > 0) & (y < thickness)
    # the flow: the layer, its ghosts mirroring the walls and the base, anti-mirroring the top
    rigid = CorrespondenceModel(cloud, build_families(cloud, horizon), elastic_law(young_modulus=1.0, poisson_ratio=0.0), 1.0, 0.0)
    planes = [(0, 0.0, 1), (0, length, 1), (1, 0.0, 1), (1, thickness, 1)]
    ghosts, partners, signs = mirror_ghosts(cloud.positions, inside, planes, dx)
    n = cloud.size
    flow = FlowSolver(rigid, np.ones(n), np.ones(n), np.zeros(n, bool), 0.0, ghosts, partners, signs, bond_fraction)
    flow.set_face_flux(inside & (y > thickness - dx), -evaporation_rate, length * cloud.thickness)
    # the mechanics: the layer and the base below it, on the same grid
    base_band = (x > 0) & (x < length) & (y < 0) & (y > -horizon)
    keep = inside | base_band
    mech_cloud = cloud.subset(keep)
    law = elastic_law(young_modulus=young_modulus, poisson_ratio=poisson_ratio)
    bulk, shear = moduli_from_young(young_modulus, poisson_ratio)
    model = CorrespondenceModel(mech_cloud, build_families(mech_cloud, horizon), law, bulk + 4 * shear / 3,
                                stabilization=stabilization)
    scatter = 1.0 + strength_scatter * np.random.default_rng(seed).uniform(-1.0, 1.0, mech_cloud.size)
    damage = BondDamage(model, critical_stretch(fracture_energy, bulk, shear, horizon, 2) * scatter)
    index = -np.ones(n, dtype=np.int64)
    index[np.nonzero(keep)[0]] = np.arange(mech_cloud.size)
    layer_points = index[np.nonzero(inside)[0]]
    base = np.zeros(mech_cloud.size, dtype=bool)
    base[index[np.nonzero(base_band)[0]]] = True
    damage.protect(base)
    mx = mech_cloud.positions[:, 0]
    constrained = np.zeros((mech_cloud.size, 2), dtype=bool)
    constrained[base] = True
    constrained[(mx < horizon) | (mx > length - horizon), 0] = True  # the mould's walls
    zeros = np.zeros((mech_cloud.size, 2))
    problem = Problem(model, constrained, zeros, zeros.copy(), zeros.copy(), np.zeros(mech_cloud.size))
    return DryingLayer(UnsaturatedFlowSolver(flow, soil), inside, problem, damage, layer_points, base, length,
                       thickness, 2.0 * (bulk + shear / 3.0))


@dataclass
class DryingRecord:
    """What :func:`dry` saw at each flow step: the time [s], the layer's mean and largest
    suction [Pa], mean degree of saturation and volumetric water content n S_r [-], the broken
    pairs, and the cracks that reach the top (count); with the damage, suction and
    displacement fields at the output times."""

    times: list = field(default_factory=list)
    mean_suction: list = field(default_factory=list)
    max_suction: list = field(default_factory=list)
    mean_saturation: list = field(default_factory=list)
    water_content: list = field(default_factory=list)
    broken_pairs: list = field(default_factory=list)
    surface_cracks: list = field(default_factory=list)
    frames: list = field(default_factory=list)  # (time, damage (N_mech,), suction (N_mech,), u (N_mech, 2))

    def first_crack(self) -> int | None:
        """The index of the first step at which a crack reached the top (None if none did)."""
        return next((k for k, c in enumerate(self.surface_cracks) if c > 0), None)


def dry(layer: DryingLayer, output_times, time_step_start: float = 1.0, growth: float = 1.2,
        time_step_max: float = 500.0, tolerance: float = 1e-6, callback=None, at_output=None,
        crack_threshold: float = 0.4, breaks_per_pass: int = 4) -> DryingRecord:
    """Dry ``layer`` to each of ``output_times`` [s] (module docstring), flow step by flow step
    (the step ``growth`` times the last up to ``time_step_max`` [s], landing on the output
    times), the mechanics brought to equilibrium after each with its overstretched bonds broken
    (ADR to the relative residual ``tolerance``), ``breaks_per_pass`` pairs at a time;
    ``callback(t, record)`` after each step and
    ``at_output(t, record)`` after each output time's frame. The cracks are counted with
    ``crack_threshold`` (:meth:`DryingLayer.surface_cracks`). A mechanics step that finds no
    equilibrium is retried with half the flow step, eight times at most; then a RuntimeError
    says when."""
    flow, problem, damage, soil = layer.flow, layer.problem, layer.damage, layer.soil
    model = problem.model
    fracture = FractureSolver(QuasiStaticSolver(problem, tolerance), damage, breaks_per_pass, max_passes=100_000)
    n_mech = model.size
    state = np.zeros((n_mech, len(model.law.state_names)))
    u = np.zeros((n_mech, 2))
    p = flow.flow.complete(np.zeros(flow.flow.model.size))
    record = DryingRecord()
    t, dt = 0.0, time_step_start
    porosity = soil.porosity
    for target in sorted(float(v) for v in output_times):
        while t < target * (1 - 1e-12):
            step = min(dt, target - t)
            for _ in range(8):
                p_new, taken = flow.step(p, step)
                suction = np.zeros(n_mech)
                suction[layer.layer_points] = -p_new[layer.flow_layer]
                saturation = soil.saturation(suction)
                problem.pore_shift = pore_shift(-suction, 0.0, saturation)
                damage.set_free_strain(-saturation * suction / layer.shrinkage_modulus)
                result = fracture.solve(u, state, t + taken, where=f"drying layer at t = {t + taken:.4g} s")
                if result.converged:
                    break
                step = 0.5 * taken
            else:
                raise RuntimeError(f"the drying layer found no equilibrium at t = {t:.4g} s even with a flow step "
                                   f"of {step:.3g} s (the last residual {result.residual:.3g})")
            p, u, t = p_new, result.u, t + taken
            dt = min(time_step_max, taken * growth) if taken >= step * (1 - 1e-12) else taken
            s_layer = suction[layer.layer_points]
            sat_layer = saturation[layer.layer_points]
            record.times.append(t)
            record.mean_suction.append(float(np.mean(s_layer)))
            record.max_suction.append(float(np.max(s_layer)))
            record.mean_saturation.append(float(np.mean(sat_layer)))
            record.water_content.append(float(porosity * np.mean(sat_layer)))
            record.broken_pairs.append(damage.broken_pairs)
            record.surface_cracks.append(len(layer.surface_cracks(crack_threshold)))
            if callback is not None:
                callback(t, record)
        record.frames.append((t, damage.damage(), suction.copy(), u.copy()))
        if at_output is not None:
            at_output(t, record)
    return record
