"""Closed surfaces bounding bodies: triangle meshes in 3-D (STL, OBJ, PLY read by trimesh) and
polygons in 2-D; their inside, volume and distance, and regular grids clipped to them.

Inside tests use the generalised winding number (robust to small gaps and inconsistent
orientation); a surface with open edges is refused, since its inside is undefined. Units SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit, prange

from .cloud import PointCloud, box_grid


@dataclass(frozen=True)
class ClosedSurface:
    """A closed triangle mesh: vertices (V, 3) [m] and faces (F, 3) of vertex indices."""

    vertices: np.ndarray
    faces: np.ndarray

    def __post_init__(self) -> None:
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3 or self.faces.ndim != 2 or self.faces.shape[1] != 3:
            raise ValueError("a closed surface needs (V, 3) vertices and (F, 3) triangles")
        open_edges = _open_edges(self.faces)
        if open_edges:
            raise ValueError(f"the surface is not closed (watertight): {open_edges} edge(s) belong to one triangle only, "
                             "so its inside is undefined")

    @property
    def corners(self) -> np.ndarray:
        """The triangles' corner coordinates (F, 3, 3) [m]."""
        return np.ascontiguousarray(self.vertices[self.faces])

    def volume(self) -> float:
        """The enclosed volume [m^3] (divergence theorem; the orientation's sign removed)."""
        c = self.corners
        return abs(float(np.einsum("fi,fi->f", c[:, 0], np.cross(c[:, 1], c[:, 2])).sum()) / 6.0)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each point (N, 3) lies inside."""
        return winding_number(np.ascontiguousarray(points, dtype=float), self.corners) > 0.5

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Each point's (N, 3) distance to the surface [m]."""
        return _triangle_distance(np.ascontiguousarray(points, dtype=float), self.corners)

    def grid_inside(self, spacing: float) -> PointCloud:
        """The cell centres of a regular grid of ``spacing`` [m] over the bounding box that lie
        inside, each with the volume ``spacing^3``: the cloud's volume approaches the surface's as
        the spacing falls (an error of the order of the boundary cells)."""
        return _clip(box_grid(*_bounds(self.vertices, spacing), spacing), self.contains)


