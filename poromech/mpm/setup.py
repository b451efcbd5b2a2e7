"""A :class:`~poromech.conditions.problem.ProblemDefinition` as a material point model, stepped
explicitly in chunks by :func:`problem_stepping`, with the time functions applied per chunk.

How each condition becomes MPM:

* the deformable bodies' points are the material points (give each body's cloud with
  ``points_per_cell`` points per cell and direction, e.g. ``box_grid`` at ``spacing /
  points_per_cell`` or ``VolumeMesh.particles``), each with its body's law and density
  (several laws run as one :class:`~poromech.materials.composite.CompositeLaw`; the stable
  step is that of the stiffest and lightest material).
* :class:`~poromech.conditions.problem.Displacement`: the grid nodes that the region holds when
  it is evaluated at the nodes' coordinates move at the rate of the displacement's time function
  (a fixed support holds them). Regions read from a mesh's groups do not apply to nodes.
* :class:`~poromech.conditions.problem.Traction`: a point force ``t A`` on the region's points,
  ``A = V / (spacing / points_per_cell)`` the share of the face each stands for.
* :class:`~poromech.conditions.problem.Gravity`: the model's gravity;
  :class:`~poromech.conditions.problem.Geostatic` with the K0 stress as the points' initial strain.
* :class:`~poromech.conditions.problem.Symmetry`: ``MPMModel.symmetry_plane``.
* :class:`~poromech.conditions.problem.RigidPlate`: a rigid body is a plate
  (``MPMModel.add_plate``) at the face of the body's box that faces the ground, bounded across
  its axis by the box (a footing of finite width), rough, smooth or Coulomb; its displacement
  history sets its velocity per chunk. Under load control the plate moves as a rigid body
  under the force history (linear over each chunk) and the ground's reaction, damped as the
  grid is; its mass is its own plus that of the ground beneath it to a depth of its width
  (:func:`plate_mass`): the explicit step stays stable with it, and its inertia is small
  against the load when the load changes slowly against the ground's period under the plate.
  A plate that has moved more than its width has plunged: the stepping stops there
  (:class:`Plunged`), the limit load of the ground.

Units SI; stress positive in tension.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..conditions.problem import (Displacement, Geostatic, Gravity, ProblemDefinition, RigidPlate, Symmetry, Traction,
                                  geostatic_strain)
from ..errors import SolverError
from ..geometry.cloud import PointCloud
from ..geometry.regions import Body, MeshGroup
from . import kernels as K
from .grid import Grid
from .solver import MPMModel


@dataclass
class MPMSetup:
    """The model, its plates (condition, index into the reactions, the displacement's sign along
    the axis at the plate's start) and the time-dependent node and point conditions."""

    definition: ProblemDefinition
    model: MPMModel
    plates: list[tuple[RigidPlate, int, float]] = field(default_factory=list)
    _nodes: list[tuple[np.ndarray, int, object]] = field(default_factory=list, repr=False)
    _tractions: list[tuple[np.ndarray, np.ndarray, Traction]] = field(default_factory=list, repr=False)

    def apply(self, t0: float, t1: float) -> None:
        """The conditions over the chunk [t0, t1] [s]: node and plate velocities from the
        displacement histories' mean rates, point forces at the chunk's middle."""
        model, span = self.model, max(t1 - t0, 1e-300)
        for mask, axis, f in self._nodes:
            model.fix(mask, axis, ("solid",), (float(f(t1)) - float(f(t0))) / span)
        for plate, index, _ in self.plates:
            if plate.load_controlled:
                model.load_plate(index, float(plate.force(t0)), (float(plate.force(t1)) - float(plate.force(t0))) / span)
            else:
                model.plates[index, K.PL_TARGET_VELOCITY] = (float(plate.displacement(t1)) - float(plate.displacement(t0))) / span
        if self._tractions:
            model.solid.external_force[...] = 0.0
            for mask, area, traction in self._tractions:
                t = traction.at(0.5 * (t0 + t1), 3)
                model.solid.external_force[mask] += area[:, None] * t[None, :]

    def plate_displacement(self, index: int) -> float:
        """The plate's displacement along its axis since the start [m]."""
        plate, q, start = self.plates[index]
        return float(self.model.plates[q, K.PL_POSITION]) - start


def assemble(definition: ProblemDefinition, spacing: float, points_per_cell: int = 2, padding: int = 2,
             shape: str = "gimp", damping: float = 0.0) -> MPMSetup:
    """The material point model of ``definition`` on a grid of ``spacing`` [m] covering the
    bodies (rigid ones included) with ``padding`` cells; ``damping`` is Cundall's local damping
    for quasi-static problems."""
    law, states = definition.point_law(deformable_only=True)
    density = definition.point_density(deformable_only=True)
    points = definition.joined_cloud(deformable_only=True)
    everything = np.concatenate([b.body.cloud.positions for b in definition.bodies])
    half = 0.5 * np.array([b.body.cloud.spacing for b in definition.bodies for _ in range(b.body.cloud.size)])[:, None]
    grid = Grid.covering(np.min(everything - half, axis=0), np.max(everything + half, axis=0), spacing, padding)
    model = MPMModel(grid, law, points.positions, points.volumes, density=density, shape=shape,
                     points_per_cell=points_per_cell, damping=damping, initial_state=states)
    setup = MPMSetup(definition, model)
    node_body = Body(PointCloud(model.coords[:, : grid.dim], np.ones(grid.node_count), spacing,
                                points.thickness), "grid nodes")
    for cond in definition.of_type(Displacement):
        region = definition.regions[cond.region]
        if isinstance(region, MeshGroup):
            raise ValueError(f"region {cond.region!r} is a mesh group: the material point method prescribes displacements "
                             "on grid nodes, which need a geometric region (a box, a plane, a half-space)")
        nodes = region.mask(node_body)
        if not nodes.any():
            raise ValueError(f"region {cond.region!r} holds no grid node")
        for axis, f in cond.components.items():
            model.fix(nodes, axis, ("solid",))
            setup._nodes.append((nodes, axis, f))
    deformable = definition.deformable_mask()
    particle = spacing / points_per_cell
    for traction in definition.of_type(Traction):
        mask = definition.masks(traction.region)[deformable]
        setup._tractions.append((mask, points.volumes[mask] / (particle * (points.thickness or 1.0) if grid.dim == 2
                                                                 else particle), traction))
    for gravity in definition.of_type(Gravity) + definition.of_type(Geostatic):
        g = np.zeros(3)
        g[: len(gravity.acceleration)] = gravity.acceleration
        model.gravity = tuple(g)
    for geostatic in definition.of_type(Geostatic):
        model.set_initial_strain(geostatic_strain(geostatic, law, points.positions, density, states))
    for plane in definition.of_type(Symmetry):
        model.symmetry_plane(plane.axis, plane.coordinate, side=-plane.side)
    ground = np.mean(points.positions, axis=0)
    for plate in definition.of_type(RigidPlate):
        low, high = definition.footprint(plate.body)
        above = float(np.mean(everything[definition.body_mask(plate.body), plate.axis])) > ground[plate.axis]
        position = float(low[plate.axis] if above else high[plate.axis])
        index = model.add_plate(plate.axis, position, 0.0, side=-1 if above else +1,
                                friction=plate.coulomb_coefficient, lower=low, upper=high,
                                mass=plate_mass(definition, plate) if plate.load_controlled else 0.0)
        setup.plates.append((plate, index, position))
    setup.apply(0.0, 0.0)
    return setup


def plate_mass(definition: ProblemDefinition, plate: RigidPlate) -> float:
    """The mass [kg] a load-controlled plate moves with: its own (its body's density times its
    volume) and the ground's beneath it to a depth of its width (the mean density of the
    deformable points; per the plane-strain thickness in 2-D)."""
    low, high = definition.footprint(plate.body)
    across = [float(high[a] - low[a]) for a in range(definition.dim) if a != plate.axis]
    body = next(b for b in definition.bodies if b.name == plate.body)
    ground = float(np.mean(definition.point_density(deformable_only=True)))
    thickness = definition.joined_cloud().thickness if definition.dim == 2 else 1.0
    return body.density * float(body.body.cloud.volumes.sum()) + ground * float(np.prod(across)) * min(across) * thickness


class Plunged(SolverError):
    """A load-controlled plate moved more than its width: the ground carries no more."""


def problem_stepping(setup: MPMSetup, dt: float, duration: float, records: int):
    """The explicit stepping of ``setup`` to ``duration`` [s] with ``records`` stops, the
    conditions applied per chunk (an integrator of :mod:`poromech.stepping`)."""
    from ..stepping.chunks import ExplicitChunks

    model = setup.model
    total = int(np.ceil(duration / dt - 1e-9))
    per_record = max(total // records, 1)

    def chunk(state) -> int:
        return per_record if state.stop < records - 1 else max(total - state.steps, 0)

    widths = {plate.body: min(float(h - lo) for a, (lo, h) in enumerate(zip(*setup.definition.footprint(plate.body)))
                              if a != plate.axis) for plate, _, _ in setup.plates}

    def advance(n: int):
        setup.apply(model.time, model.time + n * dt)
        report = model.advance(n, dt)
        for k, (plate, _, _) in enumerate(setup.plates):
            moved = abs(setup.plate_displacement(k))
            if plate.load_controlled and moved > widths[plate.body]:
                raise Plunged(f"the load-controlled plate {plate.body!r} plunged at t = {model.time:.6g} s: it moved "
                              f"{moved:.4g} m, more than its width {widths[plate.body]:.4g} m, under "
                              f"{abs(float(plate.force(model.time))):.6g} N")
        return report.steps, report

    return ExplicitChunks(advance, chunk, records, model.checkpoint_arrays, model.restore)
