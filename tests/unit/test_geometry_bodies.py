"""Bodies from meshes and surfaces, and regions of them (poromech.geometry.mesh, .surfaces,
.regions): volumes against the exact ones, groups read from files, regions selecting exactly
the expected points."""

import math

import meshio
import numpy as np
import pytest
from scipy.spatial import Delaunay  # triangulates the 2-D lattice only (3-D lattices give slivers)

from poromech.geometry.mesh import mesh_from_meshio, read_mesh
from poromech.geometry.regions import Body, Box, HalfSpace, MeshGroup, NearSurface, Plane
from poromech.geometry.surfaces import ClosedPolygon, ClosedSurface, read_surface


def lattice(n, dim):
    axis = np.linspace(0.0, 1.0, n + 1)
    return np.stack(np.meshgrid(*(axis,) * dim, indexing="ij"), axis=-1).reshape(-1, dim)


def cube_tetra(n=4, jitter=0.0, seed=1):
    """The unit cube in tetrahedra: each of n^3 cubes split into six along its main diagonal
    (Kuhn's conforming split), interior nodes jittered."""
    hexes = cube_hexahedra(n, jitter, seed)
    kuhn = [[0, 1, 2, 6], [0, 2, 3, 6], [0, 3, 7, 6], [0, 7, 4, 6], [0, 4, 5, 6], [0, 5, 1, 6]]
    cells = np.concatenate([hexes.cells[0].data[:, t] for t in kuhn])
    return meshio.Mesh(hexes.points, [("tetra", cells)])


def cube_hexahedra(n=3, jitter=0.0, seed=2):
    """The unit cube in n^3 hexahedra, interior nodes jittered (trilinear, warped faces)."""
    pts = lattice(n, 3)
    interior = np.all((pts > 0) & (pts < 1), axis=1)
    pts[interior] += jitter / n * np.random.default_rng(seed).uniform(-1, 1, (interior.sum(), 3))
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)
    cells = [[idx[i, j, k], idx[i + 1, j, k], idx[i + 1, j + 1, k], idx[i, j + 1, k],
              idx[i, j, k + 1], idx[i + 1, j, k + 1], idx[i + 1, j + 1, k + 1], idx[i, j + 1, k + 1]]
             for i in range(n) for j in range(n) for k in range(n)]
    return meshio.Mesh(pts, [("hexahedron", np.array(cells))])


def cylinder_wedges(sides=24, layers=3, radius=0.5, height=2.0):
    """A polygonal cylinder (a prism of ``sides``) in wedges: a fan of triangles extruded."""
    angle = 2 * math.pi * np.arange(sides) / sides
    ring = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    section = np.vstack([[0.0, 0.0], ring])
    fan = np.array([[0, 1 + i, 1 + (i + 1) % sides] for i in range(sides)])
    z = np.linspace(0.0, height, layers + 1)
    pts = np.vstack([np.column_stack([section, np.full(len(section), zi)]) for zi in z])
    m = len(section)
    cells = np.array([[*(f + l * m), *(f + (l + 1) * m)] for l in range(layers) for f in fan])
    exact = 0.5 * sides * radius**2 * math.sin(2 * math.pi / sides) * height
    return meshio.Mesh(pts, [("wedge", cells)]), exact


@pytest.mark.parametrize("make, exact", [(lambda: cube_tetra(4, 0.15), 1.0), (lambda: cube_hexahedra(3, 0.3), 1.0),
                                         (lambda: cylinder_wedges()[0], cylinder_wedges()[1])])
def test_element_volumes_and_centroids_sum_to_the_exact_body(make, exact):
    mesh = mesh_from_meshio(make())
    cloud = mesh.cloud().cloud
    assert cloud.volumes.sum() == pytest.approx(exact, rel=1e-12)
    # the first moment too: the volume-weighted centroids give the body's centroid
    centre = cloud.volumes @ cloud.positions / cloud.volumes.sum()
    expected = [0.5, 0.5, 0.5] if exact == 1.0 else [0.0, 0.0, 1.0]
    assert centre == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("make, per_direction", [(lambda: cube_tetra(3, 0.2), 2), (lambda: cube_hexahedra(2, 0.3), 3),
                                                 (lambda: cylinder_wedges(12, 2)[0], 2)])
