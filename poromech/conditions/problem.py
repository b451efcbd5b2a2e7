"""A boundary-value problem independent of the discretisation: bodies, named regions, and the
conditions on them, with their time functions. The peridynamic and the material point solvers
each turn it into their own problem (:func:`poromech.peridynamics.setup.assemble`,
:func:`poromech.mpm.setup.assemble`).

Units SI; stress and traction positive in tension; forces [N] per the plane-strain thickness in
2-D. Components are indexed by axis (0 = x, 1 = y, 2 = z).

The conditions:

* :class:`Displacement`: prescribed displacement components of a region's points [m] against
  time (a fixed support is a displacement of zero).
* :class:`Traction`: a traction vector [Pa] on a face (its outward ``normal``) against time;
  :func:`pressure` is the traction ``-p n``.
* :class:`Gravity`: a body force ``rho g`` on every deformable body [m/s^2].
* :class:`Geostatic`: gravity with the initial stress in equilibrium with it (K0).
* :class:`Symmetry`: a mirror plane ``x[axis] = coordinate``, the material on side ``side``.
* :class:`RigidPlate`: a rigid body (a footing, a platen) moved along ``axis`` under displacement
  control (``displacement(t)`` [m]) or load control (``force(t)`` [N], the force it exerts on
  the ground along ``+axis``), rough (no slip) or smooth (free to slip).
* the pore water's conditions (:mod:`poromech.conditions.flow`): a held pore pressure, a
  drained face and an inflow, with the problem's :class:`~poromech.conditions.flow.Seepage`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Sequence

import numpy as np
from scipy.spatial import cKDTree

from ..geometry.cloud import PointCloud
from ..geometry.regions import Body, Region
from ..materials.law import Law
from .flow import Drained, FlowCondition, Flux, PorePressure, Seepage
from .time_functions import TimeFunction, time_function


@dataclass(frozen=True)
class ProblemBody:
    """A body of the problem: its points, its law and density [kg/m^3]; a ``rigid`` body moves
    as a whole (a plate or a footing) and needs no law."""

    body: Body
    law: Law | None = None
    density: float = 0.0
    rigid: bool = False

    def __post_init__(self) -> None:
        if not self.rigid and self.law is None:
            raise ValueError(f"body {self.body.name!r} is deformable and needs a law")
        if not self.density >= 0:
            raise ValueError(f"body {self.body.name!r}: density must be non-negative, got {self.density!r}")

    @property
    def name(self) -> str:
        """The body's name."""
        return self.body.name


@dataclass(frozen=True)
class Displacement:
    """Prescribed displacement components [m] of the region's points: ``components`` maps an axis
    to its time function."""

    region: str
    components: dict[int, TimeFunction]

    def __post_init__(self) -> None:
        if not self.components:
            raise ValueError(f"the displacement on {self.region!r} prescribes no component")
        object.__setattr__(self, "components", {int(a): time_function(f) for a, f in self.components.items()})


@dataclass(frozen=True)
class Traction:
    """A traction [Pa] (``components`` per axis, tension-positive frame) on the face of the region
    whose outward normal is ``normal``."""

    region: str
    normal: tuple[float, ...]
    components: dict[int, TimeFunction]

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=float)
        if not (n.ndim == 1 and n.size in (2, 3) and np.linalg.norm(n) > 0):
            raise ValueError(f"the traction on {self.region!r} needs a non-zero normal with 2 or 3 components")
        object.__setattr__(self, "normal", tuple(n / np.linalg.norm(n)))
        object.__setattr__(self, "components", {int(a): time_function(f) for a, f in self.components.items()})

    def at(self, t: float, dim: int) -> np.ndarray:
        """The traction vector at time ``t`` [Pa]."""
        out = np.zeros(dim)
        for axis, f in self.components.items():
            out[axis] = float(f(t))
        return out


