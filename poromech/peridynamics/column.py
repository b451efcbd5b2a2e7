"""A consolidation column as a peridynamic body (plane strain), built from named arguments.

A column ``width x height`` with ``y = 0`` the drained and fixed face (as in
:mod:`poromech.reference.terzaghi`); with ``drainage = "base-and-top"`` the top row of points
is also held at the drained pressure (two-sided drainage, H_dr = L/2, the drained plane half a
spacing below the top surface). Fictitious layers two horizons thick surround the column on the
sides and below it: mirror ghosts for the mechanics (lateral confinement, and a smooth base whose
mirror continues the linear displacement field exactly), mirror ghosts for the flow (no flux
through the sides; the drained pressure on the base plane by the anti-mirror). The top is a free
surface loaded by the total stress ``load_stress`` [Pa, compression positive] (as the
peridynamic force of that uniform stress) and is impermeable (a free surface has no bonds to
carry flux).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..geometry.cloud import grid_with_layers, grid_with_layers_size
from ..geometry.families import bonds_per_lattice_point, build_families
from ..materials.law import Law
from .flow import FlowSolver, mirror_ghosts
from .model import CorrespondenceModel
from .solvers import Problem


@dataclass
class Column:
    problem: Problem
    flow: FlowSolver
    inside: np.ndarray  # mask of the column proper
    top: np.ndarray  # mask of its top row of points
    modulus: float  # constrained (P-wave) modulus of the skeleton [Pa]
    conductivity: float = 0.0  # k / mu [m^2/(Pa s)]
    storage: float = 0.0  # [1/Pa]
    load_stress: float = 0.0  # [Pa, compression positive]

    def consolidation(self, biot: float = 1.0) -> tuple[float, float]:
        """(c_v [m^2/s], undrained excess p_0 [Pa]) of the saturated column."""
        from ..porous_media.consolidation import saturated_consolidation

        return saturated_consolidation(self.conductivity, self.storage, biot, self.modulus, self.load_stress)

    def column_pressure(self, value: float) -> np.ndarray:
        """``value`` [Pa] in the column, 0 in the fictitious layers (e.g. the undrained start)."""
        return np.where(self.inside, value, 0.0)

    @property
    def y(self) -> np.ndarray:
        return self.problem.model.cloud.positions[:, 1]

    def settlement(self, u: np.ndarray) -> float:
        """Settlement of the top row [m], positive downward."""
        return -float(np.mean(u[self.top, 1]))

    def settlement_change(self, old, new) -> np.ndarray:
        """The change of the top row's mean vertical displacement from state ``old`` to ``new``
        (states with ``u``): the smooth, global quantity that adaptive time steps monitor."""
        return np.atleast_1d(np.mean(new.u[self.top, 1] - old.u[self.top, 1]))


def _column_layers(horizon_factor: float) -> tuple[int, int, int, int]:
    """Fictitious layers (left, right, bottom, top) two horizons thick; none above the free top."""
    layers = int(math.ceil(2.0 * horizon_factor - 1e-9))
    return layers, layers, layers, 0


def consolidation_column_size(*, height: float, width: float, spacing: float, horizon_factor: float = 3.0) -> tuple[int, int]:
    """(points, an upper bound of the bonds) of :func:`consolidation_column`, counted without
    building anything (for memory estimates)."""
    points = grid_with_layers_size([width, height], spacing, _column_layers(horizon_factor))
    return points, points * bonds_per_lattice_point(horizon_factor, 2)


def consolidation_column(*, height: float, width: float, spacing: float, law: Law, load_stress: float,
                         conductivity: float, storage: float, horizon_factor: float = 3.0, thickness: float = 0.01,
                         drainage: Literal["base", "base-and-top"] = "base", drained_pressure: float = 0.0,
                         stabilization: float = 0.1, bond_fraction: float = 0.3) -> Column:
    """The column (sizes [m]) of ``law`` (constant elasticity) under ``load_stress`` [Pa] with
    the flow's ``conductivity`` k / mu [m^2/(Pa s)] and ``storage`` [1/Pa]; the drained faces
    hold ``drained_pressure`` [Pa] (0 saturated, -s_0 unsaturated)."""
    if not (spacing > 0 and horizon_factor > 1 and height > 0 and width > 0 and conductivity > 0 and storage >= 0):
        raise ValueError("need positive sizes, a horizon factor above 1, a positive conductivity and a non-negative storage")
    dx = spacing
    horizon = horizon_factor * dx
    cloud = grid_with_layers([width, height], dx, _column_layers(horizon_factor), thickness)
    modulus = law.p_wave_modulus
    model = CorrespondenceModel(cloud, build_families(cloud, horizon), law, modulus, stabilization)
    n, d = cloud.size, 2
    problem = Problem(model, np.zeros((n, d), bool), np.zeros((n, d)), np.zeros((n, d)), np.zeros((n, d)))
    problem.add_symmetry_plane(0, 0.0, side=-1)
    problem.add_symmetry_plane(0, width, side=+1)
    problem.add_symmetry_plane(1, 0.0, side=-1)
    problem.body_force = -model.force_of_uniform_stress(np.array([0.0, -load_stress, 0.0, 0.0, 0.0, 0.0]))
    x, y = cloud.positions.T
    inside = (x > 0) & (x < width) & (y > 0)
    ghosts, partners, signs = mirror_ghosts(cloud.positions, inside, [(0, 0.0, 1), (0, width, 1), (1, 0.0, -1)], dx)
    top = inside & (y > height - dx)
    held = np.zeros(n, bool)
    keep = np.ones(len(ghosts), bool)
    if drainage == "base-and-top":
        held = top.copy()
        keep = ~held[partners]  # lateral ghosts of held points are held too
        held[ghosts[~keep]] = True
    ghosts, partners, signs = ghosts[keep], partners[keep], signs[keep]
    offsets = np.where(signs < 0, 2.0 * drained_pressure, 0.0) if drained_pressure != 0.0 else None  # p on the base plane
    flow = FlowSolver(model, np.full(n, conductivity), np.full(n, storage), held, drained_pressure, ghosts, partners, signs,
                      bond_fraction, offsets)
    return Column(problem, flow, inside, top, modulus, conductivity, storage, load_stress)
