"""``poromech verify``: the verification cases, each a solver against a closed form or an
independent reference with a stated tolerance, run at documentation resolution, and the report
(a table of every case with its reference, measured error, tolerance and verdict, and the
convergence plots of the cases run at two resolutions).

``quick`` runs every case at its coarse resolution (about 30 s on 2 cores); the full report also
runs the finer one and gives the observed order of convergence. Errors are relative, as each
case states; the tolerances are stated per case (tighter at the finer resolution), at or inside
those the test suite holds the same solvers to.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np


@dataclass
class Outcome:
    error: float  # the measured error (relative, see the case's quantity)
    detail: str = ""
    convergence: list[tuple[float, float]] = field(default_factory=list)  # (spacing [m], error)


@dataclass
class Case:
    name: str
    solver: str
    reference: str
    quantity: str
    tolerance: Callable[[bool], float]  # of quick
    run: Callable[[bool], Outcome]


def _scenario(name: str, overrides: list[str]) -> dict:
    from .scenarios.loader import load
    from .scenarios.run import run_scenario

    with tempfile.TemporaryDirectory() as tmp:
        return run_scenario(load(name, overrides), Path(tmp) / name, quiet=True)


def _terzaghi_degree(quick: bool) -> Outcome:
    from .reference.terzaghi import degree_of_consolidation

    u50, u90 = degree_of_consolidation(np.array([0.197, 0.848]))
    error = max(abs(u50 - 0.5) / 0.5, abs(u90 - 0.9) / 0.9)
    return Outcome(float(error), f"U(0.197) = {u50:.4f}, U(0.848) = {u90:.4f}")


def _pd_consolidation(quick: bool) -> Outcome:
    keys = [f"relative_l2_error_Tv={tv:g}" for tv in (0.05, 0.1, 0.2, 0.5, 1.0)]
    runs = [(0.01, ["column.spacing=0.01", "column.width=0.04", "load.start='step'"])]
    if not quick:
        runs.append((0.005, ["load.start='step'"]))
    convergence = []
    for spacing, overrides in runs:
        summary = _scenario("pd-consolidation", overrides)
        convergence.append((spacing, max(summary[k] for k in keys)))
    return Outcome(convergence[-1][1], f"dx = {100 * convergence[-1][0]:g} cm, loaded in the first step", convergence)


def _pd_drying(quick: bool) -> Outcome:
    keys = [f"relative_l2_error_t={t}" for t in (50, 200, 1000)]
    spacings, cells = ([0.01], 400) if quick else ([0.01, 0.005], 800)  # the reference's own error is ~0.6 % at 400 cells
    convergence = []
    for spacing in spacings:
        summary = _scenario("pd-unsaturated-drying", [f"column.spacing={spacing}", f"numerics.reference_cells={cells}"])
        convergence.append((spacing, max(summary[k] for k in keys)))
    return Outcome(convergence[-1][1], f"dx = {100 * convergence[-1][0]:g} cm, worst of 50/200/1000 s", convergence)


def _plate_block(quick: bool) -> Outcome:
    from .materials import elastic_law
    from .materials.elastic import moduli_from_young
    from .peridynamics.column import plate_block
    from .peridynamics.poroelastic import PoroelasticSolver
    from .porous_media.consolidation import plate_compression_consolidation
    from .reference.terzaghi import Terzaghi

    half_width, strain, conductivity, storage = 0.2, 1e-3, 1e-9, 0.4 / 2.2e9
    bulk, shear = moduli_from_young(10e6, 0.3)
    modulus = bulk + 4.0 * shear / 3.0
    block = plate_block(half_width=half_width, height=0.03, spacing=0.005, law=elastic_law(young_modulus=10e6, poisson_ratio=0.3),
                        strain=strain, conductivity=conductivity, storage=storage)
    solver = PoroelasticSolver(block.problem, block.flow, np.zeros((block.problem.model.size, 0)))
    c, p0 = plate_compression_consolidation(conductivity, storage, 1.0, shear, modulus, strain)
    exact = Terzaghi(2.0 * half_width, c, modulus, p0, drainage="two-sided")
    t_c = half_width**2 / c
    inside = block.flow_inside
    x = block.flow.model.cloud.positions[inside, 0] + half_width
    u, p, t, dt = np.zeros((block.problem.model.size, 2)), np.zeros(block.flow.model.size), 0.0, 1e-4 * t_c
    errors = []
    for factor in (0.05, 0.2, 1.0):
        while t < factor * t_c * (1 - 1e-12):
            size = min(dt, factor * t_c - t)
            step = solver.step(u, p, size, 1.0)
            u, p, t, dt = step.u, step.p, t + size, min(1.05 * dt, 0.002 * t_c)
        reference = exact.pore_pressure(x, t)
        errors.append(float(np.linalg.norm(p[inside] - reference) / np.linalg.norm(reference)))
    return Outcome(max(errors), "T = 0.05 / 0.2 / 1: " + " / ".join(f"{100 * e:.2f} %" for e in errors))


def _critical_state(quick: bool) -> Outcome:
    from .drivers.material_point import MaterialPointDriver, drained_triaxial_stage, isotropic_stage
    from .materials import cam_clay_law
    from .materials.tensors import mean_stress_and_q

    slope = 1.0
    law = cam_clay_law(critical_state_slope=slope, compression_index=0.11, swelling_index=0.03, initial_specific_volume=2.0,
                       preconsolidation_pressure=-150e3, elasticity="linear", young_modulus=5e6, poisson_ratio=0.3)
    driver = MaterialPointDriver(law)
    start = driver.initial_point(np.array([-1e3, -1e3, -1e3, 0.0, 0.0, 0.0]), law.initial_state.copy())
    path = driver.run(start, [isotropic_stage(150e3, 50), lambda point: drained_triaxial_stage(point, 0.4, 200)], steps=250)
    p, q = mean_stress_and_q(np.array(path.effective_stress)[-1:])
    p_cs = 150e3 / (1.0 - slope / 3.0)
    error = max(abs(q[0] / -p[0] - slope) / slope, abs(-p[0] - p_cs) / p_cs)
    return Outcome(float(error), f"q/p' = {q[0] / -p[0]:.4f}, p' = {-p[0] / 1e3:.2f} kPa (critical state {p_cs / 1e3:.1f} kPa)")


def _mpm_consolidation(quick: bool) -> Outcome:
    summary = _scenario("mpm-consolidation", [])
    keys = [k for k in summary if k.startswith("relative_l2_error_Tv=")]
    return Outcome(max(summary[k] for k in keys), "the example's mesh, worst over its time factors")


def _consolidation_fit(quick: bool) -> Outcome:
    from .calibration.consolidation import SYNTHETIC_EXAMPLE, fit_consolidation, synthetic_example_data

    data = synthetic_example_data()
    truth = SYNTHETIC_EXAMPLE
    fit = fit_consolidation(truth["height"], truth["stress"], data["time_s"], pore_pressure=data["pore_pressure_Pa"],
                            sensor_height=truth["height"], settlement=data["settlement_m"])
    errors = (abs(fit.consolidation_coefficient / truth["consolidation_coefficient"] - 1.0),
              abs(fit.constrained_modulus / truth["constrained_modulus"] - 1.0))
    return Outcome(max(errors), f"c_v {100 * errors[0]:.2f} %, E {100 * errors[1]:.2f} % off (2 % noise)")


CASES = [
    Case("terzaghi", "Terzaghi series (reference/terzaghi.py)", "U = 50 % at T_v = 0.197, 90 % at 0.848 (classical values)",
         "relative error of U", lambda quick: 0.002, _terzaghi_degree),
    Case("pd-consolidation", "coupled PD flow and deformation, monolithic", "Terzaghi's closed form",
         "max relative L2 error of p over T_v = 0.05 ... 1", lambda quick: 0.03 if quick else 0.015, _pd_consolidation),
    Case("pd-plate-block", "coupled PD, drained free faces by the flow's ghosts", "Terzaghi across the width (plate_compression_consolidation)",
         "max relative L2 error of p over T = 0.05, 0.2, 1", lambda quick: 0.015, _plate_block),
    Case("pd-drying", "PD Richards flow, path-mean bond conductivity", "finite-volume Richards solution (400 cells quick, 800 full)",
         "max relative L2 error of the suction change", lambda quick: 0.10 if quick else 0.05, _pd_drying),
    Case("cam-clay-critical-state", "Modified Cam-Clay, single-point driver", "critical state q = M p' at p' = p'_0/(1 - M/3)",
         "relative error of q/p' and p'", lambda quick: 0.005, _critical_state),
    Case("mpm-consolidation", "two-phase u-U MPM", "Terzaghi's closed form", "max relative L2 error of p",
         lambda quick: 0.03, _mpm_consolidation),
    Case("consolidation-fit", "Terzaghi fit (calibration/consolidation.py)", "the synthetic data's true c_v and E",
         "relative error of c_v and E", lambda quick: 0.02, _consolidation_fit),
]


@dataclass
class Result:
    case: Case
    outcome: Outcome | None
    tolerance: float
    wall_s: float
    failure: str = ""

    @property
    def passed(self) -> bool:
        """Whether the case ran and its error is within its tolerance."""
        return self.outcome is not None and math.isfinite(self.outcome.error) and self.outcome.error <= self.tolerance


def run_cases(quick: bool, names: list[str] | None = None, progress: Callable[[str], None] | None = None) -> list[Result]:
    """Run the cases (all, or those in ``names``); a case that raises is reported as failed."""
    chosen = [c for c in CASES if names is None or c.name in names]
    unknown = set(names or []) - {c.name for c in CASES}
    if unknown:
        raise ValueError(f"unknown verification case(s) {sorted(unknown)}; expected some of {[c.name for c in CASES]}")
    results = []
    for case in chosen:
        if progress:
            progress(case.name)
        tic = time.perf_counter()
        try:
            outcome, failure = case.run(quick), ""
        except Exception as exc:  # a crashed case is a failed case, with its reason in the report
            outcome, failure = None, f"{type(exc).__name__}: {exc}"
        results.append(Result(case, outcome, case.tolerance(quick), time.perf_counter() - tic, failure))
    return results


def _order(convergence: list[tuple[float, float]]) -> float | None:
    if len(convergence) < 2:
        return None
    from .verification import observed_order

    return float(observed_order([h for h, _ in convergence], [e for _, e in convergence]))


def report_markdown(results: list[Result], quick: bool, wall_s: float) -> str:
    """The verification report as Markdown: a table of every case (reference, error, tolerance,
    verdict, observed order) and the run time."""
    passed = sum(r.passed for r in results)
    lines = [f"# Verification report ({'quick' if quick else 'full'})", "",
             f"{passed} of {len(results)} cases pass; {wall_s:.0f} s on this machine. Generated by "
             f"`poromech verify{' --quick' if quick else ''}`.", "",
             "| case | solver | reference | quantity | error | tolerance | result | observed order | run time |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in results:
        error = f"{100 * r.outcome.error:.3g} %" if r.outcome is not None else "—"
        order = _order(r.outcome.convergence) if r.outcome is not None else None
        verdict = "pass" if r.passed else ("**FAIL**" + (f": {r.failure}" if r.failure else ""))
        lines.append(f"| `{r.case.name}` | {r.case.solver} | {r.case.reference} | {r.case.quantity} | {error} | "
                     f"{100 * r.tolerance:.3g} % | {verdict} | {'' if order is None else f'{order:.2f}'} | {r.wall_s:.1f} s |")
    lines.append("")
    for r in results:
        if r.outcome is not None and r.outcome.detail:
            lines.append(f"- `{r.case.name}`: {r.outcome.detail}")
    if any(r.outcome is not None and len(r.outcome.convergence) > 1 for r in results):
        lines += ["", "![Convergence](figures/convergence.png)"]
    return "\n".join(lines) + "\n"


def convergence_figure(results: list[Result]):
    """The convergence figure: each refined case's error against its spacing or step, with its observed
    order."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4), constrained_layout=True)
    for r in results:
        if r.outcome is not None and len(r.outcome.convergence) > 1:
            h, e = np.array(r.outcome.convergence).T
            ax.loglog(100 * h, 100 * e, "o-", label=f"{r.case.name} (order {_order(r.outcome.convergence):.2f})")
    ax.set(xlabel="spacing [cm]", ylabel="error [%]", title="error against spacing")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    return fig