def pressure(region: str, normal, value) -> Traction:
    """A pressure ``value`` [Pa, compression positive] (a number or a time function) on a face:
    the traction ``-p n``."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    p = time_function(value)
    return Traction(region, tuple(n), {a: _Scaled(p, -float(n[a])) for a in range(n.size) if n[a] != 0.0})


@dataclass(frozen=True)
class _Scaled(TimeFunction):
    """``factor * f(t)``."""

    function: TimeFunction
    factor: float

    def __call__(self, t):
        return self.factor * self.function(t)


@dataclass(frozen=True)
class Gravity:
    """The gravitational acceleration [m/s^2] acting on every deformable body (``rho g``)."""

    acceleration: tuple[float, ...]


@dataclass(frozen=True)
class Geostatic:
    """Gravity ``acceleration`` [m/s^2] with the geostatic initial stress in equilibrium with it:
    under the ground surface ``x[axis] = surface`` [m] the vertical stress
    ``sigma_v = -rho |g| (surface - x[axis])`` and the horizontal ones ``K0 sigma_v`` (tension
    positive; weightless rigid bodies). The ground's lateral faces need rollers or symmetry
    planes, which hold its horizontal stress."""

    acceleration: tuple[float, ...]
    surface: float
    k0: float

    def __post_init__(self) -> None:
        g = np.asarray(self.acceleration, dtype=float)
        if np.count_nonzero(g) != 1 or not np.all(g <= 0):
            raise ValueError(f"a geostatic state needs gravity along one axis, downwards (e.g. [0, -9.81]), got {list(g)}")
        if not self.k0 > 0:
            raise ValueError(f"K0 must be positive, got {self.k0!r}")

    @property
    def axis(self) -> int:
        """The vertical axis (that of gravity)."""
        return int(np.flatnonzero(np.asarray(self.acceleration))[0])

    def stress(self, positions: np.ndarray, density: np.ndarray) -> np.ndarray:
        """The geostatic stress (N, 6) Mandel [Pa] at ``positions`` of bodies of ``density`` (N,)."""
        axis = self.axis
        depth = np.maximum(self.surface - positions[:, axis], 0.0)
        vertical = -density * abs(float(self.acceleration[axis])) * depth
        out = np.zeros((positions.shape[0], 6))
        out[:, :3] = (self.k0 * vertical)[:, None]
        out[:, axis] = vertical
        return out


@dataclass(frozen=True)
class Symmetry:
    """A mirror plane ``x[axis] = coordinate`` [m], the material on side ``side`` (+1 above it)."""

    axis: int
    coordinate: float
    side: int = +1

    def __post_init__(self) -> None:
        if self.side not in (-1, 1):
            raise ValueError(f"a symmetry plane's side is +1 or -1, got {self.side!r}")


@dataclass(frozen=True)
class RigidPlate:
    """The rigid body ``body`` moved along ``axis`` by ``displacement(t)`` [m] or, under load
    control, so that the force it exerts on the rest along ``+axis`` is ``force(t)`` [N].
    ``friction``: ``"rough"`` (no slip), ``"smooth"`` (free slip) or a Coulomb coefficient
    mu >= 0 (slip where the tangential force would exceed mu times the normal one; the
    material point method only)."""

    body: str
    axis: int
    displacement: TimeFunction | None = None
    force: TimeFunction | None = None
    friction: Literal["rough", "smooth"] | float = "rough"

    def __post_init__(self) -> None:
        if (self.displacement is None) == (self.force is None):
            raise ValueError(f"the plate {self.body!r} takes a displacement or a force history, exactly one")
        if isinstance(self.friction, str):
            if self.friction not in ("rough", "smooth"):
                raise ValueError(f"a plate is 'rough', 'smooth' or a Coulomb coefficient, got {self.friction!r}")
        elif not float(self.friction) >= 0.0:
            raise ValueError(f"a plate's Coulomb coefficient must be non-negative, got {self.friction!r}")
        for name in ("displacement", "force"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, time_function(getattr(self, name)))

    @property
    def load_controlled(self) -> bool:
        """Whether the plate follows a force history."""
        return self.force is not None

    @property
    def coulomb_coefficient(self) -> float:
        """mu of the friction: inf when rough, 0 when smooth."""
        if self.friction == "rough":
            return np.inf
        return 0.0 if self.friction == "smooth" else float(self.friction)


Condition = Displacement | Traction | Gravity | Geostatic | Symmetry | RigidPlate | FlowCondition


@dataclass(frozen=True)
class ProblemDefinition:
    """Bodies, named regions and conditions; :meth:`masks` evaluates every region on every body.
    With ``seepage`` the pore water flows and loads the skeleton (Biot), under the flow
    conditions of :mod:`poromech.conditions.flow`."""

    bodies: Sequence[ProblemBody]
    regions: dict[str, Region]
    conditions: Sequence[Condition]
    reactions: Sequence[str] = field(default_factory=tuple)  # regions whose support reactions are recorded
    seepage: Seepage | None = None

    def __post_init__(self) -> None:
        names = [b.name for b in self.bodies]
        if not names:
            raise ValueError("a problem needs at least one body")
        if len(set(names)) != len(names):
            raise ValueError(f"body names must be unique, got {names}")
        if all(b.rigid for b in self.bodies):
            raise ValueError("a problem needs a deformable body")
        dims = {b.body.cloud.dim for b in self.bodies}
        if len(dims) != 1:
            raise ValueError("every body of a problem has the same dimension")
        rigid = {b.name for b in self.bodies if b.rigid}
        for c in self.conditions:
            if isinstance(c, (PorePressure, Drained, Flux)) and self.seepage is None:
                raise ValueError(f"a {type(c).__name__} condition acts on the pore water: give the problem its seepage")
            if isinstance(c, (Displacement, Traction, PorePressure, Flux)) and c.region not in self.regions:
                raise ValueError(f"a {type(c).__name__.lower()} refers to region {c.region!r}, which is not defined "
                                 f"(regions: {', '.join(sorted(self.regions)) or 'none'})")
            if isinstance(c, RigidPlate) and c.body not in rigid:
                raise ValueError(f"the plate refers to body {c.body!r}, which is not a rigid body "
                                 f"(rigid bodies: {', '.join(sorted(rigid)) or 'none'})")
            for axis in _axes_of(c):
                if not 0 <= axis < self.dim:
                    raise ValueError(f"axis {axis} is outside a {self.dim}-D problem")
        for name in self.reactions:
            if name not in self.regions:
                raise ValueError(f"reactions are asked on region {name!r}, which is not defined")
        if sum(isinstance(c, RigidPlate) and c.load_controlled for c in self.conditions) > 1:
            raise ValueError("at most one plate may be load-controlled")
        if sum(isinstance(c, (Gravity, Geostatic)) for c in self.conditions) > 1:
            raise ValueError("give gravity once: a gravity or a geostatic condition (which includes gravity)")

    @property
    def dim(self) -> int:
        """The problem's dimension (2: plane strain, 3)."""
        return self.bodies[0].body.cloud.dim

    def of_type(self, kind) -> list:
        """The conditions of one type."""
        return [c for c in self.conditions if isinstance(c, kind)]

    def masks(self, name: str) -> np.ndarray:
        """The region ``name`` over the points of all bodies, in body order (an empty region is an
        error naming it)."""
        region = self.regions[name]
        mask = np.concatenate([region.mask(b.body) for b in self.bodies])
        if not mask.any():
            raise ValueError(f"region {name!r} holds no point of any body")
        return mask

    def body_mask(self, name: str) -> np.ndarray:
        """The points of the body ``name`` over all bodies' points."""
        return np.concatenate([np.full(b.body.cloud.size, b.name == name) for b in self.bodies])

    def deformable_mask(self) -> np.ndarray:
        """The points of the deformable bodies over all bodies' points."""
        return np.concatenate([np.full(b.body.cloud.size, not b.rigid) for b in self.bodies])

    def joined_cloud(self, deformable_only: bool = False) -> PointCloud:
        """The bodies' clouds (or the deformable ones') as one, in body order; its spacing the
        coarsest of theirs."""
        clouds = [b.body.cloud for b in self.bodies if not (deformable_only and b.rigid)]
        if len({c.thickness for c in clouds}) != 1:
            raise ValueError("the bodies of a plane-strain problem need the same thickness")
        return PointCloud(np.concatenate([c.positions for c in clouds]), np.concatenate([c.volumes for c in clouds]),
                          max(c.spacing for c in clouds), clouds[0].thickness)

    def footprint(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The lowest and highest corners [m] of the box that body ``name``'s points fill (half a
        spacing beyond the outermost points): a plate's extent."""
        cloud = next(b.body.cloud for b in self.bodies if b.name == name)
        return cloud.positions.min(axis=0) - 0.5 * cloud.spacing, cloud.positions.max(axis=0) + 0.5 * cloud.spacing

    def point_law(self, deformable_only: bool = False) -> tuple[Law, np.ndarray]:
        """The law of the bodies' points (or of the deformable bodies' only) and each point's
        initial state, in body order: the deformable bodies' one law, or a
        :class:`~poromech.materials.composite.CompositeLaw` of their laws where they differ.
        A rigid body's points take the law of the deformable body nearest to them (the
        peridynamic plate stands in for the ground it presses on)."""
        from ..materials.composite import composite

        deformable = [b for b in self.bodies if not b.rigid]
        laws: list[Law] = []
        for b in deformable:
            if not any(_same_law(b.law, law) for law in laws):
                laws.append(b.law)
        material_of = {b.name: next(k for k, law in enumerate(laws) if _same_law(b.law, law)) for b in deformable}
        if not deformable_only:
            for b in self.bodies:
                if b.rigid:
                    distance = [cKDTree(d.body.cloud.positions).query(b.body.cloud.positions)[0].min() for d in deformable]
                    material_of[b.name] = material_of[deformable[int(np.argmin(distance))].name]
        material = np.concatenate([np.full(b.body.cloud.size, material_of[b.name]) for b in self.bodies
                                   if not (deformable_only and b.rigid)])
        if len(laws) == 1:
            return laws[0], np.tile(laws[0].initial_state, (material.size, 1))
        law = composite(laws)
        return law, law.initial_states(material)

    def point_density(self, deformable_only: bool = False) -> np.ndarray:
        """Each point's density [kg/m^3] in body order (rigid bodies weightless)."""
        return np.concatenate([np.full(b.body.cloud.size, 0.0 if b.rigid else b.density) for b in self.bodies
                               if not (deformable_only and b.rigid)])


