"""Time to solution of quasi-static peridynamics: Newton-Krylov against adaptive dynamic
relaxation on the same runs, in the same command.

1. The seed 000 specimen (``pd-unsaturated-compression`` at 30 kPa: 3-D, 7,500 points plus the
   platen layers, 80 load steps to 7.5 %), as ``poromech run`` runs it (snapshots off, a
   frame only at the last step), once with ``numerics.solver = "adr"`` and once with ``"newton"``: wall time, iterations
   per load step (ADR iterations; Newton iterations and their GMRES iterations), the residual
   evaluations, the largest difference of the load curves (relative to the ADR stress at each
   step) and of the peaks, and the bands: the plastic shear strain of the last step's frame
   (relative L2 difference and correlation).
2. With ``--fine``: the finest cloud of ``pd-mesh-sensitivity`` (3-D, spacing 3 mm at the same
   12 mm horizon), the same
   figures.
3. The products that Newton's GMRES makes (the tangent applied, two passes over the bonds)
   against a force evaluation (three passes and the law), and the optional bond-based AMG
   preconditioner's V-cycle, on the seed specimen: medians of ``--repeats``.

    python benchmarks/newton.py [--fine] [--repeats 21]
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import tempfile
import time
from pathlib import Path

import meshio
import numpy as np


def run_compression(name: str, overrides: list[str]) -> tuple[float, dict, list[dict], np.ndarray]:
    """The pd-compression scenario ``name`` with ``overrides``, run as ``poromech run`` runs it in
    a temporary folder, without snapshots or checkpoints: (wall time [s], summary, the load
    curve's rows, the last frame's plastic shear strain)."""
    from poromech.scenarios import loader
    from poromech.scenarios.run import run_scenario

    scn = loader.load(name, overrides + ["output.snapshot_strains=[]", "output.checkpoint_every=100000"])
    with tempfile.TemporaryDirectory() as tmp:
        tic = time.perf_counter()
        summary = run_scenario(scn, Path(tmp) / "out", quiet=True)
        wall = time.perf_counter() - tic
        with open(Path(tmp) / "out" / "load_curve.csv") as fh:
            rows = list(csv.DictReader(fh))
        last = sorted((Path(tmp) / "out" / "fields").glob("*/*.vtu"))[-1]  # the last load step's frame
        band = meshio.read(last).point_data["plastic_shear_strain"]
    return wall, summary, rows, band


def _run(name: str, overrides: list[str], solver: str) -> dict:
    """One run by ``solver``: its wall time, load curve and the solver's counts."""
    from poromech.peridynamics import newton, solvers

    counts = {"solves": 0, "iterations": 0, "linear": 0, "residuals": 0, "fallbacks": 0}
    adr_solve, newton_solve = solvers.QuasiStaticSolver.solve, newton.NewtonSolver.solve
    evaluate = solvers.Problem.residual

    def counting_residual(self, *args, **kwargs):
        counts["residuals"] += 1
        return evaluate(self, *args, **kwargs)

    depth = [0]  # a fallback's solve inside Newton's is counted in Newton's

    def counted(solve):
        def wrapper(self, *args, **kwargs):
            depth[0] += 1
            try:
                res = solve(self, *args, **kwargs)
            finally:
                depth[0] -= 1
            if depth[0] == 0:
                counts["solves"] += 1
                counts["iterations"] += res.iterations
                counts["linear"] += getattr(self, "linear_iterations", 0)
                counts["fallbacks"] = getattr(self, "fallback_steps", 0)
            return res
        return wrapper

    solvers.Problem.residual = counting_residual
    solvers.QuasiStaticSolver.solve, newton.NewtonSolver.solve = counted(adr_solve), counted(newton_solve)
    try:
        wall, summary, rows, band = run_compression(name, overrides + [f"numerics.solver={solver}",
                                                                       "output.frame_every=100000"])
    finally:
        solvers.Problem.residual = evaluate
        solvers.QuasiStaticSolver.solve, newton.NewtonSolver.solve = adr_solve, newton_solve
    stress = [float(r["axial_stress_Pa"]) for r in rows]
    return {"wall_s": wall, "stress": stress, "summary": summary, "band": band, **counts}


