"""Two specimens for peridynamic fracture against fracture mechanics, both plane strain and
elastic, both loaded by separating their grips (the load of their problems [m]):

* **The centre-cracked plate** (:func:`center_cracked_plate`): a plate of width W and height H
  with a central crack of length 2a across its width. The crack starts to run when

      K_I = sigma sqrt(pi a) sqrt(sec(pi a / W)) = K_Ic = sqrt(E' G_c),   E' = E / (1 - nu^2)

  (Feddersen's finite-width factor, within 0.3 % of the exact solution for 2a/W <= 0.7; Tada,
  Paris & Irwin, The Stress Analysis of Cracks Handbook, 2000), sigma the mean stress on the
  grips. Under the grips' displacement control this crack is unstable: the largest stress of
  the load curve is the stress at which it starts to run.
* **The pure-shear strip** (:func:`pure_shear_strip`, Rivlin & Thomas 1953): a long strip of
  height H clamped along its top and bottom edges, with an edge crack along its mid-line. Far
  ahead of the crack the strip is in uniaxial strain e = D / H, far behind it unloaded, so a
  crack that advances by da at fixed grips releases W H da, W = M e^2 / 2 (M = lambda + 2 mu):
  the energy release rate is W H whatever the crack's length, and the crack runs through the
  strip at the separation D_c = H sqrt(2 G_c / (M H)). At that separation the energy the crack
  dissipates per unit area is G_c: no geometry factor enters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.cloud import box_grid
from ..geometry.families import build_families
from ..materials import elastic_law
from ..materials.elastic import moduli_from_young
from .damage import BondDamage, FractureSolver, bonds_crossing, critical_stretch
from .model import CorrespondenceModel
from .solvers import Problem


def center_crack_stress(toughness: float, half_length: float, width: float) -> float:
    """The remote tensile stress [Pa] at which a centre crack of half-length a [m] in a plate of
    width W [m] starts to run, for the toughness K_Ic [Pa m^0.5] (module docstring)."""
    if not 0 < 2 * half_length < width:
        raise ValueError("the crack must be shorter than the plate is wide")
    return toughness / (np.sqrt(np.pi * half_length) * np.sqrt(1.0 / np.cos(np.pi * half_length / width)))


@dataclass
class CrackedSpecimen:
    """A cracked specimen's boundary-value problem (load = the grips' separation [m]), its bond
    damage and the top grip's points, whose reaction the specimen carries."""

    problem: Problem
    damage: BondDamage
    grip: np.ndarray  # (N,) bool
    width: float  # across which the grip's reaction is spread [m]

    def mean_stress(self, force: np.ndarray) -> float:
        """The mean tensile stress [Pa] on the top grip of the internal force density ``force``."""
        thickness = self.problem.model.cloud.thickness
        return float(self.problem.reaction(force, self.grip)[1]) / (self.width * thickness)

    def crack_tip(self) -> float:
        """The largest x [m] of a broken bond that crosses the line y = 0: the crack's tip."""
        fam, pos = self.problem.model.families, self.problem.model.cloud.positions
        owners = fam.owners()
        across = ~self.damage.intact & (pos[owners, 1] * pos[fam.neighbors, 1] < 0)
        return float(pos[owners[across], 0].max()) if across.any() else -np.inf


@dataclass
class CrackedPlate(CrackedSpecimen):
    """The centre-cracked plate, with its crack's half-length [m] and the stress of fracture
    mechanics at which the crack runs [Pa]."""

    half_length: float = 0.0
    critical_stress: float = 0.0


@dataclass
class CrackedStrip(CrackedSpecimen):
    """The pure-shear strip, with its height between the grips [m], the P-wave modulus of its
    uniaxial strain [Pa] and the separation at which fracture mechanics runs its crack [m]."""

    height: float = 0.0
    p_wave_modulus: float = 0.0
    critical_separation: float = 0.0

    def energy_release_rate(self, separation: float) -> float:
        """W H [J/m^2] at the grips' ``separation`` [m]: what the crack releases per unit area."""
        return 0.5 * self.p_wave_modulus * (separation / self.height) ** 2 * self.height


def _elastic_body(cloud, horizon, young_modulus, poisson_ratio, fracture_energy, stabilization):
    families = build_families(cloud, horizon)
    law = elastic_law(young_modulus=young_modulus, poisson_ratio=poisson_ratio)
    bulk, shear = moduli_from_young(young_modulus, poisson_ratio)
    model = CorrespondenceModel(cloud, families, law, bulk + 4 * shear / 3, stabilization=stabilization)
    return model, BondDamage(model, critical_stretch(fracture_energy, bulk, shear, horizon, 2))


