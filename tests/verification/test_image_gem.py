"""Photographs -> DIC -> GEM -> sigma' against synthetic photographs whose truth is known: rigid
motion and uniform strain of one speckled disc (accuracy tightening with resolution), the whole
chain on a small consolidating packing, and bad inputs refused by name."""

import json

import numpy as np
import pytest

pytest.importorskip("spam", reason="the image correlation needs the optional extra poromech[dic]")

from poromech.cli import main  # noqa: E402
from poromech.imaging import dic, images, segmentation, synthetic  # noqa: E402
from poromech.io.results import read_csv  # noqa: E402
from poromech.scenarios import loader  # noqa: E402

ONE_CLASS = (segmentation.GrainClass("rod", 0.0, 1.0, 21.5e6, 0.49),)
# one isolated disc with its true labels: only the blur touches its outline, so one edge pixel is left out


def one_disc(radius_px: float, noise: float = 0.01, seed: int = 3):
    pixel = 1e-4
    size = int(2 * radius_px + 40)
    camera = synthetic.Camera(size, size, pixel, speckle_px=4.0, blur_px=0.6, noise=noise)
    centre = np.array([[0.5 * (size - 1) * pixel] * 2])
    discs = synthetic.SpeckledDiscs(centre, np.array([radius_px * pixel]), camera, seed)
    grains = segmentation.describe_grains(discs.labels(), pixel, ONE_CLASS)
    return discs, grains, pixel


def test_rigid_translation_and_rotation_recovered_to_a_small_fraction_of_a_pixel_and_degree():
    """A 40-pixel disc moved by (3.37, -1.21) pixels and turned by 3 degrees, 1 % noise: the
    centroid within 0.02 pixel, the rotation within 0.02 degree, no strain beyond 2e-4."""
    discs, grains, pixel = one_disc(40)
    u = np.array([[3.37, -1.21]]) * pixel
    angle = np.deg2rad(3.0)
    f = synthetic.deformation_gradients(np.zeros((1, 3)), np.array([angle]))
    m = dic.correlate(discs.render(), discs.render(u, f), grains, edge=1)
    assert m.status == ["ok"]
    assert np.abs(m.displacement - u).max() / pixel < 0.02
    assert abs(np.rad2deg(m.rotation[0] - angle)) < 0.02
    assert np.abs(m.strain).max() < 2e-4


@pytest.mark.parametrize("radius_px, tolerance", [(20, 1e-3), (40, 2.5e-4), (60, 1.1e-4)])
def test_uniform_strain_recovered_within_a_tolerance_that_tightens_with_resolution(radius_px, tolerance):
    """A known strain (1e-3, -2e-3, 5e-4) with a 2-degree turn on a disc of 20, 40 and 60 pixels
    (1 % noise): every component within the tolerance, which falls as 1/R^2, as the affine
    registration's Gauss-Newton spread does (0.4e-3, 0.95e-4, 0.4e-4 measured over four speckle
    patterns; tolerance about 2.5 times it), and that reported spread bounds the error."""
    discs, grains, _ = one_disc(radius_px)
    strain = np.array([[1e-3, -2e-3, 5e-4]])
    f = synthetic.deformation_gradients(strain, np.array([np.deg2rad(2.0)]))
    m = dic.correlate(discs.render(), discs.render(np.zeros((1, 2)), f), grains, edge=1)
    error = np.abs(m.strain - strain)
    assert error.max() < tolerance
    assert np.all(error < 4 * m.strain_std + 2e-5)  # the reported spread is an honest one


