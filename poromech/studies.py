"""How the cases of a study (``[study]`` / ``[sweep]``) run: one after another in the process
(the default), or as tasks on a Dask cluster — a local one of ``workers`` processes, or an
existing one at a scheduler's address (``dask scheduler`` and ``dask worker`` on several
machines, or a batch system's through dask-jobqueue).

Every case writes its own files (``fields/CASE/``, its checkpoints) into the run's result
directory, which the workers must therefore see (one machine, or a shared file system); its
results come back to the calling process, which merges the curves, draws the figures and writes
the summary exactly as a serial run does. A task whose worker is lost runs again on another
(Dask's own rescheduling; the study says so), one that raises is retried once, and a case that
fails is reported with its name and error after the others have finished. Each running case's
progress comes back as Dask events (:data:`PROGRESS_TOPIC`) and is shown as its own bar (or its
plain lines) beside the study's total.

Numba's threads: a local cluster's workers run one case at a time each, with the machine's cores
shared among them (``cores // workers`` threads, at least one), so that the cases do not
oversubscribe the cores; on an existing cluster each task takes the worker machine's cores
divided by the worker's task threads (``dask worker --nthreads``). BLAS runs on one thread
(:func:`one_blas_thread`).
"""

from __future__ import annotations

import contextlib
import itertools
import os
import time
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

from threadpoolctl import threadpool_limits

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


def one_blas_thread():
    """A context in which BLAS (OpenBLAS, MKL: the dense and sparse factorisations under NumPy
    and SciPy) runs on one thread. Every run uses it: the threads of the hot loops are Numba's,
    BLAS threads only fight them for the cores (a seed 000 suction took 76 s with two, 30 s with
    one), and a sum split over a machine-dependent number of threads rounds differently, so the
    same scenario would give other last digits on another machine or on a Dask worker (which
    sets one BLAS thread itself)."""
    return threadpool_limits(limits=1, user_api="blas")


def run_cases(cases: Sequence[tuple[str, Any]], call: Case, progress: Progress) -> list:
    """``call(label, variant, progress)`` for each case of ``cases`` [(label, variant)], the
    results in the cases' order: in the process, or on the cluster of the current
    :func:`execution`. A failing case raises :class:`~poromech.errors.SolverError` naming it
    (on a cluster, after the others have finished, with every failure). Progress: the study's
    total beside each running case's own."""
    current = _current.get()
    if not current.distributed or len(cases) < 2:
        results = []
        total = progress.task(f"study of {len(cases)} cases", total=len(cases)) if len(cases) > 1 \
            else contextlib.nullcontext(lambda n=1, info=None: None)  # one case: its own bar only
        with total as advance:
            for label, variant in cases:
                try:
                    results.append(call(label, variant, progress))
                except SolverError as exc:
                    raise SolverError(f"{label + ': ' if label else ''}{exc}") from None
                advance(1, info=f"{label} done")
        return results
    return _on_cluster(cases, call, progress, current)


PROGRESS_TOPIC = "poromech-progress"  # the Dask event topic of the cases' progress


class _RelayedTask:
    """A task of a case on a worker, sent to the calling process as Dask events (at most two a
    second while it runs)."""

    def __init__(self, emit: Callable[[dict], None], row: str, description: str, total: float | None) -> None:
        self.emit, self.row = emit, row
        self.done, self.info, self.sent = 0.0, "", 0.0
        emit({"row": row, "description": description, "total": total, "done": 0.0, "info": "", "state": "start"})

    def advance(self, n: float = 1, info: str | None = None) -> None:
        self.done += n
        if info is not None:
            self.info = info
        if time.monotonic() - self.sent >= 0.5:
            self.sent = time.monotonic()
            self.emit({"row": self.row, "done": self.done, "info": self.info, "state": "update"})

    def finish(self, ok: bool = True) -> None:
        self.emit({"row": self.row, "done": self.done, "info": self.info, "state": "done" if ok else "stopped"})