def _same_law(a: Law, b: Law) -> bool:
    return a.name == b.name and np.array_equal(a.params, b.params)


def geostatic_strain(geostatic: Geostatic, law: Law, positions: np.ndarray, density: np.ndarray,
                     states: np.ndarray | None = None) -> np.ndarray:
    """The elastic strain (N, 6) Mandel that carries the geostatic stress at ``positions`` in
    ``law`` (constant elasticity; a composite law takes the points' ``states`` to know their
    materials); a stress beyond the yield surface is refused with its depth."""
    from ..materials.batch import batch_update
    from ..materials.composite import CompositeLaw
    from ..materials.tensors import isotropic_elastic_matrix

    if isinstance(law, CompositeLaw):
        out = np.zeros((len(positions), 6))
        for part, rows, _ in law.split(states):
            out[rows] = geostatic_strain(geostatic, part, positions[rows], density[rows])
        return out
    if not law.has_constant_elasticity:
        raise ValueError(f"a geostatic state needs a law with constant elasticity ({law.name!r} has none)")
    stress = geostatic.stress(positions, density)
    strain = stress @ np.linalg.inv(isotropic_elastic_matrix(law.bulk_modulus, law.shear_modulus)).T
    n = strain.shape[0]
    out, status = np.zeros((n, 6)), np.zeros(n, np.int64)
    state = np.tile(law.initial_state, (n, 1))
    batch_update(law.update)(law.params, np.ascontiguousarray(strain), state, out, state.copy(), np.zeros((n, 6, 6)), status)
    if np.any(status > 0):
        deepest = float(np.max((geostatic.surface - positions[:, geostatic.axis])[status > 0]))
        raise ValueError(f"the geostatic stress with K0 = {geostatic.k0:g} lies beyond the yield surface of {law.name!r} "
                         f"(down to {deepest:.4g} m below the surface): choose K0 inside it")
    return strain


def _axes_of(condition) -> list[int]:
    if isinstance(condition, (Displacement, Traction)):
        return list(condition.components)
    if isinstance(condition, (Symmetry, RigidPlate, Drained)):
        return [condition.axis]
    return []
