"""Callbacks of the stepping loop (:func:`poromech.stepping.loop.integrate`): curves, frames,
contour snapshots, checkpoints, progress and the divergence guard. Each is a small object
composed by the run; those with state hand it to the checkpoint (``arrays``/``restore``)."""

from __future__ import annotations

import time
import zipfile
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import SolverError
from ..io.atomic import write_with
from ..io.results import ResultDirectoryError, ResultWriter
from .loop import Callback, Run, Trial, checkpoint_arrays

Snapshot = tuple[float, np.ndarray, dict[str, np.ndarray]]  # (where on the load path, deformed xy, fields)


class RecordCurve(Callback):
    """Rows of a table: ``row(run)`` gives a mapping of column to a value (one row) or to
    equal-length arrays (several rows, e.g. an isochrone). ``initial(run)``, if given, is the
    first row of a fresh run; ``at_stops_only`` records at stops only."""

    def __init__(self, name: str, row: Callable[[Run], Mapping[str, Any]], initial: Callable[[Run], Mapping[str, Any]] | None = None,
                 at_stops_only: bool = False) -> None:
        self.name, self.row, self.initial, self.at_stops_only = name, row, initial, at_stops_only
        self.columns: dict[str, list] = {}

    def _append(self, values: Mapping[str, Any]) -> None:
        for key, value in values.items():
            column = self.columns.setdefault(key, [])
            if np.ndim(value) == 0:
                column.append(value)
            else:
                column.extend(list(value))

    def start(self, run: Run) -> None:
        if not run.resumed and self.initial is not None:
            self._append(self.initial(run))

    def step(self, run: Run) -> None:
        if run.at_stop or not self.at_stops_only:
            self._append(self.row(run))

    def table(self) -> dict[str, np.ndarray]:
        """The recorded rows as columns of arrays."""
        return {k: np.asarray(v) for k, v in self.columns.items()}

    def arrays(self) -> dict:
        return self.table()

    def restore(self, arrays: Mapping[str, Any]) -> None:
        self.columns = {k: list(v) for k, v in arrays.items()}


class WriteFrames(Callback):
    """VTU frames: ``write(run)`` writes one frame of each series in ``series`` through the
    result writer, at the start of a fresh run when ``initial`` and whenever ``when(run)``.
    The frame lists travel in the checkpoint, so a resumed run continues its series."""

    name = "frames"

    def __init__(self, writer: ResultWriter, write: Callable[[Run], None], when: Callable[[Run], bool],
                 series: Sequence[str] = ("",), initial: bool = True) -> None:
        self.writer, self.write, self.when, self.series, self.initial = writer, write, when, list(series), initial

    def start(self, run: Run) -> None:
        if not run.resumed and self.initial:
            self.write(run)

    def step(self, run: Run) -> None:
        if self.when(run):
            self.write(run)

    def arrays(self) -> dict:
        out = {}
        for k, series in enumerate(self.series):
            frames = self.writer.frames(series)
            out[f"{k}_times"] = np.array([t for t, _ in frames], dtype=float)
            out[f"{k}_files"] = np.array([f for _, f in frames], dtype=str)
        return out

    def restore(self, arrays: Mapping[str, Any]) -> None:
        for k, series in enumerate(self.series):
            if f"{k}_times" in arrays:
                self.writer.restore_frames(series, list(zip(arrays[f"{k}_times"], [str(f) for f in arrays[f"{k}_files"]])))


