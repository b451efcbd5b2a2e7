"""Command line: ``poromech run | examples | check``.

Exit status: 0 success; 2 bad input (scenario, overrides, result directory); 3 the solver stopped
(divergence, no convergence) with a message saying where and when.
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

    sub.add_parser("examples", help="list the built-in examples", description="List the built-in examples and where their TOML files are.")

    check = sub.add_parser("check", help="validate a scenario and print it resolved", description="Validate a scenario without running it; print the resolved TOML.")
    check.add_argument("scenario", help="TOML file or example name")
    check.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key (repeatable)")
    return parser


def _error(message: str, status: int) -> int:
    print(f"poromech: error: {message}", file=sys.stderr)
    return status


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from .io.results import ResultDirectoryError
    from .scenarios import loader

    if args.command is None:
        _parser().print_help()
        return 0
    if args.command == "examples":
        rows = loader.list_examples()
        width = max(len(name) for name, *_ in rows)
        for name, kind, title, path in rows:
            print(f"{name:<{width}}  [{kind}]  {title}")
        print(f"\nTOML files live in {loader.EXAMPLES_DIR}; copy one, edit it, then `poromech run FILE`.")
        return 0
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
        print(f"# {scenario.origin}: valid scenario of kind '{scenario.kind}'", file=sys.stderr)
        return 0

    from .scenarios.run import run_scenario

    out = resume or args.out or Path("results") / Path(args.scenario).stem
    try:
        summary = run_scenario(scenario, out, overwrite=args.overwrite, quiet=args.quiet, resume=resume is not None)
    except ResultDirectoryError as exc:
        return _error(str(exc), 2)
    except SolverError as exc:
        return _error(f"the run stopped: {exc}\nfiles written so far are in {out}", 3)
    except (ValueError, FileNotFoundError) as exc:
        return _error(f"{scenario.origin}: {exc}\nfiles written so far are in {out}", 2)
    if not args.quiet:
        print(f"done in {summary['wall_time_s']:.2f} s; results in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
