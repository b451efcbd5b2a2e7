"""Bodies from volume meshes (Gmsh ``.msh``, Abaqus ``.inp``, Exodus, VTU, anything meshio
reads): the points of a peridynamic cloud at the element centroids with the element volumes,
material points for the MPM (several per element), a regular grid clipped to the mesh, and the
mesh's named groups of elements and nodes.

Elements: triangles and quadrilaterals in 2-D (x-y plane, plane strain: volumes are areas times
the thickness), tetrahedra, hexahedra and wedges in 3-D. Volumes and centroids are exact for
straight-sided elements (simplices in closed form, quadrilaterals, hexahedra and wedges by
Gauss quadrature of the iso-parametric map, exact for its polynomial Jacobian). Units: the
file's coordinates times ``unit`` [m].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from .cloud import PointCloud

# the reference elements: node coordinates in the order meshio (VTK) uses, and the simplices
# each splits into (for the inside test)
_REFERENCE = {
    "triangle": np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
    "quad": np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]),
    "tetra": np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
    "hexahedron": np.array([[-1.0, -1.0, -1.0], [1.0, -1.0, -1.0], [1.0, 1.0, -1.0], [-1.0, 1.0, -1.0],
                            [-1.0, -1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]]),
    "wedge": np.array([[0.0, 0.0, -1.0], [1.0, 0.0, -1.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]),
}
_SIMPLICES = {
    "triangle": [[0, 1, 2]],
    "quad": [[0, 1, 2], [0, 2, 3]],
    "tetra": [[0, 1, 2, 3]],
    "hexahedron": [[0, 1, 3, 4], [1, 2, 3, 6], [1, 4, 5, 6], [3, 4, 6, 7], [1, 3, 4, 6]],
    "wedge": [[0, 1, 2, 3], [1, 2, 3, 4], [2, 3, 4, 5]],
}
ELEMENT_DIMENSION = {"triangle": 2, "quad": 2, "tetra": 3, "hexahedron": 3, "wedge": 3}


def _shape(kind: str, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape functions (Q, n) and their derivatives (Q, n, d) at reference points ``xi`` (Q, d)."""
    ref = _REFERENCE[kind]
    q = xi.shape[0]
    if kind in ("quad", "hexahedron"):  # (bi/tri)linear: prod (1 + xi_a r_a) / 2^d
        d = ref.shape[1]
        terms = 1.0 + xi[:, None, :] * ref[None, :, :]  # (Q, n, d)
        n = np.prod(terms, axis=2) / 2**d
        dn = np.empty((q, ref.shape[0], d))
        for a in range(d):
            others = np.prod(np.delete(terms, a, axis=2), axis=2)
            dn[:, :, a] = ref[None, :, a] * others / 2**d
        return n, dn
    if kind == "wedge":  # triangle (r, s) times a linear line in t
        r, s, t = xi[:, 0], xi[:, 1], xi[:, 2]
        tri = np.stack([1.0 - r - s, r, s], axis=1)
        dtri = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
        lo, hi = 0.5 * (1.0 - t), 0.5 * (1.0 + t)
        n = np.concatenate([tri * lo[:, None], tri * hi[:, None]], axis=1)
        dn = np.empty((q, 6, 3))
        dn[:, :3, :2] = dtri[None] * lo[:, None, None]
        dn[:, 3:, :2] = dtri[None] * hi[:, None, None]
        dn[:, :3, 2] = -0.5 * tri
        dn[:, 3:, 2] = 0.5 * tri
        return n, dn
    raise KeyError(kind)


