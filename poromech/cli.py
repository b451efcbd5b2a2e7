"""Command line: ``poromech run | examples | check | stress | verify``.

Exit status: 0 success; 2 bad input (scenario, overrides, result directory); 3 the solver stopped
(divergence, no convergence) with a message saying where and when; ``verify``: 1 when a
verification case fails.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .errors import SolverError

DEFAULT_EXAMPLE = "pd-unsaturated-compression"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="poromech",
        description="Computational poromechanics: run scenario files, list the built-in examples.",
    )
    parser.add_argument("--version", action="version", version=f"poromech {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="run a scenario file or a built-in example", description="Run a scenario.")
    run.add_argument("scenario", nargs="?", default=DEFAULT_EXAMPLE, help=f"TOML file or example name (default: {DEFAULT_EXAMPLE})")
    run.add_argument("--out", type=Path, help="result directory (default: results/NAME)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key (repeatable), e.g. --set load.stress=2e4")
    run.add_argument("--overwrite", action="store_true", help="replace files in an existing result directory")
    run.add_argument("--quiet", action="store_true", help="no progress bars")
    run.add_argument("--resume", type=Path, metavar="DIR", help="continue the interrupted run in DIR from its checkpoints")
    run.add_argument("--workers", type=int, default=1, metavar="N",
                     help="run a study's cases on a local Dask cluster of N worker processes (needs poromech[cluster])")
    run.add_argument("--scheduler", metavar="ADDRESS",
                     help="run a study's cases on the Dask cluster of this scheduler, e.g. tcp://10.0.0.5:8786")

    sub.add_parser("examples", help="list the built-in examples", description="List the built-in examples and where their TOML files are.")

    stress = sub.add_parser(
        "stress", help="effective stress from a contact list (seed 002 Eq. 16)",
        description="Effective stress sigma' = (1/V) sum sym(f x l) from a CSV of contacts, with fabric and force statistics.",
    )
    stress.add_argument("contacts", type=Path, help="CSV: particle_a, particle_b, xa_m, ya_m, xb_m, yb_m, xc_m, yc_m, fx_N, fy_N (3-D: + z columns)")
    stress.add_argument("--volume", type=float, required=True, help="volume of the sample [m^3] (2-D: area x length)")
    stress.add_argument("--pressure", type=float, default=0.0, help="pore pressure, compression positive [Pa]")
    stress.add_argument("--loading-direction", default="0,1", help="unit vector of the load, e.g. 0,1 (default) or 0,0,1")
    stress.add_argument("--out", type=Path, help="result directory (default: results/stress-NAME)")
    stress.add_argument("--overwrite", action="store_true", help="replace files in an existing result directory")

    verify = sub.add_parser("verify", help="run the verification cases and write the report",
                            description="Run every solver's verification against its closed form or independent reference "
                                        "and write a report (table, convergence plots); exit status 1 if a case fails.")
    verify.add_argument("--quick", action="store_true", help="coarse resolutions only (about a minute on 2 cores)")
    verify.add_argument("--case", dest="cases", action="append", metavar="NAME", help="run only this case (repeatable)")
    verify.add_argument("--out", type=Path, default=Path("results/verify"), help="report directory (default: results/verify)")
    verify.add_argument("--quiet", action="store_true", help="print nothing")

    check = sub.add_parser("check", help="validate a scenario and print it resolved", description="Validate a scenario without running it; print the resolved TOML.")
    check.add_argument("scenario", help="TOML file or example name")
    check.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key (repeatable)")
    return parser


def _error(message: str, status: int) -> int:
    print(f"poromech: error: {message}", file=sys.stderr)
    return status


def main(argv: list[str] | None = None) -> int:
    """The ``poromech`` command line (run, check, stress, examples, verify); returns the exit
    status: 0 done, 1 a failed verification, 2 bad input or a run stopped by a solver, 3 a run
    stopped for another reason (files written so far are kept)."""
    args = _parser().parse_args(argv)
    from .io.atomic import OutputError
    from .io.results import ResultDirectoryError
    from .scenarios import loader

    if args.command is None:
        _parser().print_help()
        return 0
    if args.command == "examples":
        rows = loader.list_examples()
        width = max(len(name) for name, *_ in rows)
        for name, kind, title, _ in rows:
            mark = "  (default)" if name == DEFAULT_EXAMPLE else ""
            print(f"{name:<{width}}  [{kind}]  {title}{mark}")
        print(f"\nTOML files live in {loader.EXAMPLES_DIR}; copy one, edit it, then `poromech run FILE`.")
        return 0
    if args.command == "stress":
        return _stress(args)
    if args.command == "verify":
        from .verify import main as verify

        try:
            return verify(args.quick, args.out, args.cases, args.quiet)
        except ValueError as exc:
            return _error(str(exc), 2)
    resume = getattr(args, "resume", None)
    try:
        if resume is not None:
            if (resume / "summary.json").exists():
                return _error(f"{resume} holds a complete run (summary.json exists); nothing to resume", 2)
            if not (resume / "scenario.toml").is_file():
                return _error(f"{resume}: no scenario.toml: not a poromech result directory", 2)
            if args.overrides:
                return _error("--resume continues the run exactly as it was started; --set is not allowed", 2)
            scenario = loader.load(str(resume / "scenario.toml"))
        else:
            scenario = loader.load(args.scenario, args.overrides)
    except loader.ScenarioError as exc:
        return _error(str(exc), 2)
    if args.command == "check":
        print(loader.dump_toml(scenario.model), end="")
        print(f"# {scenario.origin}: valid scenario of kind '{scenario.kind}'; "
              f"its arrays need {scenario.memory.describe()}", file=sys.stderr)
        return 0

    from .scenarios.run import run_scenario
    from .studies import execution

    if args.workers < 1:
        return _error(f"--workers {args.workers}: give at least 1", 2)
    out = resume or args.out or Path("results") / Path(args.scenario).stem
    try:
        with execution(args.workers, args.scheduler):
            summary = run_scenario(scenario, out, overwrite=args.overwrite, quiet=args.quiet, resume=resume is not None)
    except ResultDirectoryError as exc:
        return _error(str(exc), 2)
    except OutputError as exc:
        return _error(f"{exc}\nthe run stopped; files written so far are in {out}{_resume_hint(scenario, out)}", 2)
    except SolverError as exc:
        return _error(f"the run stopped: {exc}\nfiles written so far are in {out}", 3)
    except ValueError as exc:  # a check the scenario's preflight should have made: a bug to report
        return _error(f"{scenario.origin}: {exc}\nfiles written so far are in {out}", 2)
    if not args.quiet:
        print(f"done in {summary['wall_time_s']:.2f} s; results in {out}")
    return 0


def _resume_hint(scenario, out: Path) -> str:
    from .scenarios.run import supports_resume

    return f" (`poromech run --resume {out}` continues it)" if supports_resume(scenario) else ""


def _stress(args) -> int:
    import math

    from .granular import contact_stress as cs
    from .io.atomic import OutputError
    from .io.results import ResultDirectoryError, prepare_directory
    from .scenarios.schema import magnitude_error

    problem = magnitude_error(args.volume, "m^3") if args.volume > 0 else "expected a positive volume [m^3]"
    if problem is not None:
        return _error(f"--volume = {args.volume!r}: {problem}", 2)
    problem = magnitude_error(args.pressure, "Pa") if math.isfinite(args.pressure) else "expected a finite pore pressure [Pa]"
    if problem is not None:
        return _error(f"--pressure = {args.pressure!r}: {problem}", 2)
    try:
        direction = [float(v) for v in args.loading_direction.split(",")]
    except ValueError:
        direction = []
    if not direction or not all(math.isfinite(v) for v in direction) or not any(direction):
        return _error(f"--loading-direction = {args.loading_direction!r}: expected a non-zero vector, e.g. 0,1 or 0,0,1", 2)
    if not args.contacts.is_file():
        return _error(f"{args.contacts}: no such file", 2)
    try:
        contacts = cs.read_contacts_csv(args.contacts)
    except ValueError as exc:
        return _error(str(exc), 2)
    if contacts.between_particles().size == 0:
        return _error(f"{args.contacts}: no contacts between particles (particle_b = -1 marks walls only)", 2)
    if len(direction) != contacts.point.shape[1]:
        return _error(f"--loading-direction = {args.loading_direction!r} has {len(direction)} components; "
                      f"the contacts are {contacts.point.shape[1]}-D", 2)
    sigma = cs.effective_stress(contacts, args.volume)
    if not all(math.isfinite(v) for v in sigma.ravel()):
        return _error(f"{args.contacts}: the effective stress is not finite: check the forces and --volume", 2)
    try:
        root = prepare_directory(args.out or Path("results") / f"stress-{args.contacts.stem}", args.overwrite)
    except (ValueError, ResultDirectoryError) as exc:
        return _error(f"{args.contacts}: {exc}", 2)
    try:
        return _write_stress(args, contacts, direction, sigma, root)
    except OutputError as exc:
        return _error(str(exc), 2)


def _write_stress(args, contacts, direction, sigma, root) -> int:
    import json

    import numpy as np

    from . import __version__ as version
    from .granular import contact_stress as cs
    from .io.results import ResultWriter
    from .plots import granular as plots

    writer = ResultWriter(root)
    particles = np.unique(np.concatenate([contacts.particle_a, contacts.particle_b[contacts.particle_b >= 0]])).size
    pct, share_c, share_f = cs.force_share_above_percentiles(contacts)
    angle, magnitude = cs.force_orientation(contacts, direction)
    writer.csv("force_statistics.csv", {"percentile": pct, "contact_share": share_c, "force_share": share_f})
    writer.csv("force_orientation.csv", {"angle_deg": angle, "force_N": magnitude})
    writer.figure("figures/force_share.png", plots.force_share(pct, share_c, share_f))
    writer.figure("figures/force_orientation.png", plots.force_orientation(angle, magnitude))
    summary = {
        "poromech_version": version,
        "kind": "contact-stress",
        "contacts_file": str(args.contacts.resolve()),
        "volume_m3": args.volume,
        "pore_pressure_Pa": args.pressure,
        "effective_stress_Pa": sigma,
        "total_stress_Pa": cs.total_stress(sigma, args.pressure),
        "fabric_tensor": cs.fabric_tensor(contacts),
        "contacts": int(contacts.between_particles().size),
        "particles": int(particles),
        "coordination_number": cs.coordination_number(contacts, particles),
    }
    writer.json("summary.json", summary)
    print(json.dumps({k: summary[k] for k in ("effective_stress_Pa", "coordination_number")}, default=lambda a: np.round(a, 6).tolist()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