def test_full_chain_on_a_small_consolidating_packing(tmp_path):
    """16 rods consolidating under 20 kPa, photographed at 0.1 mm per pixel with 1 % noise and
    read back from PNG files: every grain followed, every DEM contact found, grain strains within
    15 % (rms), forces within 30 % (norm), sigma'_yy within 8 % of the applied stress of the DEM's
    truth and sigma'_yy + p within 8 % of the applied stress (measured: 7.2 %, 18 %, 5.1 %, 5.7 %)."""
    out = tmp_path / "run"
    code = main(["run", "image-gem-closed-loop", "--out", str(out), "--quiet", "--set", "synthetic.packing.large_count=2",
                 "--set", "synthetic.packing.small_count=14", "--set", "synthetic.image_steps=[2000, 8000]",
                 "--set", "gem.samples=5"])
    assert code == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["grains"] == 16 and s["grains_failed"] == 0
    rows = (out / "closed_loop_errors.csv").read_text().splitlines()
    header = rows[0].split(",")
    for row in rows[1:]:
        value = dict(zip(header, map(float, row.split(","))))
        assert value["contacts_missed"] == 0
    assert s["strain_relative_error"] < 0.15
    assert s["force_relative_error"] < 0.30
    assert s["effective_stress_error"] < 0.08
    assert s["partition_error"] < 0.08
    for name in ("grains.csv", "outlines.csv", "strains.csv", "forces.csv", "effective_stress.csv", "images/reference.png",
                 "figures/force_chains.png", "figures/stress_partition.png", "figures/closed_loop_errors.png"):
        assert (out / name).is_file(), name


def test_photographs_from_files_give_what_the_closed_loop_measured(tmp_path):
    """The closed loop's photographs, labels and times.csv given back as [images]: the same
    sigma' image by image (the same pipeline from the same files), and the pore pressure and
    applied stress columns carried into effective_stress.csv."""
    loop = tmp_path / "loop"
    assert main(["run", "image-gem-closed-loop", "--out", str(loop), "--quiet", "--set", "synthetic.packing.large_count=2",
                 "--set", "synthetic.packing.small_count=14", "--set", "synthetic.image_steps=[2000, 8000]", "--set", "gem.samples=0"]) == 0
    folder = loop / "images"
    (tmp_path / "own.toml").write_text(
        f'kind = "image-gem"\n[images]\nreference = "{folder / "reference.png"}"\n'
        f'files = ["{folder / "image_000.png"}", "{folder / "image_001.png"}"]\n'
        f'times_file = "{folder / "times.csv"}"\nlabels = "{folder / "labels.png"}"\npixel_size = 1e-4\n[gem]\nsamples = 0\n')
    own = tmp_path / "own"
    assert main(["run", str(tmp_path / "own.toml"), "--out", str(own), "--quiet"]) == 0
    expected, found = read_csv(loop / "effective_stress.csv"), read_csv(own / "effective_stress.csv")
    assert np.allclose(found["syy_Pa"], expected["syy_Pa"], rtol=1e-9)
    assert np.allclose(found["effective_plus_pressure_Pa"], expected["effective_plus_pressure_Pa"], rtol=1e-9)
    assert (own / "figures" / "stress_partition.png").is_file()


def test_images_of_different_sizes_are_refused():
    with pytest.raises(ValueError, match="every image must have the reference's size"):
        images.ImageSequence(np.zeros((10, 10)), (np.zeros((10, 12)),), np.array([1.0]), 1e-4)


def test_a_label_image_that_does_not_match_is_refused():
    from poromech.scenarios.image_gem import GrainsSpec, grains_of

    with pytest.raises(ValueError, match="the label image is 12 x 10 pixels, the reference 10 x 10"):
        grains_of(np.zeros((10, 10)), np.ones((10, 12), dtype=int), 1e-4, GrainsSpec())


def test_a_grain_without_texture_is_refused_by_name():
    discs, grains, _ = one_disc(20)
    flat = np.where(grains.labels > 0, 0.5, 0.05)
    with pytest.raises(ValueError, match="grain 1 .* has no texture to correlate"):
        dic.check_texture(flat, grains)


def _photographs(folder, count=2, size=(40, 40)):
    rng = np.random.default_rng(0)
    names = []
    for k in range(count + 1):
        name = f"p{k}.png"
        images.write_image(folder / name, rng.random(size if k == 0 else (40, 40)), bits=8)
        names.append(name)
    return names


