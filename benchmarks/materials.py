"""Throughput of the constitutive kernels: points updated per second, 1 thread and all threads.

For each law, 1,000,000 points take three kinds of step through
``poromech.materials.batch.batch_update``: an elastic step; a large plastic step (random strains of
several times the yield strain, the hardest case for the local Newton solve); and a small plastic
step continuing 5 % further along the same strain path from the state the large step left on the
yield surface (the typical step of a load-stepped simulation). The best of several repeats is
reported, after a warm-up call that compiles the kernels. A vectorised NumPy linear-elastic update of the same
points runs in the same process as a baseline.

    python benchmarks/materials.py [--points N] [--repeats R]
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from poromech.materials import cam_clay, drucker_prager, elastic
from poromech.materials.batch import batch_update

E, NU = 50e6, 0.3
K, G = elastic.moduli_from_young(E, NU)


def cases(n: int, rng: np.random.Generator):
    """(name, update, params, state, elastic strains, plastic strains)."""
    iso = np.zeros((n, 6))
    iso[:, :3] = -100e3 / K / 3  # elastic strain of p' = -100 kPa
    small = iso + rng.normal(0.0, 2e-5, (n, 6))
    large = iso + rng.normal(0.0, 3e-3, (n, 6))
    large[:, :3] -= 4e-3
    out = []
    out.append(("elastic", elastic.update, elastic.params(K, G), np.zeros((n, 0)), small, large))
    prm = drucker_prager.params(K, G, 30.0, 20e3, dilatancy_angle=10.0, softening="linear", softening_modulus=-2e5, residual_cohesion=4e3)
    dp_small = rng.normal(0.0, 2e-5, (n, 6))
    dp_small[:, :3] -= 1e-4
    dp_large = rng.normal(0.0, 3e-3, (n, 6))
    out.append(("drucker-prager", drucker_prager.update, prm, np.zeros((n, 9)), dp_small, dp_large))
    for label, unsat in (("cam-clay", False), ("cam-clay unsaturated", True)):
        prm = cam_clay.params(
            critical_state_slope=1.0, compression_index=0.11, swelling_index=0.03, initial_specific_volume=2.0,
            bulk_modulus=K, shear_modulus=G, unsaturated=unsat, ncl_void_ratio_at_unit_pressure=1.507,
            bonding_a=0.1, bonding_b=0.35,
        )
        # lightly over-consolidated (p_c = -130 kPa at p' = -100 kPa) so the small step stays elastic
        state = np.tile(cam_clay.initial_state(-130e3, 30e3 if unsat else 0.0, 0.32 if unsat else 1.0, prm), (n, 1))
        out.append((label, cam_clay.update, prm, state, small, large))
    return out


def timed(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        tic = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - tic)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    n = args.points
    rng = np.random.default_rng(0)
    threads = numba.config.NUMBA_NUM_THREADS
    print(f"{n:,} points, best of {args.repeats}; {os.cpu_count()} CPUs, Numba threads available: {threads}")

    # baseline: vectorised NumPy Hooke's law on the same array layout
    strain = rng.normal(0.0, 1e-4, (n, 6))

    def numpy_hooke():
        vol = strain[:, :3].sum(axis=1, keepdims=True) / 3.0
        stress = 2.0 * G * strain
        stress[:, :3] += (3.0 * K * vol) - 2.0 * G * vol
        return stress

    t_numpy = timed(numpy_hooke, args.repeats)
    print(f"NumPy vectorised Hooke (stress only, no tangent): {n / t_numpy / 1e6:8.2f} M points/s")
    print()
    header = f"{'law':<22} {'step':<15} {'plastic %':>9} {'1 thread':>12} {f'{threads} threads':>12} {'speed-up':>9}"
    print(header)
    print("-" * len(header))
    for name, update, params, state0, small, large in cases(n, rng):
        batch = batch_update(update)
        stress = np.zeros((n, 6))
        state_new = np.zeros_like(state0)
        tangent = np.zeros((n, 6, 6))
        status = np.zeros(n, dtype=np.int64)
        steps = [("elastic", state0, small)] + ([("plastic, large", state0, large)] if name != "elastic" else [])
        for step, state_old, strains in steps:
            run = lambda: batch(params, strains, state_old, stress, state_new, tangent, status)  # noqa: E731
            run()  # compile / warm up
            if np.any(status < 0):
                raise SystemExit(f"{name}: {np.sum(status < 0)} points failed to converge")
            plastic = 100.0 * np.mean(status > 0)
            rates = []
            for t in (1, threads):
                numba.set_num_threads(t)
                rates.append(n / timed(run, args.repeats))
            numba.set_num_threads(threads)
            print(f"{name:<22} {step:<15} {plastic:9.1f} {rates[0] / 1e6:9.2f} M/s {rates[1] / 1e6:9.2f} M/s {rates[1] / rates[0]:8.2f}x")
            if step == "plastic, large":
                # continue 5 % further along the same path from the converged state
                on_surface = state_new.copy()
                further = large + 0.05 * (large - small)
                steps.append(("plastic, small", on_surface, further))


if __name__ == "__main__":
    main()