class _RelayedProgress(Progress):
    """The :class:`~poromech.progress.Progress` a case gets on a worker: its tasks and messages
    become rows and lines of the calling process's display."""

    def __init__(self, case: str) -> None:
        super().__init__(quiet=False, plain=True)
        from distributed import get_worker

        worker = get_worker()
        self.case, self.rows = case, itertools.count()
        self._emit = lambda msg: worker.log_event(PROGRESS_TOPIC, msg)

    def start(self, description: str, total: float | None) -> _RelayedTask:
        return _RelayedTask(self._emit, f"{self.case}#{next(self.rows)}", description, total)

    def message(self, text: str) -> None:
        self._emit({"message": f"{self.case}: {text}"})


class _Board:
    """The calling process's side of the relayed progress: one row per running task of a case."""

    def __init__(self, progress: Progress) -> None:
        self.progress, self.rows = progress, {}

    def __call__(self, event) -> None:
        msg = event[1]
        if "message" in msg:
            self.progress.message(msg["message"])
            return
        row = self.rows.get(msg["row"])
        if row is not None and msg["state"] == "start":  # a case run again (its worker was lost): a new row
            row[0].finish(ok=False)
            row = None
        if row is None:
            row = self.rows[msg["row"]] = [self.progress.start(msg.get("description", msg["row"]), msg.get("total")), 0.0]
        task, shown = row
        task.advance(msg["done"] - shown, info=msg["info"] or None)
        row[1] = msg["done"]
        if msg["state"] in ("done", "stopped"):
            task.finish(ok=msg["state"] == "done")
            del self.rows[msg["row"]]

    def close(self) -> None:
        for task, _ in self.rows.values():  # the rows of lost workers' tasks
            task.finish(ok=False)
        self.rows.clear()


def _task(call: Case, label: str, variant: Any, quiet: bool, threads: int | None) -> Any:
    import numba

    if threads is None:  # an existing cluster: the cores shared among the worker's own task threads
        from distributed import get_worker

        threads = (os.cpu_count() or 1) // max(1, get_worker().state.nthreads)
    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    with one_blas_thread():
        return call(label, variant, Progress(quiet=True) if quiet else _RelayedProgress(label))


def _on_cluster(cases, call, progress: Progress, current: Execution) -> list:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise SolverError("running a study on workers needs Dask: pip install 'poromech[cluster]'") from None
    board = _Board(progress)
    with contextlib.ExitStack() as stack:
        if current.scheduler is not None:
            client = stack.enter_context(Client(current.scheduler))
            threads = None  # each worker's share, found on the worker
        else:
            cluster = stack.enter_context(LocalCluster(n_workers=current.workers, threads_per_worker=1, processes=True,
                                                       dashboard_address=":0", silence_logs=40))
            client = stack.enter_context(Client(cluster))
            threads = max(1, (os.cpu_count() or 1) // current.workers)
        if client.dashboard_link:
            progress.message(f"Dask dashboard: {client.dashboard_link}")
        results: list = [None] * len(cases)
        failures: list[str] = []
        try:  # the total's row first, then the cases' rows as they start
            with progress.task(f"study on {len(client.scheduler_info()['workers'])} workers", total=len(cases)) as advance:
                if not progress.quiet:
                    client.subscribe_topic(PROGRESS_TOPIC, board)  # before the tasks, so that no case's start is missed
                futures = {client.submit(_task, call, label, variant, progress.quiet, threads, pure=False, retries=1): k
                           for k, (label, variant) in enumerate(cases)}
                for future in as_completed(futures):
                    k = futures[future]
                    label = cases[k][0]
                    try:
                        results[k] = future.result()
                    except Exception as exc:  # noqa: BLE001 -- every case's failure is reported with its name
                        failures.append(f"case {label}: {type(exc).__name__}: {exc}")
                    advance(1, info=f"{label} {'failed' if future.status == 'error' else 'done'}")
                lost = client.run_on_scheduler(lambda keys, dask_scheduler=None: {
                    key: dask_scheduler.tasks[key].suspicious for key in keys if key in dask_scheduler.tasks},
                    [future.key for future in futures])
        finally:
            board.close()
        for future, k in futures.items():
            if lost.get(future.key) and future.status == "finished":
                progress.message(f"case {cases[k][0]}: its worker was lost while running it; it ran again on another "
                                 "worker and completed")
    if failures:
        raise SolverError(f"{len(failures)} of {len(cases)} cases failed: " + "; ".join(failures))
    return results
