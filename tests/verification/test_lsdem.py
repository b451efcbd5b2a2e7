"""Level-set DEM: grain geometry against closed forms (converging with the grid), node contacts
against the penetration the geometry predicts, conservation in free collisions, an ellipse
settling on its flat side, Eq. 16 against the wall stress, and the disc limit against the disc
DEM."""

import csv
import json

import numpy as np
import pytest

from poromech.cli import main
from poromech.granular import level_set as ls
from poromech.granular import lsdem
from poromech.granular.contact_stress import effective_stress
from poromech.granular.dem import DEM2D, ContactLaw, DiscPacking, expand_radii, polydisperse_packing
from poromech.granular.contact_stress import read_contacts_csv

ELASTIC = ContactLaw(2e4, 9e3, 0.0, 0.0)


MASS_TOLERANCE = 0.2  # relative error of mass properties <= MASS_TOLERANCE (h / smallest semi-axis)^2


@pytest.mark.parametrize("h", [0.002, 0.001, 0.0005])
def test_2d_mass_properties_against_closed_forms(h):
    """Area and polar moment (per unit density) of a disc (r = 10 mm) and an ellipse (10 x 5 mm),
    within a tolerance falling with the square of the grid spacing h."""
    a, b = 0.01, 0.005
    disc, ellipse = ls.disc(a, h, 0.001), ls.ellipse(a, b, h, 0.001)
    checks = [(disc.volume, np.pi * a * a, a), (disc.second_moment[0], 0.5 * np.pi * a**4, a),
              (ellipse.volume, np.pi * a * b, b), (ellipse.second_moment[0], np.pi * a * b * (a * a + b * b) / 4, b)]
    for measured, exact, size in checks:
        assert abs(measured / exact - 1) <= MASS_TOLERANCE * (h / size) ** 2


@pytest.mark.parametrize("h", [0.002, 0.001])
def test_3d_mass_properties_against_closed_forms(h):
    """Volume and inertia tensor of an ellipsoid (10 x 6 x 4 mm) and a sphere (r = 10 mm) within
    the same h^2 tolerance; the ellipsoid's products of inertia vanish to it too."""
    a, b, c = 0.01, 0.006, 0.004
    volume = 4.0 / 3.0 * np.pi * a * b * c
    moments = volume / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    e = ls.ellipsoid(a, b, c, h, 0.002)
    tolerance = MASS_TOLERANCE * (h / c) ** 2
    assert abs(e.volume / volume - 1) <= tolerance
    assert np.max(np.abs(np.diag(e.second_moment) / moments - 1)) <= tolerance
    assert np.max(np.abs(e.second_moment - np.diag(np.diag(e.second_moment)))) <= tolerance * moments.min()
    s = ls.sphere(a, h, 0.002)
    assert abs(s.volume / (4.0 / 3.0 * np.pi * a**3) - 1) <= MASS_TOLERANCE * (h / a) ** 2
    assert np.max(np.abs(np.diag(s.second_moment) / (0.4 * 4.0 / 3.0 * np.pi * a**5) - 1)) <= MASS_TOLERANCE * (h / a) ** 2


def test_nodes_lie_on_the_surface_at_the_chosen_spacing():
    d = ls.disc(0.01, 0.0005, 0.001)
    assert np.max(np.abs(np.linalg.norm(d.nodes, axis=1) - 0.01)) < 1e-5
    gaps = np.linalg.norm(np.diff(np.vstack([d.nodes, d.nodes[:1]]), axis=0), axis=1)
    assert gaps == pytest.approx(np.full(len(gaps), 2 * np.pi * 0.01 / len(gaps)), rel=2e-3)
    e = ls.ellipsoid(0.01, 0.006, 0.004, 0.001, 0.002)
    f = np.sqrt(np.sum((e.nodes / [0.01, 0.006, 0.004]) ** 2, axis=1)) - 1.0
    gradient = np.linalg.norm(e.nodes / np.array([0.01, 0.006, 0.004]) ** 2, axis=1) / (f + 1.0)
    # distance from the true surface within the trilinear interpolant's own offset, h^2 / (4 rho)
    # with rho = c^2 / a the smallest radius of curvature
    assert np.max(np.abs(f) / gradient) < e.spacing**2 / (4 * 0.004**2 / 0.01)
    nearest = ls.cKDTree(e.nodes).query(e.nodes, k=2)[0][:, 1]  # Poisson disc, then snapped
    assert nearest.min() >= 0.002 * 0.95 and np.median(nearest) < 0.0025


