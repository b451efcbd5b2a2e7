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

A third, dynamic specimen has no closed-form answer but a measured one:

* **The Kalthoff-Winkler plate** (:func:`kalthoff_winkler_plate`; Kalthoff & Winkler 1988,
  Kalthoff 2000, Int. J. Fract. 101, 1): a maraging-steel plate, 100 mm by 200 mm, with two
  parallel edge notches 50 mm long and 50 mm apart, struck between them at 32 m/s. The notch
  tips are loaded mostly in shear, and brittle cracks leave them at about 70 degrees to the
  notches, away from the struck part. Silling (2003) made it a peridynamic benchmark.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.cloud import box_grid
from ..geometry.families import build_families
from ..materials import elastic_law
from ..materials.elastic import moduli_from_young
from .bond_associated import correspondence_model
from .damage import BondDamage, FractureSolver, bonds_crossing, critical_stretch
from .loading import extrapolated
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


def _elastic_body(cloud, horizon, young_modulus, poisson_ratio, fracture_energy, stabilization, formulation="point"):
    """The elastic body and its bond damage; ``formulation = "bond-associated"`` takes the law
    on the bonds (no penalty: ``stabilization`` unused) and its own critical stretch."""
    families = build_families(cloud, horizon)
    law = elastic_law(young_modulus=young_modulus, poisson_ratio=poisson_ratio)
    bulk, shear = moduli_from_young(young_modulus, poisson_ratio)
    model = correspondence_model(cloud, families, law, bulk + 4 * shear / 3, formulation, stabilization)
    return model, BondDamage(model, critical_stretch(fracture_energy, bulk, shear, horizon, 2, formulation=formulation))


def center_cracked_plate(cells_across: int, width: float = 0.1, height: float = 0.2, half_length: float = 0.02,
                         young_modulus: float = 10e9, poisson_ratio: float = 0.25, fracture_energy: float = 100.0,
                         horizon_factor: float = 3.0, stabilization: float = 0.1,
                         formulation: str = "point", quarter: bool = False) -> CrackedPlate:
    """The centre-cracked plate with ``cells_across`` points across its width W [m], height H
    [m], crack half-length a [m], an elastic material (E [Pa], nu) of fracture energy G_c
    [J/m^2] and the horizon ``horizon_factor`` spacings. The crack is the set of bonds that
    cross it, broken from the start; the critical stretch follows from G_c
    (:func:`poromech.peridynamics.damage.critical_stretch`). The grips are the top and bottom
    layers one horizon deep, free to slide except for one point each. ``formulation =
    "bond-associated"`` takes the law on the bonds
    (:class:`~poromech.peridynamics.bond_associated.BondAssociatedModel`, no penalty), as the
    other specimens here do.

    With ``quarter`` only the quarter x, y > 0 is solved: the planes x = 0 and y = 0 are planes
    of mirror symmetry (:meth:`~poromech.peridynamics.solvers.Problem.add_symmetry_plane`), the
    other three quarters' points within two horizons of them follow their mirror images, and
    the top grip moves by half the separation. A bond is stretched as its mirror image is, so
    the two break together and the damage stays symmetric; the ghosts' bonds that cross y = 0
    ahead of the crack are the crack's path. On the 30-cell plate the quarter has 42 % of the
    points (its ghosts counted) and needs 42 % of the ADR iterations (it is half as tall): about
    a fifth of the work."""
    dx = width / cells_across
    horizon = horizon_factor * dx
    ghosts = np.ceil(2 * horizon / dx - 1e-9) * dx  # two horizons of whole cells beyond each plane
    lower = [-ghosts, -ghosts] if quarter else [-width / 2, -height / 2]
    cloud = box_grid(lower, [width / 2, height / 2], dx, thickness=1.0)
    model, damage = _elastic_body(cloud, horizon, young_modulus, poisson_ratio, fracture_energy, stabilization, formulation)
    fam, pos = model.families, cloud.positions
    damage.break_bonds(bonds_crossing(pos, fam.offsets, fam.neighbors, [-half_length, 0.0], [[2 * half_length, 0.0]]))
    top = pos[:, 1] > height / 2 - horizon
    bottom = pos[:, 1] < -height / 2 + horizon
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[top | bottom, 1] = True
    rate = np.zeros((cloud.size, 2))
    rate[top, 1], rate[bottom, 1] = 0.5, -0.5
    if not quarter:
        for y in (pos[:, 1].max(), pos[:, 1].min()):  # one point of each grip on the axis holds x
            constrained[np.argmin(np.hypot(pos[:, 0], pos[:, 1] - y)), 0] = True
    problem = Problem(model, constrained, np.zeros_like(rate), rate, np.zeros_like(rate))
    grip = top
    if quarter:
        problem.add_symmetry_plane(0, 0.0, side=-1)
        problem.add_symmetry_plane(1, 0.0, side=-1)
        grip = top & (pos[:, 0] > 0)
    toughness = np.sqrt(young_modulus / (1 - poisson_ratio ** 2) * fracture_energy)
    return CrackedPlate(problem, damage, grip, width / 2 if quarter else width, half_length,
                        center_crack_stress(toughness, half_length, width))


