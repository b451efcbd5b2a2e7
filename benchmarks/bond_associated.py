"""The bond-associated correspondence model against the point-wise one with its zero-energy
penalty, in the same command:

1. the force evaluation's cost per bond (elastic and unsaturated Cam-Clay laws) on the coarse
   seed specimen's cloud (2-D) and on a 3-D block: medians of ``--repeats``;
2. the coarse seed 000 specimen (``pd-compression-coarse``: 2-D, 30 kPa suction, 40 load steps
   to 7.5 %), run as ``poromech run`` runs it with ``numerics.formulation`` set to each: the
   load curves (peak, strain at the peak, final stress, the largest difference at a step
   relative to the peak), the iterations and wall time, and the bands (the last frame's
   plastic shear strain: relative L2 difference, correlation, and each one's largest value);
3. with ``--seed``: the same on the paper's specimen (``pd-unsaturated-compression`` at 30 kPa,
   3-D), much longer.

    python benchmarks/bond_associated.py [--repeats 9] [--seed]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np
from newton import run_compression  # the sibling benchmark's scenario run

from poromech.studies import one_blas_thread


def evaluation_cost(repeats: int) -> None:
    from poromech.geometry.cloud import box_grid
    from poromech.geometry.families import build_families
    from poromech.materials import elastic_law
    from poromech.peridynamics.bond_associated import BondAssociatedModel
    from poromech.peridynamics.model import CorrespondenceModel
    from poromech.scenarios import loader
    from poromech.scenarios.pd_compression import build_specimen

    seed = build_specimen(loader.load("pd-compression-coarse").model)
    cam_clay, seed_model = seed.model.law, seed.model
    elastic = elastic_law(young_modulus=50e6, poisson_ratio=0.3)
    block = box_grid([0.0] * 3, [0.2] * 3, 0.01)
    clouds = [("seed specimen 2-D", seed_model.cloud, seed_model.families), ("3-D block", block, build_families(block, 0.03))]
    print(f"\nforce evaluation, {numba.config.NUMBA_NUM_THREADS} threads, medians of {repeats}")
    print(f"  {'cloud':18} {'points':>7} {'bonds':>9} {'law':>10} {'point-wise ns/bond':>19} {'bond-assoc. ns/bond':>20} {'ratio':>6}")
    rng = np.random.default_rng(0)
    for name, cloud, families in clouds:
        for law_name, law in (("elastic", elastic), ("cam-clay", cam_clay)):
            if law is cam_clay and cloud.dim != 2:
                continue
            strain0 = seed_model.initial_strain[:1].repeat(cloud.size, 0) if law is cam_clay else None
            state0 = seed.model.point_state(seed.state0)[:1].repeat(cloud.size, 0) if law is cam_clay else np.zeros((cloud.size, 0))
            point = CorrespondenceModel(cloud, families, law, 90e6, 0.005, initial_strain=strain0)
            bond = BondAssociatedModel(cloud, families, law, 90e6, initial_strain=strain0)
            u = rng.normal(0.0, 1e-5, (cloud.size, cloud.dim))
            times = []
            for model in (point, bond):
                state = model.material_state(state0)
                model.evaluate(u, state)
                samples = []
                for _ in range(repeats):
                    tic = time.perf_counter()
                    model.evaluate(u, state)
                    samples.append(time.perf_counter() - tic)
                times.append(statistics.median(samples) / families.size * 1e9)
            print(f"  {name:18} {cloud.size:7,d} {families.size:9,d} {law_name:>10} {times[0]:19.1f} {times[1]:20.1f} "
                  f"{times[1] / times[0]:6.1f}")


def run(name: str, overrides: list[str]) -> dict:
    wall, summary, rows, band = run_compression(name, overrides)
    return {"wall": wall, "summary": summary, "band": band, "strain": np.array([float(r["axial_strain"]) for r in rows]),
            "stress": np.array([float(r["axial_stress_Pa"]) for r in rows])}


def compare(title: str, name: str, overrides: list[str]) -> None:
    runs = {f: run(name, overrides + [f"numerics.formulation={f}"]) for f in ("point", "bond-associated")}
    point, bond = runs["point"], runs["bond-associated"]
    print(f"\n{title}")
    print(f"  {'formulation':16} {'wall s':>7} {'iterations':>11} {'peak kPa':>9} {'at strain':>9} {'final kPa':>9} "
          f"{'largest plastic shear':>22}")
    for label, r in runs.items():
        peak = int(np.argmax(r["stress"]))
        print(f"  {label:16} {r['wall']:7.1f} {r['summary']['total_iterations']:11d} {r['stress'][peak] / 1e3:9.1f} "
              f"{r['strain'][peak]:9.4f} {r['stress'][-1] / 1e3:9.1f} {r['band'].max():22.4f}")
    difference = np.max(np.abs(bond["stress"] - point["stress"])) / point["stress"].max()
    band_difference = np.linalg.norm(bond["band"] - point["band"]) / np.linalg.norm(point["band"])
    correlation = np.corrcoef(point["band"], bond["band"])[0, 1]
    print(f"  load curves: largest difference at a step {difference:.2%} of the point-wise peak; bands at the last "
          f"step: relative L2 difference {band_difference:.2%}, correlation {correlation:.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--seed", action="store_true", help="add the paper's 3-D specimen (long)")
    args = parser.parse_args()
    with one_blas_thread():
        evaluation_cost(args.repeats)
        compare("coarse seed specimen (pd-compression-coarse, 2-D, dx = 5 mm, 30 kPa)", "pd-compression-coarse", [])
        if args.seed:
            compare("seed specimen (pd-unsaturated-compression, 3-D, 30 kPa)", "pd-unsaturated-compression",
                    ["sweep.values=[30e3]"])


if __name__ == "__main__":
    main()
