"""Named regions of a body: the sets of its points that boundary and initial conditions, outputs
(probes, reaction sums) and material assignment refer to.

A region is a small frozen object whose :meth:`mask` takes a :class:`Body` and returns a
boolean array over its points: boxes, half-spaces, planes with a tolerance, the points within a
distance of a closed surface or polygon, a mesh's element or node group, and unions,
intersections and complements of these. Positions are the body's reference positions [m].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .cloud import PointCloud
from .mesh import MeshCloud, VolumeMesh
from .surfaces import ClosedPolygon, ClosedSurface

_SLACK = 1e-9  # in spacings: points on a region's boundary belong to it whatever the round-off


@dataclass(frozen=True)
class Body:
    """A body's points (a :class:`~poromech.geometry.cloud.PointCloud`) with, when it was made
    from a mesh, the element each point came from (for the mesh's groups)."""

    cloud: PointCloud
    name: str = "body"
    element: np.ndarray | None = None
    mesh: VolumeMesh | None = None

    @classmethod
    def from_mesh(cls, made: MeshCloud, name: str = "body") -> "Body":
        """The body of a cloud made from a mesh (:meth:`VolumeMesh.cloud`, ``particles``, ``grid_inside``)."""
        return cls(made.cloud, name, made.element, made.mesh)

    @property
    def positions(self) -> np.ndarray:
        """The reference positions (N, d) [m]."""
        return self.cloud.positions


class Region:
    """A set of a body's points; combine with ``|``, ``&`` and ``~``."""

    def mask(self, body: Body) -> np.ndarray:
        """Whether each of the body's points belongs to the region."""
        raise NotImplementedError

    def select(self, body: Body, name: str = "region") -> np.ndarray:
        """The indices of the region's points; an empty region is an error naming it."""
        found = np.flatnonzero(self.mask(body))
        if found.size == 0:
            raise ValueError(f"region {name!r} holds no point of body {body.name!r}")
        return found

    def __or__(self, other: "Region") -> "Region":
        return Union((self, other))

    def __and__(self, other: "Region") -> "Region":
        return Intersection((self, other))

    def __invert__(self) -> "Region":
        return Complement(self)


@dataclass(frozen=True)
class Everything(Region):
    """All the body's points."""

    def mask(self, body: Body) -> np.ndarray:
        """Every point."""
        return np.ones(body.cloud.size, dtype=bool)


@dataclass(frozen=True)
class Box(Region):
    """The points inside the closed box [lower, upper] [m]; +-inf leaves a side open."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def mask(self, body: Body) -> np.ndarray:
        """Points with lower <= x <= upper in every coordinate (to round-off)."""
        lower, upper = _vector(self.lower, body), _vector(self.upper, body)
        slack = _SLACK * body.cloud.spacing
        return np.all((body.positions >= lower - slack) & (body.positions <= upper + slack), axis=1)


@dataclass(frozen=True)
class HalfSpace(Region):
    """The points on the side of the plane through ``point`` that ``normal`` points away from:
    ``(x - point) . normal <= 0`` [m]."""

    point: tuple[float, ...]
    normal: tuple[float, ...]

    def mask(self, body: Body) -> np.ndarray:
        """Points with (x - point) . n <= 0 (to round-off)."""
        return _signed(body, self.point, self.normal) <= _SLACK * body.cloud.spacing


@dataclass(frozen=True)
class Plane(Region):
    """The points within ``tolerance`` [m] of the plane through ``point`` of normal ``normal``
    (a face of a body: e.g. tolerance half the spacing)."""

    point: tuple[float, ...]
    normal: tuple[float, ...]
    tolerance: float

    def __post_init__(self) -> None:
        if not self.tolerance >= 0:
            raise ValueError(f"a plane's tolerance must be >= 0, got {self.tolerance!r}")

    def mask(self, body: Body) -> np.ndarray:
        """Points with ``|(x - point) . n| <= tolerance`` (to round-off: a cell centre half a spacing
        from a face is on a plane of tolerance spacing / 2)."""
        return np.abs(_signed(body, self.point, self.normal)) <= self.tolerance + _SLACK * body.cloud.spacing


@dataclass(frozen=True)
class NearSurface(Region):
    """The points within ``distance`` [m] of a closed surface (3-D) or polygon (2-D)."""

    surface: ClosedSurface | ClosedPolygon
    distance: float

    def __post_init__(self) -> None:
        if not self.distance > 0:
            raise ValueError(f"distance must be positive, got {self.distance!r}")

    def mask(self, body: Body) -> np.ndarray:
        """Points at most ``distance`` from the surface."""
        return self.surface.distance(body.positions) <= self.distance


@dataclass(frozen=True)
class MeshGroup(Region):
    """A named group of the body's mesh: an element group (the points made from its elements),
    or a node group such as a boundary face (the points made from the elements that touch one
    of its nodes: the layer next to that face)."""

    name: str

    def mask(self, body: Body) -> np.ndarray:
        """Points whose source element is in (or touches) the group."""
        mesh = body.mesh
        if mesh is None or body.element is None:
            raise ValueError(f"region group {self.name!r}: body {body.name!r} was not made from a mesh")
        if self.name in mesh.element_groups:
            members = np.zeros(mesh.element_count, dtype=bool)
            members[mesh.element_groups[self.name]] = True
        elif self.name in mesh.node_groups:
            nodes = np.zeros(mesh.points.shape[0], dtype=bool)
            nodes[mesh.node_groups[self.name]] = True
            members = np.concatenate([nodes[b.nodes].any(axis=1) for b in mesh.blocks])
        else:
            known = sorted([*mesh.element_groups, *mesh.node_groups])
            raise ValueError(f"region group {self.name!r}: the mesh {mesh.source or ''} has no such group "
                             f"(it has {', '.join(known) or 'none'})")
        return members[body.element]


@dataclass(frozen=True)
class Union(Region):
    """The points in any of ``parts``."""

    parts: tuple[Region, ...] = field(default_factory=tuple)

    def mask(self, body: Body) -> np.ndarray:
        """Points in at least one part."""
        return np.any([p.mask(body) for p in self.parts], axis=0)


@dataclass(frozen=True)
class Intersection(Region):
    """The points in every one of ``parts``."""

    parts: tuple[Region, ...] = field(default_factory=tuple)

    def mask(self, body: Body) -> np.ndarray:
        """Points in all parts."""
        return np.all([p.mask(body) for p in self.parts], axis=0)


@dataclass(frozen=True)
class Complement(Region):
    """The points not in ``part``."""

    part: Region

    def mask(self, body: Body) -> np.ndarray:
        """Points outside the part."""
        return ~self.part.mask(body)


def _vector(values, body: Body) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if v.shape != (body.cloud.dim,):
        raise ValueError(f"expected {body.cloud.dim} coordinates for body {body.name!r}, got {list(values)}")
    return v


def _signed(body: Body, point, normal) -> np.ndarray:
    n = _vector(normal, body)
    length = np.linalg.norm(n)
    if not length > 0:
        raise ValueError(f"a plane's normal must be non-zero, got {list(normal)}")
    return (body.positions - _vector(point, body)) @ (n / length)