def _quadrature(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Gauss points and weights exact for the iso-parametric Jacobian times a linear function."""
    g = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    if kind == "quad":
        xi = np.array([[a, b] for a in g for b in g])
        return xi, np.ones(4)
    if kind == "hexahedron":
        xi = np.array([[a, b, c] for a in g for b in g for c in g])
        return xi, np.ones(8)
    if kind == "wedge":  # a 3-point triangle rule of degree 2 times 2-point Gauss
        tri = np.array([[1 / 6, 1 / 6], [2 / 3, 1 / 6], [1 / 6, 2 / 3]])
        xi = np.array([[r, s, t] for r, s in tri for t in g])
        return xi, np.full(6, 1.0 / 6.0)
    raise KeyError(kind)


def element_volumes_and_centroids(kind: str, coordinates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Volumes (E,) [m^d] and centroids (E, d) [m] of elements of one ``kind`` with node
    coordinates (E, n, d)."""
    x = np.asarray(coordinates, dtype=float)
    if kind in ("triangle", "tetra"):
        edges = x[:, 1:, :] - x[:, :1, :]
        size = abs(np.linalg.det(edges)) / (2.0 if kind == "triangle" else 6.0)
        return size, x.mean(axis=1)
    xi, w = _quadrature(kind)
    n, dn = _shape(kind, xi)
    jac = np.einsum("eni,qna->eqia", x, dn)  # dx_i / dxi_a
    det = np.linalg.det(jac)
    if np.any(det <= 0) and np.any(det >= 0):
        raise ValueError(f"a {kind} element is inverted or degenerate (its Jacobian changes sign)")
    weight = np.abs(det) * w[None, :]
    size = weight.sum(axis=1)
    centroid = np.einsum("eq,qn,eni->ei", weight, n, x) / size[:, None]
    return size, centroid


@dataclass(frozen=True)
class ElementBlock:
    """Elements of one kind: node indices (E, n) into the mesh's points."""

    kind: str
    nodes: np.ndarray


@dataclass(frozen=True)
class VolumeMesh:
    """A mesh's volume elements (those of its highest dimension), its points (P, d) [m] and its
    named groups: ``element_groups[name]`` global element indices, ``node_groups[name]`` point
    indices (Gmsh physical groups of lower dimension, Abaqus node sets)."""

    points: np.ndarray
    blocks: tuple[ElementBlock, ...]
    element_groups: dict[str, np.ndarray] = field(default_factory=dict)
    node_groups: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = ""

    @property
    def dim(self) -> int:
        """2 (plane strain in x-y) or 3."""
        return int(self.points.shape[1])

    @property
    def element_count(self) -> int:
        """The number of volume elements."""
        return sum(b.nodes.shape[0] for b in self.blocks)

    def volumes_and_centroids(self) -> tuple[np.ndarray, np.ndarray]:
        """Each element's volume (area in 2-D) [m^d] and centroid [m], in global element order."""
        parts = [element_volumes_and_centroids(b.kind, self.points[b.nodes]) for b in self.blocks]
        return np.concatenate([v for v, _ in parts]), np.vstack([c for _, c in parts])

    def volume(self) -> float:
        """The mesh's volume (area in 2-D) [m^d]."""
        return float(self.volumes_and_centroids()[0].sum())

    def element_nodes(self) -> list[np.ndarray]:
        """Each element's node indices, in global element order."""
        return [row for b in self.blocks for row in b.nodes]

    def simplices(self) -> tuple[np.ndarray, np.ndarray]:
        """The elements split into simplices: their corner coordinates (S, d + 1, d) [m] and
        the element each belongs to (S,)."""
        corners, owner, offset = [], [], 0
        for b in self.blocks:
            for simplex in _SIMPLICES[b.kind]:
                corners.append(self.points[b.nodes[:, simplex]])
                owner.append(offset + np.arange(b.nodes.shape[0]))
            offset += b.nodes.shape[0]
        return np.concatenate(corners), np.concatenate(owner)

    def cloud(self, thickness: float | None = None) -> "MeshCloud":
        """A peridynamic cloud: one point at each element's centroid carrying its volume (times
        ``thickness`` [m] in 2-D); its spacing is the median element size V^(1/d)."""
        volume, centroid = self.volumes_and_centroids()
        spacing = float(np.median(volume ** (1.0 / self.dim)))
        scale = thickness if self.dim == 2 else 1.0
        cloud = PointCloud(centroid, volume * (scale or 0.0), spacing, thickness)
        return MeshCloud(cloud, np.arange(volume.size), self)

    def particles(self, per_direction: int = 2, thickness: float | None = None) -> "MeshCloud":
        """Material points for the MPM: each element split into ``per_direction ** d`` parts of
        equal reference size (triangles into n^2 similar triangles, quadrilaterals and
        hexahedra into n^d sub-cells, tetrahedra and wedges by halving, so n must be a power
        of 2 for them), one point at each part's centroid carrying its volume."""
        if per_direction < 1:
            raise ValueError(f"per_direction must be at least 1, got {per_direction}")
        positions, volumes, owner, offset = [], [], [], 0
        for b in self.blocks:
            parts = _subdivide(b.kind, per_direction)  # (k, n_nodes_of_part, d) in reference coordinates
            for part in parts:
                sub = _map(b.kind, part, self.points[b.nodes])  # (E, n, d) physical corners
                v, c = element_volumes_and_centroids(b.kind, sub)
                positions.append(c)
                volumes.append(v)
                owner.append(offset + np.arange(b.nodes.shape[0]))
            offset += b.nodes.shape[0]
        scale = thickness if self.dim == 2 else 1.0
        spacing = float(np.median(np.concatenate(volumes) ** (1.0 / self.dim)))
        cloud = PointCloud(np.vstack(positions), np.concatenate(volumes) * (scale or 0.0), spacing, thickness)
        return MeshCloud(cloud, np.concatenate(owner), self)

    def grid_inside(self, spacing: float, thickness: float | None = None) -> "MeshCloud":
        """A regular cell-centred grid of ``spacing`` [m] clipped to the mesh: the grid points
        inside an element, each with the volume ``spacing^d`` (times ``thickness`` in 2-D). The
        cloud's volume approaches the mesh's as the spacing falls (the boundary cells' error)."""
        if not spacing > 0:
            raise ValueError(f"spacing must be positive, got {spacing!r}")
        corners, owner = self.simplices()
        lower = self.points.min(axis=0)
        counts = np.maximum(np.ceil((self.points.max(axis=0) - lower) / spacing).astype(np.int64), 1)
        element = np.full(int(np.prod(counts)), -1, np.int64)
        _rasterise(np.ascontiguousarray(corners), owner, lower, spacing, counts, element)
        inside = np.flatnonzero(element >= 0)
        if inside.size == 0:
            raise ValueError(f"no grid point of spacing {spacing} m lies inside the mesh")
        index = np.stack(np.unravel_index(inside, tuple(counts)), axis=1)
        positions = lower + spacing * (index + 0.5)
        volume = spacing**self.dim * (thickness if self.dim == 2 else 1.0)
        return MeshCloud(PointCloud(positions, np.full(inside.size, volume), spacing, thickness), element[inside], self)


@dataclass(frozen=True)
class MeshCloud:
    """A cloud made from a mesh, with the element each point came from (for its groups)."""

    cloud: PointCloud
    element: np.ndarray  # (N,) global element index
    mesh: VolumeMesh


def _subdivide(kind: str, n: int) -> list[np.ndarray]:
    """The parts of the reference element: each part's node coordinates in reference space, in
    the node order of ``kind``."""
    ref = _REFERENCE[kind]
    if kind in ("quad", "hexahedron"):
        d = ref.shape[1]
        edges = np.linspace(-1.0, 1.0, n + 1)
        parts = []
        for index in np.ndindex(*(n,) * d):
            lo = np.array([edges[i] for i in index])
            hi = np.array([edges[i + 1] for i in index])
            parts.append(lo + (ref + 1.0) / 2.0 * (hi - lo))
        return parts
    if kind == "triangle":  # n^2 triangles: the upward and downward ones of the lattice
        parts = []
        for i in range(n):
            for j in range(n - i):
                a = np.array([i, j]) / n
                parts.append(np.array([a, a + [1 / n, 0], a + [0, 1 / n]]))
                if i + j < n - 1:
                    parts.append(np.array([a + [1 / n, 0], a + [1 / n, 1 / n], a + [0, 1 / n]]))
        return parts
    levels = int(round(np.log2(n)))
    if 2**levels != n:
        raise ValueError(f"{kind} elements split into 2^k parts per direction; per_direction = {n} is not a power of 2")
    parts = [ref.copy()]
    for _ in range(levels):
        parts = [child for part in parts for child in (_halve_tetra(part) if kind == "tetra" else _halve_wedge(part))]
    return parts


def _halve_tetra(t: np.ndarray) -> list[np.ndarray]:
    """The eight tetrahedra of one (Bey's red refinement: four corners, four of the octahedron)."""
    m = {(a, b): 0.5 * (t[a] + t[b]) for a in range(4) for b in range(a + 1, 4)}
    x0, x1, x2, x3 = t
    m01, m02, m03, m12, m13, m23 = m[0, 1], m[0, 2], m[0, 3], m[1, 2], m[1, 3], m[2, 3]
    return [np.array(c) for c in ([x0, m01, m02, m03], [m01, x1, m12, m13], [m02, m12, x2, m23], [m03, m13, m23, x3],
                                  [m01, m02, m03, m13], [m01, m02, m12, m13], [m02, m03, m13, m23], [m02, m12, m13, m23])]


def _halve_wedge(w: np.ndarray) -> list[np.ndarray]:
    """The eight wedges of one: the four triangles of the halved cross-section, in two layers."""
    bottom, top = w[:3], w[3:]
    middle = 0.5 * (bottom + top)
    return [np.vstack([a, b]) for lo, hi in ((bottom, middle), (middle, top))
            for a, b in zip(_halve_triangle(lo), _halve_triangle(hi))]


def _halve_triangle(t: np.ndarray) -> list[np.ndarray]:
    """The four triangles of one, by its edges' midpoints."""
    m01, m12, m02 = 0.5 * (t[0] + t[1]), 0.5 * (t[1] + t[2]), 0.5 * (t[0] + t[2])
    return [np.array(c) for c in ([t[0], m01, m02], [m01, t[1], m12], [m02, m12, t[2]], [m01, m12, m02])]


def _map(kind: str, reference_nodes: np.ndarray, element_nodes: np.ndarray) -> np.ndarray:
    """Physical coordinates (E, n, d) of reference points (n, d) in each element (E, m, d)."""
    if kind in ("triangle", "tetra"):  # affine: x = x0 + sum_a xi_a (x_a - x0)
        base = element_nodes[:, :1, :]
        edges = element_nodes[:, 1:, :] - base
        return base + np.einsum("na,eai->eni", reference_nodes, edges)
    n, _ = _shape(kind, reference_nodes)
    return np.einsum("qn,eni->eqi", n, element_nodes)


@njit(cache=True)
def _rasterise(corners, owner, lower, spacing, counts, element):
    """Marks in ``element`` (flattened grid, C order) the element holding each cell centre."""
    dim = corners.shape[2]
    for s in range(corners.shape[0]):
        lo = np.empty(dim, np.int64)
        hi = np.empty(dim, np.int64)
        for a in range(dim):
            cmin, cmax = corners[s, 0, a], corners[s, 0, a]
            for k in range(1, dim + 1):
                cmin = min(cmin, corners[s, k, a])
                cmax = max(cmax, corners[s, k, a])
            lo[a] = max(int(np.floor((cmin - lower[a]) / spacing - 0.5)), 0)
            hi[a] = min(int(np.ceil((cmax - lower[a]) / spacing - 0.5)), counts[a] - 1)
        # barycentric coordinates by the inverse of the edge matrix
        mat = np.empty((dim, dim))
        for a in range(dim):
            for k in range(dim):
                mat[a, k] = corners[s, k + 1, a] - corners[s, 0, a]
        inv = np.linalg.inv(mat)
        tol = 1e-12
        if dim == 2:
            for i in range(lo[0], hi[0] + 1):
                for j in range(lo[1], hi[1] + 1):
                    px = lower[0] + (i + 0.5) * spacing - corners[s, 0, 0]
                    py = lower[1] + (j + 0.5) * spacing - corners[s, 0, 1]
                    b1 = inv[0, 0] * px + inv[0, 1] * py
                    b2 = inv[1, 0] * px + inv[1, 1] * py
                    if b1 >= -tol and b2 >= -tol and b1 + b2 <= 1.0 + tol:
                        flat = i * counts[1] + j
                        if element[flat] < 0:
                            element[flat] = owner[s]
        else:
            for i in range(lo[0], hi[0] + 1):
                for j in range(lo[1], hi[1] + 1):
                    for k in range(lo[2], hi[2] + 1):
                        px = lower[0] + (i + 0.5) * spacing - corners[s, 0, 0]
                        py = lower[1] + (j + 0.5) * spacing - corners[s, 0, 1]
                        pz = lower[2] + (k + 0.5) * spacing - corners[s, 0, 2]
                        b1 = inv[0, 0] * px + inv[0, 1] * py + inv[0, 2] * pz
                        b2 = inv[1, 0] * px + inv[1, 1] * py + inv[1, 2] * pz
                        b3 = inv[2, 0] * px + inv[2, 1] * py + inv[2, 2] * pz
                        if b1 >= -tol and b2 >= -tol and b3 >= -tol and b1 + b2 + b3 <= 1.0 + tol:
                            flat = (i * counts[1] + j) * counts[2] + k
                            if element[flat] < 0:
                                element[flat] = owner[s]


def read_mesh(path, unit: float = 1.0, dim: int | None = None) -> VolumeMesh:
    """A volume mesh from a file meshio reads, its coordinates times ``unit`` [m per file unit].
    ``dim`` None: 3 when the file has 3-D elements, else 2 (the z coordinate must then be
    constant). Named groups come from Gmsh physical names (``$PhysicalNames``), meshio's cell
    and point sets (Abaqus ``*Elset``/``*Nset``, Exodus side and node sets); a physical group of
    a lower dimension (a boundary line or face) becomes a node group."""
    import meshio

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"mesh file {path} not found")
    try:
        # .msh is also ANSYS's extension: meshio would try that reader first and print its failure
        mesh = meshio.read(path, file_format="gmsh" if path.suffix.lower() == ".msh" else None)
    except (Exception, SystemExit) as exc:  # meshio raises ReadError, others, or exits on a malformed Gmsh file
        raise ValueError(f"{path}: meshio could not read it ({exc or type(exc).__name__})") from None
    return mesh_from_meshio(mesh, unit=unit, dim=dim, source=str(path))