def center_cracked_plate(cells_across: int, width: float = 0.1, height: float = 0.2, half_length: float = 0.02,
                         young_modulus: float = 10e9, poisson_ratio: float = 0.25, fracture_energy: float = 100.0,
                         horizon_factor: float = 3.0, stabilization: float = 0.1) -> CrackedPlate:
    """The centre-cracked plate with ``cells_across`` points across its width W [m], height H
    [m], crack half-length a [m], an elastic material (E [Pa], nu) of fracture energy G_c
    [J/m^2] and the horizon ``horizon_factor`` spacings. The crack is the set of bonds that
    cross it, broken from the start; the critical stretch follows from G_c
    (:func:`poromech.peridynamics.damage.critical_stretch`). The grips are the top and bottom
    layers one horizon deep, free to slide except for one point each."""
    dx = width / cells_across
    horizon = horizon_factor * dx
    cloud = box_grid([-width / 2, -height / 2], [width / 2, height / 2], dx, thickness=1.0)
    model, damage = _elastic_body(cloud, horizon, young_modulus, poisson_ratio, fracture_energy, stabilization)
    fam, pos = model.families, cloud.positions
    damage.break_bonds(bonds_crossing(pos, fam.offsets, fam.neighbors, [-half_length, 0.0], [[2 * half_length, 0.0]]))
    top = pos[:, 1] > height / 2 - horizon
    bottom = pos[:, 1] < -height / 2 + horizon
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[top | bottom, 1] = True
    for y in (pos[:, 1].max(), pos[:, 1].min()):  # one point of each grip on the axis holds x
        constrained[np.argmin(np.hypot(pos[:, 0], pos[:, 1] - y)), 0] = True
    rate = np.zeros((cloud.size, 2))
    rate[top, 1], rate[bottom, 1] = 0.5, -0.5
    problem = Problem(model, constrained, np.zeros_like(rate), rate, np.zeros_like(rate))
    toughness = np.sqrt(young_modulus / (1 - poisson_ratio ** 2) * fracture_energy)
    return CrackedPlate(problem, damage, top, width, half_length, center_crack_stress(toughness, half_length, width))


def pure_shear_strip(cells_high: int, height: float = 0.02, length: float = 0.16, crack_length: float = 0.04,
                     young_modulus: float = 10e9, poisson_ratio: float = 0.25, fracture_energy: float = 100.0,
                     horizon_factor: float = 3.0, stabilization: float = 0.1) -> CrackedStrip:
    """The pure-shear strip with ``cells_high`` points across its height H [m] between the
    grips, its ``length`` [m], an edge crack along y = 0 from x = 0 to ``crack_length`` [m], and
    the material of :func:`center_cracked_plate`. The grips are clamped layers one horizon deep
    above and below the strip."""
    dx = height / cells_high
    horizon = horizon_factor * dx
    cloud = box_grid([0.0, -height / 2 - horizon], [length, height / 2 + horizon], dx, thickness=1.0, adjust=True)
    model, damage = _elastic_body(cloud, horizon, young_modulus, poisson_ratio, fracture_energy, stabilization)
    fam, pos = model.families, cloud.positions
    damage.break_bonds(bonds_crossing(pos, fam.offsets, fam.neighbors, [-horizon, 0.0], [[crack_length + horizon, 0.0]]))
    top, bottom = pos[:, 1] > height / 2, pos[:, 1] < -height / 2
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[top | bottom, :] = True
    rate = np.zeros((cloud.size, 2))
    rate[top, 1], rate[bottom, 1] = 0.5, -0.5
    problem = Problem(model, constrained, np.zeros_like(rate), rate, np.zeros_like(rate))
    bulk, shear = moduli_from_young(young_modulus, poisson_ratio)
    p_wave = bulk + 4 * shear / 3
    return CrackedStrip(problem, damage, top, length, height, p_wave, height * np.sqrt(2 * fracture_energy / (p_wave * height)))


@dataclass
class CrackRun:
    """A loading of a cracked specimen: the grips' separations [m] and mean stresses [Pa] of the
    equilibria it passed, the crack's tip [m] and the damage field at each, the separation at
    which the crack first ran (a step found no equilibrium within the passes allowed; None if
    it never did)."""

    separations: np.ndarray
    stresses: np.ndarray
    tips: np.ndarray
    damage: list
    running_separation: float | None

    @property
    def peak_stress(self) -> float:
        """The largest mean stress of the run [Pa]."""
        return float(self.stresses.max())

    def external_work(self, specimen: CrackedSpecimen) -> float:
        """The work [J] the grips did, by the trapezoidal rule over the equilibria."""
        force = self.stresses * specimen.width * specimen.problem.model.cloud.thickness
        return float(np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(self.separations)))


def load_until_the_crack_runs(specimen: CrackedSpecimen, solver, final_separation: float, steps: int,
                              max_passes: int = 20, through_passes: int = 0, stop_at: float | None = None) -> CrackRun:
    """Separate the grips in ``steps`` equal steps to ``final_separation`` [m], each solved by
    ``solver`` (a :class:`~poromech.peridynamics.solvers.LoadStepSolver`) with the bonds
    overstretched there broken and the specimen brought back to equilibrium
    (:class:`~poromech.peridynamics.damage.FractureSolver`), until a step needs more than
    ``max_passes`` re-equilibrations: the crack then runs at that separation. With
    ``through_passes`` that step is solved again with as many passes allowed and the loading
    goes on, until the specimen carries less than 2 % of its largest stress or the crack's tip
    passes ``stop_at`` [m]."""
    fracture = FractureSolver(solver, specimen.damage, max_passes=max_passes)
    model = specimen.problem.model
    state = np.zeros((model.size, len(model.law.state_names)))
    u = np.zeros((model.size, model.dim))
    separations, stresses, tips, damage = [0.0], [0.0], [specimen.crack_tip()], [specimen.damage.damage()]
    running = None
    for k in range(1, steps + 1):
        load = final_separation * k / steps
        fracture.max_passes = max_passes
        result = fracture.solve(u, state, load, where=f"cracked specimen, step {k}")
        if not result.converged:
            if running is None:
                running = load
            if not through_passes:
                break
            fracture.max_passes = through_passes
            result = fracture.solve(u, state, load, where=f"cracked specimen, step {k}, the crack running")
            if not result.converged:
                break
        u = result.u
        separations.append(load)
        stresses.append(specimen.mean_stress(result.force))
        tips.append(specimen.crack_tip())
        damage.append(specimen.damage.damage())
        if running is not None and (stresses[-1] < 0.02 * max(stresses) or (stop_at is not None and tips[-1] > stop_at)):
            break
    return CrackRun(np.array(separations), np.array(stresses), np.array(tips), damage, running)