def pure_shear_strip(cells_high: int, height: float = 0.02, length: float = 0.16, crack_length: float = 0.04,
                     young_modulus: float = 10e9, poisson_ratio: float = 0.25, fracture_energy: float = 100.0,
                     horizon_factor: float = 3.0, stabilization: float = 0.1,
                     formulation: str = "point") -> CrackedStrip:
    """The pure-shear strip with ``cells_high`` points across its height H [m] between the
    grips, its ``length`` [m], an edge crack along y = 0 from x = 0 to ``crack_length`` [m], and
    the material of :func:`center_cracked_plate`. The grips are clamped layers one horizon deep
    above and below the strip."""
    dx = height / cells_high
    horizon = horizon_factor * dx
    cloud = box_grid([0.0, -height / 2 - horizon], [length, height / 2 + horizon], dx, thickness=1.0, adjust=True)
    model, damage = _elastic_body(cloud, horizon, young_modulus, poisson_ratio, fracture_energy, stabilization, formulation)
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
    it never did) and the inner solver's iterations over the whole run."""

    separations: np.ndarray
    stresses: np.ndarray
    tips: np.ndarray
    damage: list
    running_separation: float | None
    iterations: int = 0

    @property
    def peak_stress(self) -> float:
        """The largest mean stress of the run [Pa]."""
        return float(self.stresses.max())

    def external_work(self, specimen: CrackedSpecimen) -> float:
        """The work [J] the grips did, by the trapezoidal rule over the equilibria."""
        force = self.stresses * specimen.width * specimen.problem.model.cloud.thickness
        return float(np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(self.separations)))


def load_until_the_crack_runs(specimen: CrackedSpecimen, solver, final_separation: float, steps: int,
                              max_passes: int = 20, through_passes: int = 0, stop_at: float | None = None,
                              refinements: int = 0) -> CrackRun:
    """Separate the grips in ``steps`` equal steps to ``final_separation`` [m], each solved by
    ``solver`` (a :class:`~poromech.peridynamics.solvers.LoadStepSolver`) with the bonds
    overstretched there broken and the specimen brought back to equilibrium
    (:class:`~poromech.peridynamics.damage.FractureSolver`), until a step needs more than
    ``max_passes`` re-equilibrations: the crack then runs at that separation. With
    ``refinements`` the first such step is bisected that many times (each half from the last
    equilibrium: a half that reaches equilibrium joins the load curve), so that the largest
    stress before the crack runs is found to 2^-refinements of a step rather than to a whole
    step. With ``through_passes`` that step is solved again with as many passes allowed and the
    loading goes on, until the specimen carries less than 2 % of its largest stress or the
    crack's tip passes ``stop_at`` [m].

    Each step starts from the last two equilibria extrapolated to its load: while no bond
    breaks, the elastic specimen's displacement grows in proportion to the load, so that guess
    is already its equilibrium."""
    fracture = FractureSolver(solver, specimen.damage)
    model = specimen.problem.model
    state = model.material_state(np.zeros((model.size, len(model.law.state_names))))
    u = u_before = np.zeros((model.size, model.dim))
    separations, stresses, tips, damage = [0.0], [0.0], [specimen.crack_tip()], [specimen.damage.damage()]
    iterations = 0

    def attempt(load: float, passes: int, where: str):
        nonlocal iterations
        span = separations[-1] - (separations[-2] if len(separations) > 1 else 0.0)
        fracture.max_passes = passes
        result = fracture.solve(extrapolated(u, u_before, span, load - separations[-1]), state, load, where=where)
        iterations += result.iterations
        return result

    def commit(load: float, result) -> None:
        nonlocal u, u_before
        u_before, u = u, result.u
        separations.append(load)
        stresses.append(specimen.mean_stress(result.force))
        tips.append(specimen.crack_tip())
        damage.append(specimen.damage.damage())

    running = None
    for k in range(1, steps + 1):
        load = final_separation * k / steps
        result = attempt(load, max_passes, f"cracked specimen, step {k}")
        if not result.converged:
            if running is None:
                lower, running = separations[-1], load
                for _ in range(refinements):
                    middle = 0.5 * (lower + running)
                    trial = attempt(middle, max_passes, f"cracked specimen, step {k} bisected at {middle:.6g} m")
                    if trial.converged:
                        commit(middle, trial)
                        lower = middle
                    else:
                        running = middle
            if not through_passes:
                break
            result = attempt(load, through_passes, f"cracked specimen, step {k}, the crack running")
            if not result.converged:
                break
        commit(load, result)
        if running is not None and (stresses[-1] < 0.02 * max(stresses) or (stop_at is not None and tips[-1] > stop_at)):
            break
    return CrackRun(np.array(separations), np.array(stresses), np.array(tips), damage, running, iterations)


