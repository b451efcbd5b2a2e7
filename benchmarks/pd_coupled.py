"""Coupled peridynamic flow and deformation: cost and accuracy.

1. Terzaghi column (``pd-consolidation``: 20 cm, horizon 3 dx, monolithic backward Euler, the
   example's time steps) at dx = 1, 0.5 and 0.25 cm: wall time (assembly + steps) and the largest
   relative L2 pore-pressure error over T_v = 0.05 ... 1. Against a 1-D linear finite-element
   solution of the same consolidation equation with the same time steps, run in this script: the
   element count that reaches the same error, and its wall time (the FE column is 1-D and local,
   so it is the cost floor, not a peer of a 2-D nonlocal model).
2. The seed 000 specimen (3-D cloud, 25 x 50 x 6 = 7,500 points plus platen layers), saturated
   and coupled (``[coupling]`` of ``pd-compression``, fixed-stress split around ADR): wall time
   per coupled load step and per split iteration over a few steps of fast loading.
3. The unsaturated column of ``pd-active-air-consolidation`` (dx = 0.5 cm, its time steps) with
   passive and with active air: wall time per split iteration, and the active/passive ratio.
4. The flow Laplacian L(c) that the unsaturated split rebuilds at every iteration, on that
   column's body: the median time per assembly of ``ConductivityLaplacian`` against SciPy's
   product ``D diag(c) G`` plus the bond part (the peer, in the same process), and their
   largest difference.

    python benchmarks/pd_coupled.py [--steps 3]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from poromech.reference.terzaghi import Terzaghi
from poromech.scenarios import loader
from poromech.scenarios.run import run_scenario

TIME_FACTORS = [0.05, 0.1, 0.2, 0.5, 1.0]


def pd_column(spacing: float) -> tuple[float, float, dict]:
    scn = loader.load("pd-consolidation", [f"column.spacing={spacing}", f"column.width={4 * spacing}"])
    with tempfile.TemporaryDirectory() as tmp:
        tic = time.perf_counter()
        summary = run_scenario(scn, Path(tmp) / "out", quiet=True)
        wall = time.perf_counter() - tic
    error = max(summary[f"relative_l2_error_Tv={tv:g}"] for tv in TIME_FACTORS)
    return wall, error, summary


def fe_column(elements: int, cv: float, height: float, p0: float, start: float, growth: float, cap: float) -> tuple[float, float]:
    """1-D linear elements for S dp/dt = c_v d2p/dy2 (scaled), p = 0 at y = 0, no flux at y = H,
    backward Euler with the PD run's step sequence; returns (wall time, largest relative L2 error
    at the nodes over the output times)."""
    tic = time.perf_counter()
    h = height / elements
    n = elements + 1
    main = np.full(n, 2.0)
    main[-1] = 1.0
    stiff = sp.diags([main, -np.ones(n - 1), -np.ones(n - 1)], [0, 1, -1]) * (cv / h)
    mass_main = np.full(n, 4.0)
    mass_main[-1] = 2.0
    mass = sp.diags([mass_main, np.ones(n - 1), np.ones(n - 1)], [0, 1, -1]) * (h / 6.0)
    free = slice(1, n)
    y = np.linspace(0.0, height, n)
    p = np.full(n, p0)
    p[0] = 0.0
    t_c = height**2 / cv
    sol = Terzaghi(height, cv, 1.0, p0)
    t, dt, worst = 0.0, start * t_c, 0.0
    cache: dict[float, object] = {}
    for tv in TIME_FACTORS:
        target = tv * t_c
        while t < target * (1 - 1e-12):
            step = min(dt, target - t)
            if step not in cache:
                cache[step] = splu((mass + step * stiff).tocsc()[free, free])
            p[1:] = cache[step].solve(mass.tocsr()[free, free] @ p[1:])
            t += step
            dt = min(dt * growth, cap * t_c)
        ref = sol.pore_pressure(y, t)
        worst = max(worst, float(np.linalg.norm(p - ref) / np.linalg.norm(ref)))
    return time.perf_counter() - tic, worst


def coupled_specimen(steps: int) -> None:
    overrides = ["sweep.values=[0]", "initial.suction=0", "coupling.permeability=1e-14",
                 f"loading.steps={80}", "loading.platen_velocity=1.5e-2", "output.frame_every=1000",
                 "output.checkpoint_every=1000", "output.snapshot_strains=[]"]
    scn = loader.load("pd-unsaturated-compression", overrides).model.model_copy(update={"sweep": None, "hydraulics": None})
    from poromech.scenarios import pd_compression as pc
    from poromech.peridynamics.solvers import QuasiStaticSolver

    spec = pc.build_specimen(scn)
    prob = spec.problem
    solver = QuasiStaticSolver(prob, scn.numerics.tolerance, scn.numerics.max_iterations)
    tic = time.perf_counter()
    splitter = pc.flow_split(scn, spec)
    setup = time.perf_counter() - tic
    n = spec.model.size
    pressure, eps = np.zeros(n), np.zeros(n)
    state = spec.state0.copy()
    u = np.zeros((n, spec.model.dim))
    d_load = scn.loading.final_axial_strain * spec.height / scn.loading.steps
    total_split = 0
    tic = time.perf_counter()
    for k in range(steps):
        res, (pressure, eps, its) = splitter.solve(solver, prob, u, state, (k + 1) * d_load, f"step {k + 1}", pressure, eps,
                                                   d_load / scn.loading.platen_velocity)
        u, state = res.u, res.state
        total_split += its
    wall = time.perf_counter() - tic
    print(f"seed specimen, saturated and coupled: {n} points ({int(spec.inside.sum())} in the specimen), "
          f"{spec.model.families.size} bonds; flow operators {setup:.1f} s; {wall / steps:.1f} s per coupled load step, "
          f"{total_split / steps:.1f} split iterations per step, {wall / total_split:.2f} s per iteration "
          f"(mean p after {steps} steps: {np.mean(pressure[spec.inside]) / 1e3:.1f} kPa)")


def unsaturated_columns() -> None:
    runs = {}
    for air in ("passive", "active"):  # the active example's column and steps, with either air
        scn = loader.load("pd-active-air-consolidation", [f"unsaturated.air='{air}'"])
        with tempfile.TemporaryDirectory() as tmp:
            summary = run_scenario(scn, Path(tmp) / "out", quiet=True)
        runs[air] = summary
        per = summary["solve_wall_time_s"] / summary["fixed_stress_iterations"]
        print(f"  {air} air: {summary['steps']} steps, {summary['fixed_stress_iterations']} split iterations, "
              f"{summary['solve_wall_time_s']:.1f} s (with its reference), {per * 1e3:.1f} ms per iteration, "
              f"water error at T_v = 1: {summary['relative_l2_error_Tv=1']:.2%}")
    ratio = (runs["active"]["solve_wall_time_s"] / runs["active"]["fixed_stress_iterations"]) / (
        runs["passive"]["solve_wall_time_s"] / runs["passive"]["fixed_stress_iterations"])
    print(f"  active / passive time per split iteration: {ratio:.1f}x")


def laplacian_assembly(repeats: int = 7, calls: int = 50) -> None:
    from poromech.peridynamics.flow import ConductivityLaplacian, bond_operator, divergence_operator, gradient_operator
    from poromech.scenarios.pd_consolidation import build_column

    model = build_column(loader.load("pd-active-air-consolidation").model).problem.model
    fraction = 0.3
    conductivity = np.random.default_rng(0).uniform(1.0, 2.0, model.size)
    assembler = ConductivityLaplacian(model, fraction)
    div, grad = divergence_operator(model).tocsr(), gradient_operator(model).tocsr()

    def peer():
        return -(1.0 - fraction) * (div @ sp.diags(np.repeat(conductivity, model.dim)) @ grad) + fraction * bond_operator(
            model, conductivity)

    times = {}
    for name, assemble in (("ConductivityLaplacian", lambda: assembler(conductivity)), ("scipy D diag(c) G", peer)):
        assemble()
        runs = []
        for _ in range(repeats):
            tic = time.perf_counter()
            for _ in range(calls):
                assemble()
            runs.append((time.perf_counter() - tic) / calls)
        times[name] = float(np.median(runs))
    difference = abs(assembler(conductivity) - peer()).max() / abs(peer()).max()
    print(f"  {model.size} points: ConductivityLaplacian {times['ConductivityLaplacian'] * 1e3:.2f} ms, "
          f"scipy {times['scipy D diag(c) G'] * 1e3:.2f} ms per assembly (median of {repeats} x {calls}) -> "
          f"{times['scipy D diag(c) G'] / times['ConductivityLaplacian']:.1f}x; largest difference {difference:.1e} of the largest entry")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3, help="coupled load steps of the seed specimen")
    args = parser.parse_args()
    scn = loader.load("pd-consolidation").model
    num = scn.numerics
    print("Terzaghi column, PD (2-D, horizon 3 dx) against 1-D linear finite elements, same time steps")
    for spacing in (0.01, 0.005, 0.0025):
        wall, error, summary = pd_column(spacing)
        cv, p0 = summary["consolidation_coefficient_m2_per_s"], summary["initial_pore_pressure_Pa"]
        for elements in (2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 25, 32, 40, 50, 64, 80, 100, 128, 160, 200, 256):
            fe_wall, fe_error = fe_column(elements, cv, scn.column.height, p0, num.time_step_start, num.growth, num.time_step_max)
            if fe_error <= error:
                break
        print(f"  PD dx = {spacing * 100:g} cm: {summary['points']} points, {summary['bonds']} bonds, {summary['steps']} steps, "
              f"{wall:.2f} s, max error {error:.2%}; FE with {elements} elements: {fe_wall:.3f} s, error {fe_error:.2%} "
              f"-> PD / FE time {wall / fe_wall:.0f}x")
    coupled_specimen(args.steps)
    print("unsaturated column (dx = 0.5 cm), passive against active air")
    unsaturated_columns()
    print("flow Laplacian assembly on the unsaturated column's body")
    laplacian_assembly()
    print(json.dumps({"note": "timings are wall-clock on this machine; repeat runs vary"}))


if __name__ == "__main__":
    main()