def compare(title: str, name: str, overrides: list[str]) -> dict:
    adr = _run(name, overrides, "adr")
    nk = _run(name, overrides, "newton")
    worst = max(abs(a - b) / abs(a) for a, b in zip(adr["stress"][1:], nk["stress"][1:]))
    band_a, band_n = adr["band"], nk["band"]
    band_difference = float(np.linalg.norm(band_n - band_a) / np.linalg.norm(band_a))
    band_correlation = float(np.corrcoef(band_a, band_n)[0, 1])
    steps = len(adr["stress"]) - 1
    print(f"\n{title}: {steps} load steps")
    print(f"  {'':8} {'wall':>8} {'solves':>7} {'iterations/step':>16} {'GMRES/step':>11} {'residuals':>10} {'peak [kPa]':>11}")
    for label, r in (("ADR", adr), ("Newton", nk)):
        print(f"  {label:8} {r['wall_s']:7.1f}s {r['solves']:7d} {r['iterations'] / steps:16.1f} {r['linear'] / steps:11.1f} "
              f"{r['residuals']:10d} {max(r['stress']) / 1e3:11.2f}")
    print(f"  Newton handed {nk['fallbacks']} of its solves to ADR")
    print(f"  speed-up {adr['wall_s'] / nk['wall_s']:.2f}x; load curves within {worst:.2e} of the ADR stress at every step; "
          f"peaks differ by {abs(max(nk['stress']) / max(adr['stress']) - 1):.2e}")
    print(f"  bands at the last step: plastic shear strain differs by {band_difference:.2%} (relative L2), "
          f"correlation {band_correlation:.4f}")
    return {"adr_s": adr["wall_s"], "newton_s": nk["wall_s"], "largest_difference": worst,
            "band_difference": band_difference, "band_correlation": band_correlation,
            "adr_iterations": adr["iterations"], "newton_iterations": nk["iterations"], "gmres_iterations": nk["linear"]}


def products(repeats: int) -> dict:
    """Median times of a force evaluation, a tangent product and an AMG V-cycle on the seed specimen."""
    from poromech.peridynamics.newton import NewtonSolver
    from poromech.scenarios import loader
    from poromech.scenarios.pd_compression import build_specimen

    scn = loader.load("pd-unsaturated-compression", ["sweep={key='initial.suction', values=[30e3]}"]).model
    spec = build_specimen(scn)
    model, prob = spec.model, spec.problem
    u = np.zeros((model.size, model.dim))
    ev = model.evaluate(u, spec.state0, prob.pore_shift)
    tangent = model.tangent(ev)
    v = np.random.default_rng(0).standard_normal(u.shape)
    amg = NewtonSolver(prob, preconditioning="bond-amg")
    tic = time.perf_counter()
    cycle = amg.preconditioner()
    setup = time.perf_counter() - tic
    x = np.random.default_rng(0).standard_normal(int((~prob.constrained).sum()))

    def median_ms(call) -> float:
        call()
        times = []
        for _ in range(repeats):
            tic = time.perf_counter()
            call()
            times.append(time.perf_counter() - tic)
        return 1e3 * statistics.median(times)

    out = {"force_evaluation_ms": median_ms(lambda: model.evaluate(u, spec.state0, prob.pore_shift)),
           "tangent_build_ms": median_ms(lambda: model.tangent(ev)),
           "tangent_product_ms": median_ms(lambda: tangent.apply(v)),
           "amg_setup_s": setup, "amg_v_cycle_ms": median_ms(lambda: cycle.matvec(x))}
    print(f"\nseed specimen ({model.size} points, {model.families.size} bonds), medians of {repeats}:")
    print(f"  force evaluation {out['force_evaluation_ms']:.2f} ms, tangent product {out['tangent_product_ms']:.2f} ms, "
          f"tangent moduli {out['tangent_build_ms']:.2f} ms; bond-based AMG: set-up {setup:.2f} s, "
          f"V-cycle {out['amg_v_cycle_ms']:.2f} ms")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fine", action="store_true", help="also the mesh-sensitivity study's finest cloud")
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args()
    from poromech.studies import one_blas_thread

    with one_blas_thread():  # as every run has it
        _run("pd-compression-coarse", [], "newton")  # fill Numba's cache before anything is timed
        report = {"seed": compare("seed 000 specimen, 30 kPa", "pd-unsaturated-compression",
                                  ["sweep={key='initial.suction', values=[30e3]}"])}
        if args.fine:
            from poromech.scenarios import loader

            finest = loader.load("pd-mesh-sensitivity").model.sweep.values[-1]
            report["fine"] = compare(f"mesh-sensitivity finest cloud (spacing {finest} m)", "pd-mesh-sensitivity",
                                     [f"sweep={{key='specimen.spacing', values=[{finest}]}}", f"specimen.spacing={finest}"])
        report["products"] = products(args.repeats)
    print(json.dumps(report, default=float))


if __name__ == "__main__":
    main()