@dataclass
class ImpactedPlate:
    """The Kalthoff-Winkler plate of :func:`kalthoff_winkler_plate`: its problem (the struck
    points' x displacement is the load [m]; load rate = impact speed), damage, density
    [kg/m^3], the impact speed [m/s], the two notch tips [m] (the upper first) and the damage
    the notches alone give, which the crack measures leave out."""

    problem: Problem
    damage: BondDamage
    density: float
    impact_speed: float
    notch_tips: np.ndarray  # (2, 2)
    notch_damage: np.ndarray  # (N,) the damage the notches alone give

    def added_damage(self) -> np.ndarray:
        """The damage (N,) beyond that of the notches."""
        return self.damage.damage() - self.notch_damage

    def crack_angles(self, threshold: float = 0.35, near: float = 0.01, far: float = 0.04) -> tuple[float, float]:
        """The median direction [degrees from the notches' direction, +x] of the points whose
        added damage (:meth:`added_damage`) exceeds ``threshold`` between ``near`` and ``far``
        [m] from each notch tip, measured away from the plate's mid-line (so that the two cracks of a symmetric
        solution have the same angle); NaN where none is damaged. Returns (upper, lower)."""
        pos, phi = self.problem.model.cloud.positions, self.added_damage()
        angles = []
        for tip, away in zip(self.notch_tips, (1.0, -1.0)):
            offset = pos - tip
            distance = np.hypot(offset[:, 0], offset[:, 1])
            picked = (phi > threshold) & (distance > near) & (distance < far) & (away * offset[:, 1] > 0)
            angle = np.degrees(np.arctan2(away * offset[picked, 1], offset[picked, 0]))
            angles.append(float(np.median(angle)) if picked.any() else float("nan"))
        return angles[0], angles[1]

    def crack_lengths(self, threshold: float = 0.35) -> tuple[float, float]:
        """The distance [m] from each notch tip to its farthest point whose added damage exceeds
        ``threshold``, on its side of the mid-line (0 while none does)."""
        pos, phi = self.problem.model.cloud.positions, self.added_damage()
        lengths = []
        for tip, away in zip(self.notch_tips, (1.0, -1.0)):
            offset = pos - tip
            picked = (phi > threshold) & (away * offset[:, 1] > 0) & (offset[:, 0] > 0)
            lengths.append(float(np.hypot(offset[picked, 0], offset[picked, 1]).max()) if picked.any() else 0.0)
        return lengths[0], lengths[1]


def kalthoff_winkler_plate(cells_across: int, width: float = 0.1, height: float = 0.2, notch_length: float = 0.05,
                           notch_spacing: float = 0.05, young_modulus: float = 190e9, poisson_ratio: float = 0.25,
                           density: float = 8000.0, fracture_energy: float = 2.2e4, impact_speed: float = 32.0,
                           horizon_factor: float = 3.0, stabilization: float = 1.0,
                           formulation: str = "point") -> ImpactedPlate:
    """The Kalthoff-Winkler plate (module docstring) with ``cells_across`` points across its
    width [m] (along x; height along y), plane strain, maraging steel as Silling (2003) took it
    (E = 190 GPa, nu = 0.25, rho = 8000 kg/m^3, G_c = 2.2e4 J/m^2). The notches are the bonds
    that cross the lines y = +-notch_spacing/2 from the left edge to x = notch_length, broken
    from the start; the struck points are the left edge's first column between them, moving
    in x at ``impact_speed`` [m/s] (the projectile, stiffer than the plate, is not modelled).
    The bonds within a horizon of the left edge do not break (a no-fail zone): the step in
    velocity there overstretches them at any resolution. The zero-energy penalty is ten times
    the quasi-static specimens' (``stabilization`` G_s = 1): with G_s = 0.1 the non-affine
    motion of the points beside a running crack grows unchecked, overstretches their bonds in
    turn, and the damage spreads over the plate instead of staying in two sharp cracks."""
    dx = width / cells_across
    horizon = horizon_factor * dx
    cloud = box_grid([0.0, -height / 2], [width, height / 2], dx, thickness=1.0)
    model, damage = _elastic_body(cloud, horizon, young_modulus, poisson_ratio, fracture_energy, stabilization, formulation)
    fam, pos = model.families, cloud.positions
    half = notch_spacing / 2
    for y in (half, -half):
        damage.break_bonds(bonds_crossing(pos, fam.offsets, fam.neighbors, [-dx, y], [[notch_length + dx, 0.0]]))
    struck = (pos[:, 0] < dx) & (np.abs(pos[:, 1]) < half)
    damage.protect(pos[:, 0] < horizon)  # the struck edge's own concentration breaks no bonds
    constrained = np.zeros((cloud.size, 2), dtype=bool)
    constrained[struck, 0] = True
    rate = np.zeros((cloud.size, 2))
    rate[struck, 0] = 1.0
    problem = Problem(model, constrained, np.zeros_like(rate), rate, np.zeros_like(rate))
    tips = np.array([[notch_length, half], [notch_length, -half]])
    return ImpactedPlate(problem, damage, density, impact_speed, tips, damage.damage())