def mesh_from_meshio(mesh, unit: float = 1.0, dim: int | None = None, source: str = "") -> VolumeMesh:
    """A :class:`VolumeMesh` from a ``meshio.Mesh`` (see :func:`read_mesh`)."""
    if not unit > 0:
        raise ValueError(f"unit must be positive, got {unit!r}")
    kinds = [block.type for block in mesh.cells]
    present = [ELEMENT_DIMENSION[k] for k in kinds if k in ELEMENT_DIMENSION]
    if not present:
        raise ValueError(f"{source or 'mesh'}: no volume elements (triangle, quad, tetra, hexahedron, wedge); it has {sorted(set(kinds))}")
    dim = dim or max(present)
    points = np.asarray(mesh.points, dtype=float) * unit
    if dim == 2:
        if points.shape[1] == 3 and np.ptp(points[:, 2]) > 1e-9 * max(np.ptp(points[:, :2]), 1e-300):
            raise ValueError(f"{source or 'mesh'}: a 2-D mesh must lie in a plane z = constant (plane strain in x-y)")
        points = points[:, :2]
    blocks, element_groups, node_groups = [], {}, {}
    names = {int(tag): name for name, (tag, *_rest) in getattr(mesh, "field_data", {}).items()}
    physical = mesh.cell_data.get("gmsh:physical")
    offset = 0
    volume_block_offsets = {}
    for b, block in enumerate(mesh.cells):
        if ELEMENT_DIMENSION.get(block.type) == dim:
            volume_block_offsets[b] = offset
            blocks.append(ElementBlock(block.type, np.asarray(block.data, dtype=np.int64)))
            if physical is not None:
                for tag in np.unique(physical[b]):
                    name = names.get(int(tag), str(int(tag)))
                    found = offset + np.flatnonzero(physical[b] == tag)
                    element_groups[name] = np.concatenate([element_groups.get(name, np.zeros(0, np.int64)), found])
            offset += block.data.shape[0]
        elif physical is not None:  # a boundary group: its nodes
            for tag in np.unique(physical[b]):
                name = names.get(int(tag), str(int(tag)))
                found = np.unique(np.asarray(block.data)[physical[b] == tag])
                node_groups[name] = np.union1d(node_groups.get(name, np.zeros(0, np.int64)), found)
    for name, per_block in getattr(mesh, "cell_sets", {}).items():
        if name.startswith("gmsh:"):
            continue
        found = [volume_block_offsets[b] + np.asarray(ids, dtype=np.int64)
                 for b, ids in enumerate(per_block) if b in volume_block_offsets and ids is not None and len(ids)]
        if found:
            element_groups[name] = np.concatenate(found)
    for name, ids in getattr(mesh, "point_sets", {}).items():
        node_groups[name] = np.asarray(ids, dtype=np.int64)
    result = VolumeMesh(points, tuple(blocks), element_groups, node_groups, source)
    volume, _ = result.volumes_and_centroids()
    if not np.all(volume > 0):
        raise ValueError(f"{source or 'mesh'}: {int(np.sum(volume <= 0))} element(s) of zero volume")
    return result