def write_report(results: list[Result], out: Path, quick: bool, wall_s: float) -> Path:
    """``report.md``, ``verification.csv``, ``summary.json`` and ``figures/convergence.png`` (when a
    case ran at two resolutions) into ``out``, atomically."""
    from .io.results import ResultWriter, prepare_directory

    writer = ResultWriter(prepare_directory(out, overwrite=True))
    if any(r.outcome is not None and len(r.outcome.convergence) > 1 for r in results):
        writer.figure("figures/convergence.png", convergence_figure(results))
    writer.csv("verification.csv", {
        "case": [r.case.name for r in results],
        "error": [r.outcome.error if r.outcome is not None else float("nan") for r in results],
        "tolerance": [r.tolerance for r in results],
        "passed": [int(r.passed) for r in results],
        "wall_time_s": [r.wall_s for r in results]})
    writer.json("summary.json", {"quick": quick, "wall_time_s": wall_s, "passed": sum(r.passed for r in results),
                                 "cases": len(results), "failed": [r.case.name for r in results if not r.passed]})
    return writer.text("report.md", report_markdown(results, quick, wall_s))


def main(quick: bool, out: Path, names: list[str] | None = None, quiet: bool = False) -> int:
    """Run, write the report, print the table; exit status 0 when every case passes, 1 otherwise."""
    tic = time.perf_counter()
    results = run_cases(quick, names, None if quiet else (lambda name: print(f"verifying {name} ...", flush=True)))
    report = write_report(results, out, quick, time.perf_counter() - tic)
    if not quiet:
        print(report.read_text())
        print(f"report: {report}")
    return 0 if all(r.passed for r in results) else 1
