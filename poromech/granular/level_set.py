"""Grain shapes as level sets (Kawamoto, Andò, Viggiani & Andrade, JMPS 2016): a signed-distance
grid ``phi`` (negative inside, positive outside, ``|grad phi| = 1``) interpolated (bi/tri)linearly,
and a set of surface nodes where ``phi = 0``; 2-D and 3-D.

Every shape is built the same way, whatever it comes from: a dense set of points on the true
surface plus an inside test give the grid values (the distance to the nearest surface point,
signed by the inside test), so the grid is a true signed distance however the surface was given:

- analytic shapes (disc, ellipse, superellipse, rounded polygon; sphere, ellipsoid, superquadric)
  from an implicit function, its zero set found by Newton projection;
- labelled images (2-D) and voxel labels (3-D), e.g. a segmented photograph or CT scan, through
  SciPy's Euclidean distance transform, smoothed and projected the same way;
- closed triangle meshes (3-D; STL/OBJ read by trimesh), signed by the generalised winding number.

The body frame has its origin at the grain's centroid (computed from the level set with a
smoothed Heaviside, second order in the grid spacing); the inertia is kept as a full tensor in
that frame, so no shape has to be re-sampled onto its principal axes. Nodes are spaced along the
surface at a chosen ``node_spacing``: evenly by arc length in 2-D, in 3-D as a Poisson-disc
sample (no two nodes closer than the spacing). Units: SI; in 2-D ``volume`` is an area [m^2].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..geometry.surfaces import read_surface, winding_number

Implicit = Callable[[np.ndarray], np.ndarray]  # (M, dim) points -> (M,) values, negative inside

SURFACE_SAMPLES_PER_CELL = 4  # dense surface points per grid spacing: distance error ~ (h/4)^2 / R
GRID_PADDING_CELLS = 3  # grid cells beyond the grain on every side, so that phi > 0 at the border


@dataclass(frozen=True)
class LevelSetShape:
    """One grain shape in its body frame (origin at the centroid). ``values[i, j(, k)]`` is phi at
    ``origin + spacing * (i, j(, k))``; ``nodes`` lie on phi = 0."""

    values: np.ndarray  # (n1, n2[, n3]) signed distance [m]
    origin: np.ndarray  # (dim,) body-frame position of grid node 0 [m]
    spacing: float  # grid spacing h [m]
    nodes: np.ndarray  # (K, dim) surface nodes in the body frame [m]
    volume: float  # [m^3], in 2-D an area [m^2]
    second_moment: np.ndarray  # inertia per unit density about the centroid: 2-D (1,), 3-D (3, 3)
    node_spacing: float  # the spacing the nodes were placed at [m]
    bounding_radius: float  # radius of the centroid-centred sphere holding the whole grain [m]
    name: str = "grain"

    @property
    def dim(self) -> int:
        """The dimension (2 or 3)."""
        return int(self.values.ndim)

    @property
    def node_count(self) -> int:
        """The number of surface nodes."""
        return int(self.nodes.shape[0])

    def value(self, points: np.ndarray) -> np.ndarray:
        """phi at body-frame points (interpolated; outside the grid: the border value plus the
        distance to the grid's box, always positive)."""
        return interpolate_value(self.values, self.origin, self.spacing, np.atleast_2d(points))

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """grad phi at body-frame points (interpolated; unit length up to the interpolation error)."""
        return interpolate(self.values, self.origin, self.spacing, np.atleast_2d(points))[1]

    def nbytes(self) -> int:
        """The memory the grid and the surface nodes take [bytes]."""
        return int(self.values.nbytes + self.nodes.nbytes)


# -- interpolation (the kernels in lsdem.py inline the same formulas) ----------------------------
def interpolate(values: np.ndarray, origin: np.ndarray, spacing: float, points: np.ndarray):
    """(Bi/tri)linear phi and its gradient at ``points`` (M, dim); outside the grid phi is the
    border cell's value plus the distance to the grid (positive: no contact)."""
    dim = values.ndim
    shape = np.array(values.shape)
    u = (points - origin) / spacing
    base = np.clip(np.floor(u).astype(np.int64), 0, shape - 2)
    frac = u - base
    inside = np.all((u >= 0) & (u <= shape - 1), axis=1)
    outside_by = np.linalg.norm(np.maximum(0.0, np.maximum(-u, u - (shape - 1))), axis=1) * spacing
    frac = np.clip(frac, 0.0, 1.0)
    phi = np.zeros(len(points))
    grad = np.zeros((len(points), dim))
    for corner in np.ndindex(*([2] * dim)):
        c = np.array(corner)
        weight_axes = np.where(c == 1, frac, 1.0 - frac)
        weight = np.prod(weight_axes, axis=1)
        v = values[tuple((base + c).T)]
        phi += weight * v
        for a in range(dim):
            others = np.prod(np.delete(weight_axes, a, axis=1), axis=1)
            grad[:, a] += (1.0 if c[a] else -1.0) * others * v / spacing
    phi = np.where(inside, phi, phi + outside_by)
    return phi, grad


def interpolate_value(values: np.ndarray, origin: np.ndarray, spacing: float, points: np.ndarray) -> np.ndarray:
    """The (bi/tri)linear phi of :func:`interpolate` alone, through SciPy's map_coordinates (for
    the millions of points of the mass integrals and the surface search)."""
    u = (points - origin) / spacing
    shape = np.array(values.shape)
    phi = ndimage.map_coordinates(values, u.T, order=1, mode="nearest")
    outside_by = np.linalg.norm(np.maximum(0.0, np.maximum(-u, u - (shape - 1))), axis=1) * spacing
    return phi + outside_by


# -- surface points of an implicit function ------------------------------------------------------
def _numeric_gradient(f: Implicit, points: np.ndarray, step: float) -> np.ndarray:
    grad = np.empty_like(points)
    for a in range(points.shape[1]):
        e = np.zeros(points.shape[1])
        e[a] = step
        grad[:, a] = (f(points + e) - f(points - e)) / (2 * step)
    return grad


def _project_to_surface(f: Implicit, points: np.ndarray, step: float, iterations: int = 6) -> np.ndarray:
    """Newton steps ``x <- x - f grad f / |grad f|^2`` onto f = 0."""
    x = points.copy()
    for _ in range(iterations):
        g = _numeric_gradient(f, x, step)
        x -= (f(x) / np.maximum(np.sum(g * g, axis=1), 1e-300))[:, None] * g
    return x


def _surface_points(f: Implicit, lower: np.ndarray, upper: np.ndarray, h: float) -> np.ndarray:
    """Dense points on f = 0 and their unit normals: a lattice at spacing h, in its cells near the
    zero set a finer lattice (h / SURFACE_SAMPLES_PER_CELL), projected onto the zero set."""
    dim = len(lower)
    axes = [np.arange(lo, hi + h, h) for lo, hi in zip(lower, upper)]
    coarse = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    g = _numeric_gradient(f, coarse, 0.25 * h)
    near = np.abs(f(coarse)) < h * np.sqrt(dim) * np.maximum(np.linalg.norm(g, axis=1), 1e-300)
    n = SURFACE_SAMPLES_PER_CELL
    offsets = (np.arange(n) + 0.5) / n - 0.5
    sub = np.stack(np.meshgrid(*([offsets] * dim), indexing="ij"), axis=-1).reshape(-1, dim) * h
    pts = (coarse[near][:, None, :] + sub[None, :, :]).reshape(-1, dim)
    fine = h / n
    g = _numeric_gradient(f, pts, 0.25 * fine)
    keep = np.abs(f(pts)) < fine * np.maximum(np.linalg.norm(g, axis=1), 1e-300)
    projected = _project_to_surface(f, pts[keep], 0.25 * fine)
    g = _numeric_gradient(f, projected, 0.25 * fine)
    norm = np.linalg.norm(g, axis=1)
    good = (np.abs(f(projected)) < 1e-6 * h * np.maximum(norm, 1e-300)) & (norm > 0)
    if not np.any(good):
        raise ValueError("the shape's surface was not found: is the function negative inside and the grid fine enough?")
    return projected[good], g[good] / norm[good][:, None]


# -- mass properties -----------------------------------------------------------------------------
def _smoothed_inside(phi: np.ndarray, width: float) -> np.ndarray:
    """1 - H(phi) with a sine-smoothed Heaviside of half-width ``width``."""
    t = np.clip(phi / width, -1.0, 1.0)
    return 0.5 * (1.0 - t - np.sin(np.pi * t) / np.pi)


def _surface_distance(tree: cKDTree, normals: np.ndarray, points: np.ndarray, h: float) -> np.ndarray:
    """Unsigned distance to a densely sampled surface: within 2 h of it, the distance to the
    nearest sample's tangent plane (exact to the curvature's second order, where the distance to
    the sample itself would be off by up to half the samples' gap), beyond, to the sample."""
    distance, nearest = tree.query(points)
    plane = np.abs(np.einsum("md,md->m", points - tree.data[nearest], normals[nearest]))
    return np.where(distance < 2.0 * h, plane, distance)


MASS_SUBSAMPLES = {2: 6, 3: 4}  # sub-points per cell and axis for the mass integrals


def mass_properties(values: np.ndarray, origin: np.ndarray, spacing: float, surface=None):
    """Volume, centroid and second moment (per unit density) of {phi < 0}, about the centroid:
    a smoothed Heaviside summed over MASS_SUBSAMPLES points per cell and axis, at each the
    distance to the surface (``surface = (tree, normals)`` of its samples; else the interpolated
    phi) signed by the interpolated phi. Second order in the grid spacing."""
    dim = values.ndim
    sub = MASS_SUBSAMPLES[dim]
    fine = spacing / sub
    counts = (np.array(values.shape) - 1) * sub
    axes = [origin[a] + fine * (np.arange(counts[a]) + 0.5) for a in range(dim)]
    volume, first, outer = 0.0, np.zeros(dim), np.zeros((dim, dim))
    slab = max(1, int(2e6 // np.prod(counts[1:])))  # bounded memory: slabs along axis 0
    for start in range(0, counts[0], slab):
        x = np.stack(np.meshgrid(axes[0][start:start + slab], *axes[1:], indexing="ij"), axis=-1).reshape(-1, dim)
        phi = interpolate_value(values, origin, spacing, x)
        band = np.abs(phi) < spacing  # only there does the Heaviside see the exact distance
        if surface is not None and np.any(band):
            phi[band] = np.copysign(_surface_distance(*surface, x[band], spacing), phi[band])
        w = _smoothed_inside(phi, 1.5 * fine) * fine**dim
        volume += float(np.sum(w))
        first += w @ x
        outer += (x * w[:, None]).T @ x
    if volume <= 0:
        raise ValueError("the level set has no inside")
    centroid = first / volume
    rr = outer - volume * np.outer(centroid, centroid)
    second = np.array([np.trace(rr)]) if dim == 2 else np.trace(rr) * np.eye(3) - rr
    return volume, centroid, second


# -- surface nodes -------------------------------------------------------------------------------
def _nodes_2d(values: np.ndarray, origin: np.ndarray, spacing: float, node_spacing: float) -> np.ndarray:
    """Nodes evenly spaced by arc length along every closed zero contour of phi."""
    import contourpy

    gen = contourpy.contour_generator(z=values.T, x=origin[0] + spacing * np.arange(values.shape[0]),
                                      y=origin[1] + spacing * np.arange(values.shape[1]))
    nodes = []
    for line in gen.lines(0.0):
        closed = np.vstack([line, line[:1]]) if np.linalg.norm(line[0] - line[-1]) > 1e-12 else line
        seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        count = max(3, int(round(arc[-1] / node_spacing)))
        s = arc[-1] * np.arange(count) / count
        nodes.append(np.column_stack([np.interp(s, arc, closed[:, 0]), np.interp(s, arc, closed[:, 1])]))
    if not nodes:
        raise ValueError("the level set has no zero contour")
    return np.vstack(nodes)


def _poisson_disc(points: np.ndarray, spacing: float, seed: int = 0) -> np.ndarray:
    """A subset of ``points`` with no two closer than ``spacing`` (greedy, in a seeded order)."""
    order = np.random.default_rng(seed).permutation(len(points))
    tree = cKDTree(points)
    taken = np.zeros(len(points), dtype=bool)
    blocked = np.zeros(len(points), dtype=bool)
    for i in order:
        if blocked[i]:
            continue
        taken[i] = True
        blocked[tree.query_ball_point(points[i], spacing)] = True
    return points[taken]


def _snap_to_zero(values, origin, spacing, nodes, iterations: int = 3) -> np.ndarray:
    """Newton steps of the nodes onto the interpolated phi = 0."""
    x = nodes.copy()
    for _ in range(iterations):
        phi, grad = interpolate(values, origin, spacing, x)
        x -= (phi / np.maximum(np.sum(grad * grad, axis=1), 1e-300))[:, None] * grad
    return x


# -- the common assembly -------------------------------------------------------------------------
def shape_from_surface(surface: np.ndarray, normals: np.ndarray, inside: Callable[[np.ndarray], np.ndarray],
                       grid_spacing: float, node_spacing: float, name: str = "grain") -> LevelSetShape:
    """A shape from dense points on its surface (spaced well below ``grid_spacing``) with their
    unit normals, and an inside test (points -> bool): phi on a grid padded by
    GRID_PADDING_CELLS, centred on the centroid."""
    if not grid_spacing > 0 or not node_spacing > 0:
        raise ValueError("grid_spacing and node_spacing must be positive")
    dim = surface.shape[1]
    pad = GRID_PADDING_CELLS * grid_spacing
    lower, upper = surface.min(axis=0) - pad, surface.max(axis=0) + pad
    counts = np.ceil((upper - lower) / grid_spacing).astype(int) + 1
    axes = [lower[a] + grid_spacing * np.arange(counts[a]) for a in range(dim)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    tree = cKDTree(surface)
    distance = _surface_distance(tree, normals, grid, grid_spacing)
    values = np.where(inside(grid), -distance, distance).reshape(*counts)
    volume, centroid, second = mass_properties(values, lower, grid_spacing, (tree, normals))
    origin = lower - centroid
    if dim == 2:
        nodes = _nodes_2d(values, origin, grid_spacing, node_spacing)
    else:
        nodes = _poisson_disc(surface - centroid, node_spacing)
    nodes = _snap_to_zero(values, origin, grid_spacing, nodes)
    # the surface between nodes reaches further than the nodes (corners): bound it by the dense
    # samples, with a margin for the interpolated surface's offset from them
    reach = float(np.max(np.linalg.norm(surface - centroid, axis=1))) + 0.1 * grid_spacing
    return LevelSetShape(values, origin, float(grid_spacing), nodes, volume, second, float(node_spacing),
                         max(reach, float(np.max(np.linalg.norm(nodes, axis=1)))), name)


def shape_from_implicit(f: Implicit, half_extent, grid_spacing: float, node_spacing: float, name: str = "grain") -> LevelSetShape:
    """A shape from an implicit function (negative inside) whose zero set lies within
    ``[-half_extent, half_extent]`` on every axis."""
    half = np.asarray(half_extent, dtype=float)
    surface, normals = _surface_points(f, -half - grid_spacing, half + grid_spacing, grid_spacing)
    return shape_from_surface(surface, normals, lambda p: f(p) < 0.0, grid_spacing, node_spacing, name)


# -- analytic shapes -----------------------------------------------------------------------------
def disc(radius: float, grid_spacing: float, node_spacing: float) -> LevelSetShape:
    """A disc of ``radius`` [m] as a level set on a grid of ``grid_spacing`` with surface nodes every
    ``node_spacing`` [m]."""
    return shape_from_implicit(lambda p: np.linalg.norm(p, axis=1) - radius, [radius] * 2, grid_spacing, node_spacing, "disc")


def ellipse(a: float, b: float, grid_spacing: float, node_spacing: float) -> LevelSetShape:
    """An ellipse of semi-axes ``a``, ``b`` [m] (a superellipse of exponent 2)."""
    return superellipse(a, b, 2.0, grid_spacing, node_spacing, "ellipse")


def superellipse(a: float, b: float, exponent: float, grid_spacing: float, node_spacing: float,
                 name: str = "superellipse") -> LevelSetShape:
    """``|x/a|^n + |y/b|^n <= 1`` (n = 2: an ellipse; large n: a rounded rectangle)."""
    n = float(exponent)
    def f(p):  # a homogeneous form (degree 1), so the Newton projection converges from afar
        return (np.abs(p[:, 0] / a) ** n + np.abs(p[:, 1] / b) ** n) ** (1.0 / n) - 1.0
    return shape_from_implicit(f, [a, b], grid_spacing, node_spacing, name)


def rounded_polygon(vertices, radius: float, grid_spacing: float, node_spacing: float) -> LevelSetShape:
    """A convex or non-convex simple polygon (vertices counter-clockwise or not) dilated by
    ``radius`` (its corners rounded)."""
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise ValueError("vertices must be (M >= 3, 2)")
    edges = np.roll(v, -1, axis=0) - v

    def f(p):
        d = np.full(len(p), np.inf)
        crossings = np.zeros(len(p), dtype=bool)
        for a, e in zip(v, edges):
            t = np.clip(((p - a) @ e) / (e @ e), 0.0, 1.0)
            d = np.minimum(d, np.linalg.norm(p - a - t[:, None] * e, axis=1))
            b = a + e
            straddle = (a[1] > p[:, 1]) != (b[1] > p[:, 1])
            x_cross = a[0] + (p[:, 1] - a[1]) * e[0] / np.where(e[1] == 0, 1.0, e[1])
            crossings ^= straddle & (p[:, 0] < x_cross)
        return np.where(crossings, -d, d) - radius
    half = np.max(np.abs(v), axis=0) + radius
    return shape_from_implicit(f, half, grid_spacing, node_spacing, "rounded polygon")


def sphere(radius: float, grid_spacing: float, node_spacing: float) -> LevelSetShape:
    """A sphere of ``radius`` [m] as a level set with surface nodes every about ``node_spacing`` [m]."""
    return shape_from_implicit(lambda p: np.linalg.norm(p, axis=1) - radius, [radius] * 3, grid_spacing, node_spacing, "sphere")


def ellipsoid(a: float, b: float, c: float, grid_spacing: float, node_spacing: float) -> LevelSetShape:
    """An ellipsoid of semi-axes ``a``, ``b``, ``c`` [m] (a superquadric of exponents 2)."""
    return superquadric(a, b, c, 2.0, 2.0, grid_spacing, node_spacing, "ellipsoid")


def superquadric(a: float, b: float, c: float, exponent_xy: float, exponent_z: float, grid_spacing: float,
                 node_spacing: float, name: str = "superquadric") -> LevelSetShape:
    """Barr's superellipsoid ``(|x/a|^e1 + |y/b|^e1)^(e2/e1) + |z/c|^e2 <= 1``; e1 = e2 = 2 is an
    ellipsoid, larger exponents square the grain off."""
    e1, e2 = float(exponent_xy), float(exponent_z)
    def f(p):
        xy = np.abs(p[:, 0] / a) ** e1 + np.abs(p[:, 1] / b) ** e1
        return (xy ** (e2 / e1) + np.abs(p[:, 2] / c) ** e2) ** (1.0 / e2) - 1.0
    return shape_from_implicit(f, [a, b, c], grid_spacing, node_spacing, name)


ANALYTIC_SHAPES = ("disc", "ellipse", "superellipse", "rounded-polygon", "sphere", "ellipsoid", "superquadric")


def analytic_shape(name: str, grid_spacing: float, node_spacing: float, diameter: float | None = None,
                   semi_axes=None, exponents=None, vertices=None, corner_radius: float | None = None) -> LevelSetShape:
    """One of :data:`ANALYTIC_SHAPES` by name, with the parameters it takes (disc and sphere: the
    diameter; ellipse, ellipsoid: the semi-axes; superellipse: semi-axes and one exponent;
    superquadric: semi-axes and one or two exponents; rounded-polygon: vertices and corner radius)."""
    h, s, a = grid_spacing, node_spacing, semi_axes
    if name in ("disc", "sphere"):
        return (disc if name == "disc" else sphere)(diameter / 2, h, s)
    if name == "ellipse":
        return ellipse(a[0], a[1], h, s)
    if name == "ellipsoid":
        return ellipsoid(a[0], a[1], a[2], h, s)
    if name == "superellipse":
        return superellipse(a[0], a[1], exponents[0], h, s)
    if name == "superquadric":
        e = list(exponents) * 2 if len(exponents) == 1 else exponents
        return superquadric(a[0], a[1], a[2], e[0], e[1], h, s)
    if name == "rounded-polygon":
        return rounded_polygon(vertices, corner_radius, h, s)
    raise ValueError(f"unknown shape {name!r}; expected one of {', '.join(ANALYTIC_SHAPES)}")


def estimated_node_count(radius: float, dim: int, node_spacing: float) -> float:
    """A bound on the surface nodes of a grain within ``radius`` of its centroid, without building
    it: the circle's length, or the sphere's area over the Poisson-disc cell (0.7 s^2)."""
    if dim == 2:
        return 2 * np.pi * radius / node_spacing
    return 4 * np.pi * radius * radius / (0.7 * node_spacing**2)


# -- shapes from images, voxels and meshes -------------------------------------------------------
def _label_distance(mask: np.ndarray, pixel: float, smoothing: float) -> np.ndarray:
    """Signed distance of a binary mask (pixel centres), through the Euclidean distance
    transform, half a pixel from each side to the boundary, then Gaussian-smoothed (in pixels)
    to remove the staircase."""
    outside = ndimage.distance_transform_edt(~mask) - 0.5
    inside = ndimage.distance_transform_edt(mask) - 0.5
    phi = np.where(mask, -inside, outside) * pixel
    return ndimage.gaussian_filter(phi, smoothing) if smoothing > 0 else phi


def shapes_from_labels(labels: np.ndarray, pixel_size: float, node_spacing: float, grid_spacing: float | None = None,
                       smoothing: float = 0.5, labels_wanted=None):
    """One shape per non-zero label of a labelled image (2-D) or voxel array (3-D), e.g. a
    segmented photograph or CT scan, with the position of each grain's centroid in the image
    frame (axis 0 first, pixel centres at (i + 0.5) * pixel_size). Returns a list of
    ``(label, shape, centroid)``."""
    labels = np.asarray(labels)
    if labels.ndim not in (2, 3) or not np.issubdtype(labels.dtype, np.integer):
        raise ValueError("labels must be a 2-D or 3-D array of integers (0 = background)")
    h = grid_spacing or pixel_size
    wanted = np.unique(labels[labels > 0]) if labels_wanted is None else np.asarray(labels_wanted)
    out = []
    boxes = ndimage.find_objects(labels.astype(np.int64))
    for label in wanted:
        box = boxes[int(label) - 1] if 0 < int(label) <= len(boxes) else None
        if box is None:
            raise ValueError(f"label {label} is not in the image")
        pad = GRID_PADDING_CELLS + 2
        lo = [max(s.start - pad, 0) for s in box]
        hi = [min(s.stop + pad, n) for s, n in zip(box, labels.shape)]
        mask = labels[tuple(slice(a, b) for a, b in zip(lo, hi))] == label
        mask = np.pad(mask, pad)  # grains touching the image edge stay closed
        offset = (np.array(lo) - pad) * pixel_size
        phi = _label_distance(mask, pixel_size, smoothing)
        corner = offset + 0.5 * pixel_size

        def f(p, phi=phi, corner=corner):
            return interpolate_value(phi, corner, pixel_size, p)
        surface, normals = _surface_points(f, corner, corner + pixel_size * (np.array(mask.shape) - 1), h)
        shape = shape_from_surface(surface, normals, lambda q, f=f: f(q) < 0.0, h, node_spacing, f"label {label}")
        out.append((int(label), shape, _centroid_in_image(shape, surface)))
    return out


def _centroid_in_image(shape: LevelSetShape, surface: np.ndarray) -> np.ndarray:
    """The image-frame centroid: the grid's lower corner sits GRID_PADDING_CELLS below the
    surface's lower bound in the image frame and at ``shape.origin`` in the body frame."""
    lower = surface.min(axis=0) - GRID_PADDING_CELLS * shape.spacing
    return lower - shape.origin


def shape_from_mesh(vertices: np.ndarray, faces: np.ndarray, grid_spacing: float, node_spacing: float,
                    name: str = "mesh") -> LevelSetShape:
    """A 3-D shape from a closed triangle mesh: surface points on a barycentric lattice of each
    triangle, the inside test by the generalised winding number (robust to small gaps). The body
    frame is centred on the centroid."""
    v = np.asarray(vertices, dtype=float)
    tri = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or tri.ndim != 2 or tri.shape[1] != 3:
        raise ValueError("a mesh needs (V, 3) vertices and (F, 3) triangles")
    fine = grid_spacing / SURFACE_SAMPLES_PER_CELL
    points, normals = [], []
    for a, b, c in v[tri]:
        normal = np.cross(b - a, c - a)
        if not np.linalg.norm(normal) > 0:
            continue  # a degenerate triangle has no surface
        n = max(1, int(np.ceil(max(np.linalg.norm(b - a), np.linalg.norm(c - a), np.linalg.norm(c - b)) / fine)))
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        s, t = i[keep] / n, j[keep] / n
        points.append(a + s[:, None] * (b - a) + t[:, None] * (c - a))
        normals.append(np.repeat((normal / np.linalg.norm(normal))[None, :], len(s), axis=0))
    corners = np.ascontiguousarray(v[tri])
    return shape_from_surface(np.vstack(points), np.vstack(normals),
                              lambda p: winding_number(np.ascontiguousarray(p), corners) > 0.5, grid_spacing, node_spacing, name)


def shape_from_mesh_file(path, grid_spacing: float | None, node_spacing: float, unit: float = 1.0) -> LevelSetShape:
    """A 3-D shape from a closed STL/OBJ/PLY surface, read by trimesh (``pip install
    'poromech[shapes]'``), its coordinates times ``unit`` [m per file unit]; ``grid_spacing``
    None: a twentieth of the mesh's smallest extent."""
    surface = read_surface(path, unit)
    vertices = surface.vertices
    h = grid_spacing or float(np.ptp(vertices, axis=0).min()) / 20
    return shape_from_mesh(vertices, surface.faces, h, node_spacing, Path(path).stem)