def test_material_points_split_each_element_exactly(make, per_direction):
    mesh = mesh_from_meshio(make())
    points = mesh.particles(per_direction).cloud
    assert points.size == mesh.element_count * per_direction**3
    assert points.volumes.sum() == pytest.approx(mesh.volume(), rel=1e-12)
    assert np.all(points.volumes > 0)


def test_triangles_and_quads_in_plane_strain():
    pts = lattice(4, 2)
    tri = meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("triangle", Delaunay(pts).simplices)])
    mesh = mesh_from_meshio(tri)
    assert mesh.dim == 2 and mesh.cloud(thickness=0.1).cloud.volumes.sum() == pytest.approx(0.1, rel=1e-12)
    points = mesh.particles(3, thickness=0.1).cloud
    assert points.size == 9 * mesh.element_count and points.volumes.sum() == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(ValueError, match="positive thickness"):
        mesh.cloud()
    tilted = meshio.Mesh(np.column_stack([pts, pts[:, 0]]), [("triangle", Delaunay(pts).simplices)])
    with pytest.raises(ValueError, match="plane z = constant"):
        mesh_from_meshio(tilted, dim=2)


def test_grid_clipped_to_a_mesh_approaches_its_volume():
    mesh = mesh_from_meshio(cylinder_wedges(48, 2)[0])
    exact = mesh.volume()
    errors = [abs(mesh.grid_inside(h).cloud.volumes.sum() - exact) / exact for h in (0.1, 0.025, 0.0125)]
    assert errors[-1] < 0.005 and errors[0] > errors[1] > errors[2]  # measured 2.2, 0.87, 0.24 % (not monotone between)
    inside = mesh.grid_inside(0.05)
    assert np.all(np.hypot(inside.cloud.positions[:, 0], inside.cloud.positions[:, 1]) <= 0.5)


def test_gmsh_file_with_physical_groups_and_regions_on_a_meshed_box(tmp_path):
    """A unit cube in hexahedra written as Gmsh 2.2 with a volume group and a boundary face group;
    regions select exactly the expected points."""
    cube = cube_hexahedra(4)
    pts = cube.points
    top = np.array([[a, b, c, d] for a, b, c, d in cube.cells[0].data[:, 4:] if np.all(pts[[a, b, c, d], 2] == 1.0)])
    centres = pts[cube.cells[0].data].mean(axis=1)
    volume_tag = np.where(centres[:, 0] < 0.5, 1, 2)
    mesh = meshio.Mesh(pts, [("hexahedron", cube.cells[0].data), ("quad", top)],
                       cell_data={"gmsh:physical": [volume_tag, np.full(len(top), 3)],
                                  "gmsh:geometrical": [volume_tag, np.full(len(top), 3)]},
                       field_data={"left": np.array([1, 3]), "right": np.array([2, 3]), "top": np.array([3, 2])})
    path = tmp_path / "cube.msh"
    meshio.write(path, mesh, file_format="gmsh22", binary=False)
    read = read_mesh(path)
    assert read.element_count == 64 and set(read.element_groups) == {"left", "right"} and "top" in read.node_groups
    body = Body.from_mesh(read.cloud(), "cube")
    x = body.positions
    assert np.array_equal(MeshGroup("left").mask(body), x[:, 0] < 0.5)
    assert np.array_equal(MeshGroup("top").mask(body), x[:, 2] > 0.75)  # the elements touching the top face
    h = 0.25
    assert np.array_equal(Plane((0, 0, 1), (0, 0, 1), 0.5 * h).mask(body), np.isclose(x[:, 2], 0.875))
    edge = Plane((0, 0, 1), (0, 0, 1), 0.5 * h) & Plane((1, 0, 0), (1, 0, 0), 0.5 * h)
    assert edge.mask(body).sum() == 4
    assert np.array_equal(HalfSpace((0.5, 0, 0), (1, 0, 0)).mask(body), x[:, 0] <= 0.5)
    assert np.array_equal((~Box((-1, -1, -1), (2, 2, 0.5))).mask(body), x[:, 2] > 0.5)
    with pytest.raises(ValueError, match="has no such group .*left, right, top"):
        MeshGroup("base").mask(body)
    with pytest.raises(ValueError, match="holds no point"):
        Box((5, 5, 5), (6, 6, 6)).select(body, "far")