@pytest.mark.parametrize("extra, message", [
    ("", "give the photographs' times as exactly one of times or times_file"),
    ("times = [1.0]", "1 times for 2 images"),
    ("times = [2.0, 1.0]", "image times must be finite and increasing"),
])
def test_missing_or_bad_times_are_refused(tmp_path, extra, message):
    names = _photographs(tmp_path)
    (tmp_path / "s.toml").write_text(f'kind = "image-gem"\n[images]\nreference = "{names[0]}"\nfiles = {names[1:]!r}\n'
                                     f"pixel_size = 1e-4\n{extra}\n".replace("'", '"'))
    with pytest.raises(loader.ScenarioError, match=message):
        loader.load(str(tmp_path / "s.toml"), [])


def test_a_photograph_of_another_size_is_refused_before_any_work(tmp_path):
    names = _photographs(tmp_path, size=(30, 40))
    (tmp_path / "s.toml").write_text(f'kind = "image-gem"\n[images]\nreference = "{names[0]}"\nfiles = ["{names[1]}", "{names[2]}"]\n'
                                     "pixel_size = 1e-4\ntimes = [1.0, 2.0]\n")
    with pytest.raises(loader.ScenarioError, match="image p1.png is 40 x 40 pixels, the reference 40 x 30"):
        loader.load(str(tmp_path / "s.toml"), [])


def test_segmentation_finds_touching_speckled_discs_and_their_areas():
    """Four speckled discs (two of them touching) segmented on the photograph: four grains, each
    area within 5 % of the disc's and each centroid within a pixel (the touching pair shares the
    watershed's boundary, which need not be their radical line)."""
    pixel = 1e-4
    camera = synthetic.Camera(160, 160, pixel, noise=0.01)
    centres = np.array([[0.004, 0.004], [0.0079, 0.004], [0.004, 0.011], [0.011, 0.011]])
    radii = np.array([0.002, 0.0019, 0.0025, 0.003])
    discs = synthetic.SpeckledDiscs(centres, radii, camera, seed=1)
    labels = segmentation.segment_grains(discs.render(), min_diameter_px=30)
    grains = segmentation.describe_grains(labels, pixel, ONE_CLASS)
    assert grains.count == 4
    nearest = np.argmin(np.linalg.norm(grains.centroids[:, None] - centres[None], axis=2), axis=1)
    assert sorted(nearest) == [0, 1, 2, 3]
    assert np.all(np.abs(grains.areas / (np.pi * radii[nearest] ** 2) - 1) < 0.05)
    assert np.all(np.linalg.norm(grains.centroids - centres[nearest], axis=1) < 1.0 * pixel)


def test_a_label_file_of_another_size_is_refused_before_any_work(tmp_path):
    import imageio.v3 as iio

    names = _photographs(tmp_path)
    iio.imwrite(tmp_path / "labels.png", np.ones((30, 40), dtype=np.uint16))
    (tmp_path / "s.toml").write_text(f'kind = "image-gem"\n[images]\nreference = "{names[0]}"\nfiles = ["{names[1]}", "{names[2]}"]\n'
                                     'pixel_size = 1e-4\ntimes = [1.0, 2.0]\nlabels = "labels.png"\n')
    with pytest.raises(loader.ScenarioError, match="the label image is 40 x 30 pixels, the reference 40 x 40"):
        loader.load(str(tmp_path / "s.toml"), [])


def test_photographs_without_grains_are_refused_before_any_work(tmp_path):
    names = _photographs(tmp_path)  # noise, no 5 mm grain in 40 x 40 pixels of 0.1 mm
    (tmp_path / "s.toml").write_text(f'kind = "image-gem"\n[images]\nreference = "{names[0]}"\nfiles = ["{names[1]}", "{names[2]}"]\n'
                                     'pixel_size = 1e-4\ntimes = [1.0, 2.0]\n')
    with pytest.raises(loader.ScenarioError, match="no grain of at least grains.min_diameter = 0.005 m"):
        loader.load(str(tmp_path / "s.toml"), [])
