"""Material point throughput: material-point updates per second on the reference panels.

1. Dry reference panel (the issue's): 1 m x 2 m, dx = 0.025 m, 4 points per cell (12,800 points),
   rho = 2000 kg/m^3, E = 10 MPa, nu = 0.3, Drucker-Prager with cohesion softening linearly from
   20 to 4 kPa over an accumulated plastic strain of 0.05, phi = 20 deg, psi = 0, rough fixed base,
   rough top plate at 0.02 m/s, dt = 1e-4 s, GIMP shape functions. Timed on 1 thread and on all
   threads, in the elastic stage (first steps) and once most points are plastic.
2. A NumPy baseline in the same process: the same elastic panel, linear shape functions,
   update-stress-last, vectorised with ``np.bincount`` scatters (what one writes without Numba).
3. The two-phase version of the panel (the seed 001 example's material; solid and fluid points
   both counted), with and without the pore pressure's relaxation (``numerics.pressure_diffusion``).

    python benchmarks/mpm.py [--steps 300] [--plastic-after 4500] [--seed-panel]

``--seed-panel`` also runs the seed 001 example at its finest mesh (dx = 1.25 cm, 12,800 solid +
12,800 fluid points) and prints its time to solution (several minutes).
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from ceiling import describe, parallel_ceiling

from poromech.mpm import Grid, MPMModel, block_points
from poromech.materials import drucker_prager_law

DX, RHO, YOUNG, NU = 0.025, 2000.0, 10e6, 0.3


def reference_panel(threads: int) -> MPMModel:
    law = drucker_prager_law(young_modulus=YOUNG, poisson_ratio=NU, friction_angle=20.0, dilatancy_angle=0.0, cohesion=20e3,
                             softening="linear", softening_modulus=(4e3 - 20e3) / 0.05, residual_cohesion=4e3)
    pos, vol = block_points([0.0, 0.0], [1.0, 2.0], DX, 2)
    model = MPMModel(Grid.covering([0.0, 0.0], [1.0, 2.0], DX, padding=3), law, pos, vol, density=RHO,
                     shape="gimp", threads=threads)
    model.fixed_face(1, 0.0, side=-1, rough=True)
    model.add_plate(1, 2.0, -0.02)  # rough (no slip)
    return model


def timed(model: MPMModel, steps: int, dt: float, points: int) -> float:
    tic = time.perf_counter()
    model.advance(steps, dt)
    return points * steps / (time.perf_counter() - tic)


def numpy_baseline_rate(steps: int, dt: float = 1e-4) -> float:
    """Single-phase elastic USL step with linear shape functions in plain NumPy."""
    pos, vol = block_points([0.0, 0.0], [1.0, 2.0], DX, 2)
    x = pos[:, :2].copy()
    v = np.zeros_like(x)
    m = RHO * vol
    stress = np.zeros((len(m), 3))  # xx, yy, xy
    lam = YOUNG * NU / ((1 + NU) * (1 - 2 * NU))
    mu = YOUNG / (2 * (1 + NU))
    origin, nx, ny = np.array([-3 * DX, -3 * DX]), 47, 87
    nn = nx * ny
    node_y = origin[1] + DX * (np.arange(nn) // nx)
    fixed = node_y <= 1e-9
    plate_y = 2.0
    tic = time.perf_counter()
    for _ in range(steps):
        xi = (x - origin) / DX
        i0 = np.floor(xi).astype(np.int64)
        f = xi - i0
        wx = np.stack([1 - f[:, 0], f[:, 0]], axis=1)
        wy = np.stack([1 - f[:, 1], f[:, 1]], axis=1)
        gx = np.array([-1.0, 1.0]) / DX
        nodes = np.stack([(i0[:, 0] + a) + nx * (i0[:, 1] + b) for b in (0, 1) for a in (0, 1)], axis=1)
        w = np.stack([wx[:, a] * wy[:, b] for b in (0, 1) for a in (0, 1)], axis=1)
        g0 = np.stack([gx[a] * wy[:, b] for b in (0, 1) for a in (0, 1)], axis=1)
        g1 = np.stack([wx[:, a] * gx[b] for b in (0, 1) for a in (0, 1)], axis=1)
        flat = nodes.ravel()
        mass = np.bincount(flat, (w * m[:, None]).ravel(), nn)
        mom = [np.bincount(flat, (w * (m * v[:, c])[:, None]).ravel(), nn) for c in (0, 1)]
        fx = -np.bincount(flat, (vol[:, None] * (stress[:, [0]] * g0 + stress[:, [2]] * g1)).ravel(), nn)
        fy = -np.bincount(flat, (vol[:, None] * (stress[:, [2]] * g0 + stress[:, [1]] * g1)).ravel(), nn)
        has = mass > 0
        vn = np.zeros((nn, 2))
        vn[has, 0] = (mom[0][has] + dt * fx[has]) / mass[has]
        vn[has, 1] = (mom[1][has] + dt * fy[has]) / mass[has]
        vo = np.zeros((nn, 2))
        vo[has, 0], vo[has, 1] = mom[0][has] / mass[has], mom[1][has] / mass[has]
        vn[fixed] = 0.0
        plate = has & (node_y > plate_y - 0.5 * DX)
        vn[plate] = (0.0, -0.02)
        v += np.einsum("pk,pkc->pc", w, vn[nodes] - vo[nodes])
        x += dt * np.einsum("pk,pkc->pc", w, vn[nodes])
        lxx = np.einsum("pk,pk->p", vn[nodes, 0], g0)
        lyy = np.einsum("pk,pk->p", vn[nodes, 1], g1)
        lxy = np.einsum("pk,pk->p", vn[nodes, 0], g1) + np.einsum("pk,pk->p", vn[nodes, 1], g0)
        tr = (lxx + lyy) * dt
        stress[:, 0] += lam * tr + 2 * mu * lxx * dt
        stress[:, 1] += lam * tr + 2 * mu * lyy * dt
        stress[:, 2] += mu * lxy * dt
        vol *= 1 + tr
        plate_y -= 0.02 * dt
    return len(m) * steps / (time.perf_counter() - tic)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="timed steps per measurement")
    parser.add_argument("--plastic-after", type=int, default=4500,
                        help="steps before the plastic-stage measurement (4,500: near the peak, half the points plastic)")
    parser.add_argument("--seed-panel", action="store_true", help="also time the seed 001 example at its finest mesh")
    args = parser.parse_args()
    all_threads = numba.config.NUMBA_NUM_THREADS
    dt = 1e-4
    print(f"dry reference panel: 12,800 points, GIMP, Drucker-Prager, dt = {dt} s; {all_threads} threads available")
    rates = {}
    for threads in sorted({1, all_threads}):
        model = reference_panel(threads)
        model.advance(5, dt)  # compile
        elastic = timed(model, args.steps, dt, model.solid.size)
        model.advance(args.plastic_after, dt)
        plastic_share = float(np.mean(model.last_status > 0))
        plastic = timed(model, args.steps, dt, model.solid.size)
        rates[threads] = (elastic, plastic)
        print(f"  {threads} thread(s): elastic stage {elastic / 1e6:.2f} M updates/s; "
              f"after {args.plastic_after} steps ({plastic_share:.0%} of the points plastic) {plastic / 1e6:.2f} M updates/s")
    baseline = numpy_baseline_rate(max(args.steps // 3, 20))
    print(f"NumPy baseline (elastic, linear shapes, USL, 1 thread): {baseline / 1e6:.3f} M updates/s")
    e1 = rates[1][0]
    print(f"ratio poromech (1 thread, elastic, GIMP + MUSL) / NumPy baseline: {e1 / baseline:.1f}x")
    if all_threads > 1:
        en, pn = rates[all_threads]
        print(f"scaling 1 -> {all_threads} threads: elastic {en / e1:.2f}x, plastic {pn / rates[1][1]:.2f}x")
        print(describe(parallel_ceiling()))
        print(f"against the issue's peers on this kind of machine: GeoTaichi 1.4 M/s (2 threads) -> {pn / 1.4e6:.2f}x, "
              f"CB-Geo 0.65 M/s (1 thread) -> {rates[1][1] / 0.65e6:.2f}x (peers not run here)")

    from poromech.scenarios import loader
    from poromech.scenarios.mpm_compression import build_panel

    scn = loader.load("mpm-compression-strain-softening", ["sweep.values=[0.025]"]).model.model_copy(update={"sweep": None})
    model, _ = build_panel(scn)
    dt2 = scn.numerics.apply(model)
    model.advance(5, dt2)
    two = timed(model, args.steps, dt2, 2 * model.solid.size)
    print(f"two-phase seed panel (quarter, dx = 2.5 cm, {model.solid.size} solid + {model.solid.size} fluid points, "
          f"dt = {dt2:.3g} s): {two / 1e6:.2f} M point updates/s, {all_threads} threads")
    # the pore pressure's relaxation towards its nodal projection (numerics.pressure_diffusion): its
    # cost, from the same panel with it off and on, alternated, medians of three
    variants = {}
    for fraction in (0.0, 0.05):
        variant, _ = build_panel(scn)
        scn.numerics.apply(variant)
        variant.pressure_diffusion = fraction
        variant.advance(5, dt2)
        variants[fraction] = variant
    rates_ab = {fraction: [] for fraction in variants}
    for _ in range(3):
        for fraction, variant in variants.items():
            rates_ab[fraction].append(timed(variant, args.steps, dt2, 2 * variant.solid.size))
    off, on = (float(np.median(rates_ab[f])) for f in (0.0, 0.05))
    print(f"  pressure diffusion 0.05: {on / 1e6:.2f} M point updates/s against {off / 1e6:.2f} off "
          f"({off / on:.2f}x the time, medians of 3)")
    if args.seed_panel:
        from poromech.io.results import ResultWriter
        from poromech.progress import Progress
        from poromech.scenarios.mpm_compression import run_case
        import tempfile
        from pathlib import Path

        fine = loader.load("mpm-compression-strain-softening", ["sweep.values=[0.0125]"]).model.model_copy(update={"sweep": None})
        with tempfile.TemporaryDirectory() as tmp:
            tic = time.perf_counter()
            result = run_case(fine, ResultWriter(Path(tmp)), Progress(quiet=True), "", False)
            print(f"seed 001 panel with strain softening, finest mesh (dx = 1.25 cm): {time.perf_counter() - tic:.1f} s to solution, "
                  f"{result.summary['steps']} steps, peak {result.summary['peak_force_N'] / 1e3:.1f} kN")


if __name__ == "__main__":
    main()