def test_abaqus_sets_become_groups(tmp_path):
    cube = cube_tetra(2)
    n = len(cube.cells[0].data)
    mesh = meshio.Mesh(cube.points, cube.cells, cell_sets={"soil": [np.arange(n // 2)]},
                       point_sets={"base": np.flatnonzero(cube.points[:, 2] == 0.0)})
    path = tmp_path / "cube.inp"
    meshio.write(path, mesh)
    read = read_mesh(path)
    assert np.array_equal(np.sort(read.element_groups["soil"]), np.arange(n // 2))
    body = Body.from_mesh(read.cloud())
    base = MeshGroup("base").mask(body)
    assert base.any() and not base.all()


def test_bad_mesh_files_get_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        read_mesh(tmp_path / "missing.msh")
    (tmp_path / "junk.msh").write_text("not a mesh\n")
    with pytest.raises(ValueError, match="meshio could not read it"):
        read_mesh(tmp_path / "junk.msh")
    lines = meshio.Mesh(np.eye(3), [("line", np.array([[0, 1], [1, 2]]))])
    with pytest.raises(ValueError, match="no volume elements"):
        mesh_from_meshio(lines)


def test_closed_surface_volume_inside_and_distance(tmp_path):
    trimesh = pytest.importorskip("trimesh", reason="surface files are read by the optional extra poromech[shapes]")
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    path = tmp_path / "sphere.stl"
    sphere.export(path)
    surface = read_surface(path)
    assert surface.volume() == pytest.approx(sphere.volume, rel=1e-6)  # STL stores float32
    grid = surface.grid_inside(0.025)
    assert grid.volumes.sum() == pytest.approx(surface.volume(), rel=0.02)  # measured 0.04 %
    probes = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.7, 0.0, 0.0]])
    assert surface.contains(probes).tolist() == [True, True, False]
    assert surface.distance(probes) == pytest.approx([0.5, 0.2, 0.2], abs=0.01)  # the faceted sphere
    body = Body(grid, "sphere")
    shell = NearSurface(surface, 0.05).mask(body)
    r = np.linalg.norm(grid.positions, axis=1)
    assert np.all(r[shell] > 0.44) and np.all(r[~shell] < 0.46)
    # an open surface is refused with the reason
    open_mesh = trimesh.Trimesh(sphere.vertices, sphere.faces[1:], process=False)
    open_path = tmp_path / "open.stl"
    open_mesh.export(open_path)
    with pytest.raises(ValueError, match="not closed .watertight.: 3 edge"):
        read_surface(open_path)


def test_closed_polygon_in_plane_strain():
    square = ClosedPolygon(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]))
    assert square.area() == 2.0
    grid = square.grid_inside(0.1, thickness=0.5)
    assert grid.size == 200 and grid.volumes.sum() == pytest.approx(1.0, rel=1e-12)
    assert square.distance(np.array([[1.0, 0.5], [3.0, 0.5]])) == pytest.approx([0.5, 1.0])
    with pytest.raises(ValueError, match="not closed"):
        ClosedSurface(np.eye(3), np.array([[0, 1, 2]]))