@pytest.mark.slow
def test_shapes_from_labelled_images_and_voxels():
    """A disc (r = 16 px) and a sphere (r = 10 px) drawn as labels: area, volume and centroid
    recovered through the distance transform (smoothed by half a pixel) within 1 % and a tenth of
    a pixel."""
    pixel = 0.0005
    i, j = np.mgrid[0:80, 0:60]
    centre = np.array([30.3, 25.6])
    labels = np.where((i + 0.5 - centre[0]) ** 2 + (j + 0.5 - centre[1]) ** 2 < 16.0**2, 7, 0)
    (label, shape, centroid), = ls.shapes_from_labels(labels, pixel, 0.001)
    assert label == 7
    assert shape.volume == pytest.approx(np.pi * (16 * pixel) ** 2, rel=1e-2)
    assert np.linalg.norm(centroid - centre * pixel) < 0.1 * pixel
    k = np.mgrid[0:28, 0:28, 0:28]
    ball = np.where(np.sum((k + 0.5 - 14.0) ** 2, axis=0) < 10.0**2, 1, 0)
    (_, sphere, centroid), = ls.shapes_from_labels(ball, pixel, 0.0015)
    assert sphere.volume == pytest.approx(4 / 3 * np.pi * (10 * pixel) ** 3, rel=1e-2)
    assert np.linalg.norm(centroid - 14.0 * pixel) < 0.1 * pixel


def icosphere(radius, subdivisions):
    t = (1 + 5**0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=float)
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6],
         [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
         [8, 6, 7], [9, 8, 1]]
    verts, faces = list(v / np.linalg.norm(v, axis=1)[:, None]), [tuple(x) for x in f]
    for _ in range(subdivisions):
        cache, new = {}, []
        def middle(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]
        for a, b, c in faces:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return radius * np.array(verts), np.array(faces)


def test_shape_from_a_closed_mesh():
    """An icosphere mesh: the inside by winding number, the volume within 0.5 % of the
    polyhedron's own (divergence theorem)."""
    v, f = icosphere(0.01, 3)
    exact = np.sum(np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]]))) / 6.0
    shape = ls.shape_from_mesh(v, f, 0.001, 0.002)
    assert shape.volume == pytest.approx(exact, rel=5e-3)
    assert ls.winding_number(np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0]]), np.ascontiguousarray(v[f])) == \
        pytest.approx([1.0, 0.0], abs=1e-9)


def pair_of_discs(radius, overlap, node_spacing, law=ELASTIC, grid_cells=20):
    shape = ls.disc(radius, radius / grid_cells, node_spacing)
    grains = lsdem.GrainSet([shape], [0, 0], np.array([[0.0, 0.0], [2 * radius - overlap, 0.0]]), np.array([0.0, 0.3]),
                            1250.0, 0.0254)
    return lsdem.LSDEM(grains, law, [-1, 1, -1, 1]), shape


