"""Throughput of the correspondence force evaluation, memory per bond, and (optionally) time to
solution of the seed 000 specimen.

Force evaluation: a 37^3 simple-cubic cloud, horizon 3.0002 spacings with the exact-horizon
family (122 neighbours in the interior), linear elasticity, stabilisation on; one evaluation is
F for every point, the law's update, P K^-1 and the pairwise force assembly. Reported in
nanoseconds per bond per core (1 thread) and per bond with all threads (medians of the repeats),
with the machine's parallel ceiling measured in the same command (``ceiling.py``). The bytes an
evaluation must move at the least (every array it reads or writes, once per pass that touches
it, as if nothing stayed in the caches between passes) over its time give the bandwidth it
achieves, beside the streaming bandwidth of the same command: how far the loop is from the
memory limit. With bond damage on (5 % of the bonds broken at random, pairs from both ends) the
same evaluation is timed against the intact body's, alternating in one process, with the cost of
the critical-stretch check that a fracture run adds. Where LAMMPS is installed
(``lmp`` on the PATH, e.g. Debian's ``lammps`` package), its ``peri/lps`` pair style runs on the
same cloud in the same command and the ratio is printed.

    python benchmarks/peridynamics.py [--size 37] [--repeats 5] [--solution] [--no-damage]

``--solution`` also runs the 7,500-point seed 000 example for one suction (30 kPa) and prints its
wall time.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from ceiling import describe, parallel_ceiling

from poromech.geometry.cloud import box_grid
from poromech.geometry.families import build_families
from poromech.materials.elastic import moduli_from_young
from poromech.peridynamics.model import CorrespondenceModel
from poromech.materials import elastic_law

E, NU = 50e6, 0.3


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def compulsory_bytes(model: CorrespondenceModel) -> float:
    """The bytes one force evaluation moves at the least: the bond arrays (neighbours, weights)
    and the offsets twice (the deformation gradient's pass and the force's), the positions and
    displacements twice, K^-1 twice (F and P K^-1), F and B written once and read once, and the
    point loop's other inputs and outputs (strain offset, states, stress, tangent, status,
    penalty, pore shift, secant ratios, force) once."""
    n, d = model.size, model.dim
    n_state = len(model.law.state_names)
    bonds = 2 * (model.families.neighbors.size * 4 + model.weights.nbytes) + 2 * model.families.offsets.nbytes
    per_point = 8 * (2 * d + 2 * d + 2 * d * d + 2 * d * d + 2 * d * d  # x, u, K^-1, F, B
                     + 6 + 2 * n_state + 6 + 36 + 1 + 1 + 1 + 1 + 1 + d)  # eps0, states, stress, tangent, status, c, shift, ratios, f
    return float(bonds + n * per_point)


def poromech_force(size: int, repeats: int) -> tuple[int, float, float, float, float]:
    """(bonds, ns/bond on 1 thread, ns/bond on all threads, bytes per bond, compulsory bytes
    per bond moved by an evaluation)."""
    rss0 = rss_mb()
    cloud = box_grid([0.0] * 3, [float(size)] * 3, 1.0)
    families = build_families(cloud, 3.0002, exact_horizon=True)
    k, g = moduli_from_young(E, NU)
    law = elastic_law(young_modulus=E, poisson_ratio=NU)
    model = CorrespondenceModel(cloud, families, law, k + 4 * g / 3, stabilization=0.005)
    u = np.random.default_rng(0).normal(0.0, 1e-4, (cloud.size, 3))
    state = np.zeros((cloud.size, 0))
    model.evaluate(u, state)  # compile
    bytes_per_bond = (rss_mb() - rss0) * 1024**2 / families.size
    counts = families.counts()
    print(f"cloud {size}^3 = {cloud.size:,} points, {families.size:,} bonds, interior family {counts.max()} "
          f"(mean {counts.mean():.1f})")
    timings = []
    threads = numba.config.NUMBA_NUM_THREADS
    for t in (1, threads):
        numba.set_num_threads(t)
        times = []
        for _ in range(repeats):
            tic = time.perf_counter()
            model.evaluate(u, state)
            times.append(time.perf_counter() - tic)
        timings.append(float(np.median(times)) / families.size * 1e9)
    numba.set_num_threads(threads)
    return families.size, timings[0], timings[1], bytes_per_bond, compulsory_bytes(model) / families.size


def damage_cost(size: int, repeats: int) -> tuple[float, float, float]:
    """(ns/bond of an intact evaluation, of one with 5 % of the bonds broken, of the stretch
    check), medians of ``repeats`` alternating runs on all threads."""
    from poromech.peridynamics.damage import BondDamage

    cloud = box_grid([0.0] * 3, [float(size)] * 3, 1.0)
    families = build_families(cloud, 3.0002, exact_horizon=True)
    k, g = moduli_from_young(E, NU)
    law = elastic_law(young_modulus=E, poisson_ratio=NU)
    intact, damaged = (CorrespondenceModel(cloud, families, law, k + 4 * g / 3, stabilization=0.005) for _ in range(2))
    damage = BondDamage(damaged, 1.0)
    damage.break_bonds(np.random.default_rng(1).random(families.size) < 0.025)  # 2.5 % from each end
    u = np.random.default_rng(0).normal(0.0, 1e-4, (cloud.size, 3))
    state = np.zeros((cloud.size, 0))
    print(f"damaged body: {damage.broken_pairs:,} of {families.size // 2:,} pairs broken, "
          f"{int(damaged.detached.sum())} points detached")
    runs = {"intact": lambda: intact.evaluate(u, state), "damaged": lambda: damaged.evaluate(u, state),
            "check": lambda: damage.overstretched(u)}
    times = {name: [] for name in runs}
    for run in runs.values():
        run()  # compile
    for _ in range(repeats):
        for name, run in runs.items():
            tic = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - tic)
    return tuple(float(np.median(times[name])) / families.size * 1e9 for name in runs)


LAMMPS_INPUT = """units si
atom_style peri
atom_modify map array
boundary s s s
lattice sc 1.0
region box block 0 {last} 0 {last} 0 {last}
create_box 1 box
create_atoms 1 box
pair_style peri/lps
pair_coeff * * {bulk} {shear} 3.0002 0.0005 0.25
set group all density 2000
set group all volume 1.0
velocity all set 0.0 0.0 0.0 sum no units box
displace_atoms all random 1e-4 1e-4 1e-4 4928459 units box
fix 1 all nve
timestep 1e-7
thermo 100
run {steps}
"""


def lammps_force(size: int, steps: int) -> float | None:
    """ns per bond per step of LAMMPS peri/lps on one core, or None where LAMMPS is missing."""
    exe = shutil.which("lmp") or shutil.which("lmp_serial")
    if exe is None:
        return None
    k, g = moduli_from_young(E, NU)
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "in.peri"
        script.write_text(LAMMPS_INPUT.format(last=size - 1, bulk=k, shear=g, steps=steps))
        env = dict(os.environ, OMP_NUM_THREADS="1")
        out = subprocess.run([exe, "-in", str(script), "-log", str(Path(tmp) / "log")], capture_output=True, text=True, cwd=tmp, env=env)
        if out.returncode != 0:
            print("LAMMPS failed:", out.stdout[-500:], out.stderr[-500:])
            return None
        loop = re.search(r"Loop time of ([0-9.eE+-]+) on", out.stdout)
        bonds = re.search(r"total # of bonds = ([0-9]+)", out.stdout)
        if not (loop and bonds):
            print("could not read LAMMPS timings")
            return None
        print(f"LAMMPS peri/lps family: {int(bonds.group(1)):,} bonds")
        return float(loop.group(1)) / steps / int(bonds.group(1)) * 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=37)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--lammps-steps", type=int, default=200)
    parser.add_argument("--solution", action="store_true", help="also time the 7,500-point seed example (one suction)")
    parser.add_argument("--no-damage", action="store_true", help="skip the evaluation with broken bonds")
    args = parser.parse_args()
    bonds, one, alln, per_bond, moved = poromech_force(args.size, args.repeats)
    threads = numba.config.NUMBA_NUM_THREADS
    print(f"poromech correspondence + stabilisation: {one:6.2f} ns/bond on 1 thread, {alln:6.2f} ns/bond on {threads} threads "
          f"(speed-up {one / alln:.2f}x)")
    ceiling = parallel_ceiling()
    print(describe(ceiling))
    print(f"bytes moved: at least {moved:.1f} per bond per evaluation, so {moved / one:.2f} GB/s on 1 thread "
          f"({moved / one / ceiling['stream_gb_per_s_1_thread']:.0%} of its streaming bandwidth) and {moved / alln:.2f} GB/s "
          f"on {threads} ({moved / alln / ceiling['stream_gb_per_s_all_threads']:.0%})")
    print(f"memory: {per_bond:.0f} bytes per bond (peak resident growth while building and evaluating)")
    if not args.no_damage:
        intact, damaged, check = damage_cost(args.size, max(args.repeats, 7))
        print(f"bond damage on {threads} threads: {damaged:6.2f} ns/bond with 5 % of the bonds broken against "
              f"{intact:6.2f} intact ({damaged / intact:.2f}x); the critical-stretch check {check:5.2f} ns/bond "
              f"({check / intact:.0%} of an evaluation)")
    ref = lammps_force(args.size, args.lammps_steps)
    if ref is None:
        print("LAMMPS (lmp) not found: install Debian's 'lammps' package for the peer comparison")
    else:
        print(f"LAMMPS peri/lps: {ref:6.2f} ns/bond-step on 1 core; poromech is {ref / one:.2f}x its speed per core")
    if args.solution:
        from poromech.progress import Progress
        from poromech.scenarios import loader
        from poromech.scenarios.run import run_scenario

        scenario = loader.load("pd-unsaturated-compression", ["sweep={key='initial.suction', values=[30e3]}"])
        with tempfile.TemporaryDirectory() as tmp:
            tic = time.perf_counter()
            summary = run_scenario(scenario, Path(tmp) / "run", quiet=True)
            wall = time.perf_counter() - tic
        del Progress
        print(f"seed 000 specimen, 30 kPa: {summary['points']:,} points (7,500 in the specimen), {summary['bonds']:,} bonds, "
              f"{summary['total_iterations']:,} ADR iterations, {wall:.1f} s on {threads} threads")


if __name__ == "__main__":
    main()