class Snapshots(Callback):
    """Fields for contour figures: ``take(run)`` returns ``(where, xy, fields)`` when
    ``when(run, taken)`` holds after a step (``taken`` the number of snapshots so far); with
    ``repeat``, as long as it holds (a step that passed several snapshot positions). ``at`` names
    the load-path coordinate ``where`` in checkpoints."""

    name = "snapshots"

    def __init__(self, take: Callable[[Run], Snapshot], when: Callable[[Run, int], bool], at: str = "where",
                 repeat: bool = False) -> None:
        self.take, self.when, self.at, self.repeat = take, when, at, repeat
        self.taken: list[Snapshot] = []

    def step(self, run: Run) -> None:
        while self.when(run, len(self.taken)):
            self.taken.append(self.take(run))
            if not self.repeat:
                break

    def arrays(self) -> dict:
        return snapshot_arrays(self.taken, self.at)

    def restore(self, arrays: Mapping[str, Any]) -> None:
        self.taken = snapshots_from(arrays, self.at)


class CheckpointError(ResultDirectoryError):
    """A checkpoint cannot be resumed from (damaged, or written for another scenario)."""


class Checkpoint(Callback):
    """Checkpoints at every ``every``-th stop (not the last), written atomically into ``path``;
    with ``keep_final`` also at the end, marked finished (a resumed sweep then skips the case).
    It saves the integrator's state, the control and every named callback, and is what
    :func:`poromech.stepping.loop.integrate` resumes from (``load``). ``fingerprint`` (the
    SHA-256 of the run's scenario.toml) is stored with it, and a checkpoint with another one is
    refused, so an edited scenario cannot continue a run begun with the old one."""

    name = "checkpoint"

    def __init__(self, path: Path, every: int, control, callbacks: Sequence[Callback], keep_final: bool = False,
                 fingerprint: str | None = None) -> None:
        self.path, self.every, self.control, self.callbacks, self.keep_final = Path(path), every, control, callbacks, keep_final
        self.fingerprint = fingerprint
        self.tic = time.perf_counter()
        self.wall_before = 0.0  # wall time of the run before it was resumed [s]
        self.finished = False

    @classmethod
    def for_case(cls, writer: ResultWriter, label: str, every: int, control, callbacks: Sequence[Callback],
                 keep_final: bool = False) -> "Checkpoint":
        """The checkpoint ``checkpoints/CASE.npz`` of a result directory, fingerprinted with the
        directory's scenario.toml."""
        return cls(checkpoint_path(writer, label), every, control, callbacks, keep_final, writer.scenario_sha256)

    def wall_time(self) -> float:
        """Wall time of the run [s], including the time before a resume."""
        return self.wall_before + time.perf_counter() - self.tic

    def load(self) -> dict | None:
        """The arrays of the checkpoint, or None when there is none. Raises
        :class:`CheckpointError` for a file that is not a checkpoint of this scenario."""
        if not self.path.exists():
            return None
        try:
            with np.load(self.path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            arrays["loop.steps"]
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
            raise CheckpointError(f"{self.path}: not a readable checkpoint ({type(exc).__name__}); "
                                  "delete it to restart that case from the beginning") from None
        stored = str(arrays.get("checkpoint.scenario_sha256", ""))
        if self.fingerprint is not None and stored != self.fingerprint:
            raise CheckpointError(f"{self.path} was written for another scenario.toml (the file changed after the run "
                                  "started); restore it, or start a new run into another directory")
        self.wall_before = float(arrays.get("checkpoint.wall_s", 0.0))
        self.finished = bool(arrays.get("checkpoint.finished", False))
        return arrays

    def save(self, run: Run, finished: bool) -> None:
        """Writes a checkpoint of the loop, the control and every named callback (atomically;
        ``finished`` marks the last)."""
        arrays = checkpoint_arrays(run, self.control, [cb for cb in self.callbacks if cb is not self])
        arrays["checkpoint.finished"] = finished
        arrays["checkpoint.wall_s"] = self.wall_time()
        if self.fingerprint is not None:
            arrays["checkpoint.scenario_sha256"] = self.fingerprint
        save_arrays(self.path, arrays)

    def step(self, run: Run) -> None:
        if run.at_stop and run.stop % self.every == 0 and run.stop < run.integrator.stops:
            self.save(run, finished=False)

    def finish(self, run: Run) -> None:
        if self.keep_final and not (run.resumed and self.finished):
            self.save(run, finished=True)


class ShowProgress(Callback):
    """A progress bar over the stops: ``info(run)`` is shown beside it; ``every_step``
    refreshes it after every accepted step, not only at stops."""

    def __init__(self, progress, description: str, info: Callable[[Run], str] | None = None, every_step: bool = False) -> None:
        self.progress, self.description, self.info, self.every_step = progress, description, info, every_step
        self._task = None
        self._finished = False

    def start(self, run: Run) -> None:
        self._task = self.progress.start(self.description, total=run.integrator.stops)
        self._finished = False
        self._task.advance(run.stop)

    def step(self, run: Run) -> None:
        if run.at_stop or self.every_step:
            self._task.advance(1 if run.at_stop else 0, info=self.info(run) if self.info is not None else None)

    def finish(self, run: Run) -> None:
        self._finished = True

    def close(self) -> None:
        if self._task is not None:
            self._task.finish(ok=self._finished)  # a run that stopped on an error is not reported done
            self._task = None


class DivergenceGuard(Callback):
    """Stops the run, before the control judges it, on a trial that ``diverged(run, trial)``
    describes: a message saying where and when, and the value found."""

    def __init__(self, diverged: Callable[[Run, Trial], str | None]) -> None:
        self.diverged = diverged

    def check(self, run: Run, trial: Trial) -> None:
        message = self.diverged(run, trial)
        if message:
            raise SolverError(message)


# -- when to act -------------------------------------------------------------------------------
def at_stops(stops) -> Callable[..., bool]:
    """A predicate for ``WriteFrames``/``Snapshots``: true after a step that reached one of ``stops``."""
    stops = set(stops)
    return lambda run, *_: run.at_stop and run.stop in stops


def every_stop(every: int, also=(), last: int | None = None) -> Callable[..., bool]:
    """True after a step that reached every ``every``-th stop, one of ``also``, or ``last``."""
    also = set(also)
    return lambda run, *_: run.at_stop and (run.stop % every == 0 or run.stop in also or run.stop == last)


# -- checkpoint files -----------------------------------------------------------------------------
def checkpoint_path(writer: ResultWriter, label: str) -> Path:
    """``checkpoints/CASE.npz`` of a result directory."""
    return writer.path(f"checkpoints/{label or 'single'}.npz")


def save_arrays(path: Path, arrays: Mapping[str, object]) -> None:
    """Write a checkpoint atomically (the previous one stays readable until it is replaced)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_with(path, lambda tmp: np.savez(tmp, **arrays))


def remove_checkpoints(writer: ResultWriter) -> None:
    """Delete the checkpoints of a complete run (summary.json marks it complete from then on)."""
    folder = writer.path("checkpoints")
    if folder.exists():
        for ckpt in folder.glob("*.npz"):
            ckpt.unlink()
        folder.rmdir()


def snapshot_arrays(snapshots: list[Snapshot], at: str) -> dict[str, np.ndarray]:
    """Checkpoint entries of the snapshots; ``at`` names their load-path coordinate."""
    arrays: dict = {"n_snapshots": len(snapshots)}
    for k, (where, xy, fields) in enumerate(snapshots):
        arrays[f"snap{k}_{at}"] = where
        arrays[f"snap{k}_xy"] = xy
        arrays[f"snap{k}_names"] = np.array(list(fields))
        arrays.update({f"snap{k}_{n}": v for n, v in fields.items()})
    return arrays


def snapshots_from(data: Mapping[str, np.ndarray], at: str) -> list[Snapshot]:
    """The snapshots written by :func:`snapshot_arrays`."""
    out = []
    for k in range(int(data.get("n_snapshots", 0))):
        names = [str(n) for n in data[f"snap{k}_names"]]
        out.append((float(data[f"snap{k}_{at}"]), data[f"snap{k}_xy"], {n: data[f"snap{k}_{n}"] for n in names}))
    return out