@pytest.mark.parametrize("node_spacing", [0.0005, 0.00025])
def test_disc_pair_node_forces_against_the_geometry(node_spacing):
    """Two discs (R = 10 mm, grid R / 50) overlapping by delta = 0.2 mm: the summed node force
    equals k_n times the nodes' exact penetrations (each node of one disc inside the other, both
    ways) to 1 % (the bilinear grid's error, about h^2 / (8 R), against 0.1 mm deep nodes), and the
    continuum law F = 2 (k_n / s) (4/3) delta sqrt(2 R* delta), R* = R / 2
    (the overlap delta - x^2 / (2 R*) integrated along each surface), to 5 %."""
    radius, overlap = 0.01, 0.0002
    sim, shape = pair_of_discs(radius, overlap, node_spacing, grid_cells=50)
    expected = 0.0
    for a, b, theta in ((0, 1, 0.0), (1, 0, 0.3)):
        c, s = np.cos(theta), np.sin(theta)
        nodes = sim.x[a] + shape.nodes @ np.array([[c, -s], [s, c]]).T
        depth = np.maximum(0.0, radius - np.linalg.norm(nodes - sim.x[b], axis=1))
        expected += ELASTIC.normal_stiffness * depth.sum()
    force = -sim.pair_force[0, 0]  # disc 0 is pushed to -x
    assert force == pytest.approx(expected, rel=1e-2)
    continuum = 2 * ELASTIC.normal_stiffness / node_spacing * 4 / 3 * overlap * np.sqrt(radius * overlap)
    assert force == pytest.approx(continuum, rel=5e-2)
    assert abs(sim.pair_force[0, 1]) < 1e-2 * force


def test_disc_on_a_wall_against_the_geometry():
    """A disc pressed 0.2 mm into the bottom wall: F = (k_w / s) (4/3) delta sqrt(2 R delta)
    to 5 % (one side only: a wall has no nodes)."""
    radius, overlap, spacing = 0.01, 0.0002, 0.00025
    shape = ls.disc(radius, radius / 20, spacing)
    sim = lsdem.LSDEM(lsdem.GrainSet([shape], [0], np.array([[0.0, radius - overlap]]), np.zeros(1), 1250.0, 0.0254),
                      ELASTIC, [-1, 1, 0, 1])
    continuum = ELASTIC.normal_stiffness / spacing * 4 / 3 * overlap * np.sqrt(2 * radius * overlap)
    assert sim.force[0, 1] == pytest.approx(continuum, rel=5e-2)
    assert sim.wall_force[2] == pytest.approx(-sim.force[0, 1], rel=1e-12)


def test_head_on_collision_restitution_is_one():
    """Undamped, frictionless discs meeting head-on leave with their approach speed (within
    1 %: nodes entering and leaving contact make the spring piecewise) and momentum kept to
    round-off."""
    sim, _ = pair_of_discs(0.01, -0.001, 0.0005)
    sim.v[:] = [[0.1, 0.0], [-0.1, 0.0]]
    for _ in range(20_000):
        sim.step()
        if sim.x[1, 0] - sim.x[0, 0] > 0.021 and sim.v[1, 0] > 0:
            break
    assert (sim.v[1, 0] - sim.v[0, 0]) / 0.2 == pytest.approx(1.0, abs=1e-2)
    assert np.allclose(sim.linear_momentum(), 0.0, atol=1e-15)


def free_collision_3d(friction):
    shape = ls.superquadric(0.012, 0.006, 0.005, 4.0, 4.0, 0.0012, 0.0015)
    rng = np.random.default_rng(3)
    grains = lsdem.GrainSet([shape], [0, 0], np.array([[0.0, 0.0, 0.0], [0.024, 0.003, -0.002]]),
                            lsdem.random_orientations(2, 3, rng), 1250.0)
    sim = lsdem.LSDEM(grains, ContactLaw(2e4, 9e3, friction, 0.0), [-1, 1, -1, 1, -1, 1])
    sim.v[:] = [[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0]]
    sim.set_angular_velocity([[5.0, 0.0, 10.0], [0.0, -4.0, 0.0]])
    return sim


