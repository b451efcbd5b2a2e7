"""Peridynamic fracture against fracture mechanics, on the two specimens of
:mod:`poromech.peridynamics.fracture_specimens`, on finer and finer clouds at three spacings
per horizon (E = 10 GPa, nu = 0.25, G_c = 100 J/m^2, plane strain, ADR load steps):

* the centre-cracked plate (W = 0.1 m, 2a = 0.04 m), the horizon shrinking against the crack
  (delta = a/2, a/4, a/8), solved on a quarter behind two mirror planes (the same load curve
  as the whole plate's, tests/verification/test_fracture.py): the largest stress of the load
  curve (where the crack starts to run, the step where it runs bisected four times) against
  Feddersen's K_I = K_Ic, and the stress at which the first bond breaks;
* the pure-shear strip (H = 0.02 m, eight heights long): the separation at which the crack
  first runs (more than ten re-equilibrations in a step) and the one at which it runs through
  the strip, as energy release rates W H over G_c, and the energy the crack dissipated (the
  grips' work less the energy still stored, F D / 2) over G_c times the crack's growth.

    python benchmarks/fracture.py [--plates 30 60] [--strips 10 20] [--fine]
                                  [--formulations point bond-associated]

``--fine`` adds the 120-cell plate and the 40-cell strip.
Each specimen runs with the point-wise correspondence model (G_s = 0.1) and the bond-associated
one (:mod:`poromech.peridynamics.bond_associated`, no penalty, its own critical stretch).
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from poromech.peridynamics.fracture_specimens import center_cracked_plate, load_until_the_crack_runs, pure_shear_strip
from poromech.peridynamics.solvers import QuasiStaticSolver
from poromech.studies import one_blas_thread


def plate_row(cells: int, formulation: str) -> str:
    plate = center_cracked_plate(cells, formulation=formulation, quarter=True)
    model = plate.problem.model
    tic = time.perf_counter()
    solver = QuasiStaticSolver(plate.problem, 1e-6)
    first = solver.solve(np.zeros((model.size, 2)), model.material_state(np.zeros((model.size, 0))), 1e-5)
    first_break = plate.mean_stress(first.force) / float(plate.damage.stretch_ratios(first.u).max())
    run = load_until_the_crack_runs(plate, solver, 1.2e-4, 48, refinements=4)
    wall = time.perf_counter() - tic
    return (f"{formulation:>15} {cells:5d} {model.size:7,d} {model.families.size:9,d} "
            f"{model.families.horizon / plate.half_length:7.3f} "
            f"{run.peak_stress / 1e6:9.3f} {plate.critical_stress / 1e6:9.3f} {run.peak_stress / plate.critical_stress:9.3f} "
            f"{first_break / plate.critical_stress:14.3f} {run.iterations:10,d} {wall:7.1f}")


def strip_row(cells: int, formulation: str) -> str:
    strip = pure_shear_strip(cells, formulation=formulation)
    model = strip.problem.model
    tic = time.perf_counter()
    steps = 80
    final = 1.5 * strip.critical_separation
    run = load_until_the_crack_runs(strip, QuasiStaticSolver(strip.problem, 1e-6), final, steps, max_passes=10,
                                    through_passes=100_000, stop_at=strip.width - 2 * strip.height)
    wall = time.perf_counter() - tic
    gc = 100.0
    thickness = model.cloud.thickness
    first = strip.energy_release_rate(run.running_separation) / gc if run.running_separation else float("nan")
    # the crack ran through in the last step: between the step before and the last
    through = [strip.energy_release_rate(d) / gc for d in run.separations[-2:]]
    stored = 0.5 * run.stresses[-1] * strip.width * thickness * run.separations[-1]
    growth = run.tips[-1] - run.tips[0]
    dissipated = (run.external_work(strip) - stored) / (gc * growth * thickness)
    return (f"{formulation:>15} {cells:5d} {model.size:7,d} {model.families.horizon * 1e3:6.2f} {first:9.3f} "
            f"{through[0]:6.3f}-{through[1]:5.3f} {growth * 1e3:7.1f} {dissipated:10.3f} {run.iterations:10,d} {wall:7.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plates", type=int, nargs="*", default=[30, 60])
    parser.add_argument("--strips", type=int, nargs="*", default=[10, 20])
    parser.add_argument("--fine", action="store_true", help="add the 120-cell plate and the 40-cell strip")
    parser.add_argument("--formulations", nargs="*", default=["point", "bond-associated"],
                        choices=["point", "bond-associated"])
    args = parser.parse_args()
    plates = args.plates + ([120] if args.fine else [])
    strips = args.strips + ([40] if args.fine else [])
    print(f"E = 10 GPa, nu = 0.25, G_c = 100 J/m^2, plane strain, 3 spacings per horizon; "
          f"{numba.config.NUMBA_NUM_THREADS} threads")
    with one_blas_thread():
        if plates:
            print("centre-cracked plate, W = 0.1 m, 2a = 0.04 m, a quarter solved (points: with its mirror ghosts)")
            print(f"{'formulation':>15} {'cells':>5} {'points':>7} {'bonds':>9} {'delta/a':>7} {'peak MPa':>9} "
                  f"{'LEFM MPa':>9} {'peak/LEFM':>9} {'1st break/LEFM':>14} {'ADR iters':>10} {'wall s':>7}")
            for formulation in args.formulations:
                for n in plates:
                    print(plate_row(n, formulation), flush=True)
        if strips:
            print("pure-shear strip, H = 0.02 m, L = 8 H, edge crack 2 H: energy release rates W H over G_c")
            print(f"{'formulation':>15} {'cells':>5} {'points':>7} {'delta mm':>6} {'1st runs':>9} {'runs through':>12} "
                  f"{'da mm':>7} {'dissipated/(G_c da)':>10} {'ADR iters':>10} {'wall s':>7}")
            for formulation in args.formulations:
                for n in strips:
                    print(strip_row(n, formulation), flush=True)


if __name__ == "__main__":
    main()
