"""Run a validated scenario into a result directory (see ``poromech.io.results``)."""

from __future__ import annotations

import inspect
import platform
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from .. import __version__
from ..io.atomic import remove_temporaries
from ..io.results import ResultDirectoryError, ResultWriter, holds_unfinished_run, prepare_directory, sha256_of_file
from ..progress import Progress
from ..studies import one_blas_thread
from .loader import Scenario, dump_toml


def supports_resume(scenario: Scenario) -> bool:
    """Whether the scenario kind can resume from a checkpoint (its ``run`` takes ``resume``)."""
    return "resume" in inspect.signature(scenario.runner()).parameters


def run_scenario(scenario: Scenario, out: str | Path, overwrite: bool = False, quiet: bool = False, resume: bool = False) -> dict:
    """Write ``scenario.toml``, run the solver of the scenario's kind, then ``summary.json``.

    ``summary.json`` is written last: its presence marks a complete run. With ``resume`` the
    run continues from the checkpoints in ``out`` (kinds whose runner accepts ``resume``).
    BLAS runs on one thread (:func:`~poromech.studies.one_blas_thread`). Returns the summary."""
    if resume:
        root = Path(out)
        if not supports_resume(scenario):
            raise ResultDirectoryError(f"{root}: scenarios of kind '{scenario.kind}' have no checkpoints to resume from; "
                                       "run it again instead")
        remove_temporaries(root)
    else:
        unfinished = not overwrite and holds_unfinished_run(out)
        root = prepare_directory(out, overwrite)
        if unfinished:
            print(f"poromech: {root} held an unfinished run; this run starts afresh there "
                  f"(`poromech run --resume {root}` continues an unfinished run instead)", file=sys.stderr)
    writer = ResultWriter(root)
    scenario_file = writer.path("scenario.toml") if resume else writer.text("scenario.toml", dump_toml(scenario.model))
    writer.scenario_sha256 = sha256_of_file(scenario_file)
    if resume and not any(writer.path("checkpoints").glob("*.npz")):
        print(f"poromech: {root} has no checkpoint yet; the run starts from the beginning", file=sys.stderr)
    progress = Progress(quiet=quiet)
    started = datetime.now(timezone.utc)
    tic = time.perf_counter()
    runner = scenario.runner()
    with one_blas_thread():
        figures = runner(scenario.model, writer, progress, resume=True) if resume else runner(scenario.model, writer, progress)
    wall = time.perf_counter() - tic
    summary = {
        "poromech_version": __version__,
        "kind": scenario.kind,
        "title": getattr(scenario.model, "title", ""),
        "source": scenario.origin,
        "started_utc": started.isoformat(timespec="seconds"),
        "wall_time_s": wall,
        "python": platform.python_version(),
        "scenario_sha256": writer.scenario_sha256,
        **figures,
    }
    writer.json("summary.json", summary)
    return summary