@dataclass(frozen=True)
class ClosedPolygon:
    """A closed polygon in the x-y plane (a plane-strain section): vertices (V, 2) [m] in order."""

    vertices: np.ndarray

    def __post_init__(self) -> None:
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 2 or self.vertices.shape[0] < 3:
            raise ValueError("a polygon needs at least three (x, y) vertices")
        if not self.area() > 0:
            raise ValueError("the polygon encloses no area")

    def area(self) -> float:
        """The enclosed area [m^2] (shoelace formula)."""
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return abs(0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each point (N, 2) lies inside (matplotlib's even-odd test)."""
        from matplotlib.path import Path as PolygonPath

        return PolygonPath(self.vertices).contains_points(np.asarray(points, dtype=float)[:, :2])

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Each point's distance to the polygon's edges [m]."""
        p = np.asarray(points, dtype=float)[:, None, :2]
        a = self.vertices[None, :, :]
        b = np.roll(self.vertices, -1, axis=0)[None, :, :]
        ab = b - a
        t = np.clip(np.einsum("npi,npi->np", p - a, ab) / np.einsum("npi,npi->np", ab, ab), 0.0, 1.0)
        return np.min(np.linalg.norm(p - (a + t[..., None] * ab), axis=2), axis=1)

    def grid_inside(self, spacing: float, thickness: float) -> PointCloud:
        """The cell centres of a regular grid of ``spacing`` [m] inside, each with the volume
        ``spacing^2 thickness``."""
        lower, upper = _bounds(self.vertices, spacing)
        return _clip(box_grid(lower, upper, spacing, thickness), self.contains)


def read_surface(path, unit: float = 1.0) -> ClosedSurface:
    """A closed surface from an STL, OBJ or PLY file read by trimesh (``pip install
    'poromech[shapes]'``), its coordinates times ``unit`` [m per file unit]; a surface with open
    edges is refused."""
    try:
        import trimesh
    except ImportError as exc:  # an optional dependency
        raise ImportError("reading surface meshes needs trimesh: pip install 'poromech[shapes]'") from exc
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"surface file {path} not found")
    mesh = trimesh.load(path, force="mesh")
    try:
        return ClosedSurface(np.asarray(mesh.vertices, dtype=float) * unit, np.asarray(mesh.faces, dtype=np.int64))
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def _open_edges(faces: np.ndarray) -> int:
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.count_nonzero(counts == 1))


def _bounds(vertices: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """A box of whole cells of ``spacing`` around the vertices."""
    if not spacing > 0:
        raise ValueError(f"spacing must be positive, got {spacing!r}")
    lower = vertices.min(axis=0)
    counts = np.maximum(np.ceil((vertices.max(axis=0) - lower) / spacing - 1e-9), 1)
    return lower, lower + counts * spacing


def _clip(cloud: PointCloud, inside) -> PointCloud:
    mask = np.asarray(inside(cloud.positions), dtype=bool)
    if not mask.any():
        raise ValueError(f"no grid point of spacing {cloud.spacing} m lies inside the surface")
    return cloud.subset(mask)


@njit(parallel=True, cache=True)
def winding_number(points, triangles):
    """Generalised winding number of each point with respect to a triangle soup (Jacobson et
    al. 2013; the solid angle of each triangle by van Oosterom & Strackee 1983): 1 inside a
    closed, outward-oriented surface, 0 outside."""
    out = np.zeros(points.shape[0])
    for m in prange(points.shape[0]):
        total = 0.0
        for t in range(triangles.shape[0]):
            ax = triangles[t, 0, 0] - points[m, 0]
            ay = triangles[t, 0, 1] - points[m, 1]
            az = triangles[t, 0, 2] - points[m, 2]
            bx = triangles[t, 1, 0] - points[m, 0]
            by = triangles[t, 1, 1] - points[m, 1]
            bz = triangles[t, 1, 2] - points[m, 2]
            cx = triangles[t, 2, 0] - points[m, 0]
            cy = triangles[t, 2, 1] - points[m, 1]
            cz = triangles[t, 2, 2] - points[m, 2]
            la = np.sqrt(ax * ax + ay * ay + az * az)
            lb = np.sqrt(bx * bx + by * by + bz * bz)
            lc = np.sqrt(cx * cx + cy * cy + cz * cz)
            det = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
            den = la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (ax * cx + ay * cy + az * cz) * lb \
                + (bx * cx + by * cy + bz * cz) * la
            total += 2.0 * np.arctan2(det, den)
        out[m] = abs(total) / (4.0 * np.pi)
    return out


@njit(parallel=True, cache=True)
def _triangle_distance(points, triangles):
    """The distance of each point to the nearest triangle (Ericson, Real-Time Collision Detection,
    5.1.5: the closest point by the Voronoi regions of the corners, edges and face), in scalars."""
    out = np.empty(points.shape[0])
    for m in prange(points.shape[0]):
        px, py, pz = points[m, 0], points[m, 1], points[m, 2]
        best = math.inf
        for t in range(triangles.shape[0]):
            qx, qy, qz = _closest_on_triangle(px, py, pz, triangles[t])
            best = min(best, (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2)
        out[m] = math.sqrt(best)
    return out


@njit(cache=True, inline="always")
def _closest_on_triangle(px, py, pz, tri):
    ax, ay, az = tri[0, 0], tri[0, 1], tri[0, 2]
    abx, aby, abz = tri[1, 0] - ax, tri[1, 1] - ay, tri[1, 2] - az
    acx, acy, acz = tri[2, 0] - ax, tri[2, 1] - ay, tri[2, 2] - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az
    bpx, bpy, bpz = px - tri[1, 0], py - tri[1, 1], pz - tri[1, 2]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return tri[1, 0], tri[1, 1], tri[1, 2]
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz
    cpx, cpy, cpz = px - tri[2, 0], py - tri[2, 1], pz - tri[2, 2]
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return tri[2, 0], tri[2, 1], tri[2, 2]
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        bx, by, bz = tri[1, 0], tri[1, 1], tri[1, 2]
        return bx + w * (tri[2, 0] - bx), by + w * (tri[2, 1] - by), bz + w * (tri[2, 2] - bz)
    denom = 1.0 / (va + vb + vc)
    v, w = vb * denom, vc * denom
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w
