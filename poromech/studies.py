"""How the cases of a study (``[study]`` / ``[sweep]``) run: one after another in the process
(the default), or as tasks on a Dask cluster — a local one of ``workers`` processes, or an
existing one at a scheduler's address (``dask scheduler`` and ``dask worker`` on several
machines, or a batch system's through dask-jobqueue).

Every case writes its own files (``fields/CASE/``, its checkpoints) into the run's result
directory, which the workers must therefore see (one machine, or a shared file system); its
results come back to the calling process, which merges the curves, draws the figures and writes
the summary exactly as a serial run does. A task is retried once if its worker is lost; a case
that fails is reported with its name and error after the others have finished.

Numba's threads: a local cluster's workers run one case at a time each, with the machine's cores
shared among them (``cores // workers`` threads, at least one), so that the cases do not
oversubscribe the cores; on an existing cluster each task takes the threads its worker was
started with (``dask worker --nthreads``, one task at a time per thread).
"""

from __future__ import annotations

import contextlib
import os
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

from .errors import SolverError
from .progress import Progress


@dataclass(frozen=True)
class Execution:
    """Where a study's cases run: ``workers`` local processes (1: in the process) or the Dask
    scheduler at ``scheduler``."""

    workers: int = 1
    scheduler: str | None = None

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ValueError(f"workers must be at least 1, got {self.workers}")

    @property
    def distributed(self) -> bool:
        """Whether the cases go to a Dask cluster."""
        return self.workers > 1 or self.scheduler is not None


_current: ContextVar[Execution] = ContextVar("study_execution", default=Execution())


@contextlib.contextmanager
def execution(workers: int = 1, scheduler: str | None = None) -> Iterator[Execution]:
    """Within the context, studies run as given (see the module docstring)."""
    token = _current.set(Execution(workers, scheduler))
    try:
        yield _current.get()
    finally:
        _current.reset(token)


Case = Callable[[str, Any, Progress], Any]


def run_cases(cases: Sequence[tuple[str, Any]], call: Case, progress: Progress) -> list:
    """``call(label, variant, progress)`` for each case of ``cases`` [(label, variant)], the
    results in the cases' order: in the process, or on the cluster of the current
    :func:`execution`. A failing case raises :class:`~poromech.errors.SolverError` naming it
    (on a cluster, after the others have finished, with every failure)."""
    current = _current.get()
    if not current.distributed or len(cases) < 2:
        results = []
        for label, variant in cases:
            try:
                results.append(call(label, variant, progress))
            except SolverError as exc:
                raise SolverError(f"{label + ': ' if label else ''}{exc}") from None
        return results
    return _on_cluster(cases, call, progress, current)


def _task(call: Case, label: str, variant: Any, quiet: bool, threads: int | None) -> Any:
    import numba

    if threads is not None:
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    return call(label, variant, Progress(quiet=quiet, plain=True))


def _on_cluster(cases, call, progress: Progress, current: Execution) -> list:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise SolverError("running a study on workers needs Dask: pip install 'poromech[cluster]'") from None
    with contextlib.ExitStack() as stack:
        if current.scheduler is not None:
            client = stack.enter_context(Client(current.scheduler))
            threads = None  # each worker's own
        else:
            cluster = stack.enter_context(LocalCluster(n_workers=current.workers, threads_per_worker=1, processes=True,
                                                       dashboard_address=":0", silence_logs=40))
            client = stack.enter_context(Client(cluster))
            threads = max(1, (os.cpu_count() or 1) // current.workers)
        if client.dashboard_link:
            progress.message(f"Dask dashboard: {client.dashboard_link}")
        futures = {client.submit(_task, call, label, variant, progress.quiet, threads, pure=False, retries=1): k
                   for k, (label, variant) in enumerate(cases)}
        results: list = [None] * len(cases)
        failures: list[str] = []
        with progress.task(f"study on {len(client.scheduler_info()['workers'])} workers", total=len(cases)) as advance:
            for future in as_completed(futures):
                k = futures[future]
                label = cases[k][0]
                try:
                    results[k] = future.result()
                except Exception as exc:  # noqa: BLE001 -- every case's failure is reported with its name
                    failures.append(f"case {label}: {type(exc).__name__}: {exc}")
                advance(1, info=f"{label} {'failed' if future.status == 'error' else 'done'}")
    if failures:
        raise SolverError(f"{len(failures)} of {len(cases)} cases failed: " + "; ".join(failures))
    return results
