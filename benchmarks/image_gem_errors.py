"""The image pipeline's closed-loop errors against sensor noise, pixel size and speckle size, on
seed 002's 41-rod packing consolidating under 20 kPa (the example ``image-gem-closed-loop``: one
DEM-fluid run, photographed by each camera in turn).

Prints one row per camera: the rms strain error (absolute, and over the rms strain), the contact
force error (norm of the error over the norm of the DEM forces) and the sigma'_yy error over the
applied stress, each also from GEM on the true strains over the same network (GEM's own share),
the grains that failed, and the time to measure one image. Errors are the worst over the loaded images (those
with at least half the final rms strain). A camera whose photographs the default ZNCC threshold
refuses is reported as refused, then measured with a threshold of 0.5. Run: ``.venv/bin/python benchmarks/image_gem_errors.py``
(about 15 minutes on 2 cores; needs ``pip install 'poromech[dic]'``).
"""

from __future__ import annotations

import dataclasses
import time

from poromech.errors import SolverError
from poromech.imaging import closed_loop as cl
from poromech.imaging import pipeline as pl
from poromech.progress import Progress
from poromech.scenarios import image_closed_loop, image_gem, loader

# (pixel [m], speckle [px], noise [-]); the first is the example's camera
CAMERAS = [(1e-4, 4.0, 0.01), (1e-4, 4.0, 0.0), (1e-4, 4.0, 0.03), (1e-4, 4.0, 0.1),
           (2e-4, 4.0, 0.01), (5e-5, 4.0, 0.01), (1e-4, 2.0, 0.01), (1e-4, 8.0, 0.01)]
IMAGE_STEPS = "[2000, 6000, 15000, 40000]"
LOOSE_CORRELATION = 0.5  # the grains' ZNCC threshold for a camera the default one refuses


def main() -> None:
    scenario = loader.load("image-gem-closed-loop", [f"synthetic.image_steps={IMAGE_STEPS}"]).model
    spec = scenario.synthetic
    packing, states = image_closed_loop.consolidation_states(spec, Progress(quiet=True))
    elasticity = image_closed_loop.rod_elasticity(scenario, packing.radii)
    dic_settings, gem_settings = image_gem.settings(scenario)
    print("pixel_mm speckle_px noise | strain_rms_error strain_rel | force_rel (true strains) | sigma_err (true strains) "
          "| failed s_per_image")
    for pixel, speckle, noise in CAMERAS:
        camera = {"pixel": pixel, "speckle_px": speckle, "blur_px": spec.blur_px, "noise": noise}
        sequence, truths, discs = cl.photograph(states[1:], states[0], packing.radii, elasticity, packing.length,
                                                gem_settings.friction, camera, spec.margin, spec.seed)
        grains = image_gem.grains_of(sequence.reference, discs.labels(), pixel, scenario.grains)
        disc_of_grain = cl.grain_to_disc(grains.centroids, discs.centres)
        t0 = time.perf_counter()
        try:
            results, threshold = pl.measure(sequence, grains, dic_settings, gem_settings), ""
        except SolverError as refusal:  # too noisy for the default threshold: say so, then look past it
            print(f"{pixel * 1e3:8.3g} {speckle:10.3g} {noise:5.3g} | refused: {refusal}", flush=True)
            loose = dataclasses.replace(dic_settings, min_correlation=LOOSE_CORRELATION)
            t0 = time.perf_counter()
            results, threshold = pl.measure(sequence, grains, loose, gem_settings), f" (ZNCC >= {LOOSE_CORRELATION})"
        per_image = (time.perf_counter() - t0) / len(results)
        rows = []
        for r, truth in zip(results, truths):
            exact = cl.with_true_strains(r, truth, grains, disc_of_grain, gem_settings)
            rows.append(cl.errors(r, truth, disc_of_grain, spec.stress, exact))
        scale = max(row["strain_rms"] for row in rows)
        loaded = [row for row in rows if row["strain_rms"] >= 0.5 * scale]
        worst = lambda key: max(row[key] for row in loaded)  # noqa: E731
        print(f"{pixel * 1e3:8.3g} {speckle:10.3g} {noise:5.3g} | {worst('strain_rms_error'):16.2e} "
              f"{max(row['strain_rms_error'] / row['strain_rms'] for row in loaded):10.1%} | {worst('force_relative_error'):9.1%} "
              f"({worst('force_relative_error_true_strains'):5.1%}) | {worst('effective_stress_error'):9.1%} "
              f"({worst('effective_stress_error_true_strains'):5.1%}) | "
              f"{sum(row['grains_failed'] for row in rows):6d} {per_image:11.1f}{threshold}", flush=True)


if __name__ == "__main__":
    main()