def test_free_collision_of_elongated_3d_grains_conserves_momenta_and_energy():
    """Two spinning superellipsoids (24 x 12 x 10 mm) collide, undamped. With friction: linear
    and angular momentum kept to round-off. Frictionless: after the collision the total energy
    is the initial one within 0.2 %, and within 2 % during it (the half-step offset of the
    velocities in the energy sum)."""
    sim = free_collision_3d(0.5)
    p0, l0 = sim.linear_momentum(), sim.angular_momentum()
    touched = 0
    for _ in range(6000):
        sim.step()
        touched += bool(np.any(sim.depth > 0))
    assert touched > 20
    assert np.allclose(sim.linear_momentum(), p0, rtol=0, atol=1e-14)
    assert np.allclose(sim.angular_momentum(), l0, rtol=0, atol=1e-14 * max(1.0, np.abs(l0).max()) + 1e-18)
    sim = free_collision_3d(0.0)
    e0 = sim.kinetic_energy() + sim.potential_energy()
    energies = []
    for _ in range(6000):
        sim.step()
        energies.append(sim.kinetic_energy() + sim.potential_energy())
    drift = np.array(energies) / e0 - 1.0
    assert not np.any(sim.depth > 0)
    assert abs(drift[-1]) < 2e-3
    assert np.max(np.abs(drift)) < 2e-2


def test_ellipse_dropped_on_a_plane_rests_on_its_flat_side():
    """An ellipse (a = 2 b) released tilted by 60 degrees, under gravity and damping, comes to
    rest with its long axis horizontal and its centroid b above the floor."""
    a, b = 0.01, 0.005
    shape = ls.ellipse(a, b, 0.0005, 0.0005)
    grains = lsdem.GrainSet([shape], [0], np.array([[0.0, 0.02]]), np.array([np.pi / 3]), 1250.0, 0.0254)
    sim = lsdem.LSDEM(grains, ContactLaw(2e4, 9e3, 0.5, 0.3), [-1, 1, 0, 1], gravity=[0.0, -9.81])
    for _ in range(40_000):
        sim.step()
        if sim.steps > 2000 and sim.kinetic_energy() < 1e-12:
            break
    assert abs(np.sin(sim.theta[0])) < 0.05
    assert sim.x[0, 1] == pytest.approx(b, abs=0.05 * b)


@pytest.mark.parametrize("aggregate", [False, True])
def test_static_packing_contact_stress_equals_wall_stress(aggregate):
    """A random packing of ellipses and discs compressed and relaxed to static equilibrium:
    sigma' = (1/V) sum sym(f (x) l) over the exported contacts (Eq. 16, walls with their lever
    arms) equals the boundary stress (1/V) sum_walls f (x) x_c to 1e-6 relative, per node
    contact or aggregated per pair, and its normal components the wall stress."""
    shapes = [ls.ellipse(0.006, 0.003, 0.0005, 0.0008), ls.disc(0.004, 0.0005, 0.0008)]
    grains, walls = lsdem.random_packing(shapes, [8, 8], 0.80, 1250.0, seed=4, length=0.0254)
    sim = lsdem.grow(lsdem.LSDEM(grains, ContactLaw(2e4, 9e3, 0.5, 0.7), walls), stages=10, steps=500)
    sim.run(2000, np.array([0.0, 0.0, 0.0, -0.03 * (walls[3] - walls[2]) / (2000 * sim.dt)]))
    sim.relax(1e-10, 400_000)
    contacts = sim.contacts(aggregate=aggregate)
    sigma = effective_stress(contacts, sim.volume, include_walls=True)
    wall = sim.wall_stress()
    on_walls = contacts.particle_b < 0
    boundary = np.einsum("ci,cj->ij", contacts.force[on_walls], contacts.point[on_walls]) / sim.volume
    assert wall[1] < 0
    assert np.max(np.abs(sigma - 0.5 * (boundary + boundary.T))) < 1e-6 * abs(wall[1])
    assert sigma[1, 1] == pytest.approx(wall[1], rel=1e-6)
    assert sigma[0, 0] == pytest.approx(wall[0], rel=1e-6)


