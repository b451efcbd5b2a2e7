"""How one peridynamic compression grows with its cloud: time per load step, ADR iterations,
peak memory, and the force evaluation's speed-up from one thread to all of them.

The seed 000 specimen (3-D, 10 x 20 x 2.4 cm, 30 kPa suction, horizon three spacings) is refined
from the paper's 4 mm spacing down to ``--spacings``. Each spacing runs in its own process, so
that its peak resident memory (read before the force timing) is its own: the first four load
steps of the seed's loading (80 steps to 7.5 %), after a first process has filled Numba's cache.
Its equilibrium solves are timed, which gives the time per ADR iteration without the set-up; the
first step's iterations (the most of any step in the elastic range) show how ADR's iteration
count grows with the cloud. A load step costs its iterations times the time per iteration.

The force evaluation (F, the law's update, P K^-1, the pairwise assembly) of the same cloud is
then timed on one thread and on all, taking turns (medians of ``--repeats``), beside the
machine's parallel ceiling measured in the same command (``ceiling.py``). Last: the largest
cloud whose memory, at the measured bytes per bond of the two largest runs, fits in this
machine, and its time per iteration at the measured cost per bond.

    python benchmarks/scaling.py [--spacings 0.0035 0.003 0.0025 0.002 0.0016] [--repeats 11]
"""

from __future__ import annotations

import argparse
import csv
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SEED_STEPS, SEED_STRAIN = 80, 0.075


def _scenario(spacing: float, steps: int):
    from poromech.scenarios import loader

    return loader.load("pd-unsaturated-compression", [
        f"specimen.spacing={spacing}", f"specimen.horizon={3 * spacing}", "sweep={key='initial.suction', values=[30e3]}",
        f"loading.steps={steps}", f"loading.final_axial_strain={SEED_STRAIN * steps / SEED_STEPS}",
        "output.snapshot_strains=[]", "output.frame_every=1000", "output.checkpoint_every=1000"])


