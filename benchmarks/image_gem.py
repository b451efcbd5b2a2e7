"""Time to measure photographs of seed 002's 41-rod packing (the closed loop's images, 0.1 mm
pixels), stage by stage, and the DIC stage against spam's own discrete DIC (``spam.DIC.ddic``, one
process) on the same first image and labels, both starting from rest.

Prints the medians of REPEATS runs: DIC per image (poromech's per-grain loop on spam's
registration), contacts + GEM with 20 bootstrap re-solutions per image, and the ratio to ddic
with both one's rms strain error against the photographs' truth. Run:
``.venv/bin/python benchmarks/image_gem.py`` (needs ``pip install 'poromech[dic]'``).
"""

from __future__ import annotations

import contextlib
import io
import statistics
import time

import numpy as np

from poromech.imaging import closed_loop as cl
from poromech.imaging import dic
from poromech.imaging import images as im
from poromech.imaging import pipeline as pl
from poromech.progress import Progress
from poromech.scenarios import image_closed_loop, image_gem, loader

REPEATS = 3


def photographs():
    scenario = loader.load("image-gem-closed-loop", []).model
    spec = scenario.synthetic
    packing, states = image_closed_loop.consolidation_states(spec, Progress(quiet=True))
    elasticity = image_closed_loop.rod_elasticity(scenario, packing.radii)
    camera = {"pixel": spec.pixel_size, "speckle_px": spec.speckle_px, "blur_px": spec.blur_px, "noise": spec.noise}
    sequence, truths, discs = cl.photograph(states[1:], states[0], packing.radii, elasticity, packing.length, 0.6, camera,
                                            spec.margin, spec.seed)
    labels = discs.labels()
    grains = image_gem.grains_of(sequence.reference, labels, spec.pixel_size, scenario.grains)
    return scenario, sequence, labels, grains, truths[0].strains[cl.grain_to_disc(grains.centroids, discs.centres)]


def ddic_maps(reference, image, labels):
    import spam.DIC

    count = int(labels.max())
    with contextlib.redirect_stdout(io.StringIO()):  # ddic prints a table and a progress bar
        out = spam.DIC.ddic(reference[None].astype("<f4"), image[None].astype("<f4"), labels[None].astype("<u4"),
                            labelsToCorrelate=np.arange(1, count + 1), PhiField=np.tile(np.eye(4), (count + 1, 1, 1)),
                            processes=1, twoD=True, correlateRigid=False, margin=8, maxIter=50, deltaPhiMin=1e-5)
    phi, status = out[0], out[1]
    return np.array([im.pixel_to_world_tensor(phi[g][1:3, 1:3]) for g in range(1, count + 1)]), status[1:count + 1] == 2


def main() -> None:
    scenario, sequence, labels, grains, first_truth = photographs()
    dic_settings, gem_settings = image_gem.settings(scenario)
    print(f"{grains.count} grains, {len(sequence.images)} images of {sequence.shape[1]} x {sequence.shape[0]} pixels")
    dic_times, gem_times = [], []
    for _ in range(REPEATS):
        guess, dic_run, gem_run = None, 0.0, 0.0
        for image in sequence.images:
            t0 = time.perf_counter()
            motions = dic.correlate(sequence.reference, image, grains, guess, margin=dic_settings.margin, edge=dic_settings.edge)
            t1 = time.perf_counter()
            pl.forces_and_stress(grains, motions, gem_settings)
            t2 = time.perf_counter()
            guess = pl.next_guess(guess, motions)
            dic_run, gem_run = dic_run + t1 - t0, gem_run + t2 - t1
        dic_times.append(dic_run / len(sequence.images))
        gem_times.append(gem_run / len(sequence.images))
    print(f"DIC per image (median of {REPEATS}): {statistics.median(dic_times):.2f} s "
          f"({statistics.median(dic_times) / grains.count * 1e3:.0f} ms per grain)")
    print(f"contacts + GEM (20 bootstrap re-solutions) per image: {statistics.median(gem_times):.2f} s")

    first = sequence.images[0]
    ours, theirs = [], []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        motions = dic.correlate(sequence.reference, first, grains, margin=dic_settings.margin, edge=dic_settings.edge)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        f_ddic, converged = ddic_maps(sequence.reference, first, labels)
        theirs.append(time.perf_counter() - t0)
    both = converged & motions.ok
    ddic_strain = dic.GrainMotions(f_ddic, np.zeros((grains.count, 2)), np.ones(grains.count), np.zeros((grains.count, 3))).strain
    rms = lambda strain: float(np.sqrt(np.mean((strain[both] - first_truth[both]) ** 2)))  # noqa: E731
    print(f"first image from rest: poromech {statistics.median(ours):.2f} s, spam ddic {statistics.median(theirs):.2f} s "
          f"(ratio {statistics.median(ours) / statistics.median(theirs):.2f}); {both.sum()} grains converged in both; "
          f"rms strain error against the truth: poromech {rms(motions.strain):.2e}, ddic {rms(ddic_strain):.2e} "
          f"(rms strain {float(np.sqrt(np.mean(first_truth[both] ** 2))):.2e})")


if __name__ == "__main__":
    main()