def test_disc_limit_matches_the_disc_dem_contact_by_contact():
    """LS discs keeping only the deepest node of each pair (and of each grain on each wall) are the
    disc DEM's one spring per contact: on the same compressed random packing every contact force
    F agrees within k_n e + |F| s / (2 r_min), e = h^2 / (8 r) + (s / 2)^2 / (2 R*): the bilinear
    grid's offset of the surface (h = r / GRID_CELLS, largest on the largest disc) and the deepest
    node's distance from the line of centres, at most half the node spacing s, which lowers the
    depth by the lens's curvature (R* = r_a r_b / (r_a + r_b) >= r_min / 2) and tilts the normal,
    the other disc's gradient there, by up to s / (2 r_min); the wall forces within k_n e per wall
    contact."""
    law = ContactLaw(2e4, 9e3, 0.0, 0.7)
    packing, target = polydisperse_packing((3, 17), (0.020, 0.007), 0.80, 0.0254, 1250.0, seed=2)
    discs = expand_radii(DEM2D, packing, target, law, stages=10, steps=1000)
    for _ in range(500):  # 2 % axial strain: overlaps of about 0.1 mm
        discs.step(np.array([0.0, 0.0, 0.0, -0.02 * (packing.walls[3] - packing.walls[2]) / (500 * discs.dt)]))
    sim = ls_discs_like(packing, law, discs.dt)
    assert len(discs.pair_keys) > 20
    touching = sim.depth.reshape(-1) > 0
    assert np.count_nonzero(touching) == len(discs.pair_keys)
    where = np.searchsorted(sim.keys, discs.pair_keys)
    assert np.array_equal(sim.keys[where], discs.pair_keys)
    r_min, r_max = packing.radii.min(), packing.radii.max()
    spacing = r_max / NODES_PER_RADIUS
    geometric = (r_max / GRID_CELLS) ** 2 / (8 * r_max) + (spacing / 2) ** 2 / r_min
    tilt = np.linalg.norm(discs.contact_force, axis=1) * spacing / (2 * r_min)
    assert np.all(np.linalg.norm(sim.pair_force[where] - discs.contact_force, axis=1) < law.normal_stiffness * geometric + tilt)
    wall_contacts = np.array([np.count_nonzero(sim.contacts().particle_b < 0)])
    assert np.max(np.abs(sim.wall_force - discs.wall_force)) < wall_contacts * law.normal_stiffness * geometric


GRID_CELLS, NODES_PER_RADIUS = 50, 80  # per disc radius: grid spacing r / 50, node spacing r / 80


def ls_discs_like(packing, law, time_step):
    # one node spacing for all radii, as the function takes: r_max / NODES_PER_RADIUS
    return lsdem.discs_as_level_sets(packing, law, packing.radii.max() / NODES_PER_RADIUS, GRID_CELLS, "deepest", time_step)


@pytest.mark.slow
def test_disc_limit_oedometer_of_a_square_lattice_against_the_closed_form():
    """Four columns of four touching discs (r = 5 mm) between walls, compressed by 5 %: each column
    is five springs k_n in series (three between discs, two at the walls), so the constrained
    modulus is E = k_n (4 rows 2 r) / (5 (2 r) L) = 4 k_n / (5 L). The disc DEM and the LS discs
    with one node per contact both reproduce it within 1 % at the end of a slow loading."""
    r, length, rows = 0.005, 0.0254, 4
    law = ContactLaw(2e4, 9e3, 0.0, 0.7)
    centres = 2 * r * (np.stack(np.meshgrid(np.arange(rows), np.arange(rows), indexing="ij"), -1).reshape(-1, 2) + 0.5)
    walls = np.array([0.0, 2 * r * rows, 0.0, 2 * r * rows])
    packing = DiscPacking(centres, np.full(len(centres), r), walls.copy(), length, 1250.0)
    discs = DEM2D(packing, law)
    sim = ls_discs_like(DiscPacking(centres.copy(), np.full(len(centres), r), walls.copy(), length, 1250.0), law, discs.dt)
    steps, strain = 4000, 0.05
    speed = np.array([0.0, 0.0, 0.0, -strain * walls[3] / (steps * discs.dt)])
    for _ in range(steps):
        discs.step(speed)
        sim.step(speed)
    exact = 4 * law.normal_stiffness / (5 * length)
    for model in (discs, sim):
        assert -model.wall_stress()[1] / strain == pytest.approx(exact, rel=1e-2)