def measure_one(spacing: float, repeats: int) -> dict:
    """The figures of one spacing, measured in this process."""
    import numba
    import numpy as np

    from poromech.scenarios.pd_compression import build_specimen
    from poromech.scenarios.run import run_scenario

    from poromech.peridynamics import solvers

    solving = []  # wall time of each equilibrium solve (a load step, or a cut part of one)
    solve = solvers.QuasiStaticSolver.solve

    def timed_solve(self, *args, **kwargs):
        tic = time.perf_counter()
        try:
            return solve(self, *args, **kwargs)
        finally:
            solving.append(time.perf_counter() - tic)

    solvers.QuasiStaticSolver.solve = timed_solve
    with tempfile.TemporaryDirectory() as tmp:
        tic = time.perf_counter()
        summary = run_scenario(_scenario(spacing, 4), Path(tmp) / "run", quiet=True)
        wall = time.perf_counter() - tic
        with (Path(tmp) / "run" / "load_curve.csv").open() as handle:
            iterations = [float(row["iterations"]) for row in csv.DictReader(handle)][1:]
    case = summary["cases"][0] if "cases" in summary else summary
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    spec = build_specimen(_scenario(spacing, 1).model.model_copy(update={"sweep": None}))
    model = spec.model
    u = np.random.default_rng(0).normal(0.0, 1e-7, (model.size, 3))
    counts = (1, numba.config.NUMBA_NUM_THREADS)
    times = {threads: [] for threads in counts}
    model.evaluate(u, spec.state0)
    for _ in range(repeats):  # the thread counts take turns, so that a slow spell of a shared machine hits both
        for threads in counts:
            numba.set_num_threads(threads)
            tic = time.perf_counter()
            model.evaluate(u, spec.state0)
            times[threads].append(time.perf_counter() - tic)
    ns = {threads: statistics.median(times[threads]) / model.families.size * 1e9 for threads in counts}
    per_iteration = sum(solving) / sum(iterations)
    return {"spacing": spacing, "points": case["points"], "bonds": case["bonds"], "setup_s": wall - sum(solving),
            "first_step_iterations": iterations[0], "iterations_per_step": sum(iterations) / len(iterations),
            "iteration_s": per_iteration, "ns_per_bond_iteration": per_iteration / case["bonds"] * 1e9, "peak_rss_bytes": rss,
            "force_ns_per_bond": ns}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spacings", type=float, nargs="+", default=[0.0035, 0.003, 0.0025, 0.002, 0.0016])
    parser.add_argument("--repeats", type=int, default=11)
    parser.add_argument("--one", type=float, help=argparse.SUPPRESS)  # a child process: one spacing
    parser.add_argument("--warm", type=float, help=argparse.SUPPRESS)  # a child process that compiles
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(measure_one(args.one, args.repeats)))
        return
    if args.warm is not None:
        with tempfile.TemporaryDirectory() as tmp:
            from poromech.scenarios.run import run_scenario

            run_scenario(_scenario(args.warm, 1), Path(tmp) / "run", quiet=True)
        return
    from ceiling import describe, parallel_ceiling

    from poromech.peridynamics.specimen import compression_specimen_size
    from poromech.resources import BASELINE_BYTES, available_memory, format_bytes

    rows = []
    print(f"{'spacing':>8} {'points':>9} {'bonds':>11} {'set-up':>7} {'s/iter':>7} {'ns/bond-it':>10} {'1st step':>8} "
          f"{'peak RSS':>9} {'force 1 thr':>11} {'all thr':>8} {'speed-up':>8}")
    subprocess.run([sys.executable, __file__, "--warm", str(args.spacings[0])], check=True)  # fills Numba's cache
    for spacing in args.spacings:
        out = subprocess.run([sys.executable, __file__, "--one", str(spacing), "--repeats", str(args.repeats)],
                             capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        one, alln = (row["force_ns_per_bond"][k] for k in sorted(row["force_ns_per_bond"], key=int))
        print(f"{spacing * 1e3:6.2f}mm {row['points']:9,} {row['bonds']:11,} {row['setup_s']:6.1f}s {row['iteration_s']:7.4f} "
              f"{row['ns_per_bond_iteration']:10.2f} {row['first_step_iterations']:5.0f} it {format_bytes(row['peak_rss_bytes']):>9} "
              f"{one:8.2f} ns {alln:5.2f} ns {one / alln:7.2f}x", flush=True)
    print(describe(parallel_ceiling()))
    # memory per bond and time per bond-iteration from the two largest clouds measured
    a, b = rows[-2], rows[-1]
    per_bond = (b["peak_rss_bytes"] - a["peak_rss_bytes"]) / (b["bonds"] - a["bonds"])
    fixed = b["peak_rss_bytes"] - per_bond * b["bonds"]
    room = available_memory()
    spacing = args.spacings[-1]
    while True:  # the finest spacing whose measured memory still fits, in steps of 5 %
        finer = spacing * 0.95
        points, bonds = compression_specimen_size(0.10, 0.20, 0.024, finer, 3 * finer, 3)
        if fixed + per_bond * bonds > room:
            break
        spacing = finer
    points, bonds = compression_specimen_size(0.10, 0.20, 0.024, spacing, 3 * spacing, 3)
    iteration = b["ns_per_bond_iteration"] * 1e-9 * bonds
    print(f"memory: {per_bond:.0f} bytes per bond at the margin, {format_bytes(fixed)} besides "
          f"(poromech's estimate keeps {format_bytes(BASELINE_BYTES)} for the program)")
    print(f"largest cloud in {format_bytes(room)}: spacing {spacing * 1e3:.2f} mm, {points:,} points, about {bonds:,} bonds; "
          f"about {iteration:.2f} s per ADR iteration at the measured cost per bond")


if __name__ == "__main__":
    main()
