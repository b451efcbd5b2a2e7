"""The plane-strain compression specimen of seed 000 Section 5 as a peridynamic body, built
from named arguments (the ``pd-compression`` scenario and a Python script alike).

A specimen ``width x height`` (x, y) and ``thickness`` (z); in 3-D the cloud has points through
the thickness and ``u_z = 0`` everywhere (plane strain), in 2-D it is a plane-strain cloud with
that thickness. Fictitious layers two horizons thick above and below the specimen carry the
platens (seed 000 end of Sec. 2.3; two horizons, so that the layer points bonded to the specimen
have complete families and the uniform initial stress crosses the interface without spurious
surface forces): the bottom one is fixed, the top one moves down by the load [m];
``platens = "rough"`` also fixes their x displacement, ``"smooth"`` leaves it free (one point
pinned). The confining pressure acts on the lateral faces as the peridynamic force of the
uniform initial total stress, so the initial state is in exact equilibrium.

Stress positive in tension; pressures (confining, pore) positive in compression.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..geometry.cloud import grid_from_counts
from ..geometry.families import bonds_per_lattice_point, build_families
from ..materials.law import Law
from ..materials.tensors import IDENTITY
from .bond_associated import Formulation, correspondence_model
from .flow import FlowSolver, flow_body_beyond, hold_ghosts_of_held, mirror_ghosts, over_body
from .model import CorrespondenceModel, pore_shift, stress_fields
from .solvers import Problem

Face = Literal["top", "bottom", "left", "right"]


@dataclass
class Specimen:
    model: CorrespondenceModel
    problem: Problem
    top: np.ndarray  # mask of the top platen layer
    inside: np.ndarray  # mask of the specimen proper
    state0: np.ndarray  # initial material state, in the model's layout (per point, or per bonded pair)
    specific_volume: float  # initial v_0 [-]
    area: float  # platen area [m^2]
    height: float  # [m]
    width: float  # [m]
    spacing: float  # grid spacing along x [m]

    def platen_stress(self, force: np.ndarray) -> float:
        """Compressive stress on the top platen [Pa] from the force density of a solve."""
        return self.platen_force(force) / self.area

    def platen_force(self, force: np.ndarray) -> float:
        """Compressive force on the top platen [N]."""
        return float(-self.problem.reaction(force, self.top)[1])

    def midplane(self) -> np.ndarray:
        """The points of the middle z plane (all points in 2-D)."""
        pos = self.model.cloud.positions
        if self.model.dim == 2:
            return np.ones(len(pos), dtype=bool)
        z = np.unique(pos[:, 2])
        return np.isclose(pos[:, 2], z[len(z) // 2])

    def points3(self) -> np.ndarray:
        """Reference positions as 3-D points (ParaView's 'Warp by vector' applies the displacement)."""
        pos = self.model.cloud.positions
        return np.column_stack([pos, np.zeros(len(pos))]) if pos.shape[1] == 2 else pos

    def faces(self) -> dict[str, np.ndarray]:
        """Masks of the faces' points: top/bottom are the platen layers, left/right the outermost
        column of specimen points."""
        pos, dx = self.model.cloud.positions, self.spacing
        return {
            "top": ~self.inside & (pos[:, 1] > 0.5 * self.height),
            "bottom": ~self.inside & (pos[:, 1] < 0.5 * self.height),
            "left": self.inside & (pos[:, 0] < 0.5 * dx + 1e-9),
            "right": self.inside & (pos[:, 0] > self.width - 0.5 * dx - 1e-9),
        }

    def fields(self, u: np.ndarray, stress: np.ndarray, state: np.ndarray, deformation_gradient: np.ndarray) -> dict[str, np.ndarray]:
        """Point data in the papers' names (compression positive for pressures and volumetric strains)."""
        law = self.model.law
        state = self.model.point_state(state)
        ev = np.trace(deformation_gradient, axis1=1, axis2=2) - self.model.dim  # volumetric strain since the reference
        fields = stress_fields(law, u, stress, state)
        fields["specific_volume"] = self.specific_volume * (1.0 + ev)
        fields["plastic_volumetric_strain"] = -law.plastic_strain(state)[:, :3].sum(axis=1)
        if law.reports("effective_preconsolidation_pressure"):
            fields["effective_preconsolidation_pressure_Pa"] = law.report(state, "effective_preconsolidation_pressure")
        return fields

    def drained_flow(self, drained_faces, conductivity: float, storage: float, drained_pressure: float,
                     bond_fraction: float = 0.3) -> FlowSolver:
        """Darcy flow through the specimen with ``drained_faces`` at ``drained_pressure`` [Pa] and
        no flux elsewhere; ``conductivity`` k / mu [m^2/(Pa s)], ``storage`` [1/Pa]. A drained
        platen holds its layer's points (two horizons thick: the specimen's points next to it keep
        complete families). A drained lateral face, free for the skeleton, is the plane x = 0 or
        x = width held by anti-mirror ghosts of a flow body that reaches beyond it
        (:func:`~poromech.peridynamics.flow.flow_body_beyond`; the skeleton never sees them):
        holding the face's own points instead leaves their neighbours' flow families cut by the
        face, and a fast load oscillates there from point to point."""
        n = self.model.size
        faces = self.faces()
        fixed = np.zeros(n, bool)
        for face in drained_faces:
            if face in ("top", "bottom"):
                fixed |= faces[face]
        planes = [(0, 0.0 if face == "left" else self.width) for face in ("left", "right") if face in drained_faces]
        if not planes:
            return FlowSolver(self.model, np.full(n, conductivity), np.full(n, storage), fixed, drained_pressure,
                              bond_fraction=bond_fraction)
        body = flow_body_beyond(self.model, planes)
        size = body.size
        ghosts, partners, signs = mirror_ghosts(body.cloud.positions, over_body(np.ones(n, bool), body),
                                                [(axis, at, -1) for axis, at in planes], self.spacing)
        # the images of a drained platen's points hold its pressure too
        fixed, ghosts, partners, signs = hold_ghosts_of_held(over_body(fixed, body), ghosts, partners, signs)
        offsets = 2.0 * drained_pressure * np.ones(ghosts.size) if drained_pressure != 0.0 else None
        return FlowSolver(body, np.full(size, conductivity), np.full(size, storage), fixed, drained_pressure, ghosts,
                          partners, signs, bond_fraction, offsets)


def _specimen_grid(width: float, height: float, thickness: float, spacing: float, horizon: float, dimension: int):
    """(lower corner, cell sizes, cell counts, platen layers) of the specimen's grid, the platen
    layers (two horizons thick) included."""
    nx = max(int(round(width / spacing)), 1)
    ny = max(int(round(height / spacing)), 1)
    hx, hy = width / nx, height / ny
    layers = int(math.ceil(2.0 * horizon / hy - 1e-9))
    sizes, counts, lower = [hx, hy], [nx, ny + 2 * layers], [0.0, -layers * hy]
    if dimension == 3:
        nz = max(int(round(thickness / spacing)), 1)
        sizes.append(thickness / nz)
        counts.append(nz)
        lower.append(0.0)
    return lower, sizes, counts, layers


def compression_specimen_size(width: float, height: float, thickness: float, spacing: float, horizon: float,
                              dimension: int = 3) -> tuple[int, int]:
    """(points, an upper bound of the bonds) of :func:`compression_specimen` with these sizes,
    counted without building anything (for memory estimates)."""
    _, sizes, counts, _ = _specimen_grid(width, height, thickness, spacing, horizon, dimension)
    points = math.prod(counts)
    return points, points * bonds_per_lattice_point(horizon / min(sizes), dimension)


def compression_specimen(*, width: float, height: float, thickness: float, spacing: float, horizon: float,
                         law: Law, confining_pressure: float, specific_volume: float, dimension: Literal[2, 3] = 3,
                         platens: Literal["rough", "smooth"] = "rough", initial_strain: np.ndarray | None = None,
                         initial_state: np.ndarray | None = None,
                         suction: float = 0.0, saturation: float = 1.0, biot: float = 1.0,
                         stabilization: float = 0.1, influence: str = "constant",
                         weak_disc: tuple[tuple[float, float], float, float] | None = None,
                         formulation: Formulation = "point") -> Specimen:
    """The specimen (sizes [m]) of ``law`` (constant elasticity: its P-wave modulus scales the
    stabilisation) at the isotropic net stress ``confining_pressure`` [Pa] and a constant
    ``suction`` [Pa] with passive air (the pore shift ``-B S_r s``). ``initial_strain`` (6,)
    Mandel is the elastic strain that carries the initial effective stress (default: that of the
    law's constant elasticity), ``initial_state`` the law's state there (default
    ``law.initial_state``); ``weak_disc``
    ``((x, y), radius, factor)`` scales the preconsolidation pressure inside a disc.
    ``formulation = "bond-associated"`` evaluates the law on the bonds
    (:mod:`~poromech.peridynamics.bond_associated`; no penalty, ``stabilization`` unused)."""
    if not 0 < spacing < horizon <= 0.5 * min(width, height):
        raise ValueError(f"need 0 < spacing ({spacing:g} m) < horizon ({horizon:g} m) <= half the specimen's smaller side")
    if confining_pressure < 0 or not law.has_constant_elasticity:
        raise ValueError("need a non-negative confining pressure and a law with constant elasticity")
    d = dimension
    lower, sizes, counts, _ = _specimen_grid(width, height, thickness, spacing, horizon, d)
    hx = sizes[0]
    cloud = grid_from_counts(lower, sizes, counts, thickness=thickness if d == 2 else None)
    y = cloud.positions[:, 1]
    bottom = y < 0.0
    top = y > height
    inside = ~(bottom | top)

    state0 = np.tile(law.initial_state if initial_state is None else initial_state, (cloud.size, 1))
    if weak_disc is not None and "preconsolidation_pressure" in law.state_names:
        (cx, cy), radius, factor = weak_disc
        weak = np.hypot(cloud.positions[:, 0] - cx, cloud.positions[:, 1] - cy) <= radius
        state0[weak, law.state_index("preconsolidation_pressure")] *= factor
        if law.rederive is not None:
            rows = state0[weak]
            law.rederive(law.params, rows)
            state0[weak] = rows
    if initial_strain is None:  # isotropic, elastic: each normal strain p'/(3K), p' = -(confining + B S_r s)
        initial_strain = -(confining_pressure + biot * saturation * suction) / (3.0 * law.bulk_modulus) * IDENTITY
    strain0 = np.tile(initial_strain, (cloud.size, 1))

    families = build_families(cloud, horizon)
    model = correspondence_model(cloud, families, law, law.p_wave_modulus, formulation, stabilization, influence, strain0)
    constrained = np.zeros((cloud.size, d), dtype=bool)
    constrained[bottom | top, 1] = True
    if platens == "rough":
        constrained[bottom | top, 0] = True
    else:  # pin one bottom point in x against rigid motion
        pin = np.nonzero(bottom)[0][np.argmin(np.abs(cloud.positions[bottom, 0] - 0.5 * width))]
        constrained[pin, 0] = True
    if d == 3:
        constrained[:, 2] = True
    rate = np.zeros((cloud.size, d))
    rate[top, 1] = -1.0  # load = platen displacement [m]
    total0 = -confining_pressure * IDENTITY  # total = net stress (passive air at p_a = 0)
    body = -model.force_of_uniform_stress(total0)
    body[constrained] = 0.0
    shift = np.full(cloud.size, pore_shift(-suction, 0.0, saturation, biot))  # passive air, p_w = -s
    problem = Problem(model, constrained, np.zeros((cloud.size, d)), rate, body, shift)
    return Specimen(model, problem, top, inside, model.material_state(state0), specific_volume, width * thickness, height,
                    width, hx)