SMALL_RUN = ["--set", "packing.growth_stages=4", "--set", "packing.growth_steps=300", "--set", "loading.steps=600",
             "--set", "loading.record_every=50", "--set", "loading.relax_tolerance=1e-7"]


def test_lsdem_oedometer_scenario(tmp_path):
    """The seed example at a coarse node spacing and a short loading: Eq. 16 from the exported
    node contacts equals the wall stress after the final relaxation, and the files are there,
    the contact file in the format `poromech stress` reads."""
    out = tmp_path / "run"
    assert main(["run", "lsdem-oedometer", "--out", str(out), "--quiet", "--set", "sweep.values=[0.002]", *SMALL_RUN]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["grains"] == 41 and summary["node_contacts"] > 41
    assert summary["contact_wall_relative_difference"] < 1e-5
    assert summary["constrained_modulus_Pa"] > 0
    for name in ("oedometer.csv", "contacts_final.csv", "figures/stress_strain.png", "figures/grains.png"):
        assert (out / name).is_file(), name
    with open(out / "oedometer.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert rows[0]["case"] == "node_spacing=0.002"
    assert float(rows[-2]["axial_strain"]) == pytest.approx(0.10, rel=1e-6)
    contacts = read_contacts_csv(out / "contacts_final.csv")
    assert contacts.size > summary["node_contacts"]  # the node contacts between grains and those on the walls
    assert list((out / "fields").glob("*/series.pvd"))


@pytest.mark.slow
def test_lsdem_modulus_falls_with_the_node_spacing(tmp_path):
    """Halving the surface-node spacing doubles the nodes in each contact: the constrained
    modulus rises about in proportion (exponent between -1.6 and -0.6 here; the seed example's
    four spacings give about -1.15), and the summary names the spacing of seed 002's modulus."""
    out = tmp_path / "sweep"
    assert main(["run", "lsdem-oedometer", "--out", str(out), "--quiet", "--set", "sweep.values=[0.002, 0.001]", *SMALL_RUN]) == 0
    summary = json.loads((out / "summary.json").read_text())
    moduli = [case["constrained_modulus_Pa"] for case in summary["cases"]]
    assert moduli[1] > 1.5 * moduli[0]
    assert -1.6 < summary["modulus_node_spacing_exponent"] < -0.6
    assert (out / "figures/modulus_node_spacing.png").is_file()
    assert 1e-4 < summary["node_spacing_for_reference_modulus_m"] < 1e-2


@pytest.mark.slow
def test_dem_fluid_consolidation_with_level_set_discs(tmp_path):
    """dem-consolidation with its rods as LS-DEM discs: the contact-force stress plus the pore
    pressure still carries the applied stress (Terzaghi's partition within 3 %), the pore
    pressure decays, and the per-node stiffness makes the skeleton stiffer than one spring per
    contact (a larger fitted constrained modulus on the same packing)."""
    fitted = {}
    for name, extra in (("discs", []), ("level set", ["level_set.node_spacing=0.0007"])):
        out = tmp_path / name.replace(" ", "_")
        args = ["run", "dem-consolidation", "--out", str(out), "--quiet"]
        for item in ("packing.small_count=60", "packing.large_count=6", "load.steps=6000", "fluid.permeability=3e-10", *extra):
            args += ["--set", item]
        assert main(args) == 0
        summary = json.loads((out / "summary.json").read_text())
        fitted[name] = summary["constrained_modulus_Pa"]
        assert summary["max_partition_error"] < 0.03
        with open(out / "consolidation.csv") as handle:
            p = np.array([float(row["pore_pressure_bottom_Pa"]) for row in csv.DictReader(handle)])
        assert p.max() > 0.5 * 2e4 and p[-1] < 0.3 * p.max()
    assert fitted["level set"] > 1.5 * fitted["discs"]
