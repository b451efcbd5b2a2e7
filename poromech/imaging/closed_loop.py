"""The image pipeline's closed loop: photographs rendered from a DEM-fluid consolidation whose
forces are known, measured back, and compared with the truth at every stage.

Truth per image: each disc's displacement and rotation from the DEM, its strain from its DEM
contact forces through its elasticity (Eq. 12 of seed 002, the forward model GEM inverts:
:func:`poromech.granular.gem.particle_strains`), hence F = (I + eps) R; the DEM contact forces
(walls included); sigma' by Eq. 16 over the DEM's box. The reference photograph shows the discs
unstrained where they are before the load.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..granular import contact_stress as cs
from ..granular import gem
from ..stepping import Callback, ExplicitChunks, WholeSteps, integrate
from .images import ImageSequence
from .pipeline import ImageMeasurement, forces_and_stress
from .synthetic import Camera, SpeckledDiscs, deformation_gradients


@dataclass(frozen=True)
class PackingState:
    time: float  # [s]
    positions: np.ndarray  # (N, 2) [m]
    angles: np.ndarray  # (N,) [rad]
    walls: np.ndarray  # (4,) [m]
    contacts: cs.Contacts  # DEM contacts with their forces, walls included
    pore_pressure: float  # mean over the column [Pa], compression positive
    applied_stress: float  # top wall [Pa], compression positive


def record_states(servo, at_steps: list[int], pressure, callbacks=()) -> list[PackingState]:
    """Advance a DEM-fluid consolidation (:class:`poromech.granular.dem_fluid.ServoConsolidation`)
    through the stepping loop, one chunk to each of ``at_steps`` (0 included: before the first
    step), and keep its state there; ``callbacks`` join the loop (e.g. a progress bar)."""
    sim, states = servo.sim, []
    p = sim.p
    width = p.walls[1] - p.walls[0]

    class KeepStates(Callback):
        def step(self, run) -> None:
            if run.at_stop:
                k = at_steps[run.stop - 1]
                states.append(PackingState(k * sim.dt, p.positions.copy(), p.angles.copy(), p.walls.copy(), sim.contacts(),
                                           float(pressure()), float(sim.wall_force[3] / (width * p.length))))

    chunks = ExplicitChunks(lambda n: (servo.advance(n), None),
                            lambda st: at_steps[st.stop] - (at_steps[st.stop - 1] if st.stop else 0), len(at_steps))
    integrate(chunks, WholeSteps(), [KeepStates(), *callbacks])
    return states


@dataclass
class Truth:
    strains: np.ndarray  # (N, 3)
    deformation_gradients: np.ndarray  # (N, 2, 2)
    displacements: np.ndarray  # (N, 2) [m]
    contacts: cs.Contacts
    effective_stress: np.ndarray  # (2, 2) [Pa]
    walls: np.ndarray  # (4,) in the image frame [m]


def photograph(states: list[PackingState], reference: PackingState, radii: np.ndarray, elasticity: np.ndarray, length: float,
               friction: float, camera_settings: dict, margin: float, seed: int = 0, on_image=None):
    """Speckle photographs of ``states`` (the image frame: the DEM frame shifted by ``margin`` [m]
    so the box clears the border) and their truth. Returns (sequence, truths, discs)."""
    shift = np.array([margin, margin]) - reference.walls[[0, 2]]
    size = reference.walls[[1, 3]] - reference.walls[[0, 2]] + 2 * margin
    pixel = camera_settings["pixel"]
    camera = Camera(rows=int(np.ceil(size[1] / pixel)), columns=int(np.ceil(size[0] / pixel)), **camera_settings)
    discs = SpeckledDiscs(reference.positions + shift, radii, camera, seed)
    volumes = np.pi * radii**2 * length
    images, truths = [], []
    for state in states:
        moved = _shifted(state.contacts, shift)
        problem = gem.GEMProblem(state.positions + shift, volumes, elasticity, moved, friction)
        strains = gem.particle_strains(problem, moved.force)
        f = deformation_gradients(strains, state.angles - reference.angles)
        u = state.positions - reference.positions
        images.append(discs.render(u, f))
        box = state.walls
        sigma = cs.effective_stress(moved, (box[1] - box[0]) * (box[3] - box[2]) * length, include_walls=True)
        truths.append(Truth(strains, f, u, moved, sigma, box + np.repeat(shift, 2)))
        if on_image is not None:
            on_image()
    sequence = ImageSequence(discs.render(), tuple(images), np.array([s.time for s in states]), pixel)
    return sequence, truths, discs


def _shifted(c: cs.Contacts, shift: np.ndarray) -> cs.Contacts:
    return cs.Contacts(c.particle_a, c.particle_b, c.centroid_a + shift, c.centroid_b + shift, c.point + shift, c.force)


def grain_to_disc(grain_centroids: np.ndarray, disc_centres: np.ndarray) -> np.ndarray:
    """The disc each grain of the reference labels is (nearest centre)."""
    return cKDTree(disc_centres).query(grain_centroids)[1]


def _keyed(c: cs.Contacts, ids: np.ndarray | None, walls_at: np.ndarray) -> dict:
    """Contacts by (a, b) with a < b (force on a by b), walls as (a, -1 - side)."""
    out = {}
    for k in range(c.size):
        a = int(c.particle_a[k] if ids is None else ids[c.particle_a[k]])
        if c.particle_b[k] >= 0:
            b = int(c.particle_b[k] if ids is None else ids[c.particle_b[k]])
            out[(a, b) if a < b else (b, a)] = c.force[k] if a < b else -c.force[k]
        else:
            side = int(np.argmin(np.abs(np.array([c.point[k, 0], c.point[k, 0], c.point[k, 1], c.point[k, 1]]) - walls_at)))
            out[(a, -1 - side)] = c.force[k]
    return out


def _force_error(contacts: cs.Contacts, box: np.ndarray, truth: Truth, disc_of_grain: np.ndarray):
    """(norm of the force error over the norm of the true forces, contacts missed, spurious)."""
    found = _keyed(contacts, disc_of_grain, box)
    true = _keyed(truth.contacts, None, truth.walls)
    zero = np.zeros(2)
    diff = np.array([found.get(k, zero) - true.get(k, zero) for k in set(found) | set(true)]).reshape(-1, 2)
    reference_norm = float(np.linalg.norm(np.array(list(true.values())).reshape(-1, 2)))
    relative = float(np.linalg.norm(diff) / reference_norm) if reference_norm > 0 else None
    return relative, len(true), len(set(true) - set(found)), len(set(found) - set(true))


def errors(measured: ImageMeasurement, truth: Truth, disc_of_grain: np.ndarray, applied_stress: float,
           from_true_strains: ImageMeasurement | None = None) -> dict:
    """One image's errors: strain (over the grains followed), contacts, forces, sigma'; with
    ``from_true_strains`` (GEM re-run on the true strains over the same network) also its force
    and sigma' errors, GEM's own share."""
    ok = measured.motions.ok
    strain_error = measured.motions.strain[ok] - truth.strains[disc_of_grain[ok]]
    force_error, true_count, missed, spurious = _force_error(measured.contacts, measured.box, truth, disc_of_grain)
    sigma_error = lambda m: float(abs(m.effective_stress[1, 1] - truth.effective_stress[1, 1]) / applied_stress)  # noqa: E731
    row = {
        "strain_rms_error": float(np.sqrt(np.mean(strain_error**2))),
        "strain_rms": float(np.sqrt(np.mean(truth.strains**2))),
        "grains_failed": int(np.sum(~ok)),
        "contacts_true": true_count,
        "contacts_missed": missed,
        "contacts_spurious": spurious,
        "force_relative_error": force_error,
        "effective_stress_yy_Pa": float(-measured.effective_stress[1, 1]),
        "true_effective_stress_yy_Pa": float(-truth.effective_stress[1, 1]),
        "effective_stress_error": sigma_error(measured),
    }
    if from_true_strains is not None:
        row["force_relative_error_true_strains"] = _force_error(from_true_strains.contacts, from_true_strains.box, truth, disc_of_grain)[0]
        row["effective_stress_error_true_strains"] = sigma_error(from_true_strains)
    return row


def with_true_strains(measured: ImageMeasurement, truth: Truth, grains, disc_of_grain: np.ndarray, settings) -> ImageMeasurement:
    """GEM and Eq. 16 again on the same image's network, with the true strains."""
    contacts, _, box, sigma, sigma_std, result = forces_and_stress(grains, measured.motions, settings,
                                                                    strains=truth.strains[disc_of_grain])
    return ImageMeasurement(measured.time, measured.motions, contacts, None, box, sigma, sigma_std,
                            result.regularization, result.residual)
